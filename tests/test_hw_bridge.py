"""The hardware backend end to end: the bridge nodes against the Modbus device simulator.

Every test starts `airspring device-sim` as a process on a free loopback port (real TCP, the
pymodbus server) and runs the graph through the airspring_hw_bridge lifecycle nodes; what reached
the devices is read from the simulator's command log.
"""

import json
import math
import os
import pathlib
import signal
import socket
import subprocess
import time

import numpy as np
import pytest
from airspring_msgs.msg import TestStatus
from lifecycle_msgs.msg import State, Transition
from std_msgs.msg import String
from std_srvs.srv import Trigger

from airspring_integrator import config
from airspring_integrator.bag import bag_series, read_bag
from airspring_integrator.processes import NodeProcess, executable
from airspring_core import topology
from airspring_ros import qos
from rostest import holds, lifecycle, ros_node, spin_until

CASE = 'paper-step-10kN'
STEPS = 200


def airspring(*args, cwd, timeout=180):
    return subprocess.run([str(executable('airspring_integrator', 'airspring')), *args],
                          capture_output=True, text=True, timeout=timeout, cwd=cwd)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


class DeviceSim:
    """`airspring device-sim` as a process; its command log as a list of events."""

    def __init__(self, tmp: pathlib.Path, *faults: str, port: int = 0):
        self.log = tmp / f'device-{time.monotonic_ns()}.jsonl'
        self.out = tmp / 'device-sim.out'
        cmd = [str(executable('airspring_integrator', 'airspring')), 'device-sim', '--case',
               CASE, '--port', str(port), '--log', str(self.log)]
        for f in faults:
            cmd += ['--fault', f]
        self._out = open(self.out, 'w')
        self.proc = subprocess.Popen(cmd, stdout=self._out, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, start_new_session=True)
        deadline = time.monotonic() + 30.0
        self.port = None
        while time.monotonic() < deadline and self.proc.poll() is None:
            text = self.out.read_text()
            if 'listening on' in text:
                self.port = int(text.split('listening on ')[1].split()[0].rsplit(':', 1)[1])
                break
            time.sleep(0.05)
        if self.port is None:
            self.stop()
            raise RuntimeError(f'device-sim did not start: {self.out.read_text()}')

    def events(self, *kinds: str) -> list:
        if not self.log.exists():
            return []
        with open(self.log) as f:
            ev = [json.loads(line) for line in f if line.strip()]
        return [e for e in ev if not kinds or e['event'] in kinds]

    def moves(self) -> list:
        return [e for e in self.events('move')]

    def setpoints(self) -> list:
        return [e for e in self.events('setpoint')]

    def stop(self) -> None:
        for sig in (signal.SIGINT, signal.SIGKILL):
            if self.proc.poll() is not None:
                break
            try:
                os.killpg(self.proc.pid, sig)
                self.proc.wait(5)
            except (ProcessLookupError, subprocess.TimeoutExpired):
                continue
        self._out.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop()


def hw_run(cwd, sim: DeviceSim, *sets: str):
    args = ['run', '--case', CASE, '--backend', 'hw', '--json', '--set', f'hw.port={sim.port}']
    for s in sets:
        args += ['--set', s]
    out = airspring(*args, cwd=cwd)
    try:
        summ = json.loads(out.stdout)
    except json.JSONDecodeError:
        summ = None
    return out, summ


def assert_each_step_applied_once(sim: DeviceSim, last_step: int) -> None:
    moves = [e['step'] for e in sim.moves()]
    assert moves == list(range(last_step + 1))
    setpoints = [e['step'] for e in sim.setpoints()]
    assert setpoints == list(range(last_step + 1))


@pytest.fixture(scope='module')
def runs(tmp_path_factory):
    """The case on the sim backend and through the bridge on the device simulator."""
    cwd = tmp_path_factory.mktemp('hw')
    out = airspring('run', '--case', CASE, '--json', cwd=cwd)
    assert out.returncode == 0, out.stderr
    sim_summary = json.loads(out.stdout)
    with DeviceSim(cwd) as dev:
        out, hw = hw_run(cwd, dev)
        assert out.returncode == 0, out.stderr
        moves = dev.moves()
    return cwd, sim_summary, hw, moves


