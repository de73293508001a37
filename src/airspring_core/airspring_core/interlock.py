"""The rig side's own interlock: limits, sequence and authentication of each command (no ROS).

The integrator checks its limits before it sends a command; every node that can move something
checks again what it is told, with the same parameters and policies, as a servo controller's own
interlocks do (defence in depth):

- only the awaited next step moves anything: the step after the last one applied (the first
  command a node receives sets the sequence, e.g. step 0, or the step after a resumed record);
- a repeat of the last applied step with the same value is answered again, never re-applied;
- a stale or future step, a different value for the applied step, a non-finite value or an
  over-limit value never moves anything: it is refused with the limit it broke and the action
  of its policy (hold or abort; sequence and non-finite faults hold);
- a message without this test's id and a valid tag (auth.Signer) never moves anything; it is
  refused, counted and reported with ACTION_REPORT (the test goes on: a stranger cannot stop it);
- once an abort-policy limit has tripped, the node refuses every further move until restarted.

Limits and their units are those of the integrator's parameters (`max_stroke` [m],
`max_stroke_increment` [m], `max_force` [N], `max_pressure` [Pa gauge]), with `<limit>_policy`
'hold' or 'abort'.
"""

import math
from dataclasses import dataclass
from typing import Callable, Mapping, Optional, Sequence, Tuple

from airspring_core import auth, topology
from airspring_core.auth import Signer

# (parameter, unit) of every limit, as in the test's parameter table.
LIMITS = (
    ('max_stroke', 'm'),
    ('max_stroke_increment', 'm'),
    ('max_force', 'N'),
    ('max_pressure', 'Pa gauge'),
)
UNITS = dict(LIMITS)
# (parameter, unit) of the limits of the whole test that only the integrator can check (the
# rig side cannot know the energy balance), with the same `<limit>_policy`.
TEST_LIMITS = (
    ('max_energy_error', '1'),
)
POLICIES = ('abort', 'hold')

# The actions of a refusal: LimitEvent's ACTION_* constants.
ACTION_HOLD = 0
ACTION_ABORT = 1
ACTION_REPORT = 2

# What a node does with a command.
APPLY = 'apply'    # the awaited step, within limits: move
REPEAT = 'repeat'  # the last applied step again: answer again (or re-forward), never re-apply
REFUSE = 'refuse'  # never move; publish the refusal

# Limit names of refusals that are not parameters.
SEQUENCE = 'sequence'
NOT_FINITE = 'not_finite'
AUTHENTICATION = 'authentication'
TRIPPED = 'tripped'

# The commands a node takes: message type -> (value field, limits checked on it).
COMMANDS = {
    topology.DISPLACEMENT_COMMAND_TYPE: ('stroke', ('max_stroke', 'max_stroke_increment')),
    topology.PRESSURE_SETPOINT_TYPE: ('pressure_gauge', ('max_pressure',)),
}
# The answer a node publishes to each command type, tagged with the test's id (auth).
ANSWERS = {
    topology.DISPLACEMENT_COMMAND_TYPE: topology.REACTION_TYPE,
    topology.PRESSURE_SETPOINT_TYPE: topology.PRESSURE_TYPE,
}
# The topics (relative to the node's namespace) of each command type and of its answer.
TOPICS = {
    topology.DISPLACEMENT_COMMAND_TYPE: (topology.DISPLACEMENT_COMMAND, topology.REACTION),
    topology.PRESSURE_SETPOINT_TYPE: (topology.PRESSURE_SETPOINT, topology.PRESSURE),
}


@dataclass(frozen=True)
class Limits:
    """The test's limits [m, m, N, Pa gauge] and their policies ('hold' or 'abort')."""

    max_stroke: float
    max_stroke_increment: float
    max_force: float
    max_pressure: float
    policies: Mapping[str, str]

    @classmethod
    def from_params(cls, params: Mapping) -> 'Limits':
        """From a parameter mapping holding every limit and `<limit>_policy`; ValueError
        naming the parameter, the value and the unit for a missing or bad one."""
        values = {}
        for name, unit in LIMITS:
            value = params.get(name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value) or value < 0.0:
                raise ValueError(f'{name} must be a finite number >= 0 [{unit}], got {value!r}')
            values[name] = float(value)
        policies = {}
        for name, _ in LIMITS:
            policy = params.get(f'{name}_policy')
            if policy not in POLICIES:
                raise ValueError(f'{name}_policy must be one of {", ".join(POLICIES)}, '
                                 f'got {policy!r}')
            policies[name] = policy
        return cls(policies=policies, **values)

    def action(self, limit: str) -> int:
        """ACTION_HOLD or ACTION_ABORT, by the limit's policy."""
        return ACTION_HOLD if self.policies[limit] == 'hold' else ACTION_ABORT


