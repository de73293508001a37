"""The integrator's answers in a watchdog hold wait for the recorder's receipt of that very
message (airspring_core.receipts)."""

import pytest

from airspring_core import receipts


def test_an_answer_the_recorder_has_is_accepted_at_once():
    gate = receipts.ReceiptGate()
    assert gate.update({'/rl/reaction': 17}) == []
    delivered = []
    assert gate.check('/rl/reaction', 17, lambda: delivered.append('late')) is True
    assert delivered == [] and gate.held == {} and gate.deferred == 0


def test_an_answer_is_kept_until_a_receipt_names_its_stamp_and_then_delivered_once():
    gate = receipts.ReceiptGate()
    delivered = []
    assert gate.check('/rl/reaction', 20, lambda: delivered.append('reaction 20')) is False
    assert gate.check('/rl/pressure', 30, lambda: delivered.append('pressure 30')) is False
    assert gate.held == {'/rl/reaction': 20, '/rl/pressure': 30} and gate.deferred == 2
    # the recorder's receipts of other messages (an older one, another topic) deliver nothing
    for got in ({'/rl/reaction': 19}, {'/fl/reaction': 20}, {}):
        assert gate.update(got) == []
    due = gate.update({'/rl/reaction': 20, '/rl/pressure': 29})
    [deliver() for deliver in due]
    assert delivered == ['reaction 20'] and gate.held == {'/rl/pressure': 30}
    [deliver() for deliver in gate.update({'/rl/reaction': 20, '/rl/pressure': 30})]
    assert delivered == ['reaction 20', 'pressure 30'] and gate.held == {}
    assert gate.update({'/rl/reaction': 20, '/rl/pressure': 30}) == []  # once


def test_a_later_answer_on_the_topic_replaces_the_kept_one():
    # The rig answers the re-sent command again: the recorder may have missed the first answer
    # (its writer had not matched it yet) and got the second; only the second is delivered.
    gate = receipts.ReceiptGate()
    delivered = []
    gate.check('/reaction', 100, lambda: delivered.append(100))
    gate.check('/reaction', 200, lambda: delivered.append(200))
    assert gate.update({'/reaction': 100}) == []
    [deliver() for deliver in gate.update({'/reaction': 200})]
    assert delivered == [200] and gate.deferred == 2


def test_clear_drops_the_kept_answers():
    gate = receipts.ReceiptGate()
    gate.check('/reaction', 5, lambda: pytest.fail('delivered after the hold'))
    gate.clear()
    assert gate.update({'/reaction': 5}) == [] and gate.held == {}


def test_receipts_round_trip_and_bad_ones_are_refused_with_the_reason():
    sent = {'/fl/reaction': 1797528434789115468, '/fl/pressure': 0}
    assert receipts.decode(receipts.encode(sent)) == sent
    for text, words in (('{', 'not JSON'), ('[1, 2]', 'not {topic'),
                        ('{"/reaction": -1}', 'not {topic'), ('{"/reaction": 1.5}', 'not {topic'),
                        ('{"/reaction": true}', 'not {topic'), (None, 'not JSON')):
        with pytest.raises(ValueError, match=words):
            receipts.decode(text)