def test_hw_backend_agrees_with_sim_within_one_percent(runs):
    _, sim, hw, moves = runs
    for key in ('peak_displacement', 'period', 'time_of_peak', 'peak_force'):
        assert hw[key] == pytest.approx(sim[key], rel=1e-2), key
        # float32 registers: ~6e-8 relative quantization, nothing else differs.
        assert hw[key] == pytest.approx(sim[key], rel=1e-6), key
    assert hw['steps'] == sim['steps'] == STEPS
    assert hw['final_state'] == 'DONE' and hw['complete'] is True
    assert hw['ignored_messages'] == 0
    assert [m['step'] for m in moves] == list(range(STEPS + 1))


def test_hw_bag_holds_every_step_and_commands_match_the_device_log(runs):
    cwd, _, hw, moves = runs
    s = bag_series(cwd / hw['bag'])
    np.testing.assert_array_equal(s.step, np.arange(STEPS + 1))
    np.testing.assert_allclose([m['stroke'] for m in moves], s.stroke_command, rtol=0,
                               atol=1e-8)


LIMITS = [  # limit, --set, trip step, is the tripping step's command sent?
    ('max_stroke', 'max_stroke=0.02', 15, False),
    ('max_stroke_increment', 'max_stroke_increment=0.0015', 9, False),
    ('max_force', 'max_force=40000', 29, True),
    ('max_pressure', 'max_pressure=280000', 35, False),  # the case peaks at 291 kPa gauge
]


@pytest.mark.parametrize('limit,setting,trip,sent', LIMITS, ids=[x[0] for x in LIMITS])
def test_limit_stops_the_test_before_the_device_gets_the_command(tmp_path, limit, setting,
                                                                 trip, sent):
    threshold = float(setting.split('=')[1])
    with DeviceSim(tmp_path) as dev:
        out, summ = hw_run(tmp_path, dev, setting)
        moves, setpoints = dev.moves(), dev.setpoints()
    assert out.returncode == 1, out.stderr
    assert summ['final_state'] == 'ABORTED'
    last = trip if sent else trip - 1
    # The offending command never reached the device.
    assert [m['step'] for m in moves] == list(range(last + 1))
    assert [p['step'] for p in setpoints] == list(range(last + 1))
    if limit == 'max_stroke':
        assert max(abs(m['stroke']) for m in moves) <= threshold
    if limit == 'max_stroke_increment':
        assert max(np.abs(np.diff([m['stroke'] for m in moves]))) <= threshold
    if limit == 'max_pressure':
        assert max(p['pressure_gauge'] for p in setpoints) <= threshold
    record = read_bag(tmp_path / summ['bag'])
    events = [m for _, m in record.topic(topology.LIMIT_EVENT) if m.limit == limit]
    assert events and events[0].step == trip and limit in events[0].reason
    status = [m for _, m in record.topic(topology.STATUS)]
    assert status[-1].state == TestStatus.STATE_ABORTED and limit in status[-1].reason
    s = bag_series(tmp_path / summ['bag'])
    # Every step up to the trip is committed; a measured over-limit force is never applied, so
    # the step that measured it is not committed either (its reaction is in the bag).
    np.testing.assert_array_equal(s.step, np.arange(trip if limit == 'max_force' else last + 1))
    if limit == 'max_force':
        reactions = [m for _, m in record.topic(topology.REACTION) if m.step == trip]
        assert reactions and abs(reactions[0].force) > threshold


def test_dropped_connection_reconnects_and_no_step_is_applied_twice(runs, tmp_path):
    _, _, clean, _ = runs
    with DeviceSim(tmp_path, 'drop:at_step=50,down=1.5') as dev:
        out, summ = hw_run(tmp_path, dev, 'hw.reconnect_timeout=10')
        events = dev.events()
    assert out.returncode == 0, out.stderr
    assert summ['final_state'] == 'DONE' and summ['steps'] == STEPS
    kinds = [e['event'] for e in events]
    assert 'drop' in kinds and 'relisten' in kinds
    # Step 50 was applied, its reply lost; the bridge re-sent it after reconnecting, and the
    # device recognised the repeat: every step applied exactly once.
    assert_each_step_applied_once(dev, STEPS)
    assert any(e['event'] == 'repeat' and e['step'] == 50 for e in events)
    for key in ('peak_displacement', 'period'):
        assert summ[key] == clean[key], key


