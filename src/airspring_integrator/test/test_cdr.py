"""cdr: the recorder's one-call CDR encoding of a composed process's publications reads back, with
rclpy's deserializer and with rosbags' (two other implementations of CDR), as the message it
encoded, at the length DDS delivers it with (the recorder matches DDS's copies of a publication
by header stamp and length)."""

import math
import random

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message

from airspring_core import topology
from airspring_integrator import cdr
from airspring_integrator.bag.msgtypes import typestore
from airspring_integrator.recorder_node import message_class

# Every type the recorder records, and two it meets besides.
TYPES = sorted({type_name for _, type_name, _ in topology.RECORDED_TOPICS}
               | {'std_msgs/msg/Int64', 'airspring_msgs/msg/LimitEvent'})
TEXTS = ('', 'a', 'ab', 'abc', 'abcd', '0123456789abcdef', 'ünïcode ✓', 'x' * 1000)
FLOATS = (0.0, -0.0, 5e-324, 1.5, -2.5e5, 1.7976931348623157e308, math.inf, -math.inf)
INTS = {'uint8': (0, 255), 'uint64': (0, 2**64 - 1), 'int64': (-2**63, 2**63 - 1),
        'int32': (-2**31, 2**31 - 1), 'uint32': (0, 2**32 - 1)}


def random_message(cls, rng):
    msg = cls()
    for name, kind in cls.get_fields_and_field_types().items():
        if kind == 'std_msgs/Header':
            msg.header.stamp.sec = rng.randrange(-2**31, 2**31)
            msg.header.stamp.nanosec = rng.randrange(0, 10**9)
            msg.header.frame_id = rng.choice(TEXTS)
        elif kind == 'string':
            setattr(msg, name, rng.choice(TEXTS))
        elif kind == 'double':
            setattr(msg, name, rng.choice(FLOATS + (rng.uniform(-1e6, 1e6),)))
        elif kind == 'boolean':
            setattr(msg, name, rng.random() < 0.5)
        elif kind in INTS:
            lo, hi = INTS[kind]
            setattr(msg, name, rng.choice((lo, hi, rng.randint(lo, hi))))
        elif kind == 'uint8[32]':
            setattr(msg, name, np.frombuffer(rng.randbytes(32), dtype=np.uint8).copy())
        else:
            raise AssertionError(f'{cls.__name__}.{name}: {kind} has no generator here')
    return msg


def same(a, b) -> bool:
    for name in type(a).get_fields_and_field_types():
        x, y = getattr(a, name), getattr(b, name)
        if isinstance(x, np.ndarray):
            if not np.array_equal(x, y):
                return False
        elif hasattr(x, 'stamp'):
            if (x.stamp.sec, x.stamp.nanosec, x.frame_id) != \
                    (y.stamp.sec, y.stamp.nanosec, y.frame_id):
                return False
        elif x != y:
            return False
    return True


@pytest.mark.parametrize('type_name', TYPES)
def test_encoded_messages_read_back_with_rclpy_and_rosbags(type_name):
    cls = message_class(type_name)
    encoder = cdr.encoder(cls)
    assert encoder is not None, f'{type_name} is flat'
    store = typestore(full=True)  # rosbags' own stock definitions, Int64 included
    rng = random.Random(type_name)
    for _ in range(300):
        msg = random_message(cls, rng)
        data = encoder.encode(msg)
        assert data[:4] == cdr.ENCAPSULATION
        assert len(data) == len(serialize_message(msg))
        assert same(deserialize_message(data, cls), msg)
        other = store.deserialize_cdr(data, type_name)
        if hasattr(msg, 'header'):
            assert (other.header.stamp.sec, other.header.stamp.nanosec,
                    other.header.frame_id) == (msg.header.stamp.sec, msg.header.stamp.nanosec,
                                               msg.header.frame_id)
        for name in ('step', 'stroke', 'force', 'reason', 'test_id', 'data'):
            if hasattr(msg, name):
                assert getattr(other, name) == getattr(msg, name), name


def test_the_bytes_are_rclpys_but_for_the_padding():
    cls = message_class('airspring_msgs/msg/ReactionMeasurement')
    msg = cls(step=5, stroke=0.01, force=1234.5)
    msg.header.stamp.sec = 17
    ours, theirs = cdr.encoder(cls).encode(msg), serialize_message(msg)
    # 4 encapsulation + 8 stamp + 4 length + 1 NUL, then 3 bytes of padding to offset 16 of the
    # payload, where the uint64 step starts (aligned to 8), then the two doubles.
    padding = range(4 + 13, 4 + 16)
    assert ours[4 + 13:4 + 16] == b'\x00\x00\x00'
    assert bytes(b for i, b in enumerate(ours) if i not in padding) == \
        bytes(b for i, b in enumerate(theirs) if i not in padding)
    assert ours[4 + 16:4 + 24] == (5).to_bytes(8, 'little')


def test_a_type_that_is_not_flat_falls_back_to_rclpys_serialization():
    from std_msgs.msg import Byte, Float64MultiArray  # a layout and a sequence; an octet (bytes)
    from std_msgs.msg import Empty
    assert cdr.encoder(Float64MultiArray) is None and cdr.encoder(Byte) is None
    # (rclpy's own bytes of an Empty: its one member byte, then padding that rclpy leaves as it
    # finds it in memory, so two serializations need not be equal byte for byte)
    assert cdr.encoder(Empty) is None and cdr.serializer(Empty) is serialize_message
    ours = cdr.serializer(Empty)(Empty())
    assert ours[:5] == b'\x00\x01\x00\x00\x00' and deserialize_message(ours, Empty) == Empty()
    assert cdr.serializer(Float64MultiArray) is serialize_message
    msg = Float64MultiArray(data=[1.0, 2.0])
    assert deserialize_message(cdr.serializer(Float64MultiArray)(msg),
                               Float64MultiArray).data.tolist() == [1.0, 2.0]


