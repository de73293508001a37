"""Benchmark (not a test) of the closed loop: steps/s of the full graph against a bare-rclpy floor.

    cd /work/main && . ./env.sh && python bench/closed_loop.py [--steps 5000] [--repeats 3]

Graph: `airspring_integrator.run.run(...)`, i.e. exactly `airspring run` (recorder, rig, bellows,
pressure_controller and integrator as separate processes, plus the status monitor in this
process), on the linear-spring case paper-malmedahl with damping raised to ~critical
(6,500 N s/m) and max_stroke raised, so that nothing trips; duration = steps * dt. Its figure is
the run summary's `steps_per_second` (committed steps over the recorder's receive times of the
displacement commands).

Composed: the same run with `compose=True`, i.e. `airspring run --compose`: one process
(`integrator_sim_recorded`) holding the recorder, the integrator, rig, bellows and
pressure_controller on one executor, every message recorded in-process and on DDS only for
other processes' readers (here the status, for the monitor, on every change and at 50 Hz); the
same figure.

Baseline: five bare rclpy processes (this file, `--role ...`) in the same roles, with the same
message types, topic names, QoS (`airspring_ros.qos(topology.STEP_QOS)`) and executor helper (`airspring_ros.run_node` ->
`airspring_ros.spin`, EventsExecutor.spin_once), and the same hops per step:

    integrator --PressureSetpoint--> pressure_controller --PressureMeasurement--> bellows, integrator
    integrator --DisplacementCommand--> rig --specimen/stroke--> bellows --specimen/force--> rig
    rig --ReactionMeasurement--> integrator;  integrator --TestStatus--> (monitor, recorder)

with a recorder subscribing raw to every recorded topic (counting, not writing; `--baseline-recorder
bag` writes the same bag the real recorder writes) and the same status monitor in this process
(`run._Monitor`). No physics, no stamps, no logging, no parameters: just the lockstep messages.
Its figure is computed the same way: steps / (time of the last command - time of the first).

Specimens (`--specimens 4`): bench/specimens.py's one-corner graph (the quarter car) and its
four-corner graph (the full car, four rigs, bellows and pressure controllers under one
integrator), `--specimens-steps` steps each on the bump road: specimens1_steps_per_s,
specimens4_steps_per_s and their ratio specimens4_over_1; and the same two with `--compose`
(the whole test in one process: the recorder, the integrator and each corner's rig, bellows and
pressure controller in the corner's namespace; before 2026-12-17 noon, each corner's three nodes
in a process of its own, the corners' processes side by side): specimens1_composed_steps_per_s,
specimens4_composed_steps_per_s and specimens4_composed_over_1.

Limit: the physical limit of this layout, a bare rclpy ping-pong between two processes
(`--role ping` / `--role pong`): one DisplacementCommand out, one ReactionMeasurement back per
round trip, the same QoS and executor helper. Its figure is round trips / (time of the last reply
- time of the first command).

Hardware: `airspring run --backend hw` (exactly the CLI's `run`) against a fresh `airspring
device-sim` on a loopback port, on the case of tests/test_hw_bridge.py (paper-step-10kN) with
duration = --hw-steps * dt. Its figures are the summary's steps_per_second and the Modbus
requests per step the simulator served, counted by the server and logged with each applied move
(steady state: first move to last). Hardware composed: the same with `--compose` (the
integrator and both bridge nodes in one process).

No run draws report.png (`plot=False`, `--no-plot`): `airspring run`'s process does nothing but
the test's monitor while the steps are timed (it would otherwise import the plotting while the
test runs; run._import_plots_early).

The kinds alternate (graph, composed, baseline, limit, hw, hw_composed, graph, ...), each on its
own ROS domain; the load average is recorded at the start of each run. The last line of output
is one JSON object: graph_steps_per_s, composed_steps_per_s, baseline_steps_per_s,
limit_round_trips_per_s, hw_steps_per_s, hw_composed_steps_per_s (medians),
hw_requests_per_step, hw_composed_requests_per_step, ratio (graph/baseline of the medians),
composed_over_limit, with --specimens 4 specimens1_steps_per_s, specimens4_steps_per_s and
specimens4_over_1, the per-run figures, min/max, the <kind>_loadavg_start of each run,
per-pair ratios, the load averages and the machine, with python_loop_ms_start and
python_loop_ms_end: the thread CPU time of a fixed pure-Python loop at the start and the end
(`python_speed`), which says how fast this machine ran Python then. Only what was run and
measured is in it.
"""