def test_a_crashed_rig_bridge_is_started_again_and_checks_its_first_move(runs, tmp_path):
    """`airspring run` starts a killed hardware rig bridge again with `restarted`
    (run.RESTARTED): it reads the actuator and checks its first command's increment from
    there, even a step 0's (tests/test_rig_interlock.py drives that check), and the test goes
    on to the end with the result of a run without the crash."""
    from test_recovery import AIRSPRING, children, cmdline, wait_for_progress

    _, _, clean, _ = runs
    with DeviceSim(tmp_path, 'slow:delay=0.004') as dev:
        run = subprocess.Popen([AIRSPRING, 'run', '--case', CASE, '--backend', 'hw', '--json',
                                '--set', f'hw.port={dev.port}', '--set', 'step_timeout=1'],
                               cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True)
        wait_for_progress(run, 30)
        rig = [p for p in children(run.pid) if '/lib/airspring_hw_bridge/rig ' in cmdline(p)]
        assert len(rig) == 1
        os.kill(rig[0], signal.SIGKILL)
        stdout, stderr = run.communicate(timeout=180)
        moves = [e['step'] for e in dev.moves()]
    assert run.returncode == 0, stderr
    assert 'rig exited with code -9; restarting it (1/3)' in stderr
    summary = json.loads(stdout)
    assert summary['restarts'] == {'rig': 1} and summary['final_state'] == 'DONE'
    assert summary['steps'] == STEPS
    for key in ('peak_displacement', 'period'):
        assert summary[key] == clean[key], key
    log = (tmp_path / summary['run_dir'] / 'logs' / 'rig.log').read_text()
    assert log.count('a first command after step 0 has its increment checked from') == 1, log
    assert log.count('a first command has its increment checked from there') == 1, log
    # Every step reached the device in order; the one in flight at the kill may have been
    # applied again by the new session (its own sequence starts over).
    assert sorted(set(moves)) == list(range(STEPS + 1)) and moves == sorted(moves)
    assert len(moves) - len(set(moves)) <= 1


def test_one_device_simulator_serves_two_tests_in_a_row(runs, tmp_path):
    """Two `airspring run --backend hw` on one `airspring device-sim`: each test has its own
    session, each starts at step 0, every step of each is applied once, in one Modbus request
    per device (function 23): the machine, done within the exchange of its first move, is moved
    once the pressure of the step is in, with the read at the regulated pressure."""
    _, _, clean, _ = runs
    with DeviceSim(tmp_path) as dev:
        summaries = []
        for _ in range(2):
            out, summ = hw_run(tmp_path, dev)
            assert out.returncode == 0, out.stderr
            summaries.append(summ)
        events = dev.events('move', 'setpoint', 'session', 'repeat', 'stale', 'refused')
    for summ in summaries:
        assert summ['final_state'] == 'DONE' and summ['steps'] == STEPS
        assert summ['ignored_messages'] == 0
    # The first test on a fresh simulator is the clean run. The second starts where the first
    # left the devices: its regulator settles each set-point from another pressure, to within
    # its tolerance band (1 Pa of ~4 bar), so its peak agrees to that order, not bit for bit.
    assert summaries[0]['peak_displacement'] == clean['peak_displacement']
    assert summaries[1]['peak_displacement'] == pytest.approx(clean['peak_displacement'],
                                                              rel=1e-4)
    for device, kind in (('test_machine', 'move'), ('pressure_regulator', 'setpoint')):
        mine = [e for e in events if e.get('device') == device]
        assert [e['session'] for e in mine if e['event'] == 'session'] == [1, 2]
        assert [e['step'] for e in mine if e['event'] == kind] == 2 * list(range(STEPS + 1))
        assert not [e for e in mine if e['event'] in ('repeat', 'stale', 'refused')]
    # Requests the server answered per step, steady state (from the request counter logged
    # with each applied command): one function-23 request for the regulator and one for the
    # machine (its move and the read at the regulated pressure); the only other request is an
    # idle device's status poll, one per half second the loop stalls (hw.heartbeat_period).
    moves = [e for e in events if e['event'] == 'move']
    per_step = (moves[-1]['requests'] - moves[STEPS + 2]['requests']) / (STEPS - 1)
    assert 2.0 <= per_step < 2.05


