"""interlock: only the awaited step moves; limits and policies as the integrator's; tags."""

import math
from types import SimpleNamespace

import pytest

from airspring_core import auth, interlock as il

CMD = 'airspring_msgs/msg/DisplacementCommand'
SP = 'airspring_msgs/msg/PressureSetpoint'
RIG_TOPICS = ('/displacement_command', '/reaction')
PC_TOPICS = ('/pressure_setpoint', '/pressure')
PARAMS = {'max_stroke': 0.1, 'max_stroke_increment': 0.01, 'max_force': 50000.0,
          'max_pressure': 1.0e6, 'max_stroke_policy': 'abort',
          'max_stroke_increment_policy': 'hold', 'max_force_policy': 'abort',
          'max_pressure_policy': 'hold'}


def cmd(step, stroke, signer=None):
    msg = SimpleNamespace(step=step, time=step * 1e-3, stroke=stroke, test_id='', tag=[0] * 32)
    return signer.sign(CMD, RIG_TOPICS[0], msg) if signer else msg


@pytest.fixture
def rig():
    return il.Interlock('rig', CMD, il.Limits.from_params(PARAMS))


def test_only_the_awaited_step_moves(rig):
    path = [0.0, 0.004, 0.008, 0.012]
    for n, s in enumerate(path):
        assert rig.check(cmd(n, s)).kind == il.APPLY
    assert rig.last == (3, 0.012) and rig.awaited == 4
    # A repeat of the last with the same stroke: answered again, not re-applied.
    assert rig.check(cmd(3, 0.012)) == il.Verdict(il.REPEAT)
    # The stranger: a future step with a 90 mm stroke, and a stale step.
    for step, stroke, kind in ((4486, 0.09, 'future'), (1, 0.004, 'stale')):
        v = rig.check(cmd(step, stroke))
        assert v.kind == il.REFUSE and v.refusal.limit == il.SEQUENCE
        assert v.refusal.node == 'rig' and v.refusal.action == il.ACTION_HOLD
        assert f'a {kind} step, step 4 is awaited' in v.refusal.reason
    # The applied step with another stroke is refused too.
    v = rig.check(cmd(3, 0.02))
    assert v.refusal.limit == il.SEQUENCE and v.refusal.threshold == 0.012
    assert rig.last == (3, 0.012) and rig.rejected == 3


def test_limits_with_their_policies(rig):
    assert rig.check(cmd(0, 0.05)).kind == il.APPLY  # the first command: max_stroke only
    v = rig.check(cmd(1, 0.0611))
    assert v.refusal.limit == 'max_stroke_increment' and v.refusal.action == il.ACTION_HOLD
    assert v.refusal.value == pytest.approx(0.0111) and v.refusal.threshold == 0.01
    assert 'max_stroke_increment exceeded: 0.0111 m > 0.01 m' in v.refusal.reason
    assert rig.tripped is None and rig.last == (0, 0.05)  # hold: not latched, nothing moved
    assert rig.check(cmd(1, 0.059)).kind == il.APPLY
    for n, s in ((2, 0.068), (3, 0.077), (4, 0.086), (5, 0.095), (6, 0.099)):
        assert rig.check(cmd(n, s)).kind == il.APPLY
    v = rig.check(cmd(7, 0.1001))
    assert v.refusal.limit == 'max_stroke' and v.refusal.action == il.ACTION_ABORT
    # Abort latches: even a valid awaited step no longer moves.
    v = rig.check(cmd(7, 0.095))
    assert v.refusal.limit == il.TRIPPED and v.refusal.action == il.ACTION_ABORT
    assert rig.last == (6, 0.099)


def test_extension_counts_as_stroke_too(rig):
    assert rig.check(cmd(0, -0.1)).kind == il.APPLY
    assert rig.check(cmd(1, -0.1000001)).refusal.limit == 'max_stroke'


def test_non_finite_never_moves(rig):
    rig.check(cmd(0, 0.0))
    for bad in (math.nan, math.inf):
        v = rig.check(cmd(1, bad))
        assert v.refusal.limit == il.NOT_FINITE
    assert rig.last == (0, 0.0)


def test_pressure_controller_checks_max_pressure():
    pc = il.Interlock('pressure_controller', SP, il.Limits.from_params(PARAMS))
    sp = SimpleNamespace(step=0, pressure_gauge=5e5, test_id='', tag=b'')
    assert pc.check(sp).kind == il.APPLY
    v = pc.check(SimpleNamespace(step=1, pressure_gauge=1.2e6, test_id='', tag=b''))
    assert v.refusal.limit == 'max_pressure' and v.refusal.action == il.ACTION_HOLD
    assert 'Pa gauge' in v.refusal.reason and v.refusal.node == 'pressure_controller'


