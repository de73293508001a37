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

* the recorder keeps, for each answer topic, the header stamp of the last message it recorded
  (every answer's publisher stamps it as it publishes; a repeated answer is the same message),
  and while the test holds it publishes them on `topology.RECORDER_RECEIPTS` (:func:`encode`);
* the integrator keeps each answer it got in the hold with its stamp
  (:meth:`ReceiptGate.check`), and delivers it once the recorder's receipts name that stamp
  (:meth:`ReceiptGate.update`). A later answer on the same topic (the rig answering a re-sent
  command) replaces an earlier one.

The recorder holding one message of a writer means that the writer had matched it, so every later
message of that writer reaches it too (reliable, keep-all): once the hold ends no check is
needed, and outside a hold none is made. (rclpy's message info would name the sample itself, but
its events executor cannot take a message with it: "SystemError: null argument to internal
routine", rclpy 7.1.6.)
"""

import json
from typing import Callable, Dict, List, Mapping


def encode(receipts: Mapping[str, int]) -> str:
    """The recorder's receipts as the JSON it publishes: {topic: header stamp [ns]}."""
    return json.dumps({str(t): int(s) for t, s in receipts.items()}, sort_keys=True)


def decode(text: str) -> Dict[str, int]:
    """The receipts of :func:`encode`'s JSON, checked: ValueError naming what is wrong."""
    try:
        data = json.loads(text)
    except (json.JSONDecodeError, TypeError) as exc:
        raise ValueError(f'receipts are not JSON ({exc})') from None
    if not isinstance(data, dict) or not all(
            isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in data.values()):
        raise ValueError('receipts are not {topic: header stamp [ns] >= 0}')
    return data


class ReceiptGate:
    """The integrator's answers of a hold, each held until the recorder's receipt names it.

    :ivar receipts: the recorder's last receipts, {topic: header stamp [ns]}
    :ivar deferred: how many answers were held back (each delivered later or replaced)
    """

    def __init__(self):
        self.receipts: Dict[str, int] = {}
        self.deferred = 0
        self._held: Dict[str, tuple] = {}  # topic -> (stamp, deliver)

    def check(self, topic: str, stamp: int, deliver: Callable[[], None]) -> bool:
        """True if the recorder has the message of `topic` stamped `stamp` [ns] (the caller
        accepts it now); otherwise False, and `deliver` is kept to be called once it has
        (in place of an answer kept before on the same topic)."""
        if self.receipts.get(topic) == stamp:
            return True
        self._held[topic] = (stamp, deliver)
        self.deferred += 1
        return False

    def update(self, receipts: Mapping[str, int]) -> List[Callable[[], None]]:
        """Take the recorder's new receipts; the kept answers it now has, to be delivered
        (in the order they were kept), are no longer kept."""
        self.receipts = dict(receipts)
        due = [t for t, (stamp, _) in self._held.items() if self.receipts.get(t) == stamp]
        return [self._held.pop(t)[1] for t in due]

    def clear(self) -> None:
        """Drop the kept answers (the hold is over: the step went on without them)."""
        self._held.clear()

    @property
    def held(self) -> Dict[str, int]:
        """The kept answers: {topic: header stamp [ns]}."""
        return {t: stamp for t, (stamp, _) in self._held.items()}
