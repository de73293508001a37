"""What the simulated rig-side nodes share: the lifecycle, done as in lifecycle_py `talker.py`.

The sim rig, bellows and pressure controller answer configure/activate exactly as the hardware
bridge's nodes do, so both backends are brought up alike:

* configure: the first one builds the models from the parameters (the actuator, regulator or
  specimen, and the step gate; the interlock is built with the node), then every one creates
  the lifecycle publishers and the subscriptions to the other sim nodes' topics; a model that
  refuses its parameters fails the transition with the reason logged. A cleanup and a new
  configure keep the models and the step gate, as the hardware bridge keeps its gate and its
  device: the actuator stays at its stroke, a repeated step is answered again, never
  re-applied, and a latched trip stays latched;
* activate: create the subscriptions to the integrator's commands (as the bridge does) and
  enable the publishers; only now is anything answered or moved. The node's MatchReport says
  whether it is active, and the integrator starts only with active nodes, on both backends.
  With the test's secret only the node's autostart or an operator's tagged request to its
  `~/activate` service activates it (airspring_ros.OperatorActivation), as on the bridge; a
  ChangeState 'activate' fails;
* deactivate: destroy the command subscriptions, cancel the delayed answers, disable the
  publishers; a message that still arrives on a sim topic is dropped, never applied;
* cleanup / shutdown: destroy the publishers and subscriptions.

Parameters are declared and checked at construction (a bad one ends the process with exit code
2, as before). With `autostart_lifecycle` (default true) the node configures and activates itself
before it is spun, so `airspring run` and `--compose` need no lifecycle manager (with
`autostart_held` it configures only, and stays inactive until an operator activates it); with
false it waits, unconfigured, for lifecycle_msgs ChangeState requests (with the test's secret its
activate then comes from `airspring operator activate` only).
"""

import functools
import time
from typing import Callable, List

from airspring_core import interlock, topology
from airspring_core.parameters import LIFECYCLE_PARAMETERS
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn

from airspring_ros import (MatchReport, OperatorActivation, RefusesUnknownTransitions,
                           declare, log_refusal, publish_refusal, qos)


