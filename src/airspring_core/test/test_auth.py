"""auth: secret files readable by their owner only; tags over every field, the type and the id."""

import hashlib
import hmac
import json
import math
import os
import struct
from types import SimpleNamespace

import pytest

from airspring_core import auth

CMD = 'airspring_msgs/msg/DisplacementCommand'
SP = 'airspring_msgs/msg/PressureSetpoint'
TOPIC = '/displacement_command'


def command(step=7, time=0.007, stroke=0.0123):
    return SimpleNamespace(step=step, time=time, stroke=stroke, test_id='', tag=[0] * 32)


@pytest.fixture
def creds():
    return auth.Credentials('0123456789abcdef', bytes(range(32)))


def test_tag_is_hmac_sha256_of_the_documented_encoding(creds):
    # Independent re-encoding of the canonical bytes: type, test id, topic, then each field by
    # name.
    def text(s):
        b = s.encode()
        return struct.pack('>I', len(b)) + b
    expected = (text(CMD) + text(creds.test_id) + text(TOPIC) + text('step')
                + struct.pack('>Q', 7)
                + text('time') + struct.pack('>d', 0.007) + text('stroke')
                + struct.pack('>d', 0.0123))
    want = hmac.new(bytes(range(32)), expected, hashlib.sha256).digest()
    assert auth.Signer(creds).tag(CMD, TOPIC, command()) == want
    assert len(want) == auth.TAG_SIZE


def test_the_one_call_packing_is_the_documented_encoding_at_the_edges(creds):
    # Signer packs the canonical bytes with one precompiled struct per type and test id; the
    # field-by-field canonical_bytes is the reference, over the edges of each field's range.
    signer = auth.Signer(creds)
    edges = (0.0, -0.0, 5e-324, -1.5, 1.7976931348623157e308, math.inf, -math.inf, math.nan)
    for step in (0, 1, 2**63, 2**64 - 1):
        for value in edges:
            msg = SimpleNamespace(step=step, time=value, stroke=-value, pressure_gauge=value)
            for kind in (CMD, SP):
                for topic in (TOPIC, '/fl/pressure_setpoint'):
                    assert signer.canonical(kind, topic, msg) == auth.canonical_bytes(
                        kind, creds.test_id, topic, msg), (kind, step, value)
    # The id is part of the packing: another test's signer packs other bytes.
    other = auth.Signer(auth.Credentials('fedcba9876543210', creds.secret))
    assert other.canonical(CMD, TOPIC, command()) != signer.canonical(CMD, TOPIC, command())
    with pytest.raises(ValueError, match='not a tagged message type'):
        signer.canonical('std_msgs/msg/String', TOPIC, command())
    with pytest.raises(struct.error):  # a step out of uint64, as canonical_bytes refuses it
        signer.tag(CMD, TOPIC, command(step=-1))
    with pytest.raises(ValueError, match='fully qualified topic'):  # as a node resolves it
        signer.tag(CMD, 'displacement_command', command())


def test_a_signed_message_verifies_and_any_change_breaks_it(creds):
    signer = auth.Signer(creds)
    msg = signer.sign(CMD, TOPIC, command())
    assert msg.test_id == creds.test_id and len(msg.tag) == 32
    assert signer.check(CMD, TOPIC, msg) == ''
    for field, value in (('step', 8), ('time', 0.008), ('stroke', 0.09),
                         ('stroke', math.nextafter(0.0123, 1.0))):
        forged = SimpleNamespace(**{**vars(msg), field: value})
        assert signer.check(CMD, TOPIC, forged) == 'bad tag', field
    # The same fields under another type name, on another topic (another corner's) or under
    # another test's id do not verify.
    assert signer.check(CMD, '/fl/displacement_command', msg) == 'bad tag'
    assert signer.check(SP, TOPIC, SimpleNamespace(step=7, pressure_gauge=0.0123,
                                                   test_id=msg.test_id,
                                            tag=msg.tag)) == 'bad tag'
    other = auth.Signer(auth.Credentials('fedcba9876543210', bytes(range(32))))
    assert 'not this test' in other.check(CMD, TOPIC, msg)
    assert 'unauthenticated' in signer.check(CMD, TOPIC, command())
    assert signer.check(CMD, TOPIC, SimpleNamespace(**{**vars(msg), 'tag': [0] * 32})) == \
        'bad tag'
    # Another secret under the same id: a forged tag.
    forger = auth.Signer(auth.Credentials(creds.test_id, bytes(32)))
    assert signer.check(CMD, TOPIC, forger.sign(CMD, TOPIC, command())) == 'bad tag'


