"""`airspring run --compose` of a vehicle: with every corner simulated, the whole test is one
process (`integrator_sim_recorded`: the recorder, the integrator, and each corner's rig, bellows
and pressure controller in the corner's namespace). With a corner on another backend, that
corner keeps its separate processes and each simulated corner's three nodes share one process of
their own (`sim_composed`, in the corner's namespace; tests/test_vehicle_graph_mixed.py runs it).

The full car run twice, separate and composed, records every corner's trajectory bit for bit
alike (the sim is deterministic) and the same topics with the same message counts; the composed
run starts one process instead of fourteen.
"""

import json
import subprocess

import numpy as np
import pytest

from airspring_integrator import run as runmod
from airspring_integrator.bag import read_bag, specimen_series
from test_graph import airspring

CORNERS = ('fl', 'fr', 'rl', 'rr')
STEPS = 300
SERIES = ('step', 't', 'stroke_command', 'stroke', 'force', 'pressure_setpoint', 'pressure',
          'state')


def _run(tmp, name, *extra):
    out = airspring('run', '--case', 'full-car-bump', '--set', f'duration={STEPS / 1000}',
                    '--set', 'bump_start=0.05', '--set', 'lvdt_noise=0', '--set',
                    'load_cell_noise=0', *extra, '--bag', name, '--json', cwd=tmp, timeout=300)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def test_the_composed_vehicle_records_the_separate_runs_trajectories_bit_for_bit(tmp_path):
    separate = _run(tmp_path, 'separate')
    composed = _run(tmp_path, 'composed', '--compose')
    for summary in (separate, composed):
        assert summary['final_state'] == 'DONE' and summary['complete'], summary['reason']
        assert summary['steps'] == STEPS and summary['ignored_messages'] == 0
    a, b = specimen_series(tmp_path / 'separate'), specimen_series(tmp_path / 'composed')
    assert tuple(b.specimens) == CORNERS and list(b.step) == list(range(STEPS + 1))
    for name in SERIES:
        assert np.array_equal(np.asarray(getattr(a, name)), np.asarray(getattr(b, name))), name
    # The bump moves every corner: the comparison is not of constants.
    assert np.ptp(np.asarray(b.force), axis=0).min() > 100.0
    ra, rb = read_bag(tmp_path / 'separate'), read_bag(tmp_path / 'composed')

    def counts(record):
        return {t: len(m) for t, m in record.topics.items() if t != '/status'}

    assert counts(rb) == counts(ra)
    for corner in CORNERS:
        for topic in ('displacement_command', 'specimen/stroke', 'specimen/force', 'reaction',
                      'pressure_setpoint', 'pressure'):
            assert counts(rb)[f'/{corner}/{topic}'] == STEPS + 1, (corner, topic)
    # One process instead of fourteen: the logs name the processes that ran.
    logs = {p.name for p in (tmp_path / composed['run_dir'] / 'logs').iterdir()}
    assert logs == {'integrator_sim_recorded.log'}, logs
    separate_logs = {p.name for p in (tmp_path / separate['run_dir'] / 'logs').iterdir()}
    assert len(separate_logs) == 14 and 'recorder.log' in separate_logs, separate_logs
    print(f'\nfull car steps/s: separate {separate["steps_per_second"]:.0f}, '
          f'composed {composed["steps_per_second"]:.0f}')


def test_the_whole_test_process_takes_each_corners_arguments():
    """`run.whole_test_specimens`: every corner simulated -> {corner: its ROS arguments}, in
    order; a corner of another backend, or the SDOF's un-namespaced nodes -> None."""
    sim = [(p, e, f'{c}/{n}', ['-r', f'__ns:=/{c}', '-p', f'p0_gauge:={j}e5'])
           for j, c in enumerate(CORNERS) for p, e, n in runmod.BACKENDS['sim']]
    assert runmod.whole_test_specimens(sim) == {
        c: ['-r', f'__ns:=/{c}', '-p', f'p0_gauge:={j}e5'] for j, c in enumerate(CORNERS)}
    assert list(runmod.whole_test_specimens(sim)) == list(CORNERS)
    hw = [(p, e, f'fl/{n}', ['-r', '__ns:=/fl']) for p, e, n in runmod.BACKENDS['hw']]
    assert runmod.whole_test_specimens(hw + sim[3:]) is None
    assert runmod.whole_test_specimens(sim[:-1]) is None  # rr without its pressure controller
    sdof = [(p, e, n, []) for p, e, n in runmod.BACKENDS['sim']]
    assert runmod.whole_test_specimens(sdof) is None