@dataclass(frozen=True)
class Refusal:
    """Why a node refused a command or reports a measurement: the LimitEvent's fields."""

    node: str
    step: int
    limit: str
    value: float
    threshold: float
    action: int
    reason: str
    rejected_messages: int

    def event_fields(self) -> dict:
        """Keyword arguments of a LimitEvent (without its header)."""
        return {'node': self.node, 'step': self.step, 'limit': self.limit,
                'value': float(self.value), 'threshold': float(self.threshold),
                'action': self.action, 'reason': self.reason,
                'rejected_messages': self.rejected_messages}


@dataclass(frozen=True)
class Verdict:
    """What to do with one command: APPLY, REPEAT or REFUSE (with the refusal)."""

    kind: str
    refusal: Optional[Refusal] = None


class _Refusals:
    """What a node has refused (`rejected`), counted as each refusal is made: the number is in
    every refusal of the node (LimitEvent.rejected_messages)."""

    node: str
    signer: Optional[Signer]
    rejected: int

    def _tag_refusal(self, type_name: str, topic: str, msg) -> Optional[Refusal]:
        """`tag_refusal` of `msg` taken on `topic` (fully qualified), counted."""
        return self._counted(tag_refusal(self.node, self.signer, type_name, topic, msg,
                                         self.rejected))

    def operator_refusal(self, requests: 'OperatorRequests', service: str, request, step: int,
                         now_ns: int) -> Optional[Refusal]:
        """`requests.refusal` of an operator's request to this node's `service` (its activate:
        topology.ACTIVATE, fully qualified), counted."""
        return self._counted(requests.refusal(service, request, step, self.rejected, now_ns))

    def activation_refusal(self, service: str, step: int) -> Refusal:
        """The refusal of a lifecycle ChangeState 'activate' of this node with the test's secret
        (only its autostart or an operator's request to `service`, its topology.ACTIVATE, fully
        qualified, may activate it), counted."""
        return self._counted(Refusal(
            self.node, int(step), AUTHENTICATION, math.nan, math.nan, ACTION_REPORT,
            f'{self.node}: activate refused: with the test\'s secret only the node itself or an '
            f'operator\'s tagged request to {service} activates it (airspring operator activate)',
            self.rejected + 1))

    def _counted(self, refusal: Optional[Refusal]) -> Optional[Refusal]:
        if refusal is not None:
            self.rejected += 1
        return refusal