def test_connection_lost_past_the_timeout_aborts_cleanly(tmp_path):
    with DeviceSim(tmp_path, 'drop:at_step=50,down=60') as dev:
        t0 = time.monotonic()
        out, summ = hw_run(tmp_path, dev, 'hw.reconnect_timeout=1.5')
        took = time.monotonic() - t0
        moves = dev.moves()
    assert out.returncode == 1, out.stderr
    assert summ['final_state'] == 'ABORTED'
    assert took < 60
    assert [m['step'] for m in moves] == list(range(51))
    record = read_bag(tmp_path / summ['bag'])
    device = [m for _, m in record.topic(topology.LIMIT_EVENT) if m.limit == 'device']
    assert device and 'lost the' in device[0].reason and '1.5 s' in device[0].reason
    status = [m for _, m in record.topic(topology.STATUS)]
    assert status[-1].state == TestStatus.STATE_ABORTED and 'lost the' in status[-1].reason
    s = bag_series(tmp_path / summ['bag'])
    np.testing.assert_array_equal(s.step, np.arange(s.step.size))
    assert 49 <= s.step[-1] <= 50


@pytest.mark.parametrize('fault,register,text', [
    ('nan:register=force,at_step=20', 'force', 'is not finite'),
    ('value:register=pressure,value=5e6,at_step=30', 'pressure', 'out of the device range'),
], ids=['nan-force', 'out-of-range-pressure'])
def test_bad_register_values_are_rejected_never_published(tmp_path, fault, register, text):
    with DeviceSim(tmp_path, fault) as dev:
        out, summ = hw_run(tmp_path, dev)
    assert out.returncode == 1, out.stderr
    assert summ['final_state'] == 'ABORTED'
    record = read_bag(tmp_path / summ['bag'])
    step = 20 if register == 'force' else 30
    topic = topology.REACTION if register == 'force' else topology.PRESSURE
    published = [m for _, m in record.topic(topic)]
    # The fault starts when the machine takes `step`. The regulator reads its pressure in the
    # set-point's own exchange, which may come just before the machine's move of that step:
    # then the first bad pressure is the next step's. No bad value is ever published.
    assert max(m.step for m in published) <= (step if register == 'pressure' else step - 1)
    values = [m.force if register == 'force' else m.pressure_gauge for m in published]
    assert all(math.isfinite(v) and abs(v) < 1e6 for v in values)
    device = [m for _, m in record.topic(topology.LIMIT_EVENT) if m.limit == 'device']
    assert device and f'register {register}' in device[0].reason and text in device[0].reason
    assert ('N' if register == 'force' else 'Pa') in device[0].reason
    status = [m for _, m in record.topic(topology.STATUS)]
    assert status[-1].state == TestStatus.STATE_ABORTED


def start_nodes(tmp, sets, names=('rig', 'pressure_controller'), integrator=True):
    params = config.test_parameters(CASE, extra=sets)
    case_file = tmp / 'case.yaml'
    config.write_case(params, case_file)
    procs = {}
    for name in names:
        procs[name] = NodeProcess('airspring_hw_bridge', name, ros_args=[
            '--params-file', str(case_file)], log=open(tmp / f'{name}.log', 'w'))
    if integrator:
        procs['integrator'] = NodeProcess('airspring_integrator', 'integrator', ros_args=[
            '--params-file', str(case_file), '-p',
            'wait_for_nodes:=rig,pressure_controller,probe'],
            log=open(tmp / 'integrator.log', 'w'))
    return procs


def test_limit_with_hold_policy_holds_and_the_device_keeps_its_position(tmp_path):
    with DeviceSim(tmp_path) as dev:
        procs = start_nodes(tmp_path, {'hw.port': dev.port, 'max_stroke': 0.02,
                                       'max_stroke_policy': 'hold'})
        try:
            with ros_node('probe') as (node, executor):
                status = []
                node.create_subscription(TestStatus, topology.STATUS, status.append,
                                         qos(topology.STATUS_QOS))
                assert spin_until(executor, lambda: holds(status, 'max_stroke'), 60.0), \
                    [m.reason for m in status[-3:]]
                held = holds(status, 'max_stroke')[-1]
                assert held.step == 14
                spin_until(executor, lambda: False, 1.0)  # nothing moves while holding
                assert [m['step'] for m in dev.moves()] == list(range(15))
                client = node.create_client(Trigger, 'abort_test')
                assert client.wait_for_service(timeout_sec=10.0)
                future = client.call_async(Trigger.Request())
                assert spin_until(executor, future.done, 10.0)
            assert procs['integrator'].wait(timeout=30) == 1
        finally:
            for p in procs.values():
                p.stop()
    assert dev.moves()[-1]['step'] == 14


