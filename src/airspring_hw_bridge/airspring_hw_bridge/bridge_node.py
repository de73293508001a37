"""What the two hardware nodes share: lifecycle, the device worker thread, failure reporting.

A hardware node is a lifecycle node (lifecycle_py `talker.py`): configure = build the driver,
connect and verify the device (FAILURE with the reason when it is absent or not ready); activate =
take moves again and start serving commands; deactivate = stop serving and hold; cleanup /
shutdown = release the device. With the test's secret only the node's autostart or an
operator's tagged request to its `~/activate` service activates it
(airspring_ros.OperatorActivation): a ChangeState 'activate' fails, and the machine stays
held. With `autostart_lifecycle` (default true) the node configures and activates itself at
start, so `airspring run --backend hw` needs no lifecycle manager; configure
is retried each second for `hw.connect_timeout` (a device switched on after the bridge), then the
process ends with exit code 1 and the reason in the log.

Device I/O never runs in a callback: one worker thread owns the driver, takes the newest command
from a one-slot mailbox, polls the device with a short period until it has finished the step,
reads and checks the measurement and publishes it; while idle it polls the device's status every
`hw.heartbeat_period`, so a lost device is noticed between steps too. A `DeviceError` (the
connection did not come back within `hw.reconnect_timeout`, a fault, a NaN or out-of-range
value) ends the worker: the reason is logged, published as a LimitEvent (limit "device", ABORT,
which stops the integrator; on a latched writer of its own, so that no flood of refusals pushes
it out of what a late reader gets) and as TestStatus ABORTED on the node's `status`, and the node
deactivates itself.

Every command first passes the node's own interlock (airspring_core.interlock: the test's limits
with their policies, the step sequence, the test's tag): a refused one never reaches the device
and is published as a LimitEvent naming the node.
"""

import json
import math
import threading
import time
from typing import Optional

from airspring_core import interlock
from airspring_msgs.msg import LimitEvent, TestStatus
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from std_msgs.msg import String

from airspring_hw_bridge.drivers import DeviceError, make_driver
from airspring_core import interlock, topology
from airspring_core.parameters import HW_PARAMETERS, SAFETY_PARAMETERS
from airspring_core.step_gate import IGNORED, REPEAT, StepGate
from airspring_ros import (MatchReport, OperatorActivation, RefusesUnknownTransitions,
                           declare, header_stamp, publish_refusal, qos)

DEVICE_TOPIC = '~/device'  # latched JSON: lifecycle state, device, last failure


