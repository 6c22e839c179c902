"""``ppc-stress`` and its generator (ppc_ros.stress, ppc_ros.tools.stress; docs/stress.md).

* the generator is deterministic per seed, and ``--count 1 --seed S+i`` rewrites scenario i
  of a ``--seed S`` run byte for byte;
* every generated scenario passes ``ppc_ros.scenario`` validation;
* the feasibility rules hold on 200 generated scenarios, checked here independently of the
  generator's own checks (finer sampling of the obstacle models): obstacles slower than the
  robot, start clear at t = 0 and over the first seconds, goal clear over the whole run;
* hand-built scenarios that break a rule are rejected by ``check_feasibility``;
* a fixed-seed slice of 10 short scenarios runs end to end through the CLI with 2 workers:
  every run reaches the goal without collision, and the report says so.
"""

import json
import math
from collections import Counter

import numpy as np
import pytest
import yaml

from ppc_ros.errors import ConfigError
from ppc_ros.obstacles import load_obstacles
from ppc_ros.scenario import load_scenario, validate_obstacles, validate_scenario_dict
from ppc_ros.stress import (
    ROBOT_V_MAX,
    StressSettings,
    check_feasibility,
    generate_scenario,
    motion_max_speed,
    scenario_yaml,
)
from ppc_ros.tools import stress as cli

SETTINGS = StressSettings()
PROPERTY_SEEDS = range(1000, 1200)
# The end-to-end slice: 10 short scenarios (3 m x 3 m area, 1-5 obstacles). Seeds 518-527
# hold every motion type, every disturbance profile, both paper horizons and a workspace.
SLICE_SEED = 518
SLICE_ARGS = ['--count', '10', '--seed', str(SLICE_SEED), '--area', '3', '--obstacles', '1,5']
CHECK_DT = 0.02  # s, finer than the generator's 0.05 s
# Between the generator's 0.05 s samples an obstacle (<= 0.36 m/s) moves <= 9 mm.
CLEARANCE_SLACK = 0.36 * 0.05 / 2.0 + 1e-4


@pytest.fixture(scope='module')
def generated(tmp_path_factory):
    """The 200 property scenarios, drawn by the CLI's workers (--generate-only --jobs 2)."""
    out = tmp_path_factory.mktemp('generated')
    code = cli.main(['--count', str(len(PROPERTY_SEEDS)), '--seed', str(PROPERTY_SEEDS[0]),
                     '--generate-only', '--jobs', '2', '--no-progress', '--out', str(out)])
    assert code == 0
    return {seed: yaml.safe_load((out / f'stress-{seed}.yaml').read_text())
            for seed in PROPERTY_SEEDS}


def _track(models, t_end):
    """(K, M, 5) obstacle states every CHECK_DT over [0, t_end]."""
    times = np.arange(0.0, t_end + 1e-9, CHECK_DT)
    return times, np.array([[ob.state(float(t)) for ob in models] for t in times])


def _clearance(states, radii, robot, point):
    """Per sample, least ‖p_obs − point‖ − r_obs − r_robot (m)."""
    d = np.hypot(states[:, :, 0] - point[0], states[:, :, 1] - point[1])
    return (d - radii[None, :] - robot).min(axis=1)


def test_generator_is_deterministic_per_seed():
    a = scenario_yaml(generate_scenario(7))
    b = scenario_yaml(generate_scenario(7))
    assert a == b
    assert a != scenario_yaml(generate_scenario(8))
    other = StressSettings(area=(0.0, 4.0, 0.0, 4.0))
    assert scenario_yaml(generate_scenario(7, other)) != a
    horizons = StressSettings(horizons=(15, 50))
    assert {generate_scenario(s, horizons)['planner']['horizon'] for s in range(8)} == {15, 50}


def test_count_one_regenerates_the_identical_yaml(tmp_path):
    run = tmp_path / 'run'
    one = tmp_path / 'one'
    assert cli.main(['--count', '3', '--seed', '40', '--generate-only', '--no-progress',
                     '--out', str(run)]) == 0
    assert cli.main(['--count', '1', '--seed', '42', '--generate-only', '--no-progress',
                     '--out', str(one)]) == 0
    written = (run / 'stress-42.yaml').read_text()
    assert (one / 'stress-42.yaml').read_text() == written
    assert written == scenario_yaml(generate_scenario(42))


