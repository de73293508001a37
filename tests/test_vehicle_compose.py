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

import numpy as np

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
    assert runmod.whole_test_specimens(sim[:-1]) is None  # rr without its rig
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