class BridgeNode(RefusesUnknownTransitions, LifecycleNode):
    """Base of the hardware rig and pressure-controller nodes (one device role each)."""

    role = ''        # drivers.ROLES
    device_name = ''  # for messages: 'test machine', 'pressure regulator'
    command_type = ''  # the command it takes: 'airspring_msgs/msg/DisplacementCommand', ...

    def __init__(self, name: str):
        super().__init__(name)
        self.cfg = declare(self, (*HW_PARAMETERS, *SAFETY_PARAMETERS))
        self.interlock = interlock.for_node(name, self.command_type, self.cfg,
                                            self.resolve_topic_name)
        self.interlock.restarted = self.cfg['restarted']
        if self.interlock.signer is None:
            self.get_logger().warn(interlock.UNAUTHENTICATED)
        self.finished = False
        self.exit_code = topology.EXIT_OK
        self.ignored = 0
        self._gate = StepGate(self.device_name)
        self.driver = None
        self.description = ''
        self.failure: Optional[str] = None
        self._failure_transient = False
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._worker: Optional[threading.Thread] = None
        self._pending = None   # (step, value) waiting for the worker
        self._current = None   # step the worker is on
        self._answered = None  # (step, message) last published
        self._subs = []
        self._out = None
        self._status_pub = self.create_publisher(TestStatus, topology.STATUS, qos(topology.STATUS_QOS))
        self._limit_pub = self.create_publisher(LimitEvent, topology.LIMIT_EVENT,
                                                qos(topology.LATCHED_QOS))
        # A device failure goes out on a latched writer of its own: a late reader gets its own
        # history, which nothing a stranger can cause is written to (a flood of refusals, on
        # the writer above, would push it out of that one's).
        self._failure_pub = self.create_publisher(LimitEvent, topology.LIMIT_EVENT,
                                                  qos(topology.LATCHED_QOS))
        self._device_pub = self.create_publisher(String, DEVICE_TOPIC, qos(topology.LATCHED_QOS))
        # What its endpoints have matched, for the integrator's start (topology.MATCHED).
        self._match_report = MatchReport(self, topology.MATCH_REPORT,
                                         active=lambda: self._state() == 'active')
        # With the test's secret, only its autostart or an operator's tagged request activates
        # it: a stranger's ChangeState 'activate' does not release a machine held by a
        # deactivation.
        self._activation = OperatorActivation(
            self, topology.ACTIVATE, self.interlock,
            interlock.OperatorRequests(name, self.interlock.signer,
                                       since_ns=time.time_ns()),
            lambda: 0 if self._gate.last is None else self._gate.last,
            lambda refusal: publish_refusal(self, self._limit_pub, refusal))
        self._deactivate_requested = False
        self._autostart = self.cfg['autostart_lifecycle']
        self._autostart_until = time.monotonic() + self.cfg['hw.connect_timeout']
        self._autostart_next = 0.0
        self._announce('unconfigured')
        self.create_timer(0.05, self._tick)

    # ----- role hooks ------------------------------------------------------------------------
    def make_output(self):
        """Create the measurement publisher (on configure)."""
        raise NotImplementedError

    def make_inputs(self) -> list:
        """Create the command subscriptions (on activate); returns them."""
        raise NotImplementedError

    def on_device_active(self) -> None:
        """Device commands on activation (e.g. release the machine's hold)."""

    def on_device_inactive(self) -> None:
        """Device commands on deactivation (e.g. hold the machine)."""

    def run_step(self, step: int, value):
        """Carry out one step on the device (worker thread); returns the message or None."""
        raise NotImplementedError

    # ----- lifecycle -------------------------------------------------------------------------
    def _state(self) -> str:
        return self._state_machine.current_state[1]

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        cfg = self.cfg
        try:
            self.driver = make_driver(
                self.role, cfg['hw.driver'], map=cfg['hw.map'], host=cfg['hw.host'],
                port=cfg['hw.port'], timeout=cfg['hw.timeout'],
                reconnect_timeout=cfg['hw.reconnect_timeout'],
                backoff_max=cfg['hw.backoff_max'],
                log=lambda text: self.get_logger().warn(text))
            self.description = self.driver.connect()
        except (DeviceError, ValueError) as exc:
            self.failure = f'configure failed: {exc}'
            self.get_logger().error(self.failure)
            if self.driver is not None:
                self.driver.close()
            self.driver = None
            self._announce('unconfigured', self.failure)
            return TransitionCallbackReturn.FAILURE
        self.failure = None
        self._out = self.make_output()
        self.get_logger().info(f'configured: {self.description}')
        self._announce('inactive')
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        if self._activation.refused():  # a ChangeState 'activate' with the test's secret
            return TransitionCallbackReturn.FAILURE  # (the machine stays held)
        try:
            self.on_device_active()
        except DeviceError as exc:
            self.failure = f'activate failed: {exc}'
            self.get_logger().error(self.failure)
            self._announce('inactive', self.failure)
            return TransitionCallbackReturn.FAILURE
        self.failure = None
        self._deactivate_requested = False
        self._stop.clear()
        self._worker = threading.Thread(target=self._serve, name=f'{self.get_name()}-device',
                                        daemon=True)
        self._worker.start()
        self._subs = self.make_inputs()
        self.get_logger().info('active: serving commands')
        self._announce('active')
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._stop_worker()
        if self.driver is not None and not self._failure_transient:
            try:
                self.on_device_inactive()
            except DeviceError as exc:
                self.get_logger().warn(f'deactivate: could not hold the device: {exc}')
        self.get_logger().info('inactive: holding' + (f' ({self.failure})' if self.failure
                                                      else ''))
        self._announce('inactive', self.failure or '')
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release()
        self._announce('unconfigured', self.failure or '')
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release()
        self._announce('finalized', self.failure or '')
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release()
        return TransitionCallbackReturn.SUCCESS

    def _stop_worker(self) -> None:
        for sub in self._subs:
            self.destroy_subscription(sub)
        self._subs = []
        self._stop.set()
        self._wake.set()
        if self.driver is not None and hasattr(self.driver, 'cancel'):
            self.driver.cancel(True)
        if self._worker is not None:
            self._worker.join(timeout=5.0)
            self._worker = None
        if self.driver is not None and hasattr(self.driver, 'cancel'):
            self.driver.cancel(False)
        with self._lock:
            self._pending = None
            self._current = None

    def _release(self) -> None:
        self._stop_worker()
        if self.driver is not None:
            self.driver.close()
            self.driver = None
        if self._out is not None:
            self.destroy_publisher(self._out)
            self._out = None

    def destroy_node(self):
        self._release()
        return super().destroy_node()

    # ----- commands (executor thread) --------------------------------------------------------
    def take(self, step: int, value: float, what: str, msg) -> None:
        """A command for `step`: refuse what the interlock refuses, answer a repeat, ignore a
        duplicate or stale one, else queue."""
        with self._lock:
            verdict = self.interlock.check(msg)
            if verdict.kind == interlock.REFUSE:
                self.ignored += 1
                publish_refusal(self, self._limit_pub, verdict.refusal)
                return
            answered = self._answered
            verdict = self._gate.admit(step, **{what: value})
            if verdict == REPEAT:  # answer again, never re-apply (or: still in progress)
                if answered is not None and step == answered[0]:
                    self._out.publish(answered[1])
                return
            if verdict == IGNORED:
                self.ignored += 1
                self.get_logger().warn(f'ignored: {self._gate.reason}')
                return
            self._pending = (step, value)
        self._wake.set()

    # ----- worker thread -----------------------------------------------------------------------
    def _serve(self) -> None:
        last_beat = time.monotonic()
        while not self._stop.is_set():
            self._wake.wait(timeout=self.cfg['hw.heartbeat_period'])
            self._wake.clear()
            if self._stop.is_set():
                break
            with self._lock:
                job, self._pending = self._pending, None
                if job is not None:
                    self._current = job[0]
            try:
                if job is None:
                    if time.monotonic() - last_beat >= self.cfg['hw.heartbeat_period']:
                        self._heartbeat()
                        last_beat = time.monotonic()
                    continue
                msg = self.run_step(*job)
                last_beat = time.monotonic()
            except DeviceError as exc:
                self._fail(exc, job[0] if job else None)
                return
            with self._lock:
                self._current = None
                if msg is not None and not self._stop.is_set():
                    self.interlock.sign_answer(msg)
                    self._answered = (job[0], msg)
                    msg.header.stamp = header_stamp(self.get_clock())
                    self._out.publish(msg)

    def _heartbeat(self) -> None:
        status = self.driver.status()
        if status.fault:
            raise DeviceError(f'the {self.device_name} reports a fault while idle')

    def wait(self, seconds: float) -> bool:
        """Sleep in the worker; True if the node is stopping."""
        return self._stop.wait(seconds) if seconds > 0 else self._stop.is_set()

    def poll_done(self, step: int, first=None, read=None):
        """Poll the device until it has finished `step`; what the last poll read (a status, or
        a sample with a `status`), or None if stopping. `first`: a sample already read (from the
        command's own exchange); `read`: what to poll (default the driver's status). DeviceError
        on a fault, a hold, or no answer within hw.settle_timeout."""
        read = read or self.driver.status
        deadline = time.monotonic() + self.cfg['hw.settle_timeout']
        got = first
        while True:
            if got is None:
                got = read()
            status = getattr(got, 'status', got)
            if status.fault:
                raise DeviceError(f'the {self.device_name} reports a fault at step {step}')
            if status.step == step:
                return got
            if status.step > step:
                raise DeviceError(f'the {self.device_name} echoes step {status.step} while '
                                  f'step {step} was commanded')
            if status.held:
                raise DeviceError(f'the {self.device_name} is held and refuses step {step}')
            if time.monotonic() > deadline:
                raise DeviceError(f'the {self.device_name} did not finish step {step} within '
                                  f'hw.settle_timeout = {self.cfg["hw.settle_timeout"]:g} s '
                                  f'(echoes step {status.step})')
            if self.wait(self.cfg['hw.poll_period']):
                return None
            got = None

    def _fail(self, exc: DeviceError, step: Optional[int]) -> None:
        """Report a device failure and ask the executor to deactivate the node."""
        if self._stop.is_set():
            return  # cancelled by a transition, not a failure
        reason = f'{self.get_name()}: {exc}'
        self.failure = reason
        self._failure_transient = exc.transient
        self.get_logger().error(f'device failure, leaving active: {reason}')
        answered = self._answered
        event = LimitEvent(node=self.get_name(),
                           step=step if step is not None else (answered[0] + 1 if answered
                                                               else 0),
                           limit='device', value=math.nan, threshold=math.nan,
                           action=LimitEvent.ACTION_ABORT, reason=reason)
        event.header.stamp = header_stamp(self.get_clock())
        self._failure_pub.publish(event)
        status = TestStatus(state=TestStatus.STATE_ABORTED, reason=reason,
                            ignored_messages=self.ignored)
        if answered is not None:
            status.step = answered[0]
        status.header.stamp = header_stamp(self.get_clock())
        self._status_pub.publish(status)
        self._announce('failed', reason)
        self._deactivate_requested = True

    def _tick(self) -> None:
        if self._deactivate_requested and self._state() == 'active':
            self._deactivate_requested = False
            self.trigger_deactivate()
        if self._autostart and time.monotonic() >= self._autostart_next:
            self._autostart_step()

    def _autostart_step(self) -> None:
        """Configure and activate; retry configure each second for hw.connect_timeout (a
        device switched on after the bridge), then give up: exit code 1."""
        state = self._state()
        if state == 'unconfigured':
            if self.trigger_configure() != TransitionCallbackReturn.SUCCESS:
                if time.monotonic() < self._autostart_until:
                    self._autostart_next = time.monotonic() + 1.0
                    return
                self._give_up('configure')
                return
            state = self._state()
        if state == 'inactive' and self.cfg['autostart_held']:
            self.get_logger().warn(topology.HELD_MESSAGE.format(
                node=self.get_fully_qualified_name().lstrip('/')))
        elif state == 'inactive':
            if self._activation.own(self.trigger_activate) != TransitionCallbackReturn.SUCCESS:
                self._give_up('activate')
                return
        self._autostart = False

    def _give_up(self, step: str) -> None:
        self._autostart = False
        self.get_logger().error(f'autostart: {step} failed for '
                                f'{self.cfg["hw.connect_timeout"]:g} s, giving up: '
                                f'{self.failure}')
        self.exit_code = topology.EXIT_ABORTED
        self.finished = True

    def _announce(self, state: str, reason: str = '') -> None:
        info = {'state': state, 'role': self.role, 'device': self.description,
                'reason': reason,
                'reconnects': getattr(self.driver, 'reconnects', 0) if self.driver else 0}
        self._device_pub.publish(String(data=json.dumps(info)))