import argparse
import json
import os
import pathlib
import platform
import signal
import statistics
import subprocess
import sys
import tempfile
import time

HERE = pathlib.Path(__file__).resolve()
ROLES = ('integrator', 'rig', 'bellows', 'pressure_controller', 'recorder')
LIMIT_ROLES = ('ping', 'pong')


# ----- the baseline nodes (run in child processes: --role ROLE) --------------------------------

def _baseline_node(role: str, steps: int, result: str, recorder_mode: str, bag: str,
                   status_every: int):
    import rclpy
    from airspring_msgs.msg import (DisplacementCommand, PressureMeasurement, PressureSetpoint,
                                    ReactionMeasurement, TestStatus)
    from rclpy.duration import Duration
    from rclpy.node import Node

    import airspring_ros
    from airspring_core import topology

    Q = airspring_ros.qos(topology.STEP_QOS)

    class Integrator(Node):
        def __init__(self):
            super().__init__('integrator')
            self.finished = False
            self.sp = self.create_publisher(PressureSetpoint, topology.PRESSURE_SETPOINT, Q)
            self.cmd = self.create_publisher(DisplacementCommand, topology.DISPLACEMENT_COMMAND, Q)
            self.status = self.create_publisher(TestStatus, topology.STATUS, Q)
            self.rsub = self.create_subscription(ReactionMeasurement, topology.REACTION,
                                                 self.on_reaction, Q)
            self.psub = self.create_subscription(PressureMeasurement, topology.PRESSURE,
                                                 self.on_pressure, Q)
            self.step = None
            self.got_r = self.got_p = False
            self.sent = {}
            self.ready_since = None
            self.last_send = 0.0
            self.resent = 0
            self.create_timer(0.05, self.tick)

        def ready(self):
            names = set(self.get_node_names())
            return (all(r in names for r in ROLES if r != 'integrator')
                    and self.cmd.get_subscription_count() >= 2
                    and self.sp.get_subscription_count() >= 2
                    and self.status.get_subscription_count() >= 1
                    and self.rsub.get_publisher_count() >= 1
                    and self.psub.get_publisher_count() >= 1)

        def tick(self):
            now = time.monotonic()
            if self.step is None:
                if not self.ready():
                    self.ready_since = None
                elif self.ready_since is None:
                    self.ready_since = now
                elif now - self.ready_since > 1.0:  # let the other endpoints match too
                    self.send(0)
            elif not self.finished and now - self.last_send > 1.0:
                self.resent += 1  # a stall (an endpoint not yet matched): repeat, idempotent
                self.send(self.step)

        def send(self, n):
            if n != self.step:
                self.step, self.got_r, self.got_p = n, False, False
                self.sent[n] = time.monotonic()
            self.sp.publish(PressureSetpoint(step=n, pressure_gauge=2.0e5 + n))
            self.cmd.publish(DisplacementCommand(step=n, time=n * 1e-3, stroke=n * 1e-6))
            self.last_send = time.monotonic()

        def on_reaction(self, msg):
            if msg.step == self.step and not self.got_r:
                self.got_r = True
                self.maybe_next()

        def on_pressure(self, msg):
            if msg.step == self.step and not self.got_p:
                self.got_p = True
                self.maybe_next()

        def maybe_next(self):
            if not (self.got_r and self.got_p):
                return
            n = self.step
            done = n >= steps
            if not done:
                self.send(n + 1)  # next command first, then the status (as the integrator does)
            if done or n % status_every == 0:
                self.status.publish(TestStatus(state=5 if done else 1, step=n, time=n * 1e-3))
            if not done:
                return
            self.status.wait_for_all_acked(Duration(seconds=2.0))
            t = self.sent[steps] - self.sent[0]
            pathlib.Path(result).write_text(json.dumps(
                {'steps': steps, 'seconds': t, 'steps_per_second': steps / t,
                 'resent': self.resent}))
            self.finished = True

    class Rig(Node):
        def __init__(self):
            super().__init__('rig')
            self.to_spec = self.create_publisher(DisplacementCommand, topology.SPECIMEN_STROKE, Q)
            self.reaction = self.create_publisher(ReactionMeasurement, topology.REACTION, Q)
            self.create_subscription(DisplacementCommand, topology.DISPLACEMENT_COMMAND,
                                     self.on_cmd, Q)
            self.create_subscription(ReactionMeasurement, topology.SPECIMEN_FORCE, self.on_force, Q)
            self.pending = None
            self.answered = None

        def on_cmd(self, msg):
            if self.answered is not None and msg.step == self.answered.step:
                self.reaction.publish(self.answered)
                return
            self.pending = DisplacementCommand(step=msg.step, time=msg.time, stroke=msg.stroke)
            self.to_spec.publish(self.pending)

        def on_force(self, msg):
            if self.pending is None or msg.step != self.pending.step:
                return
            out = ReactionMeasurement(step=msg.step, stroke=self.pending.stroke, force=msg.force)
            self.pending, self.answered = None, out
            self.reaction.publish(out)

    class Bellows(Node):
        def __init__(self):
            super().__init__('bellows')
            self.pub = self.create_publisher(ReactionMeasurement, topology.SPECIMEN_FORCE, Q)
            self.create_subscription(DisplacementCommand, topology.SPECIMEN_STROKE, self.on_stroke,
                                     Q)
            self.create_subscription(PressureMeasurement, topology.PRESSURE, self.on_pressure, Q)
            self.stroke = {}
            self.pressure = {}
            self.last = None

        def on_stroke(self, msg):
            if self.last is not None and self.last.step == msg.step:
                self.pub.publish(self.last)
                return
            self.stroke[msg.step] = msg.stroke
            self.answer(msg.step)

        def on_pressure(self, msg):
            self.pressure[msg.step] = msg.pressure_gauge
            self.answer(msg.step)

        def answer(self, n):
            if n not in self.stroke or n not in self.pressure:
                return
            s, p = self.stroke[n], self.pressure[n]
            self.stroke, self.pressure = {}, {}
            self.last = ReactionMeasurement(step=n, stroke=s, force=p * 0.01)
            self.pub.publish(self.last)

    class PressureController(Node):
        def __init__(self):
            super().__init__('pressure_controller')
            self.pub = self.create_publisher(PressureMeasurement, topology.PRESSURE, Q)
            self.create_subscription(PressureSetpoint, topology.PRESSURE_SETPOINT, self.on_sp, Q)

        def on_sp(self, msg):
            self.pub.publish(PressureMeasurement(step=msg.step, pressure_gauge=msg.pressure_gauge,
                                                 settled=True))

    class Recorder(Node):
        def __init__(self):
            super().__init__('recorder')
            from airspring_integrator.recorder_node import message_class
            self.count = 0
            self.writer = None
            if recorder_mode == 'bag':
                from airspring_integrator.bag import BagWriter
                self.writer = BagWriter(bag)
            for name, type_name, spec in topology.RECORDED_TOPICS:
                qos = airspring_ros.qos(spec)
                self.create_subscription(message_class(type_name), name,
                                         self.callback(self.resolve_topic_name(name), type_name,
                                                       qos), qos, raw=True)

        def callback(self, topic, type_name, qos):
            if self.writer is None:
                def cb(data):
                    self.count += 1
            else:
                def cb(data):
                    self.count += 1
                    self.writer.write(topic, type_name, qos, time.time_ns(), data)
            return cb

        def destroy_node(self):
            if self.writer is not None:
                self.writer.close()
            super().destroy_node()

    class Ping(Node):
        """The limit: one message out, one back, lockstep (the 2-process round trip)."""

        def __init__(self):
            super().__init__('ping')
            self.finished = False
            self.pub = self.create_publisher(DisplacementCommand, topology.DISPLACEMENT_COMMAND, Q)
            self.sub = self.create_subscription(ReactionMeasurement, topology.REACTION,
                                                self.on_reply, Q)
            self.step = None
            self.t0 = None
            self.last_send = 0.0
            self.ready_since = None
            self.resent = 0
            self.create_timer(0.05, self.tick)

        def tick(self):
            now = time.monotonic()
            if self.step is None:
                if self.pub.get_subscription_count() < 1 or self.sub.get_publisher_count() < 1:
                    self.ready_since = None
                elif self.ready_since is None:
                    self.ready_since = now
                elif now - self.ready_since > 1.0:
                    self.send(0)
            elif not self.finished and now - self.last_send > 1.0:
                self.resent += 1
                self.send(self.step)

        def send(self, n):
            if n != self.step:
                self.step = n
                if n == 0:
                    self.t0 = time.monotonic()
            self.pub.publish(DisplacementCommand(step=n, time=n * 1e-3, stroke=n * 1e-6))
            self.last_send = time.monotonic()

        def on_reply(self, msg):
            if self.finished or msg.step != self.step:
                return
            if msg.step < steps:
                self.send(msg.step + 1)
                return
            t = time.monotonic() - self.t0
            pathlib.Path(result).write_text(json.dumps(
                {'steps': steps, 'seconds': t, 'round_trips_per_second': steps / t,
                 'resent': self.resent}))
            self.finished = True

    class Pong(Node):
        def __init__(self):
            super().__init__('pong')
            self.pub = self.create_publisher(ReactionMeasurement, topology.REACTION, Q)
            self.create_subscription(DisplacementCommand, topology.DISPLACEMENT_COMMAND,
                                     self.on_cmd, Q)

        def on_cmd(self, msg):
            self.pub.publish(ReactionMeasurement(step=msg.step, stroke=msg.stroke, force=0.0))

    factory = {'integrator': Integrator, 'rig': Rig, 'bellows': Bellows,
               'pressure_controller': PressureController, 'recorder': Recorder,
               'ping': Ping, 'pong': Pong}[role]
    raise SystemExit(airspring_ros.run_node(factory))


