"""One device role over Modbus TCP: connection, retries with back-off, checked register I/O.

A device talks through one synchronous pymodbus `ModbusTcpClient` with a response timeout. A lost
connection or a timeout is retried with exponential back-off (from `backoff_min` to `backoff_max`)
until `reconnect_timeout` has passed without an answer; then it gives up with a `DeviceError`.
Retrying is safe because every command carries its step index and the device ignores a command
for a step it has already taken (the sequence register). Every value read is checked (finite,
within the register's range) before it is returned.

One step costs as few Modbus transactions as the map allows: when the command registers and the
state registers (status, echo, measurements) are each one contiguous span of holding registers,
`exchange` writes the command and reads the state back in one function-23 request (read/write
multiple registers; the device does the write first). Otherwise it is a write, then a read per
span. A map with session registers (`command_session`/`setpoint_session` and `echo_session`) lets
one device serve any number of tests in a row: each driver takes a session one larger than the
device's at connect and sends it with every command (docs/hardware.md).
"""

import logging
import math
import socket
import threading
import time
from typing import Mapping, Optional, Sequence

from pymodbus.client import ModbusTcpClient
from pymodbus.exceptions import ModbusException

from airspring_hw_bridge.drivers import DeviceError, DeviceStatus
from airspring_hw_bridge.modbus.register_map import (FC23_MAX_READ, FC23_MAX_WRITE,
                                                     SESSION_MAX, SESSION_REGISTERS,
                                                     RegisterMap, blocks)

# pymodbus logs every refused connection attempt; the drivers report failures themselves.
logging.getLogger('pymodbus').setLevel(logging.CRITICAL)


