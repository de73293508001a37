"""Mixed backends per specimen: the full car with corner fl on the hardware bridge against the
device simulator (`airspring device-sim`, Modbus TCP, the corner's spring behind it) and the
other three corners on simulated rigs agrees with `airspring simulate` of the case within 1 %
(the issue's claim), and the device applied every step of fl exactly once. With `--compose`, fl
keeps its two bridge processes and each simulated corner's three nodes share one process of their
own (`sim_composed`, in the corner's namespace), with the same results."""

import json

import pytest
import yaml

import test_hw_bridge
from airspring_integrator import config
from test_hw_bridge import DeviceSim
from test_vehicle_graph import DURATION, simulate
from test_graph import airspring


@pytest.mark.parametrize('compose', [False, True], ids=['separate', 'composed'])
def test_one_corner_on_the_hardware_bridge_three_on_sim_rigs(tmp_path, monkeypatch, compose):
    sim = simulate('full-car-bump', DURATION)
    # the device simulator takes a case's spring: corner fl's, at its levelled p0_gauge
    values = config.read_case('full-car-bump')
    values.update(p0_gauge=sim['p0_gauge']['fl'], level_springs=False, case='fl-corner')
    case = tmp_path / 'fl-corner.yaml'
    case.write_text(yaml.safe_dump({'/**': {'ros__parameters': values}}))
    monkeypatch.setattr(test_hw_bridge, 'CASE', str(case))
    with DeviceSim(tmp_path) as dev:
        out = airspring('run', '--case', 'full-car-bump', '--set', DURATION, '--backend',
                        'fl=hw,fr=sim,rl=sim,rr=sim', '--set', f'fl.hw.port={dev.port}',
                        '--bag', 'bag', '--json', *['--compose'] * compose, cwd=tmp_path,
                        timeout=300)
        assert out.returncode == 0, out.stderr
        run = json.loads(out.stdout)
        moves = [e['step'] for e in dev.moves()]
    assert moves == list(range(301))          # fl's machine applied each step once
    assert run['final_state'] == 'DONE' and run['complete']
    assert run['body_acceleration_rms'] == pytest.approx(sim['body_acceleration_rms'], rel=0.01)
    for corner, peak in sim['suspension_travel_peak'].items():
        assert run['suspension_travel_peak'][corner] == pytest.approx(peak, rel=0.01), corner
    logs = {p.name for p in (tmp_path / run['run_dir'] / 'logs').iterdir()}
    assert 'fl.rig.log' in logs and 'fl.bellows.log' not in logs
    sim_logs = {f'{c}.{n}.log' for c in ('fr', 'rl', 'rr') for n in ('rig', 'bellows')}
    if compose:  # one process per simulated corner
        assert {f'{c}.rig_side.log' for c in ('fr', 'rl', 'rr')} <= logs and not sim_logs & logs
    else:
        assert sim_logs <= logs and 'fr.rig_side.log' not in logs


def test_a_backend_map_naming_an_unknown_corner_is_refused_in_one_line(tmp_path):
    out = airspring('run', '--case', 'full-car-bump', '--backend', 'fl=hw,xx=sim', '--bag',
                    'bag', cwd=tmp_path)
    assert out.returncode == 2 and out.stderr.count('\n') == 1
    assert "'xx' is not a specimen of this test" in out.stderr
    out = airspring('run', '--case', 'full-car-bump', '--set', 'rx.hw.port=5021', '--bag',
                    'bag', cwd=tmp_path)
    assert out.returncode == 2 and out.stderr.count('\n') == 1
    assert "'rx' is not a specimen" in out.stderr
    assert not (tmp_path / 'bag').exists()
