"""The tag as the messages carry it (a uint8[32] numpy array in rclpy and rosbags): signing
puts the same fields on the wire as a list of ints did, a received tag reads back as those
bytes, and every form of a tag (array, list, bytes) gives the same bytes and the same verdict."""

import numpy as np
from airspring_msgs.msg import (DisplacementCommand, PressureMeasurement, PressureSetpoint,
                                ReactionMeasurement)
from rclpy.serialization import deserialize_message, serialize_message

from airspring_core import auth

CMD = 'airspring_msgs/msg/DisplacementCommand'
SP = 'airspring_msgs/msg/PressureSetpoint'
REACTION = 'airspring_msgs/msg/ReactionMeasurement'
PRESSURE = 'airspring_msgs/msg/PressureMeasurement'
TOPIC = '/fl/reaction'  # (any fully qualified topic: the tag is bound to it)
# A field each type's tag covers, and a changed value for it.
CHANGED = {CMD: ('stroke', 0.5), SP: ('pressure_gauge', 3.0e5), REACTION: ('force', 1.0e4),
           PRESSURE: ('settled', False)}


def test_signed_messages_serialize_as_with_a_list_tag_and_verify_after_the_wire():
    signer = auth.Signer(auth.new_credentials())
    for name, cls, fields in ((CMD, DisplacementCommand, dict(step=7, time=0.007,
                                                            stroke=-0.0123)),
                              (SP, PressureSetpoint, dict(step=7, pressure_gauge=2.5e5)),
                              (REACTION, ReactionMeasurement, dict(step=7, stroke=-0.0123,
                                                                   force=2.4e4)),
                              (PRESSURE, PressureMeasurement, dict(step=7, pressure_gauge=2.5e5,
                                                                   settled=True))):
        msg = signer.sign(name, TOPIC, cls(**fields))
        assert isinstance(msg.tag, np.ndarray) and msg.tag.dtype == np.uint8
        assert msg.tag.tobytes() == signer.tag(name, TOPIC, msg) and len(msg.tag) == auth.TAG_SIZE
        as_list = cls(**fields)
        as_list.test_id, as_list.tag = signer.test_id, list(signer.tag(name, TOPIC, msg))
        # (compared after the wire: CDR padding bytes are not defined)
        got = deserialize_message(serialize_message(msg), cls)
        assert got == deserialize_message(serialize_message(as_list), cls) == as_list
        assert got.tag.tobytes() == signer.tag(name, TOPIC, as_list)
        assert signer.check(name, TOPIC, got) == ''
        field, value = CHANGED[name]
        setattr(got, field, value)
        assert signer.check(name, TOPIC, got) == 'bad tag'  # a changed field fails the tag


def test_every_form_of_a_tag_gives_the_same_bytes():
    raw = bytes(range(200, 232))
    array = np.frombuffer(raw, dtype=np.uint8)
    assert auth.tag_bytes(array) == auth.tag_bytes(list(raw)) == auth.tag_bytes(raw) == raw
    assert auth.tag_bytes(array[::2]) == raw[::2]  # a strided view: its elements, in order
    assert auth.tag_bytes([256 + 5, -1]) == bytes([5, 255])  # ints kept to their low byte
