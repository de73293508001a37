"""The simulated devices behind a pymodbus Modbus TCP server: commands, sequence, sessions.

`DeviceSimulator` serves the register image (`register_image`) of a register map
(modbus.RegisterMap; the packaged default unless --map) over real TCP, with the plant
(`plant`) behind it and the faults of `faults` switched on.

A move acts when the sequence register `command_step` is written with a step larger than the last
one taken (the stroke in the same request, or written before); the same step again is logged as a
repeat and not applied, an older one as stale. `echo_step` reads the last step finished
(0xFFFFFFFF before the first). Likewise `setpoint_step` / `echo_step` on the regulator.

Sessions (maps with `command_session` / `setpoint_session` and `echo_session`): every command
carries its test's session, and the sequence rule holds within a session. A command with a larger
session starts a new test: the sequence starts afresh (`echo_step` reads all ones until its first
step is done), so one simulator serves any number of tests in a row; the one exception is a new
session whose first command is exactly the step and value last taken (a bridge restarted within a
test): that is a repeat, not applied again. A smaller session is an earlier test's and is refused
as stale. `echo_session` reads the session of the last command taken.

The command log (--log FILE, JSON lines) holds every applied move and set-point with its step,
every repeat/stale/refused command, connections and faults: what tests assert on.
"""

import asyncio
import functools
import json
import math
import signal
import time
from typing import Mapping, Optional, Sequence

import numpy as np
from pymodbus.server import ModbusTcpServer
from pymodbus.server.requesthandler import ServerRequestHandler
from pymodbus.simulator import DataType, SimData, SimDevice

from airspring_hw_bridge.device_sim.faults import Fault
from airspring_hw_bridge.device_sim.plant import PHYSICS_DEFAULTS, Machine, Regulator
from airspring_hw_bridge.device_sim.register_image import RegisterImage
from airspring_hw_bridge.modbus.register_map import Register, RegisterMap
from airspring_core.specimens.bellows import DEFAULTS as SPRING_DEFAULTS, make_spring
from airspring_core.step_gate import IGNORED, REPEAT, StepGate

NO_STEP = 2 ** 32 - 1  # echo_step before the first command
DEFAULT_PORT = 5020


class _RequestHandler(ServerRequestHandler):
    """pymodbus' request handler, with each request started on the server's loop directly.

    pymodbus schedules the handling of a received request with `run_coroutine_threadsafe`, which
    wakes the loop through its self-pipe: one more system call and one more turn of the loop per
    request. The simulator serves from one thread, so the task is created in place.
    """

    def handle_later(self):
        task = self.loop.create_task(self.handle_request())
        _RUNNING.add(task)
        task.add_done_callback(_RUNNING.discard)


_RUNNING = set()  # the handlers' tasks in progress (asyncio keeps weak references only)


class _TcpServer(ModbusTcpServer):
    def callback_new_connection(self):
        return _RequestHandler(self, self.trace_packet, self.trace_pdu, self.trace_connect)


class CommandLog:
    """JSON lines, one per event, flushed at once (None: no file)."""

    def __init__(self, path=None):
        self._file = open(path, 'a', buffering=1) if path else None
        self.t0 = time.monotonic()

    def write(self, event: str, **data) -> None:
        if self._file is None:
            return
        data = {'t': round(time.monotonic() - self.t0, 6), 'event': event, **data}
        self._file.write(json.dumps(data, allow_nan=True) + '\n')

    def close(self) -> None:
        if self._file is not None:
            self._file.close()


def read_log(path) -> list:
    """The events of a command log file."""
    with open(path) as f:
        return [json.loads(line) for line in f if line.strip()]