class Interlock(_Refusals):
    """One node's check of the commands of one message type.

    :param node: the node's name, named in every refusal
    :param type_name: a command type (COMMANDS: topology.DISPLACEMENT_COMMAND_TYPE or
        topology.PRESSURE_SETPOINT_TYPE)
    :param limits: the test's limits
    :param signer: the test's signer; None = no authentication (a warning for the node to log)
    :param topics: with a signer, the fully qualified topics of the node's commands and of its
        answers ('/fl/displacement_command', '/fl/reaction'): the tags are bound to them
    """

    def __init__(self, node: str, type_name: str, limits: Limits,
                 signer: Optional[Signer] = None, topics: Optional[Tuple[str, str]] = None):
        if type_name not in COMMANDS:
            raise ValueError(f'{type_name} is not a command type')
        if signer is not None and topics is None:
            raise ValueError(f'{node}: an authenticating interlock needs its topics')
        self.topics = topics
        self.node = node
        self.type_name = type_name
        self.field, self.checked = COMMANDS[type_name]
        self.limits = limits
        self.signer = signer
        self.last: Optional[tuple] = None  # (step, value) last applied
        # The measured value a first command's increment is taken from when that command is
        # not step 0 (a node that came into a test under way: restarted, or a --resume): the
        # hardware rig's actuator stroke, read when it is activated. None: not checked (a
        # simulated actuator, which starts where the test says). A new test's step 0 moves the
        # actuator to the test's start, checked against max_stroke only, as before; unless
        # `restarted`: the node came back after a crash within a test under way, where even a
        # step 0 (a captured copy of the test's first command) is a move from the actuator's
        # measured stroke.
        self.reference: Optional[float] = None
        self.restarted = False
        self.rejected = 0   # messages refused: unauthenticated, foreign, or faulty
        # A set-point below 0 Pa gauge is refused unless this is set (a sealed bellows: no
        # regulator acts on the set-point).
        self.below_ambient = False
        self.tripped: Optional[Refusal] = None  # the abort that latched this node

    @property
    def awaited(self) -> Optional[int]:
        """The only step that may move anything next (None: any, before the first)."""
        return None if self.last is None else self.last[0] + 1

    def check(self, msg) -> Verdict:
        """The verdict on command `msg` (any object with step, the value field, test_id, tag);
        an APPLY verdict makes its step the last applied one."""
        step = int(msg.step)
        value = float(getattr(msg, self.field))
        unit = 'm' if self.field == 'stroke' else 'Pa gauge'
        what = f'{self.node}: {self.type_name.rsplit("/", 1)[-1]} for step {step}'
        if self.signer is not None:
            why = self.signer.check(self.type_name, self.topics[0], msg)
            if why:
                return self._refuse(step, AUTHENTICATION, math.nan, math.nan, ACTION_REPORT,
                                    f'{what} refused: {why}')
        if not math.isfinite(value):
            return self._refuse(step, NOT_FINITE, value, math.nan, ACTION_HOLD,
                                f'{what} refused: {self.field} {value} {unit} is not finite')
        if self.last is not None and step == self.last[0]:
            if value == self.last[1]:
                return Verdict(REPEAT)
            return self._refuse(step, SEQUENCE, value, self.last[1], ACTION_HOLD,
                                f'{what} refused: {self.field} {value:.6g} {unit} differs from '
                                f'the {self.last[1]:.6g} {unit} applied for that step')
        if self.last is not None and step != self.awaited:
            kind = 'stale' if step < self.last[0] else 'future'
            return self._refuse(step, SEQUENCE, step, self.awaited, ACTION_HOLD,
                                f'{what} refused: a {kind} step, step {self.awaited} is awaited')
        if self.tripped is not None:
            return self._refuse(step, TRIPPED, value, math.nan, ACTION_ABORT,
                                f'{what} refused: the interlock tripped at step '
                                f'{self.tripped.step} ({self.tripped.limit}); restart the node')
        for limit in self.checked:
            since = ''
            if limit == 'max_pressure' and value < 0.0 and not self.below_ambient:
                # (|p| is bounded above; a set-point below ambient is refused as well: a
                # regulator cannot draw the bellows to a vacuum)
                refusal = self._refuse(step, limit, value, 0.0, self.limits.action(limit),
                                       f'{what} refused: {self.field} {value:.6g} {unit} is '
                                       f'below 0 {unit}: a regulator cannot draw a vacuum')
                if refusal.refusal.action == ACTION_ABORT:
                    self.tripped = refusal.refusal
                return refusal
            if limit != 'max_stroke_increment':
                amount = abs(value)
            elif self.last is not None:
                amount = abs(value - self.last[1])
            elif self.reference is not None and (step > 0 or self.restarted):
                amount = abs(value - self.reference)
                since = f' from the measured {self.field} {self.reference:.6g} {unit}'
            else:
                amount = 0.0
            threshold = getattr(self.limits, limit)
            if amount > threshold:
                refusal = self._refuse(step, limit, amount, threshold, self.limits.action(limit),
                                       f'{what} refused: {limit} exceeded: {amount:.6g} '
                                       f'{UNITS[limit]} > {threshold:.6g} {UNITS[limit]}'
                                       f'{since}')
                if refusal.refusal.action == ACTION_ABORT:
                    self.tripped = refusal.refusal
                return refusal
        self.last = (step, value)
        return Verdict(APPLY)

    def sign_answer(self, msg):
        """`msg`, this node's answer to a command (ANSWERS), with the test's id and its tag
        (auth.Signer.sign; the integrator refuses an answer without them); as it is without
        authentication. Returns msg."""
        return self.sign(ANSWERS[self.type_name], self.topics[1] if self.topics else '', msg)

    def sign(self, type_name: str, topic: str, msg):
        """`msg` of `type_name` (auth.SIGNED_FIELDS) with the test's id and its tag for `topic`
        (fully qualified: a simulated rig's stroke to its specimen); as it is without
        authentication. Returns msg."""
        if self.signer is not None:
            self.signer.sign(type_name, topic, msg)
        return msg

    def check_answer(self, type_name: str, topic: str, msg) -> Optional[Refusal]:
        """`tag_refusal` of an answer this node takes on `topic` (the hardware rig waits
        for the pressure controller's), counted with its refused commands."""
        return self._tag_refusal(type_name, topic, msg)

    def check_force(self, step: int, force: float) -> Optional[Refusal]:
        """A refusal when a measured force [N] exceeds `max_force` (or is not finite); the
        measurement is still reported, the refusal tells the integrator to hold or abort."""
        if math.isfinite(force) and abs(force) <= self.limits.max_force:
            return None
        refusal = Refusal(self.node, int(step), 'max_force', abs(force), self.limits.max_force,
                          self.limits.action('max_force'),
                          f'{self.node}: max_force exceeded at step {step}: {abs(force):.6g} N > '
                          f'{self.limits.max_force:.6g} N', self.rejected)
        if refusal.action == ACTION_ABORT:
            self.tripped = refusal
        return refusal

    def _refuse(self, step, limit, value, threshold, action, reason) -> Verdict:
        self.rejected += 1
        return Verdict(REFUSE, Refusal(self.node, step, limit, value, threshold, action, reason,
                                       self.rejected))