def test_every_generated_scenario_validates(generated, tmp_path):
    for seed, data in generated.items():
        path = tmp_path / f'stress-{seed}.yaml'
        path.write_text(scenario_yaml(data))
        sc = load_scenario(path)
        assert sc.name == f'stress-{seed}'
        assert 1 <= len(sc.obstacles) <= 8
    for seed in list(PROPERTY_SEEDS)[:5]:  # the workers wrote what the seed draws
        assert generated[seed] == generate_scenario(seed)


def test_generated_scenarios_cover_the_schema(generated):
    motions = Counter(ob['motion']['type'] for d in generated.values() for ob in d['obstacles'])
    profiles = Counter(d['disturbance']['profile'] for d in generated.values())
    counts = Counter(len(d['obstacles']) for d in generated.values())
    horizons = Counter(d['planner']['horizon'] for d in generated.values())
    assert set(motions) == {'static', 'linear', 'arc', 'weave', 'spline'}
    assert set(profiles) == {'paper', 'pwl', 'constant', 'none'}
    assert set(counts) == set(range(1, 9))
    assert set(horizons) == {14, 19}
    for d in generated.values():  # the paper's horizons: 14 static-only, 19 dynamic
        dynamic = any(ob['motion']['type'] != 'static' for ob in d['obstacles'])
        assert d['planner']['horizon'] == (19 if dynamic else 14)
    assert 0 < sum('workspace' in d for d in generated.values()) < len(generated)
    assert any(ob['motion'].get('loop') for d in generated.values() for ob in d['obstacles'])


def test_feasibility_properties_hold(generated):
    margin = SETTINGS.margin - CLEARANCE_SLACK
    for seed, data in generated.items():
        sc = validate_scenario_dict(data, data['name'])
        models = load_obstacles(sc.obstacles)
        radii = np.array([ob.radius for ob in models])
        times, states = _track(models, float(sc.time_limit_s))
        speed = np.hypot(states[:, :, 2], states[:, :, 3])
        assert speed.max() <= SETTINGS.obstacle_speed_max + 1e-6, seed
        assert speed.max() < ROBOT_V_MAX, seed
        # finite differences agree with the model velocities (no jumps)
        steps = np.hypot(*np.moveaxis(np.diff(states[:, :, :2], axis=0), 2, 0)) / CHECK_DT
        assert steps.max() <= SETTINGS.obstacle_speed_max + 1e-3, seed

        early = times <= SETTINGS.start_clear_s
        at_start = _clearance(states, radii, sc.robot_radius, sc.start)
        at_goal = _clearance(states, radii, sc.robot_radius, sc.goal)
        assert at_start[0] >= margin, seed  # not spawned on the start
        assert at_start[early].min() >= margin, seed  # not rammed at rest
        assert at_goal.min() >= margin, seed  # never on (or parked on) the goal
        assert math.dist(sc.start[:2], sc.goal[:2]) >= SETTINGS.min_distance
        x0, x1, y0, y1 = SETTINGS.area
        for pose in (sc.start, sc.goal):
            assert x0 <= pose[0] <= x1 and y0 <= pose[1] <= y1
        assert 'witness:' in data['description']


def _base(obstacles, **extra):
    data = {'name': 'hand', 'start': {'x': 0.0, 'y': 0.0, 'theta_deg': 0.0},
            'goal': {'x': 3.0, 'y': 0.0, 'theta_deg': 0.0}, 'time_limit_s': 40.0,
            'obstacles': obstacles, 'disturbance': {'profile': 'none'}}
    data.update(extra)
    return data


def test_feasible_hand_scenario_passes():
    feas = check_feasibility(_base([
        {'id': 1, 'radius': 0.2, 'motion': {'type': 'static', 'position': [1.5, 1.5]}}]))
    assert feas.ok, feas.problems
    assert feas.witness['path'] == 'straight'
    assert feas.witness['arrival_s'] <= 30.0