class SimLifecycleNode(RefusesUnknownTransitions, LifecycleNode):
    """Base of the simulated rig-side nodes; subclasses implement `configure` and `inputs`."""

    def __init__(self, name: str, table, **node_args):
        """`node_args`: rclpy Node keyword arguments (a corner's namespace and parameters in a
        process of several corners: `cli_args`)."""
        super().__init__(name, **node_args)
        self.cfg = declare(self, (*table, *LIFECYCLE_PARAMETERS))
        self.active = False
        self.failure = ''
        self._refused = ''
        self._owned: List = []   # (destroy, entity) made on configure
        self._inputs: List = []  # command subscriptions made on activate
        self._timers: List = []  # one-shot timers of delayed answers
        # What its endpoints have matched, for the integrator's start (topology.MATCHED).
        self._match_report = MatchReport(self, topology.MATCH_REPORT,
                                         active=lambda: self.active)

    # ----- subclass hooks ----------------------------------------------------------------------
    def configure(self) -> None:
        """Build the models, publishers and sim-topic subscriptions (ValueError: refused)."""
        raise NotImplementedError

    def inputs(self) -> None:
        """Create the command subscriptions (with `self.command_subscription`)."""

    def release(self) -> None:
        """What a subclass lets go of on cleanup and shutdown (the models stay: see the
        module docstring)."""

    # ----- entities ----------------------------------------------------------------------------
    def publisher(self, msg_type, topic: str, spec):
        """A lifecycle publisher: it publishes only while the node is active."""
        pub = self.create_lifecycle_publisher(msg_type, topic, qos(spec))
        self._owned.append((self.destroy_lifecycle_publisher, pub))
        return pub

    def subscription(self, msg_type, topic: str, callback: Callable, spec):
        """A subscription that lives from configure to cleanup and acts only while active."""
        sub = self.create_subscription(msg_type, topic, self._when_active(callback), qos(spec))
        self._owned.append((self.destroy_subscription, sub))
        return sub

    def command_subscription(self, msg_type, topic: str, callback: Callable, spec):
        """A subscription that lives only while the node is active."""
        sub = self.create_subscription(msg_type, topic, self._when_active(callback), qos(spec))
        self._inputs.append(sub)
        return sub

    def one_shot(self, delay: float, callback: Callable) -> None:
        """Call `callback` once after `delay` [s] (wall clock), unless the node deactivates."""
        timer = None
        fired = []

        def fire():
            # The events executor can run a timer's callback again after the callback destroyed
            # it (an expiry queued before: seen in a busy composed process), and an answer must
            # go out once.
            if fired:
                return
            fired.append(True)
            self._drop_timer(timer)
            callback()
        timer = self.create_timer(delay, fire)
        self._timers.append(timer)

    def _drop_timer(self, timer) -> None:
        if timer in self._timers:
            self._timers.remove(timer)
        self.destroy_timer(timer)

    def _when_active(self, callback: Callable) -> Callable:
        @functools.wraps(callback)
        def gated(msg):
            if self.active:
                callback(msg)
        return gated

    # ----- lifecycle ---------------------------------------------------------------------------
    def autostart(self, refusals) -> None:
        """The operator's `~/activate` service (with the test's secret the only way to activate
        the node besides this), then configure and activate now if `autostart_lifecycle` (the
        end of a subclass's __init__); ValueError with the reason when a transition fails.

        :param refusals: the node's count of refused messages, with its signer (its
            airspring_core.interlock Interlock or Tags)
        """
        self._activation = OperatorActivation(
            self, topology.ACTIVATE, refusals,
            interlock.OperatorRequests(self.get_name(), refusals.signer,
                                       since_ns=time.time_ns()),
            lambda: 0,  # (the step a refusal names: the request is of no step)
            self._report_refusal)
        if not self.cfg['autostart_lifecycle']:
            self.get_logger().info('unconfigured: waiting for configure/activate')
            return
        if self.trigger_configure() != TransitionCallbackReturn.SUCCESS:
            raise ValueError(self._refused or f'{self.get_name()}: configure failed')
        if self.cfg['autostart_held']:
            self.get_logger().warn(topology.HELD_MESSAGE.format(
                node=self.get_fully_qualified_name().lstrip('/')))
            return
        if self._activation.own(self.trigger_activate) != TransitionCallbackReturn.SUCCESS:
            raise ValueError(self.failure or f'{self.get_name()}: activate failed')

    def _report_refusal(self, refusal) -> None:
        """A refused request to activate: a LimitEvent while the node is active (its lifecycle
        LimitEvent writer is disabled while it is not), logged either way."""
        if self.active:
            publish_refusal(self, self._limit_pub, refusal)
        else:
            log_refusal(self, refusal)

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        try:
            self.configure()
        except ValueError as exc:
            self._destroy_owned()
            self.release()
            self._refused = ' '.join(str(exc).split())  # what autostart exits with (code 2)
            self.failure = f'{self.get_name()}: configure failed: {self._refused}'
            self.get_logger().error(self.failure)
            return TransitionCallbackReturn.FAILURE
        self.failure = ''
        return super().on_configure(state)

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        if self._activation.refused():  # a ChangeState 'activate' with the test's secret
            return TransitionCallbackReturn.FAILURE  # (it stays held)
        self.inputs()
        self.active = True
        self.get_logger().info('active: serving commands')
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._stop()
        self.get_logger().info('inactive: commands are not taken')
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._teardown()
        return super().on_cleanup(state)

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._teardown()
        return super().on_shutdown(state)

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._teardown()
        return TransitionCallbackReturn.SUCCESS

    def _stop(self) -> None:
        self.active = False
        for sub in self._inputs:
            self.destroy_subscription(sub)
        self._inputs = []
        for timer in list(self._timers):
            self._drop_timer(timer)

    def _destroy_owned(self) -> None:
        for destroy, entity in reversed(self._owned):
            destroy(entity)
        self._owned = []

    def _teardown(self) -> None:
        self._stop()
        self._destroy_owned()
        self.release()