def tag_refusal(node: str, signer: Optional[Signer], type_name: str, topic: str, msg,
                rejected: int) -> Optional[Refusal]:
    """None when `msg` (any tagged type: auth.SIGNED_FIELDS), received on `topic` (fully
    qualified), carries this test's id and a valid tag for that topic, or when there is no
    authentication (`signer` None); else the refusal (ACTION_REPORT: the message is dropped; an
    answer's test waits for the rig side's own), the `rejected + 1`-th of `node`."""
    if signer is None:
        return None
    why = signer.check(type_name, topic, msg)
    if not why:
        return None
    step = int(msg.step)
    return Refusal(node, step, AUTHENTICATION, math.nan, math.nan, ACTION_REPORT,
                   f'{node}: {type_name.rsplit("/", 1)[-1]} for step {step} refused: {why}',
                   rejected + 1)


# How far an operator request's nonce (its sender's clock) may be from the integrator's clock [s]:
# a request older than this is refused, so that one captured before a restart of the integrator
# cannot be replayed to the new one; hosts of a test keep their clocks within it (NTP).
OPERATOR_MAX_AGE = 60.0


class OperatorRequests:
    """The check of an operator's requests that let a test move (airspring_msgs/srv/
    OperatorRequest): the integrator's start_test and resume_test (topology.AUTHORIZED_SERVICES),
    a rig-side node's activate (topology.ACTIVATE).

    With the test's signer, a request is taken only with the test's id and a valid tag for the
    service's fully qualified name, and a nonce newer than every one taken before, newer than
    `since_ns` and within `max_age` of this node's clock (a captured request cannot be replayed,
    to this node or to a restarted one: a restarted process has taken none, but a request signed
    before it started was meant for another). A validly tagged request refused because its nonce
    is ahead of that window is remembered: it is refused again when this clock comes to it (the
    operator was told it was refused). Without a signer every request is taken.

    :param since_ns: this node's wall clock [ns] when the process started (time.time_ns(), the
        clock the nonces are compared with): a request signed before it is refused as replayed
    """

    def __init__(self, node: str, signer: Optional[Signer], max_age: float = OPERATOR_MAX_AGE,
                 since_ns: int = 0):
        self.node = node
        self.signer = signer
        self.max_age = max_age
        self.since_ns = int(since_ns)
        self.last_nonce = 0  # the nonce of the last request taken
        self.ahead = set()  # nonces of tagged requests refused as ahead of the window

    def refusal(self, service: str, request, step: int, rejected: int,
                now_ns: int) -> Optional[Refusal]:
        """None when `request` to `service` (fully qualified: '/resume_test') may be acted on
        (its nonce is then the last taken); else the refusal (ACTION_REPORT), the
        `rejected + 1`-th of the node, at the test's `step`; `now_ns` is this node's clock."""
        if self.signer is None:
            return None
        why = self.signer.check(topology.OPERATOR_REQUEST_TYPE, service, request)
        nonce = int(request.nonce)
        if not why and nonce <= self.last_nonce:
            why = (f'nonce {nonce} is not newer than the last one taken, {self.last_nonce} '
                   '(a replayed request)')
        elif not why and nonce <= self.since_ns:
            why = (f'nonce {nonce} was signed {(self.since_ns - nonce) / 1e9:.3g} s before this '
                   'node started (a request to an earlier process, replayed; or the '
                   'sender\'s clock is behind this node\'s)')
        elif not why and nonce in self.ahead:
            why = f'nonce {nonce} was refused before (a replayed request)'
        elif not why and abs(now_ns - nonce) > self.max_age * 1e9:
            why = (f'its nonce is {(now_ns - nonce) / 1e9:.3g} s off this node\'s clock, more '
                   f'than {self.max_age:g} s (an old request, or the clocks are not in sync)')
            if nonce > now_ns:
                self.ahead = {n for n in self.ahead if n > now_ns} | {nonce}
        if not why:
            self.last_nonce = nonce
            return None
        return Refusal(self.node, int(step), AUTHENTICATION, math.nan, math.nan, ACTION_REPORT,
                       f'{self.node}: {service.rsplit("/", 1)[-1]} refused: {why}', rejected + 1)