@pytest.mark.parametrize(('obstacle', 'problem'), [
    # parked on the goal disc (touching it: the scenario loader rejects overlap itself)
    ({'type': 'static', 'position': [3.0, 0.55]}, 'goal clearance'),
    ({'type': 'static', 'position': [3.2, 0.3]}, 'invalid'),
    # spline that ends on the goal
    ({'type': 'spline', 'waypoints': [[3.0, 3.0], [3.0, 0.1]], 'speed': 0.2}, 'goal clearance'),
    # rams the robot at rest at the start after 2 s
    ({'type': 'linear', 'start': [0.0, 1.0], 'heading_deg': -90.0, 'speed': 0.1},
     'start clearance'),
    # faster than the robot
    ({'type': 'linear', 'start': [-5.0, 5.0], 'heading_deg': 90.0, 'speed': 0.5}, '0.500 m/s'),
    # a weave whose along-track speed is slow but whose |v| is not
    ({'type': 'weave', 'start': [10.0, 10.0], 'heading_deg': 0.0, 'speed': 0.3,
      'amplitude': 0.5, 'wavelength': 1.0}, 'm/s >'),
])
def test_infeasible_hand_scenarios_are_rejected(obstacle, problem):
    feas = check_feasibility(_base([{'id': 1, 'radius': 0.2, 'motion': obstacle}]))
    assert not feas.ok
    assert any(problem in p for p in feas.problems), feas.problems


def test_blocked_route_has_no_witness():
    # a ring of static discs round the goal: every path to it is closed
    ring = [{'id': i + 1, 'radius': 0.3, 'motion': {'type': 'static', 'position': [
        round(3.0 + 1.0 * math.cos(a), 3), round(1.0 * math.sin(a), 3)]}}
        for i, a in enumerate(np.linspace(0.0, 2.0 * math.pi, 12, endpoint=False))]
    feas = check_feasibility(_base(ring))
    assert not feas.ok
    assert feas.problems == ['no witness motion along the candidate paths']
    # a gate that opens: a linear obstacle crossing the line at t ≈ 5 s forces a wait
    crossing = [{'id': 1, 'radius': 0.3, 'motion': {'type': 'linear', 'start': [1.5, -1.5],
                                                     'heading_deg': 90.0, 'speed': 0.3}}]
    assert check_feasibility(_base(crossing)).ok


def test_weave_speed_is_the_peak_speed():
    m = {'type': 'weave', 'speed': 0.2, 'amplitude': 0.3, 'wavelength': 1.5}
    ob = load_obstacles(validate_obstacles([{'id': 1, 'radius': 0.2, 'motion': {
        **m, 'start': [0.0, 0.0], 'heading_deg': 0.0}}]))[0]
    peak = max(math.hypot(*ob.state(t)[2:4]) for t in np.arange(0.0, 20.0, 0.01))
    assert motion_max_speed(m) == pytest.approx(peak, rel=1e-4)


def test_settings_reject_bad_values():
    with pytest.raises(ConfigError, match='obstacle_speed_max'):
        StressSettings(obstacle_speed_max=0.45)
    with pytest.raises(ConfigError, match='max_obstacles'):
        StressSettings(min_obstacles=3, max_obstacles=2)
    with pytest.raises(ConfigError, match='area'):
        StressSettings(area=(0.0, -1.0, 0.0, 1.0))
    with pytest.raises(ConfigError, match='witness_speed'):
        StressSettings(witness_speed=0.25)
    with pytest.raises(ConfigError, match=r'horizons\[1\]: expected an integer in \[1, 200\]'):
        StressSettings(horizons=(14, 201))
    with pytest.raises(ConfigError, match=r'obstacle_speed_max: expected a number in \(0, 0\.45\)'):
        StressSettings(obstacle_speed_max=0.45)
    assert StressSettings(horizons=[15, 50.0], area=[0, 4, 0, 4]).to_dict()['horizons'] == [15, 50]
    assert StressSettings(area=[0, 4, 0, 4]).area == (0.0, 4.0, 0.0, 4.0)
    with pytest.raises(ConfigError, match='seed'):
        generate_scenario(-1)


