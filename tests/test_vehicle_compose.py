"""`airspring run --compose` of a vehicle: each simulated corner's rig, bellows and pressure
controller share one process of their own (`sim_composed`, in the corner's namespace), the four
corners' processes run side by side, and the integrator and the recorder keep theirs.

The full car run twice, separate and composed, records every corner's trajectory bit for bit
alike (the sim is deterministic) and the same topics with the same message counts; the composed
run starts one process per corner instead of three. A corner on another backend keeps its
separate processes.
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


def test_composed_corners_record_the_separate_runs_trajectories_bit_for_bit(tmp_path):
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
    # One process per corner instead of three: the logs name the processes that ran.
    logs = {p.name for p in (tmp_path / composed['run_dir'] / 'logs').iterdir()}
    assert {f'{c}.rig_side.log' for c in CORNERS} <= logs
    assert not any(f'{c}.{n}.log' in logs for c in CORNERS for n in ('rig', 'bellows'))
    print(f'\nfull car steps/s: separate {separate["steps_per_second"]:.0f}, '
          f'composed corners {composed["steps_per_second"]:.0f}')


def test_a_corner_on_another_backend_keeps_its_separate_processes():
    sim = [(p, e, f'{c}/{n}', ['-r', f'__ns:=/{c}']) for c in CORNERS
           for p, e, n in runmod.BACKENDS['sim']]
    hw = [(p, e, f'fl/{n}', ['-r', '__ns:=/fl']) for p, e, n in runmod.BACKENDS['hw']]
    nodes = hw + [n for n in sim if not n[2].startswith('fl/')]
    out = runmod.composed_specimen_nodes(nodes)
    assert out[:2] == hw  # fl on the hardware bridge: its two nodes, unchanged
    assert out[2:] == [('airspring_rig_sim', 'sim_composed', f'{c}/rig_side', ['-r', f'__ns:=/{c}'])
                       for c in CORNERS[1:]]