def test_one_field_types_are_rclpys_bytes():
    # (the generated encoder of a single field: no tuple from the field getter)
    from std_msgs.msg import Int64, String
    for msg in (Int64(data=-5), Int64(data=2**63 - 1), String(data=''), String(data='h\u00e9')):
        assert cdr.encoder(type(msg)).encode(msg) == serialize_message(msg), msg


def test_a_tag_of_the_wrong_size_is_refused_not_cut_or_padded():
    cls = message_class('airspring_msgs/msg/DisplacementCommand')
    msg = cls(step=1)
    for size in (31, 33):
        msg.tag = np.zeros(size, dtype=np.uint8)
        with pytest.raises(ValueError, match=f'tag holds {size} bytes, not 32'):
            cdr.encoder(cls).encode(msg)


def test_a_nul_inside_a_string_goes_through_rclpy_which_cuts_it_there():
    from std_msgs.msg import String
    msg = String(data='ab\0cd')
    assert cdr.encoder(String).encode(msg) is None
    data = cdr.serializer(String)(msg)
    assert data == serialize_message(msg) and deserialize_message(data, String).data == 'ab'


def test_the_lengths_are_those_dds_delivers():
    # One message of every recorded type through Fast DDS to a raw subscription of another
    # participant: what arrives has the encoder's length and reads back as the message.
    import time

    import rclpy
    from rclpy.node import Node

    import airspring_ros

    rng = random.Random(7)
    contexts = [rclpy.Context(), rclpy.Context()]
    for c in contexts:
        rclpy.init(context=c)
    try:
        sender, receiver = Node('cdr_sender', context=contexts[0]), \
            Node('cdr_receiver', context=contexts[1])
        qos = airspring_ros.qos(topology.LATCHED_QOS)
        got, expected, pubs = {}, {}, []
        for i, type_name in enumerate(TYPES):
            cls = message_class(type_name)
            topic = f'cdr_check_{i}'
            receiver.create_subscription(cls, topic, lambda data, t=type_name: got.setdefault(
                t, data), qos, raw=True)
            msg = random_message(cls, rng)
            expected[type_name] = (cls, msg)
            pub = sender.create_publisher(cls, topic, qos)
            pub.publish(msg)
            pubs.append(pub)
        executor = rclpy.executors.SingleThreadedExecutor(context=contexts[1])
        executor.add_node(receiver)
        deadline = time.monotonic() + 30
        while len(got) < len(TYPES) and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        assert sorted(got) == TYPES
        for type_name, data in got.items():
            cls, msg = expected[type_name]
            ours = cdr.serializer(cls)(msg)
            assert len(data) == len(ours), type_name
            assert same(deserialize_message(data, cls), deserialize_message(ours, cls))
        executor.shutdown()
    finally:
        for c in contexts:
            rclpy.try_shutdown(context=c)


@pytest.mark.parametrize('type_name', TYPES)
def test_the_decoder_reads_rclpys_bytes_as_rclpys_deserializer_does(type_name):
    # The recorder checks a tag on the fields `cdr.reader` reads from the bytes DDS delivered.
    cls = message_class(type_name)
    read = cdr.reader(cls)
    rng = random.Random('decode ' + type_name)
    for _ in range(300):
        data = serialize_message(random_message(cls, rng))  # rclpy's bytes, padding and all
        got, want = read(data), deserialize_message(data, cls)
        assert not isinstance(got, cls)  # (read by the decoder, not by rclpy)
        for name, kind in cls.get_fields_and_field_types().items():
            x, y = getattr(got, name), getattr(want, name)
            if kind == 'std_msgs/Header':
                assert (x.stamp.sec, x.stamp.nanosec, x.frame_id) == \
                    (y.stamp.sec, y.stamp.nanosec, y.frame_id)
            elif kind == 'uint8[32]':
                assert x == y.tobytes()
            elif isinstance(y, float) and math.isnan(y):
                assert math.isnan(x)
            else:
                assert x == y and type(x) is type(y), (name, x, y)


def test_the_recorders_tag_check_on_decoded_bytes_is_the_check_on_the_message():
    from airspring_core import auth
    signer = auth.Signer(auth.new_credentials())
    type_name = 'airspring_msgs/msg/ReactionMeasurement'
    cls = message_class(type_name)
    read = cdr.reader(cls)
    good = serialize_message(signer.sign(type_name, '/reaction', cls(step=7, force=12.5)))
    forged = bytearray(good)
    forged[4 + 32 + 6] ^= 1  # a bit of the force (payload offset 32: after the step, the stroke)
    for data, why in ((good, ''), (bytes(forged), 'bad tag')):
        assert signer.check(type_name, '/reaction', read(data)) == why
        assert signer.check(type_name, '/reaction', deserialize_message(data, cls)) == why
    assert signer.check(type_name, '/pressure', read(good)) == 'bad tag'
    # Bytes the decoder cannot read (cut short, another encapsulation) go to rclpy's reader.
    assert cdr.Decoder(cls.get_fields_and_field_types()).decode(good[:-5]) is None
    assert cdr.Decoder(cls.get_fields_and_field_types()).decode(b'\x00\x00' + good[2:]) is None
