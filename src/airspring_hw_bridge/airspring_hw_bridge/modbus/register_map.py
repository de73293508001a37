"""The register map: which registers a device role has, where, and how each value is coded.

A map file in YAML (docs/hardware.md; the default ships as `airspring_hw_bridge/maps/default.yaml`)
gives per device role its Modbus unit id and, per named register, the register type (holding,
input, coil, discrete), the protocol address (0-based), the format (uint16, int16, uint32, int32,
float32, float64, bool), the scale and offset to SI units, the unit, the device's range and the
word order of 32/64-bit values; registers may also be given as blocks of contiguous registers
(each takes the next address). `RegisterMap` reads and checks the file; `Register` encodes and
decodes values with precompiled `struct` codecs that give the words of pymodbus'
`convert_to_registers` / `convert_from_registers` (big-endian bytes in each word, the word order
of the register), at a tenth of their cost per value.
"""

import importlib.resources
import math
import pathlib
import struct
from dataclasses import dataclass, field
from typing import Mapping, Optional, Sequence

import yaml

from airspring_hw_bridge.drivers import DeviceError

TYPES = ('holding', 'input', 'coil', 'discrete')
WRITABLE = ('holding', 'coil')
FORMATS = {  # format -> (pymodbus DATATYPE name, 16-bit words, smallest raw, largest raw)
    'uint16': ('UINT16', 1, 0, 2 ** 16 - 1),
    'int16': ('INT16', 1, -2 ** 15, 2 ** 15 - 1),
    'uint32': ('UINT32', 2, 0, 2 ** 32 - 1),
    'int32': ('INT32', 2, -2 ** 31, 2 ** 31 - 1),
    'float32': ('FLOAT32', 2, None, None),
    'float64': ('FLOAT64', 4, None, None),
    'bool': (None, 1, 0, 1),
}
# format -> (value, words): the struct codecs of a value and of its 16-bit words, big-endian
# bytes (the codes of pymodbus' DATATYPE: 'H', 'h', 'I', 'i', 'f', 'd').
_CODECS = {fmt: (struct.Struct('>' + code), struct.Struct('>' + 'H' * words))
           for fmt, code, words in (('uint16', 'H', 1), ('int16', 'h', 1), ('uint32', 'I', 2),
                                    ('int32', 'i', 2), ('float32', 'f', 2),
                                    ('float64', 'd', 4))}
WORD_ORDERS = ('big', 'little')

# The registers each role needs (name -> required types), and its status bits.
ROLE_REGISTERS = {
    'test_machine': {
        'command_step': ('holding',), 'command_stroke': ('holding',),
        'status': ('input', 'holding'), 'echo_step': ('input', 'holding'),
        'stroke': ('input', 'holding'), 'force': ('input', 'holding'),
        'hold': ('coil',), 'stop': ('coil',),
    },
    'pressure_regulator': {
        'setpoint_step': ('holding',), 'setpoint': ('holding',),
        'status': ('input', 'holding'), 'echo_step': ('input', 'holding'),
        'pressure': ('input', 'holding'),
    },
}
# Optional per role: the session registers (command side, echo side), both or neither.
SESSION_REGISTERS = {
    'test_machine': {'command_session': ('holding',), 'echo_session': ('input', 'holding')},
    'pressure_regulator': {'setpoint_session': ('holding',),
                           'echo_session': ('input', 'holding')},
}
SESSION_MAX = 2 ** 32 - 2  # all ones is "no session" on a uint32
FC23_MAX_READ = 125   # Modbus application protocol 1.1b3, 6.17: read count 1..125 words
FC23_MAX_WRITE = 121  # write count 1..121 words
STATUS_BITS = ('ready', 'done', 'fault', 'held')
DEFAULT_STATUS_BITS = {'ready': 0, 'done': 1, 'fault': 2, 'held': 3}


def default_map_path() -> pathlib.Path:
    """The register map shipped with the package."""
    return pathlib.Path(str(importlib.resources.files('airspring_hw_bridge') / 'maps'
                            / 'default.yaml'))