def test_a_corner_on_another_backend_keeps_its_separate_processes():
    sim = [(p, e, f'{c}/{n}', ['-r', f'__ns:=/{c}']) for c in CORNERS
           for p, e, n in runmod.BACKENDS['sim']]
    hw = [(p, e, f'fl/{n}', ['-r', '__ns:=/fl']) for p, e, n in runmod.BACKENDS['hw']]
    nodes = hw + [n for n in sim if not n[2].startswith('fl/')]
    out = runmod.composed_specimen_nodes(nodes)
    assert out[:2] == hw  # fl on the hardware bridge: its two nodes, unchanged
    assert out[2:] == [('airspring_rig_sim', 'sim_composed', f'{c}/rig_side', ['-r', f'__ns:=/{c}'])
                       for c in CORNERS[1:]]


def test_the_composed_vehicles_rigs_and_controllers_have_no_dds_subscription_to_commands(
        tmp_path):
    """The whole test's nodes, built as `integrator_sim_recorded --specimens` builds them (the
    real classes, each corner's own arguments): after `deliver_locally` no rig or pressure
    controller of any corner has a DDS subscription to its corner's commands or set-points, so
    a stranger's reach none; each gets its own corner's from the integrator in-process, and the
    recorder keeps its DDS subscriptions (it records a stranger's as rejected). A process whose
    corners are not the test's is refused, naming both."""
    import rclpy
    from airspring_core import topology
    from airspring_integrator import composed, config
    params = config.test_parameters('full-car-bump')
    case = tmp_path / 'case.yaml'
    config.write_case(params, case)
    corners = runmod.whole_test_specimens(runmod.specimen_nodes(params, 'sim'))
    assert list(corners) == list(CORNERS)
    waited = ['recorder'] + [f'{c}/{n}' for c in CORNERS for _, _, n in runmod.BACKENDS['sim']]
    rclpy.init(args=['--ros-args', '--params-file', str(case), '-p',
                     f'bag:={tmp_path / "bag"}', '-p', f'specimens:={",".join(CORNERS)}',
                     '-p', f'wait_for_nodes:={",".join(waited)}'])
    nodes = []
    try:
        nodes = [build() for build in composed.factories('sim', record=True, specimens=corners)]
        keys = [topology.node_key(n.get_name(), n.get_namespace()) for n in nodes]
        assert keys[0] == 'recorder' and keys[-1] == 'integrator'
        assert sorted(keys[1:-1]) == sorted(waited[1:])  # every corner's three, in its namespace
        local = composed.deliver_locally(nodes)
        commands = {f'/{c}/{t}' for c in CORNERS
                    for t in (topology.DISPLACEMENT_COMMAND, topology.PRESSURE_SETPOINT)}
        for node in nodes[1:-1]:  # every corner's rig, bellows and pressure controller
            assert not {s.topic_name for s in node.subscriptions} & commands, node.get_name()
        recorder = {s.topic_name for s in nodes[0].subscriptions}
        assert commands <= recorder  # the recorder still hears a stranger on DDS
        for c in CORNERS:  # each corner's command reaches its own rig only, in-process
            assert len(local.callbacks[f'/{c}/{topology.DISPLACEMENT_COMMAND}']) == 1
            assert len(local.callbacks[f'/{c}/{topology.PRESSURE_SETPOINT}']) >= 1
        without_rr = [n for n in nodes if n.get_namespace() != '/rr']
        with pytest.raises(ValueError, match='names the specimens fl, fr, rl, the test has '
                                             'fl, fr, rl, rr'):
            composed._check_specimens(without_rr)
    finally:
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()


@pytest.mark.parametrize('value, message', [
    ('{', 'takes a JSON object of specimen -> ROS arguments'),
    ('{"fl": "-r"}', 'takes a JSON object of specimen -> list of ROS arguments'),
    ('{}', 'names no specimen'),
    ('{"Front Left": []}', 'specimen name must be lower_snake_case'),
])
def test_a_bad_specimens_option_is_one_line_and_exit_2(tmp_path, value, message):
    from airspring_integrator import composed
    from airspring_integrator.processes import executable
    with pytest.raises(ValueError, match=message):
        composed.specimens_argument(['x', '--specimens', value, '--ros-args'])
    out = subprocess.run([str(executable('airspring_integrator', 'integrator_sim_recorded')),
                          '--specimens', value, '--ros-args', '-p', f'bag:={tmp_path / "bag"}'],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and out.stderr.count('\n') == 1, out.stderr
    assert out.stderr.startswith('error: --specimens') or 'lower_snake_case' in out.stderr
    assert not (tmp_path / 'bag').exists()


def test_compose_of_a_vehicle_with_no_simulated_corner_is_refused_in_one_line(tmp_path):
    out = airspring('run', '--case', 'full-car-bump', '--backend', 'hw', '--compose', '--bag',
                    'bag', cwd=tmp_path)
    assert out.returncode == 2 and out.stderr.count('\n') == 1, out.stderr
    assert '--compose: no corner of this test is simulated (--backend hw)' in out.stderr
    assert not (tmp_path / 'bag').exists()
