"""airspring_msgs: generated Python types match the .msg files; CDR agrees with rosbags."""

import pathlib
import re

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

import airspring_msgs.msg as generated

ROOT = pathlib.Path(__file__).resolve().parents[1]
MSG_DIR = ROOT / 'src' / 'airspring_msgs' / 'msg'
MSG_FILES = sorted(MSG_DIR.glob('*.msg'))

ROSIDL_TO_PY = {
    'uint8': 'uint8', 'uint64': 'uint64', 'float64': 'double', 'bool': 'boolean',
    'string': 'string', 'std_msgs/Header': 'std_msgs/Header', 'uint8[32]': 'uint8[32]',
}


def parse_msg(path):
    """(fields [(name, type)], constants {name: value}) of a .msg file, by reading it."""
    fields, constants = [], {}
    for line in path.read_text().splitlines():
        line = line.split('#', 1)[0].strip()
        if not line:
            continue
        typ, rest = line.split(None, 1)
        if '=' in rest:
            name, value = (s.strip() for s in rest.split('=', 1))
            constants[name] = int(value)
        else:
            fields.append((rest.strip(), typ))
    return fields, constants


def test_every_msg_file_is_listed_in_cmake():
    cmake = (ROOT / 'src' / 'airspring_msgs' / 'CMakeLists.txt').read_text()
    assert len(MSG_FILES) == 6
    for path in MSG_FILES:
        assert f'"msg/{path.name}"' in cmake


@pytest.mark.parametrize('path', MSG_FILES, ids=lambda p: p.stem)
def test_generated_type_matches_msg_file(path):
    cls = getattr(generated, path.stem)
    fields, constants = parse_msg(path)
    got = cls.get_fields_and_field_types()
    assert list(got) == [name for name, _ in fields]
    for name, typ in fields:
        assert got[name] == ROSIDL_TO_PY[typ], name
    for name, value in constants.items():
        assert getattr(cls, name) == value
    assert path.read_text().startswith('# '), 'purpose comment at the top'


# [1]: a dimensionless ratio (the parameters' unit '1', e.g. the energy balance error)
SI_UNIT = re.compile(r'\[(s|m|N|Pa|Pa gauge|Pa absolute|m/s|m/s\^2|N/m|K|kg|1)\]')
SAME_UNIT = re.compile(r'in the unit of|same unit')


@pytest.mark.parametrize('path', MSG_FILES, ids=lambda p: p.stem)
def test_every_quantity_carries_a_unit(path):
    """Every field and constant has a comment line directly above it; every float64 field's
    comment names its SI unit in brackets (or refers to the unit of the limit it reports)."""
    lines = path.read_text().splitlines()
    checked = 0
    for i, line in enumerate(lines):
        code = line.split('#', 1)[0].strip()
        if not code or code.split()[0] == 'std_msgs/Header':
            continue
        comment = []
        j = i - 1
        while j >= 0 and lines[j].startswith('#'):
            comment.insert(0, lines[j])
            j -= 1
        assert comment, f'{path.name}: {code!r} has no comment line above it'
        if code.split()[0] == 'float64':
            text = ' '.join(comment)
            assert SI_UNIT.search(text) or SAME_UNIT.search(text), \
                f'{path.name}: {code!r} names no unit: {text!r}'
        checked += 1
    assert checked >= 2


def sample(cls):
    msg = cls()
    msg.header.stamp.sec = 1765622400
    msg.header.stamp.nanosec = 123456789
    msg.header.frame_id = 'rig'
    rng = np.random.default_rng(7)
    for name, typ in cls.get_fields_and_field_types().items():
        if typ == 'uint64':
            setattr(msg, name, 2**40 + 17)
        elif typ == 'double':
            setattr(msg, name, float(rng.normal()) * 1e4)
        elif typ == 'boolean':
            setattr(msg, name, True)
        elif typ == 'uint8':
            setattr(msg, name, 3)
        elif typ == 'string':
            setattr(msg, name, 'max_stroke 0.021 m > 0.020 m')
        elif typ == 'uint8[32]':
            setattr(msg, name, list(range(200, 232)))
    return msg


@pytest.fixture(scope='module')
def typestore():
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for path in MSG_FILES:
        types.update(get_types_from_msg(path.read_text(), f'airspring_msgs/msg/{path.stem}'))
    store.register(types)
    return store


@pytest.mark.parametrize('path', MSG_FILES, ids=lambda p: p.stem)
def test_rosbags_cdr_roundtrip_is_byte_identical_to_rclpy(path, typestore):
    cls = getattr(generated, path.stem)
    msg = sample(cls)
    raw = serialize_message(msg)
    name = f'airspring_msgs/msg/{path.stem}'
    decoded = typestore.deserialize_cdr(raw, name)
    for field in cls.get_fields_and_field_types():
        if field != 'header':
            assert np.array_equal(getattr(decoded, field), getattr(msg, field)), field
    assert decoded.header.frame_id == 'rig'
    ours = bytes(typestore.serialize_cdr(decoded, name))
    raw = bytes(raw)
    assert len(ours) == len(raw)
    # Identical bytes except alignment padding, which rosbags zeroes and Fast CDR leaves as is.
    diff = [i for i in range(len(raw)) if ours[i] != raw[i]]
    assert all(ours[i] == 0 for i in diff)
    for i in diff:
        # Proof that byte i is padding: changing it does not change what it decodes to.
        mutated = bytearray(raw)
        mutated[i] ^= 0xFF
        again = typestore.deserialize_cdr(bytes(mutated), name)
        assert bytes(typestore.serialize_cdr(again, name)) == ours, i
    assert deserialize_message(ours, cls) == msg
    assert deserialize_message(raw, cls) == msg


def test_commands_carry_the_test_id_and_a_32_byte_tag_that_verifies_after_cdr():
    """A tag computed on the rclpy message verifies on what rosbags decodes from its CDR bytes
    (the recorder and the nodes see the same fields), and on what rclpy decodes."""
    from airspring_core import auth

    signer = auth.Signer(auth.new_credentials())
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register({k: v for path in MSG_FILES for k, v in get_types_from_msg(
        path.read_text(), f'airspring_msgs/msg/{path.stem}').items()})
    topic = '/displacement_command'
    for cls, name in ((generated.DisplacementCommand, 'airspring_msgs/msg/DisplacementCommand'),
                      (generated.PressureSetpoint, 'airspring_msgs/msg/PressureSetpoint')):
        msg = sample(cls)
        assert cls.get_fields_and_field_types()['tag'] == 'uint8[32]'
        signer.sign(name, topic, msg)
        raw = serialize_message(msg)
        assert signer.check(name, topic, deserialize_message(raw, cls)) == ''
        assert signer.check(name, topic, store.deserialize_cdr(raw, name)) == ''
        msg.step += 1
        assert signer.check(name, topic, deserialize_message(serialize_message(msg),
                                                             cls)) == 'bad tag'
    assert generated.LimitEvent.ACTION_REPORT == 2
    assert 'node' in generated.LimitEvent.get_fields_and_field_types()
    assert 'rejected_messages' in generated.TestStatus.get_fields_and_field_types()