def test_pressure_controller_refuses_a_set_point_below_ambient():
    pc = il.Interlock('pressure_controller', SP, il.Limits.from_params(PARAMS))
    assert pc.check(SimpleNamespace(step=0, pressure_gauge=0.0, test_id='', tag=b'')).kind \
        == il.APPLY                                       # ambient itself is a set-point
    v = pc.check(SimpleNamespace(step=1, pressure_gauge=-1.0, test_id='', tag=b''))
    assert v.kind == il.REFUSE and pc.last == (0, 0.0)
    assert (v.refusal.limit, v.refusal.value, v.refusal.threshold, v.refusal.action) == \
        ('max_pressure', -1.0, 0.0, il.ACTION_HOLD)       # the max_pressure policy: hold
    assert v.refusal.reason == ('pressure_controller: PressureSetpoint for step 1 refused: '
                                'pressure_gauge -1 Pa gauge is below 0 Pa gauge: a regulator '
                                'cannot draw a vacuum')
    sealed = il.Interlock('pressure_controller', SP, il.Limits.from_params(PARAMS))
    sealed.below_ambient = True                           # regulator=off: nothing acts on it
    assert [sealed.check(SimpleNamespace(step=n, pressure_gauge=p, test_id='', tag=b'')).kind
            for n, p in ((0, 0.0), (1, -1.0))] == [il.APPLY, il.APPLY]


def test_force_check(rig):
    assert rig.check_force(3, 49999.0) is None
    r = rig.check_force(3, -50001.0)
    assert r.limit == 'max_force' and r.action == il.ACTION_ABORT and r.value == 50001.0
    assert rig.tripped is r


def test_authentication():
    creds = auth.new_credentials()
    signer = auth.Signer(creds)
    rig = il.Interlock('rig', CMD, il.Limits.from_params(PARAMS), signer=auth.Signer(creds),
                       topics=RIG_TOPICS)
    assert rig.check(cmd(0, 0.0, signer)).kind == il.APPLY
    # Unsigned, forged (signed by another secret), and tampered commands for the awaited step.
    forger = auth.Signer(auth.Credentials(creds.test_id, bytes(32)))
    tampered = cmd(1, 0.001, signer)
    tampered.stroke = 0.009
    for msg in (cmd(1, 0.001), cmd(1, 0.001, forger), tampered):
        v = rig.check(msg)
        assert v.refusal.limit == il.AUTHENTICATION and v.refusal.action == il.ACTION_REPORT
    assert rig.rejected == 3 and rig.last == (0, 0.0)
    v = rig.check(cmd(1, 0.001, signer))
    assert v.kind == il.APPLY and rig.rejected == 3
    fields = rig.check(cmd(4486, 0.09)).refusal.event_fields()
    assert fields['node'] == 'rig' and fields['rejected_messages'] == 4


@pytest.mark.parametrize('name,value', [('max_stroke', -1.0), ('max_force', math.nan),
                                        ('max_pressure', 'x'), ('max_stroke_policy', 'stop')])
def test_bad_limits_name_the_parameter(name, value):
    with pytest.raises(ValueError, match=name):
        il.Limits.from_params({**PARAMS, name: value})


def test_a_measured_reference_checks_the_first_commands_increment(rig):
    """With `reference` (the hardware rig's measured stroke before its first command), the
    first command's increment is the move from there: a resumed test's step 300 at 40 mm is
    refused for an actuator found at -30 mm, as any later 70 mm step would be."""
    rig.reference = -0.03
    v = rig.check(cmd(300, 0.04))
    assert v.kind == il.REFUSE and v.refusal.limit == 'max_stroke_increment'
    assert v.refusal.value == pytest.approx(0.07) and v.refusal.action == il.ACTION_HOLD
    assert v.refusal.reason.endswith('max_stroke_increment exceeded: 0.07 m > 0.01 m from the '
                                     'measured stroke -0.03 m')
    assert rig.last is None  # nothing applied: the sequence is still open
    assert rig.check(cmd(300, -0.025)).kind == il.APPLY
    assert rig.last == (300, -0.025)
    # Without a reference (a simulated actuator) the first increment is not checked, nor is a
    # new test's step 0 (the move to the test's start).
    fresh = il.Interlock('rig', CMD, il.Limits.from_params(PARAMS))
    assert fresh.check(cmd(300, 0.04)).kind == il.APPLY
    new_test = il.Interlock('rig', CMD, il.Limits.from_params(PARAMS))
    new_test.reference = 0.075
    assert new_test.check(cmd(0, 0.0)).kind == il.APPLY
    # A node started again after a crash (`restarted`): a step 0 is a move from the actuator
    # too (a captured copy of the test's first command, sent before the integrator's re-send).
    again = il.Interlock('rig', CMD, il.Limits.from_params(PARAMS))
    again.reference, again.restarted = 0.075, True
    v = again.check(cmd(0, 0.0))
    assert v.kind == il.REFUSE and v.refusal.limit == 'max_stroke_increment'
    assert v.refusal.value == pytest.approx(0.075) and again.last is None
    assert again.check(cmd(0, 0.07)).kind == il.APPLY  # (5 mm from where the actuator is)