class Tags(_Refusals):
    """The tags of a node that takes no command of its own to limit (the simulated bellows, the
    replay rig): it tags what it publishes and checks the tag of what it takes, bound to its
    topics, which are resolved once.

    :param node: the node's name, named in every refusal
    :param signer: the test's signer; None = no authentication (nothing tagged or checked)
    :param resolve: the node's topic resolution (rclpy's `Node.resolve_topic_name`)
    :param topics: the node's topics (relative names) that carry tagged messages
    """

    def __init__(self, node: str, signer: Optional[Signer], resolve: Callable[[str], str],
                 topics: Sequence[str]):
        self.node = node
        self.signer = signer
        self.topics = {name: resolve(name) for name in topics}
        self.rejected = 0  # messages refused: without the test's id or a valid tag

    def sign(self, type_name: str, topic: str, msg):
        """`msg` with the test's id and its tag for `topic` (one of `topics`); as it is
        without authentication. Returns msg."""
        if self.signer is not None:
            self.signer.sign(type_name, self.topics[topic], msg)
        return msg

    def refusal(self, type_name: str, topic: str, msg) -> Optional[Refusal]:
        """`tag_refusal` of `msg`, taken on `topic` (one of `topics`), counted."""
        return self._tag_refusal(type_name, self.topics[topic], msg)


def for_node(node: str, type_name: str, params: Mapping,
             resolve: Callable[[str], str]) -> Interlock:
    """The interlock of a node from its parameters: the limits and, when `auth_file` is set,
    the test's signer (ValueError naming the parameter when the file or a limit is bad).

    :param resolve: the node's topic resolution (rclpy's `Node.resolve_topic_name`): its
        command and answer topics (TOPICS) fully qualified, in its namespace
    """
    topics = tuple(resolve(t) for t in TOPICS[type_name])
    return Interlock(node, type_name, Limits.from_params(params), auth.signer_from(params),
                     topics)


# What a node logs at start when it has no auth_file.
UNAUTHENTICATED = ('no auth_file: commands are not authenticated; any process on this ROS domain '
                   'that passes the limits and the sequence is obeyed (docs/safety.md)')
