"""Record an in-process run (``ppc_ros.sim.simulate``) as the bag the graph's recorder writes.

Every message is built by the function the publishing node calls, from the loop's values at
the same step, and serialised with ``rclpy.serialization`` (no DDS):

* ``/odom`` (plant, every step t_k, k = 0…K−1): ``odometry_msg(t_k, pose_k, body_twist_k)``;
* ``/joint_states`` (plant, every step): ``joint_state_msg(t_k, Ω_k, τ_applied,k, true params)``;
* ``/wheel_torque`` (controller, every step it ran, k = 0…K−2):
  ``wheel_torque_msg(t_k, τ_cmd,k, nominal params)``;
* ``/controller/reference`` (controller, every step that tracked a fresh plan, i.e. a row of
  ``ref_pose`` that is not NaN): ``reference_cdr(t_k, Xr_k, Ω_r,k)``; left out with
  ``reference=False`` (a bag recorded before the controller published it);
* ``/reference_trajectory`` (planner, every planning tick with a plan):
  ``plan_to_trajectory_cdr(t_ns, plan)``, and the planner's ``/diagnostics`` with
  ``solve_time_ms`` (``solver_status: not run`` when nothing was solved);
* ``/obstacles`` (obstacle node, every obstacle tick): ``obstacles_to_pointcloud``;
* ``/goal_pose`` once at t = 0; ``custom_data`` as the recorder writes it.

Log time = stamp (a sim-clock recorder, ``ppc_ros.log_clock: sim``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ppc_ros.bags.writer import BagWriter, default_qos


def record_sim(result, components, path: Path, repeat_first: int = 0, reference: bool = True,
               plans: bool = True) -> Path:
    """Write ``result`` (a ``SimResult``) of ``components`` (``sim.build``) to bag ``path``.

    ``repeat_first``: extra copies of the t_0 ``/odom`` and ``/joint_states`` (a lockstep
    graph's plant re-publishes t_0 until every node is up). ``reference`` / ``plans``: write
    ``/controller/reference`` / ``/reference_trajectory`` (and the planner's diagnostics).
    """
    from rclpy.serialization import serialize_message

    from ppc_ros.conversions.diagnostics import diagnostic_array
    from ppc_ros.conversions.obstacles import obstacles_to_pointcloud
    from ppc_ros.conversions.state import joint_state_msg, odometry_msg
    from ppc_ros.conversions.tracked_reference import reference_cdr
    from ppc_ros.conversions.trajectory import goal_msg, plan_to_trajectory_cdr
    from ppc_ros.conversions.wrench import wheel_torque_msg
    from ppc_ros.geometry import seconds_to_ns
    from ppc_ros.obstacles import obstacle_ids
    from ppc_ros.sim import TS_NS

    sc, opts = components.scenario, components.options
    a = result.arrays
    k_end = a['t'].shape[0]
    custom = {
        'ppc_ros.scenario': sc.name,
        'ppc_ros.robot_radius': repr(float(sc.robot_radius)),
        'ppc_ros.goal_position_tolerance': repr(float(sc.goal_tolerance['position_m'])),
        'ppc_ros.goal_heading_tolerance': repr(float(sc.goal_tolerance['heading_rad'])),
        'ppc_ros.log_clock': 'sim',
    }
    ids = obstacle_ids(components.obstacles)
    decisions = {seconds_to_ns(d.t): d for d in result.plans} if plans else {}
    types = {
        '/odom': 'nav_msgs/msg/Odometry',
        '/joint_states': 'sensor_msgs/msg/JointState',
        '/wheel_torque': 'geometry_msgs/msg/WrenchStamped',
        '/reference_trajectory': 'trajectory_msgs/msg/MultiDOFJointTrajectory',
        '/obstacles': 'sensor_msgs/msg/PointCloud2',
        '/goal_pose': 'geometry_msgs/msg/PoseStamped',
        '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
    }
    if reference:
        types['/controller/reference'] = 'nav_msgs/msg/Odometry'
    with BagWriter(path, custom_data=custom) as bag:
        for topic, msgtype in types.items():
            bag.add_topic(topic, msgtype, [default_qos()])
        bag.write('/goal_pose', serialize_message(goal_msg(0, sc.goal)), 0)
        for k in range(k_end):
            t_ns = k * TS_NS
            assert seconds_to_ns(a['t'][k]) == t_ns
            if k % opts.obstacle_every == 0:
                cloud = obstacles_to_pointcloud(t_ns, a['obstacles'][k], ids)
                bag.write('/obstacles', serialize_message(cloud), t_ns)
            d = decisions.get(t_ns)
            if d is not None and d.plan is not None:
                bag.write('/reference_trajectory', plan_to_trajectory_cdr(t_ns, d.plan), t_ns)
                solved = d.solved
                values = {
                    'solver_status': str(solved.status) if solved is not None else 'not run',
                    'solve_time_ms': (1e3 * float(solved.solve_time_s)
                                      if solved is not None else 0.0),
                }
                diag = diagnostic_array(t_ns, 'planner', 0, 'ok', values)
                bag.write('/diagnostics', serialize_message(diag), t_ns)
            odom = odometry_msg(t_ns, a['pose'][k], a['body_twist'][k])
            js = joint_state_msg(t_ns, a['wheel_velocity'][k], a['torque'][k],
                                 components.plant_params)
            for _ in range(1 + (repeat_first if k == 0 else 0)):
                bag.write('/odom', serialize_message(odom), t_ns)
                bag.write('/joint_states', serialize_message(js), t_ns)
            if k < k_end - 1:  # the loop ends at t_K before the controller runs
                wt = wheel_torque_msg(t_ns, np.asarray(a['torque_cmd'][k]), components.nominal)
                bag.write('/wheel_torque', serialize_message(wt), t_ns)
                if reference and not np.isnan(a['ref_pose'][k]).any():
                    bag.write('/controller/reference',
                              reference_cdr(t_ns, a['ref_pose'][k], a['ref_velocity'][k]), t_ns)
    return path
