"""Who may command the rig: each test's id and secret, and the HMAC tags of its commands (no ROS).

Every test gets an id (not secret: it is in the bag) and a random 32-byte secret. The secret
reaches the test's nodes through a file readable only by its owner (mode 0600; a file that the
group or others may read is refused), never on a command line, in a parameter value or in the
bag: the nodes are given the file's path. The integrator tags each DisplacementCommand and
PressureSetpoint with HMAC-SHA256 over a canonical byte encoding of the message's type name, the
test id, the fully qualified topic it is published on and its fields (the topic binds a command
to its specimen: a vehicle's corners share the test's secret); the rigs, bridges and pressure
controllers verify the tag (constant-time compare) and refuse a message whose test id or tag is
wrong. They tag their answers
(ReactionMeasurement, PressureMeasurement) the same way, and the integrator refuses an answer
whose test id or tag is wrong. What this stops and what it does not
is in docs/safety.md.
"""

import hashlib
import hmac
import json
import operator
import os
import secrets
import stat
import struct
import threading
from dataclasses import dataclass

import numpy as np

from airspring_core import topology

TAG_SIZE = 32  # bytes of an HMAC-SHA256 tag
SECRET_SIZE = 32  # bytes of a test's secret

# Name of the node parameter holding the path of the secret file ('' = no authentication).
PARAMETER = 'auth_file'

# The fields that are tagged, in order, for each tagged message type: (field, kind).
# Kinds: 'u64' (unsigned 64-bit), 'f64' (IEEE 754 double, bit-exact).
SIGNED_FIELDS = {
    topology.DISPLACEMENT_COMMAND_TYPE: (('step', 'u64'), ('time', 'f64'), ('stroke', 'f64')),
    topology.PRESSURE_SETPOINT_TYPE: (('step', 'u64'), ('pressure_gauge', 'f64')),
    # The rig side's answers, tagged by the node that measured them (a bool as 0 or 1).
    topology.REACTION_TYPE: (('step', 'u64'), ('stroke', 'f64'), ('force', 'f64')),
    topology.PRESSURE_TYPE: (('step', 'u64'), ('pressure_gauge', 'f64'), ('settled', 'u64')),
    # An operator's start_test or resume_test (its topic: the service's fully qualified name).
    topology.OPERATOR_REQUEST_TYPE: (('nonce', 'u64'),),
}
# The tagged answers (the rest of SIGNED_FIELDS are the integrator's commands).
MEASUREMENTS = (topology.REACTION_TYPE, topology.PRESSURE_TYPE)


@dataclass(frozen=True)
class Credentials:
    """A test's id and secret. `repr` never shows the secret."""

    test_id: str
    secret: bytes

    def __repr__(self) -> str:
        return f'Credentials(test_id={self.test_id!r}, secret=<{len(self.secret)} bytes>)'


def new_credentials() -> Credentials:
    """A fresh test id (16 hex digits) and a random secret from the OS's CSPRNG."""
    return Credentials(secrets.token_hex(8), secrets.token_bytes(SECRET_SIZE))


def write_credentials(path, credentials: Credentials) -> None:
    """Create `path` (must not exist) with mode 0600 holding the test id and secret (JSON)."""
    fd = os.open(os.fspath(path), os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, 'w') as f:
        os.fchmod(f.fileno(), 0o600)  # whatever the umask
        json.dump({'test_id': credentials.test_id, 'secret': credentials.secret.hex()}, f)


def read_credentials(path) -> Credentials:
    """The credentials in `path`; ValueError naming the file when it is absent, readable by the
    group or others, owned by another user, or malformed."""
    path = os.fspath(path)
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError as exc:
        raise ValueError(f'{PARAMETER} {path}: cannot open: {exc.strerror}') from None
    if not stat.S_ISREG(os.fstat(fd).st_mode):  # (before fdopen, which fails on a directory)
        os.close(fd)
        raise ValueError(f'{PARAMETER} {path} is not a file (a test secret file is the run '
                         'directory\'s test.secret)')
    with os.fdopen(fd) as f:
        info = os.fstat(f.fileno())
        if info.st_mode & 0o077:
            raise ValueError(f'{PARAMETER} {path} has mode {stat.S_IMODE(info.st_mode):04o}; it '
                             f'must be readable by its owner only (chmod 600)')
        if info.st_uid != os.getuid():
            raise ValueError(f'{PARAMETER} {path} is owned by uid {info.st_uid}, not by this '
                             f'user ({os.getuid()})')
        try:
            data = json.load(f)
            creds = Credentials(str(data['test_id']), bytes.fromhex(data['secret']))
        except (ValueError, KeyError, TypeError):
            raise ValueError(f'{PARAMETER} {path} is not a test secret file') from None
    if not creds.test_id or len(creds.secret) != SECRET_SIZE:
        raise ValueError(f'{PARAMETER} {path} holds no test id or a secret of '
                         f'{len(creds.secret)} bytes (expected {SECRET_SIZE})')
    return creds