class ModbusDevice:
    """One device role over Modbus TCP: connection, retries with back-off, checked I/O.

    :param role: 'test_machine' or 'pressure_regulator'
    :param map: register map file ('' = the packaged default) or a RegisterMap
    :param host: device address (unless the map names one for this device)
    :param port: device TCP port (unless the map names one)
    :param timeout: response (and connect) timeout of one request [s]
    :param reconnect_timeout: give up after a lost connection has not come back in this long [s]
    :param backoff_min: first wait before reconnecting [s]; doubled per attempt
    :param backoff_max: longest wait between reconnection attempts [s]
    """

    role = ''

    def __init__(self, map='', host='127.0.0.1', port=502, timeout=1.0, reconnect_timeout=5.0,
                 backoff_min=0.02, backoff_max=0.5, log=None):
        regmap = map if isinstance(map, RegisterMap) else RegisterMap.load(map)
        self.map = regmap[self.role]
        self.map_source = regmap.source
        self.host = self.map.host or host
        self.port = int(self.map.port or port)
        for name, value in (('timeout', timeout), ('reconnect_timeout', reconnect_timeout),
                            ('backoff_min', backoff_min), ('backoff_max', backoff_max)):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f'{name} must be positive, got {value} s')
        self.timeout = float(timeout)
        self.reconnect_timeout = float(reconnect_timeout)
        self.backoff_min = float(backoff_min)
        self.backoff_max = float(backoff_max)
        self.reconnects = 0
        self.requests = 0
        self.session: Optional[int] = None  # ours, from connect (maps with session registers)
        names = SESSION_REGISTERS[self.role]
        self._session_names = tuple(names) if all(n in self.map.registers for n in names) \
            else ()
        self._log = log or (lambda text: None)
        self._client: Optional[ModbusTcpClient] = None
        self._cancel = threading.Event()
        self._lock = threading.Lock()
        self._plans = {}  # (written names, read names) -> exchange plan (_plan)

    # ----- connection ------------------------------------------------------------------------
    @property
    def address(self) -> str:
        return f'{self.host}:{self.port} (Modbus TCP, unit {self.map.unit})'

    def _new_client(self) -> ModbusTcpClient:
        return ModbusTcpClient(self.host, port=self.port, timeout=self.timeout, retries=0,
                               reconnect_delay=0.0, reconnect_delay_max=0.0,
                               name=self.role)

    def connect(self) -> str:
        """Connect once (no retries) and verify the device; DeviceError with the reason."""
        self._cancel.clear()
        self._client = self._new_client()
        if not self._client.connect():
            raise DeviceError(f'cannot connect to the {self.role} at {self.address}: '
                              f'{self._why_not()}')
        self.session = None
        status = self.verify()
        return (f'{self.role} at {self.address}, map {self.map_source}: '
                f'{"ready" if status.ready else "not ready"}, last step {status.step}'
                + (f', session {self.session}' if self.session is not None else ''))

    def _why_not(self) -> str:
        try:
            socket.create_connection((self.host, self.port), timeout=self.timeout).close()
        except OSError as exc:
            return exc.strerror or str(exc) or type(exc).__name__
        return 'the connection was refused by the Modbus client'

    def verify(self) -> DeviceStatus:
        """Read every readable register once (addresses exist, values valid); check status."""
        names = [n for n, r in self.map.registers.items()
                 if r.type in ('input', 'holding', 'discrete') and n not in self._write_only]
        values = self.read(*names)
        status = self._status_from(values)
        if self._session_names:
            # A new test: one session past the device's last (all ones: none yet).
            last = int(values['echo_session'])
            last = 0 if last == 2 ** 32 - 1 else last
            if last >= SESSION_MAX:
                raise DeviceError(f'the {self.role} at {self.address} has used up its session '
                                  f'register (session {last}); reset the device')
            self.session = last + 1
        if status.fault:
            raise DeviceError(f'the {self.role} at {self.address} reports a fault '
                              f'(status word {int(values["status"]):#06x})')
        if not status.ready:
            raise DeviceError(f'the {self.role} at {self.address} is not ready for remote '
                              f'control (status word {int(values["status"]):#06x})')
        return status

    _write_only = ()

    def close(self) -> None:
        self._cancel.set()
        with self._lock:
            if self._client is not None:
                self._client.close()
                self._client = None

    def cancel(self, on: bool = True) -> None:
        """Make a retry loop in progress (another thread) give up at once (on), or allow
        retries again (off)."""
        if on:
            self._cancel.set()
        else:
            self._cancel.clear()

    def _call(self, what: str, request):
        """Run `request(client)`, retrying lost connections with back-off."""
        if self._client is None:
            raise DeviceError(f'the {self.role} is not connected')
        deadline = None
        delay = self.backoff_min
        lost = None
        while True:
            with self._lock:
                client = self._client
                if client is None:
                    raise DeviceError(f'the {self.role} connection was closed')
                try:
                    if not client.connected and not client.connect():
                        raise ConnectionError(f'cannot connect: {self._why_not()}')
                    if lost is not None:
                        self.reconnects += 1
                        self._log(f'{self.role} at {self.address}: reconnected after {lost}')
                        lost = None
                    self.requests += 1
                    response = request(client)
                except (ModbusException, OSError) as exc:
                    client.close()
                    text = ' '.join(str(exc).split()) or type(exc).__name__
                    response = None
            if response is not None:
                if response.isError():
                    raise DeviceError(f'the {self.role} at {self.address} refused {what}: '
                                      f'{response}')
                return response
            now = time.monotonic()
            if deadline is None:
                deadline = now + self.reconnect_timeout
                self._log(f'{self.role} at {self.address}: {what} failed ({text}); '
                          f'reconnecting for up to {self.reconnect_timeout:g} s')
            lost = text
            if now >= deadline or self._cancel.is_set():
                raise DeviceError(f'lost the {self.role} at {self.address}: {what} failed '
                                  f'({text}) and no answer for {self.reconnect_timeout:g} s',
                                  transient=True)
            if self._cancel.wait(min(delay, max(deadline - now, 0.0))):
                raise DeviceError(f'{what} on the {self.role} cancelled', transient=True)
            delay = min(2.0 * delay, self.backoff_max)

    # ----- registers -------------------------------------------------------------------------
    def read(self, *names: str) -> dict:
        """Checked SI values of the named registers, in as few requests as possible."""
        regs = [self.map[n] for n in names]
        unit = self.map.unit
        out = {}
        for rtype, first, count, members in blocks(regs):
            what = f'reading {", ".join(r.name for r in members)}'
            if rtype == 'holding':
                rr = self._call(what, lambda c: c.read_holding_registers(
                    first, count=count, device_id=unit))
                words = rr.registers
            elif rtype == 'input':
                rr = self._call(what, lambda c: c.read_input_registers(
                    first, count=count, device_id=unit))
                words = rr.registers
            elif rtype == 'coil':
                rr = self._call(what, lambda c: c.read_coils(first, count=count,
                                                             device_id=unit))
                words = rr.bits
            else:
                rr = self._call(what, lambda c: c.read_discrete_inputs(first, count=count,
                                                                       device_id=unit))
                words = rr.bits
            out.update(self._decode(first, count, words, members, what))
        return out

    def _decode(self, first: int, count: int, words: Sequence, members, what: str) -> dict:
        if len(words) < count:
            raise DeviceError(f'the {self.role} at {self.address} answered {len(words)} '
                              f'values for {count} ({what})')
        return {r.name: r.read_value(words[r.address - first:r.address - first + r.count])
                for r in members}

    def exchange(self, values: Mapping[str, float], names: Sequence[str]) -> dict:
        """Write `values` (as `write`), then read the named registers (as `read`).

        One function-23 request when the written registers are one gap-free span of holding
        registers and the read ones one span of holding registers; else `write`, then `read`.
        """
        plan = self._plans.get((tuple(values), tuple(names)))
        if plan is None:
            plan = self._plans[(tuple(values), tuple(names))] = self._plan(values, names)
        regs, span, what = plan
        words = [w for r in regs for w in r.encode(float(values[r.name]))]  # all checks first
        if span is None or len(words) > FC23_MAX_WRITE:
            self.write(**values)
            return self.read(*names)
        first, count, members = span
        unit = self.map.unit
        rr = self._call(what, lambda c: c.readwrite_registers(
            read_address=first, read_count=count, write_address=regs[0].address, values=words,
            device_id=unit))
        return self._decode(first, count, rr.registers, members, what)

    def _plan(self, values, names) -> tuple:
        """How `exchange` sends these registers (the same every step, so worked out once):
        the written registers in address order, the read span (first, count, registers) or
        None when one function-23 request cannot carry them, and the request's description."""
        regs = sorted((self.map[n] for n in values), key=lambda r: r.address)
        spans = blocks([self.map[n] for n in names], FC23_MAX_READ)
        gap_free = all(a.address + a.count == b.address for a, b in zip(regs, regs[1:]))
        if not (regs and gap_free and len(spans) == 1 and spans[0][0] == 'holding'
                and all(r.type == 'holding' for r in regs)):
            return regs, None, ''
        _, first, count, members = spans[0]
        return regs, (first, count, members), (
            f'writing {", ".join(r.name for r in regs)} and reading '
            f'{", ".join(r.name for r in members)}')

    def write(self, **values) -> None:
        """Write SI values to the named registers (each checked against its range first).

        Holding registers that are contiguous go in one request (in address order), so a
        command and its sequence register arrive together.
        """
        regs = {n: self.map[n] for n in values}
        coded = {n: r.encode(float(values[n])) for n, r in regs.items()}  # all checks first
        unit = self.map.unit
        holding = sorted((r for r in regs.values() if r.type == 'holding'),
                         key=lambda r: r.address)
        spans = []
        for r in holding:
            if spans and spans[-1][0] + len(spans[-1][1]) == r.address:
                spans[-1][1].extend(coded[r.name])
                spans[-1][2].append(r.name)
            else:
                spans.append((r.address, list(coded[r.name]), [r.name]))
        # The sequence register (`*_step`) goes last: the device acts when it is written.
        spans.sort(key=lambda span: any(n.endswith('_step') for n in span[2]))
        for address, words, names in spans:
            self._call(f'writing {", ".join(names)}', lambda c: c.write_registers(
                address, words, device_id=unit))
        for r in regs.values():
            if r.type == 'coil':
                self._call(f'writing {r.name}', lambda c: c.write_coil(
                    r.address, bool(coded[r.name][0]), device_id=unit))

    def _status_from(self, values: Mapping) -> DeviceStatus:
        flags = self.map.status_flags(int(values['status']))
        step = int(values['echo_step'])
        if step == 2 ** (16 * self.map['echo_step'].count) - 1:
            step = -1  # all ones: no step taken yet
        if self.session is not None and 'echo_session' in values:
            echoed = int(values['echo_session'])
            if echoed != 2 ** 32 - 1 and echoed > self.session:
                raise DeviceError(f'the {self.role} at {self.address} was taken over by another '
                                  f'test (session {echoed}, ours {self.session})')
            if echoed != self.session:
                step = -1  # the echo belongs to an earlier test: none of ours taken yet
        return DeviceStatus(step=step, ready=flags.get('ready', True),
                            done=flags.get('done', False), fault=flags.get('fault', False),
                            held=flags.get('held', False))

    def status(self) -> DeviceStatus:
        return self._status_from(self.read('status', 'echo_step', *self._session_names[1:]))

    def _command(self, values: dict) -> dict:
        """`values` with our session (maps with session registers)."""
        if self._session_names:
            if self.session is None:
                raise DeviceError(f'the {self.role} is not connected (no session)')
            values[self._session_names[0]] = self.session
        return values

    _state = ()  # the registers of a sample: status, echo and the measurements

    def _exchange_sample(self, command: dict):
        """Send `command` (with our session) and read the state back: one request when the map
        allows (function 23)."""
        return self._sample(self.exchange(self._command(command),
                                          self._state + self._session_names[1:]))

    def sample(self):
        """Status and measurements in one read (one request when contiguous), checked."""
        return self._sample(self.read(*self._state, *self._session_names[1:]))

    def _sample(self, values: Mapping):
        raise NotImplementedError