# ----- orchestration ---------------------------------------------------------------------------

def _stop(proc: subprocess.Popen, grace: float = 3.0) -> None:
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
        if proc.poll() is not None:
            return
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        try:
            proc.wait(grace)
        except subprocess.TimeoutExpired:
            continue


def run_baseline(steps: int, workdir: pathlib.Path, recorder_mode: str = 'count',
                 status_every: int = 1, monitor_on: bool = True, timeout: float = 600.0) -> dict:
    """One baseline run (five processes + the monitor here); returns the integrator's result."""
    from airspring_integrator.isolation import claim_domain
    from airspring_integrator.run import _Monitor

    workdir.mkdir(parents=True, exist_ok=True)
    result = workdir / 'result.json'
    claim = claim_domain()
    env = claim.env()
    saved = {k: os.environ.get(k) for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE')}
    os.environ.update({k: env[k] for k in saved})
    procs = {}
    monitor = None
    try:
        def start(role):
            log = open(workdir / f'{role}.log', 'w')
            procs[role] = subprocess.Popen(
                [sys.executable, str(HERE), '--role', role, '--steps', str(steps),
                 '--result', str(result), '--baseline-recorder', recorder_mode,
                 '--bag', str(workdir / 'bag'), '--status-every', str(status_every)],
                env=env, stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
                start_new_session=True)
            log.close()

        for role in ('recorder', 'rig', 'bellows', 'pressure_controller'):
            start(role)
        if monitor_on:
            monitor = _Monitor(lambda msg: None)
        start('integrator')
        deadline = time.monotonic() + timeout
        while procs['integrator'].poll() is None:
            if monitor is not None:
                monitor.spin(0.1)
            else:
                time.sleep(0.1)
            if time.monotonic() > deadline:
                raise RuntimeError(f'baseline did not finish in {timeout} s ({workdir})')
            dead = [r for r, p in procs.items() if r != 'integrator' and p.poll() is not None]
            if dead:
                raise RuntimeError(f'baseline {dead[0]} exited early (log {workdir})')
        if procs['integrator'].returncode != 0 or not result.exists():
            raise RuntimeError(f'baseline integrator failed (log {workdir / "integrator.log"})')
    finally:
        for role in ('rig', 'bellows', 'pressure_controller', 'integrator', 'recorder'):
            if role in procs:
                _stop(procs[role], grace=5.0 if role == 'recorder' else 3.0)
        if monitor is not None:
            monitor.close()
        claim.release()
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    return json.loads(result.read_text())


def run_limit(steps: int, workdir: pathlib.Path, timeout: float = 600.0) -> dict:
    """The layout's physical limit: bare rclpy ping-pong between two processes, one message
    each way per round trip (DisplacementCommand out, ReactionMeasurement back), topology.STEP_QOS,
    the same executor helper. Returns the ping node's result."""
    from airspring_integrator.isolation import claim_domain

    workdir.mkdir(parents=True, exist_ok=True)
    result = workdir / 'result.json'
    claim = claim_domain()
    env = claim.env()
    procs = {}
    try:
        for role in ('pong', 'ping'):
            log = open(workdir / f'{role}.log', 'w')
            procs[role] = subprocess.Popen(
                [sys.executable, str(HERE), '--role', role, '--steps', str(steps),
                 '--result', str(result)],
                env=env, stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
                start_new_session=True)
            log.close()
        try:
            procs['ping'].wait(timeout)
        except subprocess.TimeoutExpired:
            raise RuntimeError(f'limit run did not finish in {timeout} s ({workdir})') from None
        if procs['ping'].returncode != 0 or not result.exists():
            raise RuntimeError(f'limit ping failed (log {workdir / "ping.log"})')
    finally:
        for proc in procs.values():
            _stop(proc)
        claim.release()
    return json.loads(result.read_text())


KINDS = ('graph', 'composed', 'baseline', 'limit', 'hw', 'hw_composed')
# With --specimens 4: the one-corner and the four-corner graph of bench/specimens.py.
# `_composed`: the same with `--compose` (the whole test in one process).
SPECIMEN_KINDS = ('specimens1', 'specimens4', 'specimens1_composed', 'specimens4_composed')
KEYS = {'graph': 'graph_steps_per_s', 'composed': 'composed_steps_per_s',
        'baseline': 'baseline_steps_per_s', 'limit': 'limit_round_trips_per_s',
        'hw': 'hw_steps_per_s', 'hw_composed': 'hw_composed_steps_per_s',
        'specimens1': 'specimens1_steps_per_s', 'specimens4': 'specimens4_steps_per_s',
        'specimens1_composed': 'specimens1_composed_steps_per_s',
        'specimens4_composed': 'specimens4_composed_steps_per_s'}
UNITS = {'graph': 'steps/s', 'composed': 'steps/s', 'baseline': 'steps/s', 'limit': 'rt/s',
         'hw': 'steps/s', 'hw_composed': 'steps/s'}
UNITS.update({k: 'steps/s' for k in SPECIMEN_KINDS})
HW_CASE = 'paper-step-10kN'  # the case of tests/test_hw_bridge.py, strokes within the device


def _device_sim(workdir: pathlib.Path, regmap: str = ''):
    """`airspring device-sim` on a free loopback port; (process, port, command-log path)."""
    from airspring_integrator.processes import executable

    log = workdir / 'device.jsonl'
    out = workdir / 'device-sim.out'
    with open(out, 'w') as f:
        proc = subprocess.Popen([str(executable('airspring_integrator', 'airspring')),
                                 'device-sim', '--case', HW_CASE, '--port', '0', '--log',
                                 str(log)] + (['--map', regmap] if regmap else []),
                                stdout=f, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, start_new_session=True)
    deadline = time.monotonic() + 30.0
    while time.monotonic() < deadline and proc.poll() is None:
        text = out.read_text()
        if 'listening on' in text:
            port = int(text.split('listening on ')[1].split()[0].rsplit(':', 1)[1])
            return proc, port, log
        time.sleep(0.05)
    _stop(proc)
    raise RuntimeError(f'device-sim did not start: {out.read_text()}')


def requests_per_step(log: pathlib.Path) -> float:
    """Modbus requests the simulator served per step, in steady state: the server's request
    counter logged with each applied move, from the first move to the last."""
    from airspring_hw_bridge.device_sim import read_log
    moves = [e for e in read_log(log) if e['event'] == 'move' and 'requests' in e]
    if len(moves) < 2:
        raise RuntimeError(f'the device log {log} has no request counts')
    return (moves[-1]['requests'] - moves[0]['requests']) / (moves[-1]['step'] - moves[0]['step'])


def run_hw(steps: int, workdir: pathlib.Path, regmap: str = '', compose: bool = False) -> dict:
    """One `airspring run --backend hw` (`--compose` with `compose`) against a fresh
    `airspring device-sim` (loopback), on the register map `regmap` ('' = the packaged one) for
    both."""
    from airspring_integrator import config
    from airspring_integrator import run as runmod

    workdir.mkdir(parents=True, exist_ok=True)
    proc, port, log = _device_sim(workdir, regmap)
    cwd = os.getcwd()
    os.chdir(workdir)
    try:
        p = config.test_parameters(HW_CASE, extra={'hw.port': port, 'hw.map': regmap})
        p['duration'] = steps * p['dt']
        summary = runmod.run(p, backend='hw', quiet=True, compose=compose, plot=False)
    finally:
        os.chdir(cwd)
        _stop(proc)
    if summary.get('exit_code') != 0 or summary.get('final_state') != 'DONE':
        raise RuntimeError(f'hw run did not finish cleanly: {summary.get("final_state")} '
                           f'exit {summary.get("exit_code")} ({summary.get("run_dir")})')
    summary['requests_per_step'] = requests_per_step(log)
    return summary


def graph_params(steps: int, dt: float, damping: float) -> dict:
    from airspring_integrator import config
    return config.test_parameters('paper-malmedahl', extra={
        'dt': dt, 'duration': steps * dt, 'damping': damping, 'max_stroke': 1.0,
        'case': 'bench-closed-loop'})


def run_graph(steps: int, dt: float, damping: float, workdir: pathlib.Path,
              compose: bool = False) -> dict:
    """One `airspring run` of the graph, `--compose` with `compose` (cwd = workdir, so runs/
    lands there)."""
    from airspring_integrator import run as runmod
    workdir.mkdir(parents=True, exist_ok=True)
    cwd = os.getcwd()
    os.chdir(workdir)
    try:
        summary = runmod.run(graph_params(steps, dt, damping), quiet=True, compose=compose,
                             plot=False)
    finally:
        os.chdir(cwd)
    if summary.get('exit_code') != 0 or summary.get('final_state') != 'DONE':
        raise RuntimeError(f'graph run did not finish cleanly: {summary.get("final_state")} '
                           f'exit {summary.get("exit_code")} ({summary.get("run_dir")})')
    return summary


def run_specimens(n: int, steps: int, workdir: pathlib.Path, compose: bool = False) -> float:
    """One `airspring run` of bench/specimens.py's graph of `n` specimens (1: the quarter
    car's one corner, 4: the full car's four), `steps` steps; its summary's steps/s."""
    import specimens
    workdir.mkdir(parents=True, exist_ok=True)
    case = specimens.CASES['one_corner' if n == 1 else 'four_corner']
    return specimens.steps_per_second(case, steps, str(workdir), compose)


# The graph's case: a 1 ms step and about critical virtual damping, so that nothing trips.
DT = 0.001  # [s]
DAMPING = 6500.0  # [N s/m]


def python_speed(n: int = 2_000_000, repeats: int = 3) -> float:
    """This machine's speed at pure Python now: the least thread CPU time [ms] of `repeats`
    runs of a fixed loop (`n` additions). A shared or throttled host can run the same code two or
    three times slower from one hour to the next; this figure, taken next to the others, tells
    such a machine from a slower graph."""
    best = float('inf')
    for _ in range(repeats):
        t0 = time.thread_time()
        total = 0
        for i in range(n):
            total += i
        best = min(best, time.thread_time() - t0)
    return round(best * 1e3, 1)


def spread(values):
    return {'median': statistics.median(values), 'min': min(values), 'max': max(values)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--steps', type=int, default=5000, help='steps per run (default 5000)')
    ap.add_argument('--repeats', type=int, default=3, help='runs of each kind (default 3)')
    ap.add_argument('--dt', type=float, default=DT, help='graph time step [s]')
    ap.add_argument('--damping', type=float, default=DAMPING,
                    help='graph virtual damping [N s/m] (about critical: no overshoot)')
    ap.add_argument('--only', metavar='KIND[,KIND...]',
                    help=f'run these kinds only (of {", ".join(KINDS)})')
    ap.add_argument('--hw-steps', type=int, default=2000,
                    help='steps per hardware-backend run (default 2000)')
    ap.add_argument('--hw-map', default='', metavar='FILE',
                    help='register map of the hardware runs (default: the packaged map)')
    ap.add_argument('--baseline-recorder', choices=('count', 'bag'), default='count',
                    help='baseline recorder: count messages (default) or write the bag')
    ap.add_argument('--status-every', type=int, default=1,
                    help='experiment: baseline status every N steps (default 1, as the graph)')
    ap.add_argument('--no-monitor', action='store_true',
                    help='experiment: baseline without the status monitor in this process')
    ap.add_argument('--specimens', type=int, choices=(4,),
                    help='also measure the four-corner graph against the one-corner one '
                         '(bench/specimens.py)')
    ap.add_argument('--specimens-steps', type=int, default=500,
                    help='steps per run of the specimen graphs (default 500)')
    ap.add_argument('--workdir', help='where runs and bags go (default: a new temp dir)')
    # internal: one baseline node
    ap.add_argument('--role', choices=ROLES + LIMIT_ROLES, help=argparse.SUPPRESS)
    ap.add_argument('--result', help=argparse.SUPPRESS)
    ap.add_argument('--bag', help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.role:
        _baseline_node(args.role, args.steps, args.result, args.baseline_recorder, args.bag,
                       args.status_every)
        return 0

    work = pathlib.Path(args.workdir or tempfile.mkdtemp(prefix='airspring-bench-'))
    print(f'closed loop: {args.steps} steps per run, {args.repeats} repeats, work dir {work}',
          flush=True)
    known = KINDS + (SPECIMEN_KINDS if args.specimens else ())
    only = args.only.split(',') if args.only else list(known)
    unknown = sorted(set(only) - set(known))
    if unknown:
        ap.error(f'--only: unknown kind {unknown[0]!r} (known: {", ".join(known)})')
    kinds = [k for k in known if k in only]
    load0 = os.getloadavg()  # other processes on the machine make every figure noisier
    speed0 = python_speed()
    print(f'python_loop_ms at start: {speed0} (a fixed pure-Python loop; see python_speed)',
          flush=True)
    rates = {k: [] for k in kinds}
    loads = {k: [] for k in kinds}
    hw_requests = {}
    for i in range(args.repeats):
        for kind in kinds:
            loads[kind].append(os.getloadavg()[0])
            if kind in ('graph', 'composed'):
                s = run_graph(args.steps, args.dt, args.damping, work / f'{kind}-{i}',
                              compose=kind == 'composed')
                rates[kind].append(float(s['steps_per_second']))
                note = f'{s["steps"]} steps, {s["ignored_messages"]} ignored, {s["run_dir"]}'
            elif kind == 'baseline':
                b = run_baseline(args.steps, work / f'baseline-{i}', args.baseline_recorder,
                                 args.status_every, not args.no_monitor)
                rates[kind].append(float(b['steps_per_second']))
                note = f'{b["steps"]} steps, {b["resent"]} re-sends'
            elif kind in SPECIMEN_KINDS:
                n = 1 if kind.startswith('specimens1') else args.specimens
                rates[kind].append(run_specimens(n, args.specimens_steps, work / f'{kind}-{i}',
                                                 compose=kind.endswith('_composed')))
                note = f'{args.specimens_steps} steps, {n} specimen{"s" if n > 1 else ""}'
            elif kind == 'limit':
                b = run_limit(args.steps, work / f'limit-{i}')
                rates[kind].append(float(b['round_trips_per_second']))
                note = f'{b["steps"]} round trips, {b["resent"]} re-sends'
            else:
                s = run_hw(args.hw_steps, work / f'{kind}-{i}', args.hw_map,
                           compose=kind == 'hw_composed')
                rates[kind].append(float(s['steps_per_second']))
                hw_requests.setdefault(kind, []).append(s['requests_per_step'])
                note = (f'{s["steps"]} steps, {s["requests_per_step"]:.2f} Modbus requests/step, '
                        f'{s["run_dir"]}')
            print(f'  {kind:8s} run {i}: {rates[kind][-1]:8.1f} {UNITS[kind]}  ({note}; load '
                  f'{loads[kind][-1]:.2f})', flush=True)

    out = {'steps': args.steps, 'hw_steps': args.hw_steps, 'hw_map': args.hw_map,
           'repeats': args.repeats,
           'baseline_recorder': args.baseline_recorder, 'status_every': args.status_every,
           'monitor': not args.no_monitor,
           'cpus': os.cpu_count(), 'python': platform.python_version(),
           'date': time.strftime('%Y-%m-%d %H:%M'), 'loadavg_start': load0,
           'python_loop_ms_start': speed0}
    if args.specimens:
        out['specimens_steps'] = args.specimens_steps
    for kind in kinds:
        r = spread(rates[kind])
        key = KEYS[kind]
        out.update({key: r['median'], f'{kind}_runs': rates[kind], f'{kind}_min': r['min'],
                    f'{kind}_max': r['max'], f'{kind}_loadavg_start': loads[kind]})
        print(f'{kind + ":":9s} median {r["median"]:.1f} {UNITS[kind]} (min {r["min"]:.1f}, '
              f'max {r["max"]:.1f})')
    for kind, counts in hw_requests.items():
        out[f'{kind}_requests_per_step'] = statistics.median(counts)
        print(f'{kind}: {statistics.median(counts):.2f} Modbus requests per step')
    if rates.get('graph') and rates.get('baseline'):
        pairs = [g_ / b_ for g_, b_ in zip(rates['graph'], rates['baseline'])]
        out.update(ratio=out['graph_steps_per_s'] / out['baseline_steps_per_s'],
                   ratio_per_pair=pairs, ratio_min=min(pairs), ratio_max=max(pairs))
        print(f'ratio graph/baseline: {out["ratio"]:.2f} (per pair {min(pairs):.2f}..'
              f'{max(pairs):.2f}; goal >= 0.8)')
    if rates.get('graph') and rates.get('limit'):
        out['graph_over_limit'] = out['graph_steps_per_s'] / out['limit_round_trips_per_s']
        print(f'graph/limit: {out["graph_over_limit"]:.2f}')
    if rates.get('composed') and rates.get('limit'):
        out['composed_over_limit'] = (out['composed_steps_per_s']
                                      / out['limit_round_trips_per_s'])
        print(f'composed/limit: {out["composed_over_limit"]:.2f} (goal >= 0.8)')
    if rates.get('specimens1') and rates.get('specimens4'):
        out['specimens4_over_1'] = (out['specimens4_steps_per_s']
                                    / out['specimens1_steps_per_s'])
        print(f'specimens 4/1: {out["specimens4_over_1"]:.2f} (goal >= 0.5)')
    if rates.get('specimens1_composed') and rates.get('specimens4_composed'):
        out['specimens4_composed_over_1'] = (out['specimens4_composed_steps_per_s']
                                             / out['specimens1_composed_steps_per_s'])
        print(f'specimens 4/1, composed corners: {out["specimens4_composed_over_1"]:.2f} '
              '(goal >= 0.5)')
    out['loadavg_end'] = os.getloadavg()
    out['python_loop_ms_end'] = python_speed()
    print(json.dumps(out))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
