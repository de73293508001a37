"""The CDR bytes of a flat message in one `struct.pack`, for the recorder of a composed process
(it serializes every message the process publishes, several a step).

Plain CDR, little-endian (encapsulation 00 01 00 00), as rmw_fastrtps writes it and DDS delivers
it: each primitive aligned to its size from the start of the payload, a string as uint32 length
(its NUL included), its UTF-8 bytes and the NUL, a fixed uint8 array as its bytes. The padding
bytes are zeros (rclpy's serialization leaves them as they were; no reader looks at them). A
message type of std_msgs/Header, numeric and bool primitives, strings and fixed uint8 arrays
only is "flat"; `encoder(cls)` gives None for any other, and `serializer(cls)` then uses rclpy's
serialization, as it does for a message with a NUL inside a string (which rmw cuts there). The
struct of a message is compiled once per tuple of its strings' lengths (a few per topic: a
test's id and frame ids do not change, a status's reason rarely).
"""

import operator
import re
import struct
from types import SimpleNamespace
from typing import Callable, Dict, Optional

ENCAPSULATION = b'\x00\x01\x00\x00'  # plain CDR, little-endian
# rosidl field type -> (struct code, size = alignment)
PRIMITIVES = {'boolean': ('?', 1), 'uint8': ('B', 1), 'int8': ('b', 1),
              'uint16': ('H', 2), 'int16': ('h', 2), 'uint32': ('I', 4), 'int32': ('i', 4),
              'uint64': ('Q', 8), 'int64': ('q', 8), 'float': ('f', 4), 'double': ('d', 8)}
_BYTES = re.compile(r'uint8\[(\d+)\]')  # (octet arrays are bytes in rclpy: not flat here)
MAX_LAYOUTS = 64  # compiled structs kept per type (string lengths seen)


class Encoder:
    """`encode(msg)`: the CDR bytes of a message of one flat type, or None for one that holds a
    NUL inside a string (see the module)."""

    def __init__(self, fields: Dict[str, str]):
        """`fields`: name -> rosidl type, in order (`cls.get_fields_and_field_types()`);
        ValueError for a type that is not flat."""
        self._fields = []
        for name, kind in fields.items():
            if kind == 'std_msgs/Header' or kind in PRIMITIVES or kind == 'string':
                self._fields.append((name, kind))
                continue
            match = _BYTES.fullmatch(kind)
            if match is None:
                raise ValueError(f'field {name} of type {kind} is not flat')
            self._fields.append((name, int(match.group(1))))
        if not self._fields:  # (an empty message's CDR is rclpy's: one padding byte)
            raise ValueError('a message type without fields is not flat')
        self._layouts: Dict[tuple, struct.Struct] = {}
        self.encode = self._generate()

    def _generate(self) -> Callable[[object], Optional[bytes]]:
        """`encode` as straight-line code for this type (no loop over the fields, each read
        once, as dataclasses generate theirs): the bytes of the loop it replaced, in 2.0 us
        against 3.2 for a ReactionMeasurement (timeit, min of 5 x 20,000)."""
        names = [f'f{i}' for i in range(len(self._fields))]
        lines, values, texts = [], ['ENCAPSULATION'], []
        for (name, kind), var in zip(self._fields, names):
            if kind == 'std_msgs/Header':
                lines += [f'{var}s = {var}.stamp', f'{var}t = {var}.frame_id.encode("utf-8")']
                texts.append(f'{var}t')
                values += [f'{var}s.sec', f'{var}s.nanosec', f'len({var}t) + 1', f'{var}t']
            elif kind == 'string':
                lines.append(f'{var}t = {var}.encode("utf-8")')
                texts.append(f'{var}t')
                values += [f'len({var}t) + 1', f'{var}t']
            elif isinstance(kind, int):
                lines += [f'{var}b = {var}.tobytes() if hasattr({var}, "tobytes") else '
                          f'bytes({var})',
                          f'if len({var}b) != {kind}:  # (rclpy refuses it too)',
                          f'    raise ValueError(f"field {name} holds {{len({var}b)}} bytes, '
                          f'not {kind}")']
                values.append(f'{var}b')
            else:
                values.append(var)
        if texts:
            lines.append(f'if {" or ".join(repr(chr(0).encode()) + " in " + t for t in texts)}:')
            lines.append('    return None')
        key = f'({"".join(f"len({t}), " for t in texts)})'
        source = '\n    '.join([
            'def encode(msg):',
            f'{", ".join(names)}{"," if len(names) == 1 else ""} = get(msg)',
            *lines,
            f'key = {key}',
            'layout = layouts.get(key)',
            'if layout is None:',
            '    layout = layout_of(key)',
            f'return layout.pack({", ".join(values)})'])
        scope = {'get': operator.attrgetter(*(name for name, _ in self._fields)),
                 'layouts': self._layouts, 'layout_of': self._layout_of,
                 'ENCAPSULATION': ENCAPSULATION}
        if len(self._fields) == 1:
            scope['get'] = (lambda msg, get=scope['get']: (get(msg),))
        exec(source, scope)
        return scope['encode']

    def _layout_of(self, key: tuple) -> struct.Struct:
        layout = self._compile(key)
        if len(self._layouts) < MAX_LAYOUTS:
            self._layouts[key] = layout
        return layout

    def _compile(self, lengths: tuple) -> struct.Struct:
        fmt = ['<4s']
        at = 0  # offset in the payload (after the encapsulation)
        texts = iter(lengths)

        def put(code: str, size: int, align: int) -> None:
            nonlocal at
            pad = -at % align
            fmt.append('x' * pad + code)
            at += pad + size

        for _, kind in self._fields:
            if kind == 'std_msgs/Header':
                put('i', 4, 4)
                put('I', 4, 4)
                kind = 'string'
            if kind == 'string':
                n = next(texts) + 1
                put('I', 4, 4)
                put(f'{n}s', n, 1)  # (struct pads the bytes with the NUL)
            elif isinstance(kind, int):
                put(f'{kind}s', kind, 1)
            else:
                code, size = PRIMITIVES[kind]
                put(code, size, size)
        return struct.Struct(''.join(fmt))