def _field_bytes(kind: str, value) -> bytes:
    if kind == 'u64':
        return struct.pack('>Q', int(value))
    if kind == 'f64':
        return struct.pack('>d', float(value))
    raise ValueError(f'unknown field kind {kind!r}')


def _text(value: str) -> bytes:
    raw = value.encode('utf-8')
    return struct.pack('>I', len(raw)) + raw


def canonical_bytes(type_name: str, test_id: str, topic: str, msg) -> bytes:
    """The bytes that are tagged: type name, test id, topic, then each field of SIGNED_FIELDS
    in order (length-prefixed UTF-8 text, big-endian integers, IEEE 754 doubles bit for bit).

    :param topic: the fully qualified topic the message is published on ('/fl/reaction'), as
        the publisher and every subscriber resolve it: a message tagged for one topic fails on
        any other (one corner's command on another corner's rig)
    :param msg: any object with the type's fields as attributes (an rclpy or rosbags message)
    """
    try:
        fields = SIGNED_FIELDS[type_name]
    except KeyError:
        raise ValueError(f'{type_name} is not a tagged message type') from None
    _check_topic(topic)
    out = [_text(type_name), _text(test_id), _text(topic)]
    for name, kind in fields:
        out.append(_text(name) + _field_bytes(kind, getattr(msg, name)))
    return b''.join(out)


_KINDS = {'u64': ('Q', int), 'f64': ('d', float)}  # canonical field kind -> struct code, type


def _check_topic(topic: str) -> None:
    if not isinstance(topic, str) or not topic.startswith('/'):
        raise ValueError(f'a tag needs the fully qualified topic (from "/"), got {topic!r}')


class _Layout:
    """The canonical bytes of one type under one test id on one topic as a single `struct`
    format: the constant parts (type name, test id, topic, field names, length-prefixed) as
    fixed-size byte strings between the fields' values, so that a message is packed in one
    call (a command and a set-point are tagged and checked several times a step)."""

    def __init__(self, type_name: str, test_id: str, topic: str):
        try:
            fields = SIGNED_FIELDS[type_name]
        except KeyError:
            raise ValueError(f'{type_name} is not a tagged message type') from None
        _check_topic(topic)
        head = _text(type_name) + _text(test_id) + _text(topic)
        fmt, self._constants, self._fields = ['>'], [], []
        for name, kind in fields:
            if kind not in _KINDS:
                raise ValueError(f'unknown field kind {kind!r}')
            text = head + _text(name)
            head = b''
            fmt.append(f'{len(text)}s{_KINDS[kind][0]}')
            self._constants.append(text)
            self._fields.append((name, _KINDS[kind][1]))
        self._struct = struct.Struct(''.join(fmt))
        self.pack = self._specialized() or self._pack

    def _specialized(self):
        """`pack` for one to three fields as one closure (attrgetter, no loop): the same bytes."""
        if not 1 <= len(self._fields) <= 3:
            return None
        pack, c, f = self._struct.pack, self._constants, [conv for _, conv in self._fields]
        get = operator.attrgetter(*(name for name, _ in self._fields))
        if len(f) == 1:
            return lambda msg: pack(c[0], f[0](get(msg)))
        if len(f) == 2:
            c0, c1, f0, f1 = c[0], c[1], f[0], f[1]

            def pack2(msg):
                a, b = get(msg)
                return pack(c0, f0(a), c1, f1(b))
            return pack2
        c0, c1, c2, f0, f1, f2 = c[0], c[1], c[2], f[0], f[1], f[2]

        def pack3(msg):
            a, b, d = get(msg)
            return pack(c0, f0(a), c1, f1(b), c2, f2(d))
        return pack3

    def _pack(self, msg) -> bytes:
        values = []
        for text, (name, convert) in zip(self._constants, self._fields):
            values += (text, convert(getattr(msg, name)))
        return self._struct.pack(*values)


def tag_bytes(tag) -> bytes:
    """A message's tag field (bytes, list or numpy uint8 array) as bytes."""
    if isinstance(tag, np.ndarray) and tag.dtype == np.uint8 and tag.ndim == 1:
        return tag.tobytes()  # (a received message's field: the same bytes, at once)
    if isinstance(tag, bytes):
        return tag  # (as the recorder reads it from the CDR bytes)
    return bytes(bytearray(int(b) & 0xFF for b in tag))


