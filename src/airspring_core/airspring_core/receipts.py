"""Answers held back until the recorder has them (no ROS).

When a node of the test is lost and restarted, its new writers match each reader separately: DDS
matches a writer to a reader and the reader to the writer on their own, and a new writer may
reach the integrator before it reaches the recorder. An answer that the integrator accepted then
would be missing from the bag, and so would every answer after it until the recorder matched
the writer. (`python bench/match_gap.py --starts 15`: a writer started next to two reader
processes reached one of them before the other in 6 of the 15 starts, by up to 5 messages sent
2 ms apart, on an idle machine. A vehicle test's bag in a fresh-clone CI run lacked 10 of 301
steps of a corner whose rig had been killed and restarted.)

So while the integrator holds a step after a lost answer (its watchdog), it accepts an answer
only once the recorder has recorded that very message:

* the recorder keeps, for each answer topic, the last message it recorded, and while the test
  holds it publishes each one's step and header stamp (:func:`encode`) on
  `topology.RECORDER_RECEIPTS`;
* when the hold begins, the integrator gates every answer topic of each specimen it awaits
  (:meth:`ReceiptGate.hold`); so it does for a specimen when a new writer appears on one of its
  answer topics while the test is paused or held by a limit (no watchdog hold comes then: a
  node restarted meanwhile), and the answers kept once the test runs again are taken at the
  watchdog's hold that follows. An answer on a gated topic is kept (:meth:`ReceiptGate.offer`)
  until the recorder's receipts name its step and stamp (:meth:`ReceiptGate.update`); a later
  answer on the same topic (the rig answering a re-sent command) replaces it. A specimen's
  answers are delivered once each of its gated topics has one the recorder has: a process that
  publishes both of a specimen's answers (a composed corner, the replay rig) may have died
  after the first, and its successor's writer of that one must be checked too.

The recorder holding one message of a writer means that the writer had matched it, so every later
message of that writer reaches it too (reliable, keep-all): once a specimen's topics are
confirmed no check is needed, and outside a hold none is made. (rclpy's message info would name
the sample itself, but its events executor cannot take a message with it: "SystemError: null
argument to internal routine", rclpy 7.1.6.) The step is part of the key because a stamp alone
may repeat: simulated time, or a repeated answer sent before its first copy was stamped.
"""

import json
from typing import Callable, Dict, List, Mapping, Tuple


def encode(receipts: Mapping[str, Tuple[int, int]]) -> str:
    """The recorder's receipts as the JSON it publishes: {topic: [step, header stamp [ns]]}."""
    return json.dumps({str(t): [int(step), int(stamp)] for t, (step, stamp) in receipts.items()},
                      sort_keys=True)


def decode(text: str) -> Dict[str, Tuple[int, int]]:
    """The receipts of :func:`encode`'s JSON, checked: ValueError naming what is wrong."""
    try:
        data = json.loads(text)
    except (json.JSONDecodeError, TypeError) as exc:
        raise ValueError(f'receipts are not JSON ({exc})') from None
    if not isinstance(data, dict) or not all(
            isinstance(v, list) and len(v) == 2 and all(
                isinstance(n, int) and not isinstance(n, bool) and n >= 0 for n in v)
            for v in data.values()):
        raise ValueError('receipts are not {topic: [step, header stamp [ns]], both >= 0}')
    return {t: (v[0], v[1]) for t, v in data.items()}


class ReceiptGate:
    """The integrator's answers in a hold, kept until the recorder's receipts name them.

    Answers are keyed by (step, header stamp [ns]); topics are grouped by specimen.

    :ivar receipts: the recorder's last receipts, {topic: (step, stamp)}
    :ivar deferred: how many answers were kept because the recorder had not reported them yet
    """

    def __init__(self):
        self.receipts: Dict[str, Tuple[int, int]] = {}
        self.deferred = 0
        self._held: Dict[str, tuple] = {}  # topic -> (key, deliver), not yet recorded
        self._pending: Dict[object, set] = {}  # specimen -> its gated topics not confirmed
        self._ready: Dict[object, dict] = {}  # specimen -> {topic: deliver} confirmed
        self._specimen: Dict[str, object] = {}  # topic -> its specimen

    def hold(self, specimen, topics) -> None:
        """A hold began awaiting `specimen`: its answers on `topics` are gated until each has
        one the recorder has recorded. A specimen gated already stays as it is (the topics it
        has confirmed stay confirmed)."""
        if specimen in self._pending:
            return
        self._pending[specimen] = set(topics)
        for t in topics:
            self._specimen[t] = specimen

    def gates(self, topic: str) -> bool:
        """An answer on `topic` must be offered (its specimen is not confirmed yet)."""
        return self._specimen.get(topic) in self._pending

    def offer(self, topic: str, key: Tuple[int, int],
              deliver: Callable[[], None]) -> List[Callable[[], None]]:
        """The answer of gated `topic` keyed `key` (step, stamp), with `deliver` to hand it on:
        the answers to deliver now (this one and the specimen's other confirmed ones, once
        all its topics are confirmed), else [] and it is kept (in place of one kept before on
        the same topic)."""
        if self.receipts.get(topic) == tuple(key):
            self._held.pop(topic, None)
            return self._confirmed(topic, deliver)
        self._held[topic] = (tuple(key), deliver)
        self.deferred += 1
        return []

    def update(self, receipts: Mapping[str, Tuple[int, int]]) -> List[Callable[[], None]]:
        """Take the recorder's new receipts: the kept answers now due, in the order kept."""
        self.receipts = {t: tuple(v) for t, v in receipts.items()}
        due = []
        for t in [t for t, (key, _) in self._held.items() if self.receipts.get(t) == key]:
            if t in self._held:  # (not dropped by the release of its specimen just before)
                due += self._confirmed(t, self._held.pop(t)[1])
        return due

    def _confirmed(self, topic: str, deliver) -> List[Callable[[], None]]:
        specimen = self._specimen.get(topic)
        pending = self._pending.get(specimen)
        if pending is None:
            return [deliver]
        pending.discard(topic)
        self._ready.setdefault(specimen, {})[topic] = deliver
        if pending:
            return []
        del self._pending[specimen]
        for t in [t for t in self._held if self._specimen.get(t) == specimen]:
            del self._held[t]  # a later copy of a confirmed answer (a re-sent step's repeat)
        return list(self._ready.pop(specimen).values())

    def clear(self) -> None:
        """Drop every gate and kept answer (the test ended)."""
        self._held.clear()
        self._pending.clear()
        self._ready.clear()

    @property
    def held(self) -> Dict[str, Tuple[int, int]]:
        """The kept answers not recorded yet: {topic: (step, stamp)}."""
        return {t: key for t, (key, _) in self._held.items()}

    @property
    def pending(self) -> Dict[object, set]:
        """The gated topics not confirmed yet, by specimen."""
        return {s: set(t) for s, t in self._pending.items()}