def test_an_answer_without_the_tests_tag_is_refused_and_a_signed_one_taken():
    creds = auth.new_credentials()
    signer = auth.Signer(creds)
    rig = il.Interlock('rig', CMD, il.Limits.from_params(PARAMS), signer, RIG_TOPICS)
    reaction = rig.sign_answer(SimpleNamespace(step=4, stroke=0.01, force=2.0e4, test_id='',
                                               tag=b''))
    assert reaction.test_id == creds.test_id
    assert il.tag_refusal('integrator', signer, il.ANSWERS[CMD], '/reaction', reaction,
                             0) is None
    forged = SimpleNamespace(step=4, stroke=0.01, force=4.0e4, test_id=creds.test_id,
                             tag=reaction.tag)                # the tag of another force
    r = il.tag_refusal('integrator', signer, il.ANSWERS[CMD], '/reaction', forged, 2)
    assert (r.node, r.step, r.limit, r.action, r.rejected_messages) == (
        'integrator', 4, il.AUTHENTICATION, il.ACTION_REPORT, 3)
    assert r.reason == 'integrator: ReactionMeasurement for step 4 refused: bad tag'
    other = auth.Signer(auth.new_credentials())               # another test's node
    assert 'is not this test' in il.tag_refusal(
        'integrator', signer, il.ANSWERS[CMD], '/reaction', other.sign(
            il.ANSWERS[CMD], '/reaction', SimpleNamespace(step=4, stroke=0.01, force=2.0e4)),
        0).reason
    # Another corner's answer, validly tagged for its own topic, fails on this one's.
    assert il.tag_refusal('integrator', signer, il.ANSWERS[CMD], '/fl/reaction', reaction,
                             0).reason.endswith('refused: bad tag')
    assert il.tag_refusal('integrator', None, il.ANSWERS[CMD], '/reaction', forged,
                             0) is None
    # A node's refused answers count with its refused commands.
    pc = il.Interlock('rig', SP, il.Limits.from_params(PARAMS), signer, PC_TOPICS)
    assert pc.check(SimpleNamespace(step=0, pressure_gauge=1.0e5, test_id='', tag=b'')).kind \
        == il.REFUSE
    assert pc.check_answer(il.ANSWERS[SP], '/pressure', SimpleNamespace(
        step=9, pressure_gauge=1.0e5, settled=True, test_id='', tag=b'')).rejected_messages == 2
    assert pc.rejected == 2
    unsigned = il.Interlock('rig', CMD, il.Limits.from_params(PARAMS))
    assert unsigned.sign_answer(SimpleNamespace(step=0, test_id='')).test_id == ''


def test_a_corners_interlock_takes_its_own_commands_only():
    """The tags are bound to the topic: in a vehicle test every corner shares the test's secret,
    and a command tagged for the front-left rig is refused by the front-right one."""
    signer = auth.Signer(auth.new_credentials())
    resolve = {'fl': lambda t: f'/fl/{t}', 'fr': lambda t: f'/fr/{t}'}
    rigs = {c: il.for_node('rig', CMD, {**PARAMS, 'auth_file': ''}, r) for c, r in resolve.items()}
    assert rigs['fl'].topics == ('/fl/displacement_command', '/fl/reaction')
    for c in rigs:
        rigs[c].signer = signer
    fl = signer.sign(CMD, '/fl/displacement_command',
                     SimpleNamespace(step=0, time=0.0, stroke=0.002))
    assert rigs['fl'].check(fl).kind == il.APPLY
    v = rigs['fr'].check(fl)
    assert v.kind == il.REFUSE and v.refusal.limit == il.AUTHENTICATION and rigs['fr'].last is None
    assert v.refusal.reason == 'rig: DisplacementCommand for step 0 refused: bad tag'
    answer = rigs['fl'].sign_answer(SimpleNamespace(step=0, stroke=0.002, force=1.0e3))
    assert signer.check(il.ANSWERS[CMD], '/fl/reaction', answer) == ''
    assert signer.check(il.ANSWERS[CMD], '/fr/reaction', answer) == 'bad tag'
    with pytest.raises(ValueError, match='needs its topics'):
        il.Interlock('rig', CMD, il.Limits.from_params(PARAMS), signer)


OPERATOR = 'airspring_msgs/srv/OperatorRequest_Request'
NOW = 1_797_000_000_000_000_000  # [ns] the integrator's clock in these cases


def request(nonce, signer=None, service='/resume_test'):
    req = SimpleNamespace(test_id='', nonce=nonce, tag=[0] * 32)
    return signer.sign(OPERATOR, service, req) if signer else req