# Tags remembered per test's credentials (a few steps of a vehicle's messages).
RECENT_TAGS = 256
_RECENT = {}  # Credentials -> {canonical bytes: tag}
_RECENT_LOCK = threading.Lock()


class Signer:
    """Tags and verifies the messages of one test.

    :param credentials: the test's id and secret
    """

    def __init__(self, credentials: Credentials):
        self.test_id = credentials.test_id
        # HMAC-SHA256 keyed once: each tag copies this state (the key's two padded blocks
        # already hashed) and hashes the message only, the same tag as hmac.digest's.
        self._keyed = hmac.new(credentials.secret, digestmod=hashlib.sha256)
        self._layouts = {}  # (type name, topic) -> _Layout under this test's id
        # canonical bytes -> tag of the last messages tagged under these credentials in this
        # process (every Signer of them: a composed process's nodes), so that a check of a
        # message tagged here computes no HMAC again (the same tag: HMAC is a function)
        self._recent = _RECENT.setdefault(credentials, {})

    def canonical(self, type_name: str, topic: str, msg) -> bytes:
        """`canonical_bytes(type_name, self.test_id, topic, msg)`, packed in one call
        (`_Layout`)."""
        layout = self._layouts.get((type_name, topic))
        if layout is None:
            layout = self._layouts[(type_name, topic)] = _Layout(type_name, self.test_id, topic)
        return layout.pack(msg)

    def tag(self, type_name: str, topic: str, msg) -> bytes:
        """HMAC-SHA256 of `msg`'s canonical bytes on `topic` under this test's id (32 bytes)."""
        return self._tag(self.canonical(type_name, topic, msg))

    def _tag(self, data: bytes) -> bytes:
        mac = self._keyed.copy()
        mac.update(data)
        return mac.digest()

    def _remember(self, data: bytes, tag: bytes) -> None:
        # (under a lock: a hardware bridge's nodes sign in their worker threads, beside the
        # executor's; a lookup in check() is one dict read)
        with _RECENT_LOCK:
            recent = self._recent
            recent[data] = tag
            if len(recent) > RECENT_TAGS:
                del recent[next(iter(recent))]

    def sign(self, type_name: str, topic: str, msg):
        """Set `msg.test_id` and `msg.tag` for publication on `topic` (fully qualified);
        returns msg."""
        msg.test_id = self.test_id
        # The field's own type (rclpy's and rosbags' uint8[32]): no per-element conversion.
        data = self.canonical(type_name, topic, msg)
        tag = self._tag(data)
        self._remember(data, tag)
        msg.tag = np.frombuffer(tag, dtype=np.uint8).copy()
        return msg

    def check(self, type_name: str, topic: str, msg) -> str:
        """'' when `msg`, received on `topic` (fully qualified), carries this test's id and a
        valid tag for that topic, else why not (one line)."""
        test_id = getattr(msg, 'test_id', '')
        if not test_id:
            return 'no test id (unauthenticated)'
        if not hmac.compare_digest(test_id.encode('utf-8'), self.test_id.encode('utf-8')):
            return f'test id {test_id!r} is not this test\'s'
        try:
            got = tag_bytes(getattr(msg, 'tag', b''))
        except (TypeError, ValueError):
            return 'unreadable tag'
        data = self.canonical(type_name, topic, msg)
        expected = self._recent.get(data)
        if expected is None:
            expected = self._tag(data)
        if not hmac.compare_digest(got, expected):
            return 'bad tag'
        return ''


def signer_from(params) -> 'Signer | None':
    """The signer of the test whose secret file `params[PARAMETER]` names; None if unset."""
    path = params.get(PARAMETER, '')
    return Signer(read_credentials(path)) if path else None


# The label of a test's live-view token (HMAC-SHA256 of it under the test's secret).
LIVE_TOKEN_LABEL = b'airspring live view token v1'


def live_token(credentials: Credentials) -> str:
    """The token an operator's screen presents to the live view to pause, resume or abort the
    test: 32 hex digits of HMAC-SHA256(secret, LIVE_TOKEN_LABEL). It reveals nothing of the
    secret, so it may be printed; it is valid for this test only."""
    return hmac.new(credentials.secret, LIVE_TOKEN_LABEL, hashlib.sha256).hexdigest()[:32]


def token_matches(expected: str, given: str) -> bool:
    """Constant-time comparison of a presented token with the test's."""
    return bool(expected) and hmac.compare_digest(expected.encode(), given.encode())
