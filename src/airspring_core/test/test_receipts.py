"""After a watchdog hold the integrator's answers wait for the recorder's receipt of that very
message, a specimen's all together (airspring_core.receipts)."""

import pytest

from airspring_core import receipts

RL = ('/rl/reaction', '/rl/pressure')


def delivered_now(due):
    return [deliver() for deliver in due]


def test_a_topic_is_gated_only_while_its_specimen_is_held():
    gate = receipts.ReceiptGate()
    assert not gate.gates('/rl/reaction')
    gate.hold(2, RL)
    assert gate.gates('/rl/reaction') and gate.gates('/rl/pressure')
    assert not gate.gates('/fl/reaction')
    assert gate.pending == {2: set(RL)}


def test_a_specimens_answers_are_delivered_once_each_topic_has_one_the_recorder_has():
    gate = receipts.ReceiptGate()
    gate.hold(2, RL)
    got = []
    # the pressure: recorded already (its receipt came first); the reaction: not yet
    assert gate.update({'/rl/pressure': (51, 900)}) == []
    assert gate.offer('/rl/pressure', (51, 900), lambda: got.append('pressure')) == []
    assert gate.offer('/rl/reaction', (51, 800), lambda: got.append('reaction')) == []
    assert gate.held == {'/rl/reaction': (51, 800)} and gate.pending == {2: {'/rl/reaction'}}
    # receipts of other messages (an older one, another step, another topic) deliver nothing
    for other in ({'/rl/reaction': (51, 799)}, {'/rl/reaction': (50, 800)},
                  {'/fl/reaction': (51, 800)}):
        assert gate.update({'/rl/pressure': (51, 900), **other}) == []
    delivered_now(gate.update({'/rl/pressure': (51, 900), '/rl/reaction': (51, 800)}))
    assert got == ['pressure', 'reaction']
    assert gate.pending == {} and gate.held == {} and not gate.gates('/rl/reaction')
    assert gate.update({'/rl/pressure': (51, 900), '/rl/reaction': (51, 800)}) == []  # once
    assert gate.deferred == 1  # the reaction: the pressure was recorded when it came


def test_the_first_answer_confirmed_waits_for_its_specimens_other_topic():
    # A process that published the reaction of step 51 and died before the pressure: the
    # pressure alone would complete the step, and its successor's reaction writer would never
    # be checked. So the pressure waits until a reaction of the successor is recorded too.
    gate = receipts.ReceiptGate()
    gate.hold('rl', RL)
    gate.update({'/rl/pressure': (51, 950), '/rl/reaction': (51, 700)})
    got = []
    assert gate.offer('/rl/pressure', (51, 950), lambda: got.append('p')) == []
    assert got == [] and gate.pending == {'rl': {'/rl/reaction'}}
    # the restarted process answers the re-sent command: not recorded yet, then recorded
    assert gate.offer('/rl/reaction', (51, 1000), lambda: got.append('r')) == []
    delivered_now(gate.update({'/rl/pressure': (51, 950), '/rl/reaction': (51, 1000)}))
    assert got == ['p', 'r']


def test_a_later_answer_on_the_topic_replaces_the_kept_one():
    # The rig answers the re-sent command again: the recorder may have missed the first answer
    # (its writer had not matched it yet) and got the second; only the second is delivered.
    gate = receipts.ReceiptGate()
    gate.hold(0, ('/reaction',))
    got = []
    gate.offer('/reaction', (7, 100), lambda: got.append(100))
    gate.offer('/reaction', (7, 200), lambda: got.append(200))
    assert gate.update({'/reaction': (7, 100)}) == []
    delivered_now(gate.update({'/reaction': (7, 200)}))
    assert got == [200] and gate.deferred == 2


def test_an_answer_whose_receipt_is_in_is_delivered_at_once_and_nothing_stays_kept():
    gate = receipts.ReceiptGate()
    gate.hold(0, ('/reaction',))
    got = []
    gate.offer('/reaction', (7, 100), lambda: got.append(100))    # kept: not recorded yet
    gate.update({'/reaction': (7, 150)})                        # a later copy was recorded
    delivered_now(gate.offer('/reaction', (7, 150), lambda: got.append(150)))
    assert got == [150] and gate.held == {} and gate.pending == {}


def test_clear_drops_every_gate_and_kept_answer():
    gate = receipts.ReceiptGate()
    gate.hold(0, ('/reaction',))
    gate.offer('/reaction', (5, 5), lambda: pytest.fail('delivered after the clear'))
    gate.clear()
    assert gate.update({'/reaction': (5, 5)}) == [] and gate.held == {}
    assert not gate.gates('/reaction')


def test_receipts_round_trip_and_bad_ones_are_refused_with_the_reason():
    sent = {'/fl/reaction': (57, 1797528434789115468), '/fl/pressure': (0, 0)}
    assert receipts.decode(receipts.encode(sent)) == sent
    for text, words in (('{', 'not JSON'), ('[1, 2]', 'not {topic'),
                        ('{"/reaction": [1]}', 'not {topic'),
                        ('{"/reaction": [1, -1]}', 'not {topic'),
                        ('{"/reaction": [1, 1.5]}', 'not {topic'),
                        ('{"/reaction": [true, 1]}', 'not {topic'),
                        ('{"/reaction": 5}', 'not {topic'), (None, 'not JSON')):
        with pytest.raises(ValueError, match=words):
            receipts.decode(text)


def test_a_released_specimen_keeps_no_answer_and_a_second_hold_changes_nothing():
    # The rig's answer to a re-sent step comes after its first one was confirmed: once the
    # specimen is released that later copy is dropped (it is not an answer still missing), and
    # the watchdog's hold of a specimen gated already keeps what it has confirmed.
    gate = receipts.ReceiptGate()
    delivered = []
    gate.hold('fl', ['/fl/reaction', '/fl/pressure'])
    gate.update({'/fl/reaction': (51, 10)})
    assert gate.offer('/fl/reaction', (51, 10), lambda: delivered.append('r')) == []
    assert gate.offer('/fl/reaction', (51, 20), lambda: delivered.append('r2')) == []
    gate.hold('fl', ['/fl/reaction', '/fl/pressure'])  # (a second hold: nothing changes)
    assert gate.pending == {'fl': {'/fl/pressure'}}
    assert gate.offer('/fl/pressure', (51, 11), lambda: delivered.append('p')) == []
    for due in gate.update({'/fl/reaction': (51, 10), '/fl/pressure': (51, 11)}):
        due()
    assert sorted(delivered) == ['p', 'r'] and gate.held == {} and gate.pending == {}
    assert not gate.gates('/fl/reaction')