@pytest.mark.parametrize(('argv', 'name'), [
    (['--count', '0'], '--count'),
    (['--seed', 'x'], '--seed'),
    (['--jobs', '-2'], '--jobs'),
    (['--goal-rate', '1.5'], '--goal-rate'),
    (['--horizon', 'long'], '--horizon'),
    (['--area', '0,1,2'], '--area'),
    (['--obstacles', '5,2'], '--obstacles'),
    (['--obstacles', '0,2'], '--obstacles'),
    (['--horizon', '14,300'], '--horizon'),
    (['--area', '0,-1,0,1'], '--area'),
    (['--colour', 'red'], '--colour'),
])
def test_bad_arguments_exit_2_naming_the_argument(argv, name, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(argv)
    assert exc.value.code == 2
    assert name in capsys.readouterr().err


def test_end_state_flags_a_robot_hit_at_rest():
    class Series:
        t = np.arange(0.0, 3.0, 0.01)
        twist = np.zeros((300, 3))

    assert cli._end_state(Series) == {'speed_mps': 0.0, 'at_rest': True}
    Series.twist[-20, 0] = -0.1  # moved within the last 0.5 s
    Series.twist[-1, 0] = -0.3
    assert cli._end_state(Series) == {'speed_mps': -0.3, 'at_rest': False}


def test_classify():
    assert cli.classify(None) == 'error'
    assert cli.classify({'collision': True, 'reached_goal': True}) == 'collision'
    assert cli.classify({'collision': False, 'reached_goal': True}) == 'goal'
    assert cli.classify({'collision': False, 'reached_goal': False,
                         'final_position_error_m': 0.2}) == 'parking_miss'
    assert cli.classify({'collision': False, 'reached_goal': False,
                         'final_position_error_m': 2.0}) == 'timeout'


@pytest.mark.timeout(240)
def test_fixed_seed_slice_end_to_end(tmp_path, capsys):
    out = tmp_path / 'slice'
    code = cli.main([*SLICE_ARGS, '--jobs', '2', '--no-progress', '--out', str(out)])
    text = capsys.readouterr().out
    rep = json.loads((out / 'report.json').read_text())
    outcomes = {r['seed']: (r['kind'], r['error']) for r in rep['runs']}
    assert sorted(outcomes) == list(range(SLICE_SEED, SLICE_SEED + 10))
    assert all(kind == 'goal' for kind, _ in outcomes.values()), outcomes
    assert code == 0, text
    assert rep['goals'] == 10 and rep['collisions'] == 0 and rep['targets_met']
    assert rep['goal_rate'] == 1.0
    assert rep['outcomes'] == {'goal': 10, 'parking_miss': 0, 'timeout': 0, 'collision': 0,
                               'error': 0}
    assert rep['failures'] == []
    assert rep['collisions_at_rest'] == 0 and rep['collisions_reversing'] == 0
    motions = set().union(*(r['facts']['motions'] for r in rep['runs']))
    assert motions == {'static', 'linear', 'arc', 'weave', 'spline'}
    assert {r['facts']['disturbance'] for r in rep['runs']} == {'paper', 'pwl', 'constant',
                                                               'none'}
    assert {r['facts']['horizon'] for r in rep['runs']} == {14, 19}
    for r in rep['runs']:
        s = r['summary']
        assert s['reached_goal'] and not s['collision']
        assert s['min_clearance_m'] >= 0.0
        assert s['final_position_error_m'] <= 0.05
        assert s['final_heading_error_rad'] <= 0.05
        assert 0.0 < s['time_to_goal_s'] <= r['facts']['time_limit_s']
        # the YAML the worker ran is the seed's scenario
        assert (out / f'stress-{r["seed"]}.yaml').read_text() == scenario_yaml(
            generate_scenario(r['seed'], StressSettings(area=(0.0, 3.0, 0.0, 3.0),
                                                        max_obstacles=5)))
    clearances = [r['summary']['min_clearance_m'] for r in rep['runs']]
    assert rep['min_clearance_m'][0] == pytest.approx(min(clearances))
    assert rep['min_clearance_m'][-1] == pytest.approx(max(clearances))
    assert rep['solves'] > 0 and 0.0 < rep['solve_ms']['p50'] <= rep['solve_ms']['max']
    assert 'goal rate      10/10 = 100.0 %' in text
    assert 'targets met' in text
    assert (out / 'report.png').stat().st_size > 10_000
