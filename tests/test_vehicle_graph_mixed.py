"""Mixed backends per specimen: the full car with corner fl on the hardware bridge against the
device simulator (`airspring device-sim`, Modbus TCP, the corner's spring behind it) and the
other three corners on simulated rigs agrees with `airspring simulate` of the case within 1 %
(the issue's claim), and the device applied every step of fl exactly once. With `--compose`, fl
keeps its two bridge processes and each simulated corner's three nodes share one process of their
own (`sim_composed`, in the corner's namespace), with the same results."""

import json
import os
import signal

import pytest
import yaml

import test_hw_bridge
from airspring_integrator import config
from test_hw_bridge import DeviceSim
from test_vehicle_graph import DURATION, simulate
from test_graph import airspring


def fl_on_the_device(tmp_path, monkeypatch) -> dict:
    """`airspring simulate` of the full car; the device simulator (DeviceSim) then takes corner
    fl's spring, at its levelled p0_gauge."""
    sim = simulate('full-car-bump', DURATION)
    values = config.read_case('full-car-bump')
    values.update(p0_gauge=sim['p0_gauge']['fl'], level_springs=False, case='fl-corner')
    case = tmp_path / 'fl-corner.yaml'
    case.write_text(yaml.safe_dump({'/**': {'ros__parameters': values}}))
    monkeypatch.setattr(test_hw_bridge, 'CASE', str(case))
    return sim


@pytest.mark.parametrize('compose', [False, True], ids=['separate', 'composed'])
def test_one_corner_on_the_hardware_bridge_three_on_sim_rigs(tmp_path, monkeypatch, compose):
    sim = fl_on_the_device(tmp_path, monkeypatch)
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


def test_a_corners_sim_process_deactivated_during_the_test_comes_back_held_after_a_crash(
        tmp_path, monkeypatch):
    """A corner's composed sim process (fr/rig_side: its rig, bellows and pressure controller
    in one process, beside fl on the hardware bridge) whose rig was deactivated during the test
    and which then crashed is started again held: all three nodes configured and inactive until
    the operator activates each, as `airspring run` says. The run watched only 'fr/rig_side',
    a node that does not exist, so it came back active. Once activated the test finishes
    with fl's every step applied once and the simulated result."""
    import subprocess

    from lifecycle_msgs.msg import State

    from rostest import lifecycle, ros_node, spin_until
    from test_recovery import AIRSPRING, children, cmdline, deactivate, follow

    sim = fl_on_the_device(tmp_path, monkeypatch)
    corner = ('fr/rig', 'fr/bellows', 'fr/pressure_controller')  # (topology.BACKENDS['sim'])
    with DeviceSim(tmp_path) as dev:
        run = subprocess.Popen(
            [AIRSPRING, 'run', '--case', 'full-car-bump', '--set', DURATION, '--set',
             'delay=0.01', '--set', 'step_timeout=1', '--set', 'abort_timeout=300',
             '--backend', 'fl=hw,fr=sim,rl=sim,rr=sim', '--set', f'fl.hw.port={dev.port}',
             '--compose', '--bag', 'bag', '--json'], cwd=tmp_path,
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        run_dir, domain, lines, reader = follow(run)
        secret = str(tmp_path / run_dir / 'test.secret')
        log = tmp_path / run_dir / 'logs' / 'fr.rig_side.log'
        with ros_node('held_probe', domain) as (node, ex):
            deactivate(node, ex, 'fr/rig')
            side = [p for p in children(run.pid) if 'sim_composed' in cmdline(p) and
                    '__ns:=/fr ' in cmdline(p)]
            assert len(side) == 1
            os.kill(side[0], signal.SIGKILL)
            assert spin_until(ex, lambda: [p for p in children(run.pid) if p != side[0] and
                                           'sim_composed' in cmdline(p) and
                                           '__ns:=/fr ' in cmdline(p)], 30.0)
            assert spin_until(ex, lambda: log.read_text().count('held (autostart_held)') == 3,
                              30.0), log.read_text()[-2000:]  # (each of the three nodes)
            spin_until(ex, lambda: False, 2.0)
            for name in corner:  # held: none activated itself
                _, state = lifecycle(node, ex, name)
                assert state() == State.PRIMARY_STATE_INACTIVE, name
            assert run.poll() is None
            for name in corner:
                out = subprocess.run([AIRSPRING, 'operator', 'activate', '--node', name,
                                      '--auth-file', secret], capture_output=True, text=True,
                                     timeout=60, cwd=tmp_path,
                                     env={**os.environ, 'ROS_DOMAIN_ID': domain})
                assert (out.returncode, out.stdout, out.stderr) == (
                    0, f'{name}/activate: active\n', ''), name
        stdout = run.stdout.read()
        run.wait(timeout=180)
        reader.join(timeout=10)
        moves = [e['step'] for e in dev.moves()]
    stderr = ''.join(lines)
    assert run.returncode == 0, stderr
    assert 'fr/rig_side exited with code -9; restarting it (1/3)' in stderr
    release = '; '.join(f'airspring operator activate --node {name} --auth-file '
                        f'{run_dir}/test.secret' for name in corner)
    assert f'fr/rig_side had been deactivated during the test: it comes back held; release ' \
        f'them with {release}\n' in stderr, stderr
    summary = json.loads(stdout)
    assert summary['restarts'] == {'fr/rig_side': 1} and summary['final_state'] == 'DONE'
    assert moves == list(range(301))  # fl's machine applied each step once
    assert summary['body_acceleration_rms'] == pytest.approx(sim['body_acceleration_rms'],
                                                             rel=0.01)