class Decoder:
    """`decode(data)`: the fields of a message of one flat type from its CDR bytes, as a
    SimpleNamespace with the message's attribute names (`header.stamp.sec`, a uint8 array as
    bytes), or None when the bytes are not plain little-endian CDR of the type (the caller then
    uses rclpy's deserializer). For the recorder's check of a tag: rclpy's deserialization of
    a tagged step message costs 17-32 µs, several a step."""

    def __init__(self, fields: Dict[str, str]):
        self._fields = Encoder(fields)._fields  # (ValueError for a type that is not flat)

    def decode(self, data: bytes):
        if data[:4] != ENCAPSULATION:
            return None
        out = SimpleNamespace()
        at = 0  # offset in the payload (after the encapsulation)
        view = memoryview(data)[4:]
        try:
            for name, kind in self._fields:
                if kind == 'std_msgs/Header':
                    at += -at % 4
                    sec, nanosec = struct.unpack_from('<iI', view, at)
                    at += 8
                    frame_id, at = _string(view, at)
                    value = SimpleNamespace(stamp=SimpleNamespace(sec=sec, nanosec=nanosec),
                                            frame_id=frame_id)
                elif kind == 'string':
                    value, at = _string(view, at)
                elif isinstance(kind, int):
                    value = bytes(view[at:at + kind])
                    if len(value) != kind:
                        return None
                    at += kind
                else:
                    code, size = PRIMITIVES[kind]
                    at += -at % size
                    value, = struct.unpack_from('<' + code, view, at)
                    at += size
                setattr(out, name, value)
        except (struct.error, UnicodeDecodeError, ValueError):
            return None
        return out


def _string(view, at: int):
    """A CDR string at payload offset `at`: (its text, the offset after it)."""
    at += -at % 4
    n, = struct.unpack_from('<I', view, at)
    at += 4
    raw = bytes(view[at:at + n])
    if n == 0 or len(raw) != n or raw[-1] != 0:
        raise ValueError('not a CDR string')
    return raw[:-1].decode('utf-8'), at + n


_ENCODERS: Dict[type, Optional[Encoder]] = {}
_DECODERS: Dict[type, Optional[Decoder]] = {}


def encoder(cls) -> Optional[Encoder]:
    """The Encoder of message class `cls` (an rclpy message), None if it is not flat."""
    if cls not in _ENCODERS:
        try:
            _ENCODERS[cls] = Encoder(cls.get_fields_and_field_types())
        except ValueError:
            _ENCODERS[cls] = None
    return _ENCODERS[cls]


def reader(cls) -> Callable[[bytes], object]:
    """The fastest reading of the fields of messages of class `cls` from their CDR bytes: its
    Decoder, else (not flat, or bytes it cannot read) rclpy's deserialization."""
    from rclpy.serialization import deserialize_message
    if cls not in _DECODERS:
        try:
            _DECODERS[cls] = Decoder(cls.get_fields_and_field_types())
        except ValueError:
            _DECODERS[cls] = None
    dec = _DECODERS[cls]
    if dec is None:
        return lambda data: deserialize_message(data, cls)
    decode = dec.decode

    def read(data: bytes):
        msg = decode(data)
        return deserialize_message(data, cls) if msg is None else msg
    return read


def serializer(cls) -> Callable[[object], bytes]:
    """The fastest serialization of messages of class `cls`: its Encoder, else rclpy's."""
    from rclpy.serialization import serialize_message
    enc = encoder(cls)
    if enc is None:
        return serialize_message
    encode = enc.encode
    return lambda msg: encode(msg) or serialize_message(msg)
