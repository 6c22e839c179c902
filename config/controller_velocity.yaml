# The `controller` node on a velocity-controlled base (README "Velocity-base mode"): load it
# after config/controller.yaml (which the node loads first), e.g.
#   ppc-controller --ros-args --params-file config/controller_velocity.yaml
# ppc-sim / ppc-graph --base velocity apply the control-law keys below over controller.yaml.
controller:
  ros__parameters:
    output: cmd_vel               # publish the EPKC's (v_c, omega_c) as the command on cmd_vel_topic
    state_input: odom             # pose and (vx, omega_z) from the robot's /odom alone