def test_an_operator_request_is_taken_once_fresh_and_tagged_for_its_service():
    signer = auth.Signer(auth.new_credentials())
    gate = il.OperatorRequests('integrator', signer)
    first = request(NOW - 2_000_000_000, signer)  # sent 2 s ago by a host's clock
    assert gate.refusal('/resume_test', first, 50, 0, NOW) is None
    assert gate.last_nonce == NOW - 2_000_000_000

    def reason(req, service='/resume_test', rejected=0):
        r = gate.refusal(service, req, 50, rejected, NOW)
        assert (r.node, r.step, r.limit, r.action) == ('integrator', 50, il.AUTHENTICATION,
                                                       il.ACTION_REPORT)
        assert math.isnan(r.value) and r.rejected_messages == rejected + 1
        return r.reason

    # The same request again (captured and replayed), and an older one signed before it.
    assert reason(first, rejected=3) == (
        f'integrator: resume_test refused: nonce {NOW - 2_000_000_000} is not newer than the '
        f'last one taken, {NOW - 2_000_000_000} (a replayed request)')
    assert 'a replayed request' in reason(request(NOW - 3_000_000_000, signer))
    # Untagged, forged, another test's, and one tagged for start_test.
    assert reason(request(NOW)) == ('integrator: resume_test refused: no test id '
                                    '(unauthenticated)')
    forged = request(NOW, signer)
    forged.tag = [7] * 32
    assert reason(forged) == 'integrator: resume_test refused: bad tag'
    other = auth.Signer(auth.new_credentials())
    assert 'refused: ' in reason(request(NOW, other))
    assert reason(request(NOW, signer, '/start_test')) == \
        'integrator: resume_test refused: bad tag'
    # A nonce 61 s behind or ahead of this clock: an old request (to a restarted integrator,
    # which has taken none yet), or clocks out of sync.
    restarted = il.OperatorRequests('integrator', signer)
    assert restarted.refusal('/resume_test', request(NOW - 61_000_000_000, signer), 50, 0,
                             NOW).reason == (
        "integrator: resume_test refused: its nonce is 61 s off this node's clock, more than "
        "60 s (an old request, or the clocks are not in sync)")
    ahead = request(NOW + 61_000_000_000, signer)
    assert 'is -61 s off' in reason(ahead)
    assert restarted.last_nonce == 0
    assert gate.last_nonce == NOW - 2_000_000_000  # (nothing refused was taken)
    # A fresh one is taken; so is the next, on start_test.
    assert gate.refusal('/resume_test', request(NOW - 1, signer), 50, 0, NOW) is None
    assert gate.refusal('/start_test', request(NOW, signer, '/start_test'), 50, 0, NOW) is None
    assert gate.last_nonce == NOW
    # The one refused as 61 s ahead is refused again once this clock has come to it (a copy
    # that a stranger kept is worth nothing); others are taken then.
    later = NOW + 61_000_000_000
    r = gate.refusal('/resume_test', ahead, 50, 0, later)
    assert r.reason == (f'integrator: resume_test refused: nonce {later} was refused before '
                        '(a replayed request)')
    assert gate.refusal('/resume_test', request(later - 5, signer), 50, 0, later) is None


def test_a_request_signed_before_the_node_started_is_refused_as_replayed():
    # A restarted process has taken no request yet: one captured from its predecessor, still
    # within the 60 s window, is refused because it was signed before this process started.
    signer = auth.Signer(auth.new_credentials())
    started = NOW - 1_000_000_000
    gate = il.OperatorRequests('rig', signer, since_ns=started)
    captured = request(started - 2_500_000_000, signer, '/rig/activate')
    r = gate.refusal('/rig/activate', captured, 0, 4, NOW)
    assert (r.limit, r.action, r.rejected_messages) == (il.AUTHENTICATION, il.ACTION_REPORT, 5)
    assert r.reason == (f'rig: activate refused: nonce {started - 2_500_000_000} was signed '
                        '2.5 s before this node started (a request to an earlier process, '
                        "replayed; or the sender's clock is behind this node's)")
    assert gate.last_nonce == 0
    # Without the floor (a process that started before it was signed) the same one is taken.
    assert il.OperatorRequests('rig', signer).refusal('/rig/activate', captured, 0, 0,
                                                      NOW) is None
    # One signed after the start is taken, the first of this process.
    fresh = request(started + 1, signer, '/rig/activate')
    assert gate.refusal('/rig/activate', fresh, 0, 5, NOW) is None
    assert gate.last_nonce == started + 1


def test_without_the_secret_every_operator_request_is_taken():
    gate = il.OperatorRequests('integrator', None)
    for nonce in (5, 5, 0):
        assert gate.refusal('/resume_test', request(nonce), 0, 0, NOW) is None