def test_lifecycle_configure_without_device_fails_then_activate_deactivate_cleanup(tmp_path):
    port = free_port()
    procs = start_nodes(tmp_path, {'hw.port': port, 'autostart_lifecycle': False},
                        names=('rig',), integrator=False)
    try:
        with ros_node('probe') as (node, executor):
            info = []
            node.create_subscription(String, 'rig/device', lambda m: info.append(
                json.loads(m.data)), qos(topology.LATCHED_QOS))
            transition, state = lifecycle(node, executor, 'rig')
            assert state() == State.PRIMARY_STATE_UNCONFIGURED
            # No device on the port: configure fails, and says why.
            assert not transition(Transition.TRANSITION_CONFIGURE)
            assert state() == State.PRIMARY_STATE_UNCONFIGURED
            assert spin_until(executor, lambda: info and info[-1]['reason'], 5.0)
            assert 'cannot connect to the test_machine' in info[-1]['reason']
            assert f'127.0.0.1:{port}' in info[-1]['reason']
            assert 'refused' in info[-1]['reason'].lower()
            with DeviceSim(tmp_path, port=port) as dev:
                assert transition(Transition.TRANSITION_CONFIGURE)
                assert state() == State.PRIMARY_STATE_INACTIVE
                assert transition(Transition.TRANSITION_ACTIVATE)
                assert state() == State.PRIMARY_STATE_ACTIVE
                assert spin_until(executor, lambda: node.count_subscribers(
                    topology.DISPLACEMENT_COMMAND) == 1, 10.0)
                assert transition(Transition.TRANSITION_DEACTIVATE)
                assert state() == State.PRIMARY_STATE_INACTIVE
                assert spin_until(executor, lambda: node.count_subscribers(
                    topology.DISPLACEMENT_COMMAND) == 0, 10.0)
                assert transition(Transition.TRANSITION_CLEANUP)
                assert state() == State.PRIMARY_STATE_UNCONFIGURED
                spin_until(executor, lambda: False, 0.3)
                holds = [e['value'] for e in dev.events('hold')]
                assert holds == [False, True]  # activate releases, deactivate holds
                kinds = [e['event'] for e in dev.events('connect', 'disconnect')]
                assert kinds == ['connect', 'disconnect']  # cleanup released the device
                assert transition(Transition.TRANSITION_CONFIGURE)
                assert state() == State.PRIMARY_STATE_INACTIVE
    finally:
        for p in procs.values():
            p.stop()


def test_autostart_without_device_exits_with_the_reason(tmp_path):
    port = free_port()
    procs = start_nodes(tmp_path, {'hw.port': port}, names=('pressure_controller',),
                        integrator=False)
    try:
        assert procs['pressure_controller'].wait(timeout=30) == 1
    finally:
        procs['pressure_controller'].stop()
    log = (tmp_path / 'pressure_controller.log').read_text()
    assert f'cannot connect to the pressure_regulator at 127.0.0.1:{port}' in log


def test_device_sim_refuses_a_bad_fault_in_one_line(tmp_path):
    out = airspring('device-sim', '--fault', 'melt:register=force', cwd=tmp_path, timeout=60)
    assert out.returncode == 2
    assert "unknown fault 'melt'" in out.stderr and len(out.stderr.strip().splitlines()) == 1


def test_the_documented_example_map_is_valid():
    import re

    import yaml

    from airspring_hw_bridge.modbus import RegisterMap

    doc = (pathlib.Path(__file__).resolve().parents[1] / 'docs' / 'hardware.md').read_text()
    example = re.findall(r'```yaml\n(.*?)```', doc, re.S)[-1]
    regmap = RegisterMap.from_dict(yaml.safe_load(example), 'docs/hardware.md')
    assert regmap['test_machine']['force'].scale == 1000.0
    assert regmap['pressure_regulator']['setpoint'].high == 1.0e6