@dataclass(frozen=True)
class Register:
    """One named value of a device: where it is, how it is coded, and its range in SI units.

    SI value = raw * scale + offset. `low`/`high` bound the SI value (the device's range).
    """

    device: str
    name: str
    type: str
    address: int
    format: str = 'uint16'
    scale: float = 1.0
    offset: float = 0.0
    unit: str = ''
    low: float = -math.inf
    high: float = math.inf
    word_order: str = 'big'

    @property
    def count(self) -> int:
        """Number of 16-bit registers (1 for a coil or discrete input)."""
        return FORMATS[self.format][1]

    @property
    def where(self) -> str:
        return f'{self.device} register {self.name} ({self.type} {self.address})'

    def check(self, value: float) -> float:
        """`value` if finite and within the range, else DeviceError naming register and unit."""
        unit = f' {self.unit}' if self.unit else ''
        if not math.isfinite(value):
            raise DeviceError(f'{self.where}: value {value}{unit} is not finite')
        if not self.low <= value <= self.high:
            raise DeviceError(f'{self.where}: value {value:.9g}{unit} is out of the device '
                              f'range [{self.low:.9g}, {self.high:.9g}]{unit}')
        return value

    def encode(self, value: float, check: bool = True) -> list:
        """Registers holding the SI `value` (checked against the range unless `check` False)."""
        if check:
            self.check(value)
        if self.format == 'bool':
            return [bool(value)]
        raw = (value - self.offset) / self.scale
        _, _, low, high = FORMATS[self.format]
        if low is not None:
            if not math.isfinite(raw):
                raise DeviceError(f'{self.where}: value {value} {self.unit} cannot be coded')
            raw = int(round(raw))
            if not low <= raw <= high:
                raise DeviceError(f'{self.where}: value {value:.9g} {self.unit} does not fit '
                                  f'{self.format} (raw {raw})')
        packed, words = _CODECS[self.format]
        try:
            out = list(words.unpack(packed.pack(raw)))
        except OverflowError:  # a finite value beyond float32: what pymodbus raises too
            raise DeviceError(f'{self.where}: value {value:.9g} {self.unit} does not fit '
                              f'{self.format}') from None
        return out[::-1] if self.word_order == 'little' else out

    def decode(self, registers: Sequence) -> float:
        """The SI value of the register words (or coil bit), unchecked."""
        if self.format == 'bool':
            return float(bool(registers[0]))
        packed, words = _CODECS[self.format]
        regs = registers[:words.size // 2]
        if self.word_order == 'little':
            regs = regs[::-1]
        raw = packed.unpack(words.pack(*regs))[0]
        return float(raw) * self.scale + self.offset

    def read_value(self, registers: Sequence) -> float:
        """Decoded and checked value."""
        return self.check(self.decode(registers))


@dataclass
class DeviceMap:
    """The registers of one device role."""

    role: str
    unit: int
    registers: Mapping[str, Register]
    status_bits: Mapping[str, int] = field(default_factory=lambda: dict(DEFAULT_STATUS_BITS))
    host: Optional[str] = None
    port: Optional[int] = None

    def __getitem__(self, name: str) -> Register:
        return self.registers[name]

    def status_word(self, **flags) -> int:
        """Compose a status word from flags (ready, done, fault, held)."""
        word = 0
        for name, on in flags.items():
            if on and name in self.status_bits:
                word |= 1 << self.status_bits[name]
        return word

    def status_flags(self, word: int) -> dict:
        return {name: bool(int(word) >> bit & 1) for name, bit in self.status_bits.items()}


class RegisterMap:
    """A register map file: `RegisterMap.load(path)`; `map['test_machine']` -> DeviceMap."""

    def __init__(self, devices: Mapping[str, DeviceMap], source: str = ''):
        self.devices = dict(devices)
        self.source = source

    def __getitem__(self, role: str) -> DeviceMap:
        try:
            return self.devices[role]
        except KeyError:
            raise ValueError(f'register map {self.source} has no device {role!r}') from None

    @classmethod
    def load(cls, path=None) -> 'RegisterMap':
        """Read and check a map file ('' or None: the packaged default map)."""
        path = pathlib.Path(path) if path else default_map_path()
        try:
            data = yaml.safe_load(path.read_text())
        except OSError as exc:
            raise ValueError(f'register map {path} cannot be read: {exc.strerror}') from None
        except yaml.YAMLError as exc:
            raise ValueError(f'register map {path} is not valid YAML: '
                             f'{str(exc).splitlines()[0]}') from None
        return cls.from_dict(data, str(path))

    @classmethod
    def from_dict(cls, data, source: str = '<dict>') -> 'RegisterMap':
        def bad(msg):
            return ValueError(f'register map {source}: {msg}')

        if not isinstance(data, dict) or not isinstance(data.get('devices'), dict):
            raise bad('needs a "devices" mapping')
        if data.get('format', 1) != 1:
            raise bad(f'format {data.get("format")!r} is not supported (known: 1)')
        word_order = data.get('word_order', 'big')
        if word_order not in WORD_ORDERS:
            raise bad(f'word_order must be big or little, got {word_order!r}')
        devices = {}
        for role, dev in data['devices'].items():
            if role not in ROLE_REGISTERS:
                raise bad(f'unknown device {role!r} (known: {", ".join(ROLE_REGISTERS)})')
            if not isinstance(dev, dict) or not (isinstance(dev.get('registers'), dict)
                                                 or isinstance(dev.get('blocks'), dict)):
                raise bad(f'device {role} needs a "registers" or a "blocks" mapping')
            unit = dev.get('unit', 1)
            if not isinstance(unit, int) or not 0 <= unit <= 247:
                raise bad(f'device {role}: unit must be an integer 0..247, got {unit!r}')
            order = dev.get('word_order', word_order)
            regs = {}
            for name, spec in (dev.get('registers') or {}).items():
                regs[name] = _register(role, name, spec, order, bad)
            for name, reg in _block_registers(role, dev.get('blocks') or {}, order, bad):
                if name in regs:
                    raise bad(f'device {role} register {name} is given twice')
                regs[name] = reg
            needed = dict(ROLE_REGISTERS[role])
            session = [n for n in SESSION_REGISTERS[role] if n in regs]
            if session and len(session) != len(SESSION_REGISTERS[role]):
                raise bad(f'device {role} has {session[0]} but not '
                          f'{" and ".join(n for n in SESSION_REGISTERS[role] if n not in regs)}'
                          f' (session registers come in pairs)')
            if session:
                needed.update(SESSION_REGISTERS[role])
            for name, types in needed.items():
                if name not in regs:
                    raise bad(f'device {role} lacks register {name!r}')
                if regs[name].type not in types:
                    raise bad(f'device {role} register {name} must be of type '
                              f'{" or ".join(types)}, got {regs[name].type}')
            bits = dict(DEFAULT_STATUS_BITS)
            bits.update(dev.get('status_bits') or {})
            for name, bit in bits.items():
                if name not in STATUS_BITS or not isinstance(bit, int) or not 0 <= bit <= 15:
                    raise bad(f'device {role}: status bit {name}: {bit!r} (names '
                              f'{", ".join(STATUS_BITS)}, bits 0..15)')
            port = dev.get('port')
            if port is not None and (not isinstance(port, int) or not 1 <= port <= 65535):
                raise bad(f'device {role}: port must be 1..65535, got {port!r}')
            devices[role] = DeviceMap(role, unit, regs, bits, dev.get('host'), port)
        return cls(devices, source)


def _number(value):
    """A number, also from YAML 1.1 text such as '1.0e6' (PyYAML reads it as a string)."""
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            return value
    return value


def _register(role, name, spec, word_order, bad) -> Register:
    if not isinstance(spec, dict):
        raise bad(f'{role}.{name} must be a mapping')
    unknown = set(spec) - {'type', 'address', 'format', 'scale', 'offset', 'unit', 'range',
                           'word_order', 'description'}
    if unknown:
        raise bad(f'{role}.{name}: unknown key(s) {", ".join(sorted(unknown))}')
    rtype = spec.get('type')
    if rtype not in TYPES:
        raise bad(f'{role}.{name}: type must be one of {", ".join(TYPES)}, got {rtype!r}')
    address = spec.get('address')
    if not isinstance(address, int) or not 0 <= address <= 65535:
        raise bad(f'{role}.{name}: address must be an integer 0..65535, got {address!r}')
    fmt = spec.get('format', 'bool' if rtype in ('coil', 'discrete') else 'uint16')
    if fmt not in FORMATS:
        raise bad(f'{role}.{name}: format must be one of {", ".join(FORMATS)}, got {fmt!r}')
    if (fmt == 'bool') != (rtype in ('coil', 'discrete')):
        raise bad(f'{role}.{name}: coils and discrete inputs are bool, registers are not')
    scale = _number(spec.get('scale', 1.0))
    offset = _number(spec.get('offset', 0.0))
    if not isinstance(scale, (int, float)) or not math.isfinite(scale) or scale == 0:
        raise bad(f'{role}.{name}: scale must be a non-zero number, got {scale!r}')
    if not isinstance(offset, (int, float)) or not math.isfinite(offset):
        raise bad(f'{role}.{name}: offset must be a number, got {offset!r}')
    low, high = -math.inf, math.inf
    if 'range' in spec:
        rng = spec['range']
        rng = [_number(v) for v in rng] if isinstance(rng, (list, tuple)) else rng
        if (not isinstance(rng, (list, tuple)) or len(rng) != 2
                or not all(isinstance(v, (int, float)) for v in rng) or rng[0] > rng[1]):
            raise bad(f'{role}.{name}: range must be [low, high], got {rng!r}')
        low, high = float(rng[0]), float(rng[1])
    order = spec.get('word_order', word_order)
    if order not in WORD_ORDERS:
        raise bad(f'{role}.{name}: word_order must be big or little, got {order!r}')
    return Register(role, name, rtype, address, fmt, float(scale), float(offset),
                    str(spec.get('unit', '')), low, high, order)


def _block_registers(role, blocks, word_order, bad):
    """(name, Register) of each register of the `blocks` mapping: a block has a type, a first
    address and an ordered `registers` mapping; each register takes the next free address."""
    if not isinstance(blocks, dict):
        raise bad(f'device {role}: blocks must be a mapping of block name to block')
    for bname, block in blocks.items():
        where = f'{role} block {bname}'
        if not isinstance(block, dict) or not isinstance(block.get('registers'), dict):
            raise bad(f'{where} needs a "registers" mapping')
        unknown = set(block) - {'type', 'address', 'registers', 'description'}
        if unknown:
            raise bad(f'{where}: unknown key(s) {", ".join(sorted(unknown))}')
        address = block.get('address')
        if not isinstance(address, int) or not 0 <= address <= 65535:
            raise bad(f'{where}: address must be an integer 0..65535, got {address!r}')
        rtype = block.get('type', 'holding')
        for name, spec in block['registers'].items():
            if not isinstance(spec, dict):
                raise bad(f'{role}.{name} must be a mapping')
            placed = set(spec) & {'type', 'address'}
            if placed:
                raise bad(f'{role}.{name}: {" and ".join(sorted(placed))} come from block '
                          f'{bname}; a register in a block takes the next address')
            reg = _register(role, name, {**spec, 'type': rtype, 'address': address},
                            word_order, bad)
            yield name, reg
            address += reg.count


def blocks(registers: Sequence[Register], max_words: int = 120) -> list:
    """Group registers of one type into contiguous read spans: [(type, first, count, regs)]."""
    out = []
    for rtype in TYPES:
        regs = sorted((r for r in registers if r.type == rtype), key=lambda r: r.address)
        for r in regs:
            if out and out[-1][0] == rtype and \
                    r.address + r.count - out[-1][1] <= max_words and \
                    r.address <= out[-1][1] + out[-1][2]:
                first = out[-1][1]
                out[-1] = (rtype, first, max(out[-1][2], r.address + r.count - first),
                           out[-1][3] + [r])
            else:
                out.append((rtype, r.address, r.count, [r]))
    return out