def test_a_check_takes_the_tag_remembered_from_signing_and_computes_a_forgotten_one(creds):
    # Signers of one test's credentials in one process (a composed process's nodes) remember
    # the last RECENT_TAGS tags they made, by canonical bytes: a check of a message tagged here
    # computes no HMAC again, with the same verdict (HMAC is a function of those bytes).
    a, b = auth.Signer(creds), auth.Signer(creds)
    msgs = [a.sign(CMD, TOPIC, command(step=n)) for n in range(auth.RECENT_TAGS + 10)]
    recent = auth._RECENT[creds]
    assert len(recent) == auth.RECENT_TAGS  # the oldest 10 forgotten
    assert b.canonical(CMD, TOPIC, msgs[0]) not in recent
    assert b.canonical(CMD, TOPIC, msgs[-1]) in recent
    assert [b.check(CMD, TOPIC, m) for m in msgs] == [''] * len(msgs)
    want = hmac.new(creds.secret, b.canonical(CMD, TOPIC, msgs[-1]), hashlib.sha256).digest()
    assert recent[b.canonical(CMD, TOPIC, msgs[-1])] == want
    for m in (msgs[0], msgs[-1]):  # forgotten and remembered: a changed tag is refused
        forged = SimpleNamespace(**{**vars(m), 'tag': [1] * 32})
        assert b.check(CMD, TOPIC, forged) == 'bad tag'
    # Signers of the same id and another secret remember their own: a tag remembered under
    # one secret is never taken for another's (the forger's tag, checked by b, is refused).
    forger = auth.Signer(auth.Credentials(creds.test_id, bytes(32)))
    assert forger.check(CMD, TOPIC, msgs[-1]) == 'bad tag'
    assert b.check(CMD, TOPIC, forger.sign(CMD, TOPIC, command(step=3))) == 'bad tag'
    # and a check of a message tagged here computes no HMAC: it takes the remembered tag
    computed = []
    b._tag = lambda data: computed.append(data) or auth.Signer._tag(b, data)
    assert b.check(CMD, TOPIC, msgs[-1]) == '' and computed == []
    assert b.check(CMD, TOPIC, msgs[0]) == '' and len(computed) == 1  # (forgotten: computed)


def test_signers_in_several_threads_keep_the_remembered_tags_bounded(creds):
    # (a hardware bridge's nodes sign in their worker threads, beside the executor's)
    import sys
    import threading
    errors = []

    def work(k):
        signer = auth.Signer(creds)
        try:
            for n in range(30_000):
                signer.sign(CMD, f'/r{k}', command(step=n))
        except Exception as exc:  # (what a thread raised, for the assertion below)
            errors.append(repr(exc))
    interval = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)
    try:
        threads = [threading.Thread(target=work, args=(k,)) for k in range(3)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    finally:
        sys.setswitchinterval(interval)
    assert errors == [] and len(auth._RECENT[creds]) == auth.RECENT_TAGS


def test_secret_file_round_trip_mode_0600(tmp_path, creds):
    path = tmp_path / 'secret'
    old = os.umask(0)
    try:
        auth.write_credentials(path, creds)
    finally:
        os.umask(old)
    assert os.stat(path).st_mode & 0o777 == 0o600
    assert auth.read_credentials(path) == creds
    assert 'secret=<32 bytes>' in repr(creds) and bytes(range(32)).hex() not in repr(creds)
    with pytest.raises(FileExistsError):
        auth.write_credentials(path, creds)


@pytest.mark.parametrize('mode', [0o640, 0o604, 0o644, 0o660])
def test_a_group_or_world_readable_file_is_refused(tmp_path, creds, mode):
    path = tmp_path / 'secret'
    auth.write_credentials(path, creds)
    os.chmod(path, mode)
    with pytest.raises(ValueError, match=f'auth_file .* has mode {mode:04o}.*chmod 600'):
        auth.read_credentials(path)


def test_bad_files_are_refused_by_name(tmp_path):
    with pytest.raises(ValueError, match='auth_file .*missing.*cannot open'):
        auth.read_credentials(tmp_path / 'missing')
    path = tmp_path / 'bad'
    path.write_text(json.dumps({'test_id': 'x', 'secret': 'abcd'}))
    os.chmod(path, 0o600)
    with pytest.raises(ValueError, match='secret of 2 bytes'):
        auth.read_credentials(path)
    path.write_text('not json')
    with pytest.raises(ValueError, match='not a test secret file'):
        auth.read_credentials(path)
    # a directory (it was "[Errno 21] Is a directory: 3", naming neither the file nor the fd)
    with pytest.raises(ValueError) as err:
        auth.read_credentials(tmp_path)
    assert str(err.value) == (f"auth_file {tmp_path} is not a file (a test secret file is the "
                              "run directory's test.secret)")


def test_new_credentials_are_random():
    a, b = auth.new_credentials(), auth.new_credentials()
    assert a.test_id != b.test_id and a.secret != b.secret
    assert len(a.secret) == 32 and len(a.test_id) == 16