class DeviceSimulator:
    """The simulated devices behind a pymodbus Modbus TCP server.

    :param params: physics parameters (spring table keys and PHYSICS_DEFAULTS keys; missing ones
        take the sim nodes' defaults)
    :param regmap: the register map (RegisterMap or path; '' = packaged default)
    :param faults: Fault switches
    :param log: command-log path (JSON lines) or None
    """

    def __init__(self, params: Mapping = None, regmap='', faults: Sequence[Fault] = (),
                 log=None, host='127.0.0.1', port=DEFAULT_PORT):
        p = {**SPRING_DEFAULTS, **PHYSICS_DEFAULTS, **dict(params or {})}
        self.map = regmap if isinstance(regmap, RegisterMap) else RegisterMap.load(regmap)
        spring = make_spring({k: p[k] for k in SPRING_DEFAULTS})
        rng = np.random.default_rng(int(p['seed']))
        ts = float(p['time_scale'])
        self.machine = Machine(p, spring, rng, ts)
        self.regulator = Regulator(p, ts)
        # repeat / stale / future by the one step gate; values by the registers' ranges
        self.machine_gate = StepGate('test_machine command_step')
        self.regulator_gate = StepGate('pressure_regulator setpoint_step')
        self.faults = list(faults)
        self.log = CommandLog(log)
        self.host = host
        self.port = int(port)
        self.server: Optional[ModbusTcpServer] = None
        self.t0 = time.monotonic()
        self._tasks = []
        self.requests = 0  # Modbus requests served (what the bench and the tests count)
        self._roles = {role: self.map[role] for role in ('test_machine', 'pressure_regulator')}
        for f in self.faults:
            if f.register:
                self._resolve(f.register)
        # Per unit and register type, the register image (16-bit words or bits) we serve.
        self.image = RegisterImage(self._roles)
        for role in self._roles:
            self._put(role, 'echo_step', NO_STEP)
        self._refresh(time.monotonic())

    # ----- map helpers -----------------------------------------------------------------------
    def _resolve(self, name: str) -> Register:
        role, dot, short = name.rpartition('.')
        if dot:
            return self._roles[role][short]
        found = [dev[name] for dev in self._roles.values() if name in dev.registers]
        if len(found) != 1:
            raise ValueError(f'fault register {name!r} is ' + (
                'unknown' if not found else 'ambiguous: say test_machine.NAME or '
                'pressure_regulator.NAME'))
        return found[0]

    def _put(self, role: str, name: str, value: float, raw: bool = False) -> None:
        self.image.put(role, name, value, raw)

    def _get(self, role: str, name: str) -> float:
        return self.image.get(role, name)

    # ----- state -> registers ----------------------------------------------------------------
    def _faulted(self, now: float) -> dict:
        """register -> fault currently overriding it."""
        out = {}
        for f in self.faults:
            if f.register and f.active(now, self.t0, self.machine.last_step):
                out[self._resolve(f.register)] = f
        return out

    def _refresh(self, now: float, unit: Optional[int] = None) -> None:
        """The plant's state at `now` into the registers of the devices on `unit` (all: None);
        a read refreshes only what it can see, so a regulator read costs no load-cell reading."""
        m, r = self.machine, self.regulator
        m.update(now)
        r.update(now)
        pressure = r.pressure(now)
        roles = [role for role, dev in self._roles.items() if unit is None or dev.unit == unit]
        values = {}
        if 'test_machine' in roles:
            stroke, force = m.reading(now, pressure)
            values.update({
                ('test_machine', 'status'): self._roles['test_machine'].status_word(
                    ready=not (m.stopped or m.fault), done=m.finished_step == m.last_step,
                    fault=m.fault, held=m.held),
                ('test_machine', 'echo_step'): NO_STEP if m.finished_step < 0
                else m.finished_step,
                ('test_machine', 'stroke'): stroke,
                ('test_machine', 'force'): force,
            })
        if 'pressure_regulator' in roles:
            values.update({
                ('pressure_regulator', 'status'): self._roles['pressure_regulator'].status_word(
                    ready=not r.fault, done=r.finished_step == r.last_step and r.settled,
                    fault=r.fault),
                ('pressure_regulator', 'echo_step'): NO_STEP if r.finished_step < 0
                else r.finished_step,
                ('pressure_regulator', 'pressure'): pressure,
            })
        for role, dev in (('test_machine', m), ('pressure_regulator', r)):
            if role in roles and 'echo_session' in self._roles[role].registers:
                values[(role, 'echo_session')] = NO_STEP if dev.session is None else dev.session
        faulted = self._faulted(now)
        for (role, name), value in values.items():
            fault = faulted.get(self._roles[role][name])
            if fault is not None:
                if fault.kind == 'freeze':
                    continue
                if fault.kind == 'nan':
                    self._put(role, name, math.nan, raw=True)
                    continue
                if fault.kind == 'value':
                    value = fault.value
            self._put(role, name, value)

    # ----- commands ----------------------------------------------------------------------------
    def _on_write(self, unit: int, rtype: str, address: int, values: list, now: float):
        self.image.write(unit, rtype, address, values)
        image = self.image[(unit, rtype)]
        span = range(address, address + len(values))
        for role, dev in self._roles.items():
            if dev.unit != unit:
                continue
            if role == 'test_machine':
                if rtype == 'coil':
                    for name in ('hold', 'stop'):
                        reg = dev[name]
                        if reg.type == 'coil' and reg.address in span:
                            setattr(self.machine, 'held' if name == 'hold' else 'stopped',
                                    bool(image[reg.address]))
                            self.log.write(name, device=role, value=bool(image[reg.address]))
                elif dev['command_step'].type == rtype and dev['command_step'].address in span:
                    self._machine_command(int(self._get(role, 'command_step')),
                                          self._get(role, 'command_stroke'), now,
                                          self._session(role, 'command_session'))
            elif rtype != 'coil' and dev['setpoint_step'].type == rtype and \
                    dev['setpoint_step'].address in span:
                self._regulator_command(int(self._get(role, 'setpoint_step')),
                                        self._get(role, 'setpoint'), now,
                                        self._session(role, 'setpoint_session'))

    def _session(self, role: str, name: str) -> Optional[int]:
        return int(self._get(role, name)) if name in self._roles[role].registers else None

    def _start_session(self, role: str, dev, session: Optional[int], step: int,
                       value: float, last_value: float, field: str) -> bool:
        """Apply the session rule (module docstring); False if the command is refused."""
        if session is None or session == dev.session:
            return True
        if dev.session is not None and session < dev.session:
            self.log.write('stale', device=role, step=step, session=session,
                           reason=f'session {session} is older than {dev.session}',
                           **{field: value})
            return False
        restart = step == dev.last_step and value == last_value
        self.log.write('session', device=role, session=session, previous=dev.session,
                       last_step=dev.last_step, continues=restart)
        dev.session = session
        if not restart:
            dev.last_step = dev.finished_step = -1  # a new test: its sequence starts afresh
            gate = self.machine_gate if role == 'test_machine' else self.regulator_gate
            gate.last = None
        return True

    def _machine_command(self, step: int, stroke: float, now: float,
                         session: Optional[int] = None) -> None:
        m = self.machine
        reg = self._roles['test_machine']['command_stroke']
        if not self._start_session('test_machine', m, session, step, stroke, m.last_stroke,
                                   'stroke'):
            return
        verdict = self.machine_gate.check(step)  # the stroke is checked against the range below
        if verdict == REPEAT:
            self.log.write('repeat', device='test_machine', step=step, stroke=stroke)
            return
        if verdict == IGNORED:
            self.log.write('stale' if step < m.last_step else 'future', device='test_machine',
                           step=step, stroke=stroke)
            return
        why = ''
        if m.held or m.stopped:
            why = 'held' if m.held else 'stopped'
        elif not (math.isfinite(stroke) and reg.low <= stroke <= reg.high):
            why = f'stroke {stroke} m outside [{reg.low}, {reg.high}] m'
            m.fault = True
        if why:
            self.log.write('refused', device='test_machine', step=step, stroke=stroke,
                           reason=why)
            return
        hold = m.command(step, stroke, now)
        self.machine_gate.applied(step)
        self.log.write('move', device='test_machine', step=step, stroke=stroke,
                       held=hold.stroke, requests=self.requests)
        for f in self.faults:
            if f.kind == 'drop' and f.at_step is not None and not f.fired and \
                    step >= f.at_step:
                self._fire_drop(f)

    def _regulator_command(self, step: int, setpoint: float, now: float,
                           session: Optional[int] = None) -> None:
        r = self.regulator
        reg = self._roles['pressure_regulator']['setpoint']
        if not self._start_session('pressure_regulator', r, session, step, setpoint,
                                   r.last_setpoint, 'pressure_gauge'):
            return
        verdict = self.regulator_gate.check(step)
        if verdict == REPEAT:
            self.log.write('repeat', device='pressure_regulator', step=step,
                           pressure_gauge=setpoint)
            return
        if verdict == IGNORED:
            self.log.write('stale' if step < r.last_step else 'future',
                           device='pressure_regulator', step=step, pressure_gauge=setpoint)
            return
        if not (math.isfinite(setpoint) and reg.low <= setpoint <= reg.high):
            r.fault = True
            self.log.write('refused', device='pressure_regulator', step=step,
                           pressure_gauge=setpoint, reason=f'set-point outside [{reg.low}, '
                           f'{reg.high}] Pa')
            return
        result = r.command(step, setpoint, now)
        self.regulator_gate.applied(step)
        self.log.write('setpoint', device='pressure_regulator', step=step,
                       pressure_gauge=setpoint, settled=result.settled, requests=self.requests)

    # ----- pymodbus action -------------------------------------------------------------------
    async def _action(self, unit: int, rtypes: dict, func_code: int, start_address: int,
                      address: int, count: int, registers: list, set_values) -> None:
        if not (func_code == 23 and set_values is not None):
            self.requests += 1  # function 23 calls this twice (write, then read): count once
        now = time.monotonic()
        for f in self.faults:
            if f.kind == 'slow' and f.active(now, self.t0, self.machine.last_step):
                await asyncio.sleep(f.delay)
                now = time.monotonic()
        rtype = rtypes[func_code]
        if set_values is not None:
            self._on_write(unit, rtype, address, list(set_values), now)
            return None
        self._refresh(now, unit)
        self.image.read_into(unit, rtype, start_address, address, count, registers)
        return None

    def _devices(self) -> list:
        fc = {1: 'coil', 5: 'coil', 15: 'coil', 2: 'discrete', 3: 'holding', 6: 'holding',
              16: 'holding', 23: 'holding', 22: 'holding', 4: 'input'}
        out = []
        for unit in self.image.units:
            blocks = []
            for rtype in ('coil', 'discrete', 'holding', 'input'):
                image = self.image[(unit, rtype)]
                if rtype in ('coil', 'discrete'):
                    blocks.append([SimData(0, values=[False] * len(image),
                                           datatype=DataType.BITS)])
                else:
                    blocks.append([SimData(0, count=len(image) - 1, values=0,
                                           datatype=DataType.REGISTERS)])
            out.append(SimDevice(unit, simdata=tuple(blocks),
                                 action=functools.partial(self._action, unit, fc)))
        return out

    # ----- serving ---------------------------------------------------------------------------
    def _trace_connect(self, connected: bool) -> None:
        self.log.write('connect' if connected else 'disconnect')

    async def _listen(self) -> None:
        self.server = _TcpServer(self._devices(), address=(self.host, self.port),
                                      trace_connect=self._trace_connect)
        await self.server.serve_forever(background=True)
        if self.port == 0:
            self.port = self.server.transport.sockets[0].getsockname()[1]

    def _fire_drop(self, fault: Fault) -> None:
        if fault.fired:
            return
        fault.fired = True
        server = self.server
        if server is None:
            return
        self.log.write('drop', down=fault.down, step=self.machine.last_step)
        for conn in list(server.active_connections.values()):
            if conn.transport is not None:
                conn.transport.abort()  # no reply for the request in progress
        self._tasks.append(asyncio.get_running_loop().create_task(
            self._relisten(server, fault.down)))

    async def _relisten(self, server, down: float) -> None:
        await server.shutdown()
        self.server = None
        await asyncio.sleep(down)
        await self._listen()
        self.log.write('relisten', port=self.port)

    async def serve(self, ready=None, stop: Optional[asyncio.Event] = None) -> None:
        """Serve until `stop` is set; `ready(host, port)` is called once listening."""
        stop = stop or asyncio.Event()
        self.t0 = time.monotonic()
        await self._listen()
        self.log.write('start', host=self.host, port=self.port)
        if ready is not None:
            ready(self.host, self.port)
        # A timed drop fires from a timer of the loop: no polling while the devices are idle.
        timers = [asyncio.get_running_loop().call_later(max(f.at_time, 0.0), self._fire_drop, f)
                  for f in self.faults if f.kind == 'drop' and f.at_step is None]
        try:
            await stop.wait()
        finally:
            for timer in timers:
                timer.cancel()
            for task in self._tasks:
                task.cancel()
            await asyncio.gather(*self._tasks, return_exceptions=True)
            if self.server is not None:
                await self.server.shutdown()
            self.log.write('stop', requests=self.requests)
            self.log.close()

def serve(params: Mapping = None, host: str = '127.0.0.1', port: int = DEFAULT_PORT,
          regmap: str = '', faults: Sequence[str] = (), log=None) -> int:
    """Run the simulator until SIGINT/SIGTERM (the `airspring device-sim` command)."""
    sim = DeviceSimulator(params, regmap, [Fault.parse(f) for f in faults], log, host, port)

    async def main():
        stop = asyncio.Event()
        loop = asyncio.get_running_loop()
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.add_signal_handler(sig, stop.set)

        def ready(h, p):
            print(f'airspring device-sim: listening on {h}:{p} (map '
                  f'{sim.map.source}); Ctrl-C stops', flush=True)

        await sim.serve(ready, stop)

    try:
        asyncio.run(main())
    except (OSError, RuntimeError) as exc:
        raise OSError(f'cannot listen on {host}:{port}: '
                      f'{getattr(exc, "strerror", None) or exc}') from None
    return 0
