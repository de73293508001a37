"""The Modbus drivers against the device simulator's real pymodbus server on loopback (no ROS)."""

import asyncio
import contextlib
import math
import socket
import threading
import time

import pytest
import yaml

from airspring_hw_bridge.device_sim import DeviceSimulator, Fault, read_log
from airspring_hw_bridge.drivers import DRIVERS, DeviceError, PressureRegulator, make_driver
from airspring_hw_bridge.drivers import TestMachine as MachineRole
from airspring_hw_bridge.modbus import (ModbusPressureRegulator, ModbusTestMachine, Register,
                                        RegisterMap, default_map_path)

PAPER = {'model': 'membrane_as_printed', 'p_ambient': 0.0, 'gamma': 1.0,
         'load_cell_capacity': 100000.0}


@contextlib.contextmanager
def device_sim(tmp_path, *faults, regmap='', params=PAPER):
    """The simulator serving on a free loopback port in a thread; yields it (log in .logfile)."""
    log = tmp_path / 'device.jsonl'
    sim = DeviceSimulator(params, regmap, [Fault.parse(f) for f in faults], log, port=0)
    sim.logfile = log
    loop = asyncio.new_event_loop()
    stop = asyncio.Event()
    ready = threading.Event()

    def run():
        asyncio.set_event_loop(loop)
        loop.run_until_complete(sim.serve(lambda h, p: ready.set(), stop))

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    assert ready.wait(10.0)
    try:
        yield sim
    finally:
        loop.call_soon_threadsafe(stop.set)
        thread.join(10.0)


def drivers(sim, regmap='', **kw):
    opts = dict(map=regmap, port=sim.port, timeout=0.5, reconnect_timeout=2.0, **kw)
    return ModbusTestMachine(**opts), ModbusPressureRegulator(**opts)


def events(sim, *kinds):
    return [e for e in read_log(sim.logfile) if not kinds or e['event'] in kinds]


def free_port():
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


# ----- register map ------------------------------------------------------------------------------
def test_default_map_loads_with_every_register_of_both_roles():
    regmap = RegisterMap.load('')
    machine = regmap['test_machine']
    assert machine.unit == 1 and regmap['pressure_regulator'].unit == 2
    assert machine['command_stroke'].format == 'float32' and machine['force'].unit == 'N'
    assert machine['force'].high == 100000.0
    assert default_map_path().name == 'default.yaml'
    # Blocks: each register at the next address; command block, then the state block after it.
    for role, first in (('test_machine', 'command_session'),
                        ('pressure_regulator', 'setpoint_session')):
        regs = sorted(regmap[role].registers.values(), key=lambda r: r.address)
        holding = [r for r in regs if r.type == 'holding']
        assert holding[0].name == first and holding[0].address == 0
        assert all(a.address + a.count == b.address for a, b in zip(holding, holding[1:]))
    assert [machine[n].address for n in ('status', 'echo_session', 'echo_step', 'stroke',
                                         'force')] == [6, 7, 9, 11, 13]


def test_the_legacy_per_register_map_stays_valid():
    regmap = RegisterMap.from_dict(_legacy_dict(), 'legacy.yaml')
    assert regmap['test_machine']['force'].type == 'input'
    assert regmap['test_machine']['force'].address == 5


@pytest.mark.parametrize('edit,message', [
    (lambda d: d['devices']['test_machine']['blocks']['state']['registers']['force'].update(
        address=40), 'come from block state'),
    (lambda d: d['devices']['test_machine']['blocks']['state']['registers'].pop(
        'echo_session'), 'session registers come in pairs'),
    (lambda d: d['devices']['test_machine']['registers'].update(
        force={'type': 'input', 'address': 0, 'format': 'float32'}), 'given twice'),
    (lambda d: d['devices']['test_machine']['blocks']['command'].update(address=-1),
     'block command: address must be'),
    (lambda d: d['devices']['test_machine']['blocks']['command'].update(colour='red'),
     'unknown key'),
])
def test_bad_blocks_are_refused_with_the_reason(edit, message):
    _assert_refused(_map_dict(), edit, message)


def _assert_refused(data, edit, message):
    edit(data)
    with pytest.raises(ValueError, match=message):
        RegisterMap.from_dict(data, 'bad.yaml')


def _map_dict():
    return yaml.safe_load(default_map_path().read_text())


# The per-register format without blocks or sessions (the packaged map before function 23): it
# stays valid, with input registers and one write and one read per step and device.
LEGACY_MAP = (default_map_path().parent / 'per_register.yaml').read_text()


def _legacy_dict():
    return yaml.safe_load(LEGACY_MAP)


@pytest.mark.parametrize('edit,message', [
    (lambda d: d['devices']['test_machine']['registers'].pop('force'), 'lacks register'),
    (lambda d: d['devices']['test_machine']['registers']['command_step'].update(type='input'),
     'must be of type holding'),
    (lambda d: d['devices']['test_machine']['registers']['force'].update(type='coil'),
     'coils and discrete inputs are bool'),
    (lambda d: d['devices']['test_machine']['registers']['force'].update(format='int8'),
     'format must be one of'),
    (lambda d: d['devices']['test_machine']['registers']['force'].update(range=[5, 1]),
     'range must be'),
    (lambda d: d['devices']['test_machine'].update(unit=300), 'unit must be'),
    (lambda d: d['devices']['test_machine']['registers']['force'].update(scale=0),
     'scale must be'),
    (lambda d: d.update(word_order='middle'), 'word_order'),
    (lambda d: d['devices']['test_machine']['registers']['force'].update(colour='red'),
     'unknown key'),
])
def test_bad_maps_are_refused_with_the_reason(edit, message):
    _assert_refused(_legacy_dict(), edit, message)


def test_overlapping_registers_are_refused_by_the_simulator():
    data = _legacy_dict()
    data['devices']['test_machine']['registers']['force']['address'] = 4
    with pytest.raises(ValueError, match='overlap'):
        DeviceSimulator(PAPER, RegisterMap.from_dict(data))


def test_register_coding_scale_word_order_and_checks():
    big = Register('dev', 'x', 'input', 0, 'float32', unit='m', low=-1.0, high=1.0)
    little = Register('dev', 'x', 'input', 0, 'float32', unit='m', word_order='little')
    assert big.encode(0.5) == list(reversed(little.encode(0.5)))
    assert big.decode(big.encode(0.25)) == 0.25
    scaled = Register('dev', 'p', 'holding', 0, 'uint16', scale=100.0, unit='Pa',
                      low=0.0, high=6.0e6)
    assert scaled.encode(200049.0) == [2000]  # 1 count = 100 Pa: quantized
    assert scaled.decode([2000]) == 200000.0
    with pytest.raises(DeviceError, match=r'dev register x \(input 0\): value nan m is not'):
        big.read_value(big.encode(math.nan, check=False))
    with pytest.raises(DeviceError, match=r'value 2 m is out of the device range \[-1, 1\] m'):
        big.encode(2.0)
    with pytest.raises(DeviceError, match='does not fit uint16'):
        scaled.encode(7.0e6, check=False)



@pytest.mark.parametrize('fmt', ['uint16', 'int16', 'uint32', 'int32', 'float32', 'float64'])
@pytest.mark.parametrize('order', ['big', 'little'])
def test_register_codecs_give_the_words_of_pymodbus(fmt, order):
    """The register's struct codecs against pymodbus' own conversions, word for word."""
    from pymodbus.client import ModbusTcpClient
    kind = getattr(ModbusTcpClient.DATATYPE, fmt.upper())
    reg = Register('dev', 'x', 'holding', 0, fmt, word_order=order)
    values = {'uint16': [0, 1, 0x1234, 65535], 'int16': [-32768, -1, 0, 12345],
              'uint32': [0, 1, 0x12345678, 2 ** 32 - 1], 'int32': [-2 ** 31, -2, 0, 2 ** 31 - 1],
              'float32': [0.0, -0.0, 1.5e-3, -98765.4321, 3.0e38, math.inf, math.nan],
              'float64': [0.0, 1.0 / 3.0, -2.5e300, math.inf]}[fmt]
    for v in values:
        words = ModbusTcpClient.convert_to_registers(v, kind, order)
        assert reg.encode(v, check=False) == words, v
        back = ModbusTcpClient.convert_from_registers(words, kind, order)
        got = reg.decode(words)
        assert (math.isnan(got) and math.isnan(back)) or got == back, v

def test_drivers_are_chosen_by_name_and_implement_the_roles(tmp_path):
    assert list(DRIVERS['test_machine']) == ['modbus']
    assert DRIVERS['test_machine']['modbus'] is ModbusTestMachine
    assert DRIVERS['pressure_regulator']['modbus'] is ModbusPressureRegulator
    machine = make_driver('test_machine', 'modbus', port=1)
    assert isinstance(machine, MachineRole)
    assert isinstance(make_driver('pressure_regulator', 'modbus', port=1), PressureRegulator)
    with pytest.raises(ValueError, match="unknown driver 'serial'"):
        make_driver('test_machine', 'serial')
    with pytest.raises(ValueError, match='unknown device role'):
        make_driver('load_frame', 'modbus')


def test_faults_parse_and_bad_specs_are_refused():
    f = Fault.parse('drop:at_step=50,down=2')
    assert (f.kind, f.at_step, f.down) == ('drop', 50, 2.0)
    assert Fault.parse('value:register=force,value=1e9').value == 1e9
    for bad, msg in (('melt', 'unknown fault'), ('nan', 'needs register'),
                     ('slow', 'needs delay'), ('drop:at_step=x', 'must be a number'),
                     ('drop:when=3', 'unknown key'),
                     ('drop:at_step=-5', r'at_step must be an integer >= 0, got -5$'),
                     ('drop:down=-1', r'down must be > 0 s, finite, got -1.0$'),
                     ('drop:down=nan', r'down must be > 0 s, finite, got nan$'),
                     ('drop:duration=-1', r'duration must be > 0 s \(inf: for good\), got -1'),
                     ('slow:delay=inf', r'delay must be >= 0 s, finite, got inf$'),
                     ('freeze:register=force,at_time=nan', r'at_time must be >= 0 s, finite')):
        with pytest.raises(ValueError, match=msg):
            Fault.parse(bad)


# ----- against the server ------------------------------------------------------------------------
def test_connect_to_an_absent_device_fails_with_a_clear_reason():
    port = free_port()
    machine = ModbusTestMachine(port=port, timeout=0.5)
    with pytest.raises(DeviceError, match=rf'cannot connect to the test_machine at '
                                          rf'127.0.0.1:{port} .*: Connection refused'):
        machine.connect()


def test_a_step_through_both_drivers(tmp_path):
    with device_sim(tmp_path) as sim:
        machine, regulator = drivers(sim)
        assert 'ready' in machine.connect() and 'last step -1' in regulator.connect()
        assert machine.status().step == -1
        regulator.set_pressure_gauge(0, 200000.0)
        machine.move_to(0, 0.0)
        assert regulator.status().step == 0 and regulator.status().done
        regulator.set_pressure_gauge(1, 250000.0)
        machine.move_to(1, 0.01)
        status = machine.status()
        assert status.step == 1 and status.done and status.ready and not status.fault
        stroke, force = machine.measure()
        assert stroke == pytest.approx(0.01, rel=1e-6)
        assert force == pytest.approx(machine.read_force())
        pressure = regulator.read_pressure_gauge()
        assert pressure == pytest.approx(250000.0, abs=1.0)  # the regulator's 1 Pa band
        assert force == pytest.approx(sim.machine.spring.force_at_pressure(0.01, pressure),
                                      rel=1e-6)
        machine.close()
        regulator.close()
    moves = events(sim, 'move')
    assert [(m['step'], m['stroke']) for m in moves] == [(0, 0.0), (1, pytest.approx(0.01))]


def test_a_repeated_step_is_not_applied_again_and_an_old_one_is_stale(tmp_path):
    with device_sim(tmp_path) as sim:
        machine, _ = drivers(sim)
        machine.connect()
        machine.move_to(0, 0.0)
        machine.move_to(1, 0.002)
        machine.move_to(1, 0.002)
        machine.move_to(0, 0.0)
        assert machine.read_stroke() == pytest.approx(0.002)
        machine.close()
    assert [e['event'] for e in events(sim, 'move', 'repeat', 'stale')] == \
        ['move', 'move', 'repeat', 'stale']


def test_out_of_range_command_is_refused_before_it_is_written(tmp_path):
    with device_sim(tmp_path) as sim:
        machine, regulator = drivers(sim)
        machine.connect()
        regulator.connect()
        with pytest.raises(DeviceError, match=r'command_stroke .*value 0.5 m is out of'):
            machine.move_to(0, 0.5)
        with pytest.raises(DeviceError, match=r'setpoint .*not finite'):
            regulator.set_pressure_gauge(0, math.nan)
        requests = machine.requests + regulator.requests
        machine.close()
        regulator.close()
    assert events(sim, 'move', 'setpoint', 'refused') == []
    assert requests == 2  # the verification reads only


def test_hold_refuses_moves_and_is_reported(tmp_path):
    with device_sim(tmp_path) as sim:
        machine, _ = drivers(sim)
        machine.connect()
        machine.hold(True)
        machine.move_to(0, 0.001)
        assert machine.status().held and machine.status().step == -1
        machine.hold(False)
        machine.move_to(0, 0.001)
        assert machine.status().step == 0
        machine.close()
    assert [e['event'] for e in events(sim, 'move', 'refused')] == ['refused', 'move']


@pytest.mark.parametrize('fault,register,text', [
    ('nan:register=force', 'force', 'value nan N is not finite'),
    ('value:register=stroke,value=0.5', 'stroke', 'value 0.5 m is out of the device range'),
    ('value:register=pressure_regulator.pressure,value=-2e5', 'pressure',
     'is out of the device range'),
])
def test_nan_and_out_of_range_readings_raise_naming_register_value_and_unit(tmp_path, fault,
                                                                            register, text):
    with device_sim(tmp_path, fault) as sim:
        machine, regulator = drivers(sim)
        with pytest.raises(DeviceError, match=f'register {register} .*{text}'):
            # connect() verifies every readable register
            (regulator if register == 'pressure' else machine).connect()
        machine.close()
        regulator.close()


def test_a_frozen_echo_register_is_seen_as_an_unfinished_step(tmp_path):
    with device_sim(tmp_path, 'freeze:register=test_machine.echo_step,at_step=1') as sim:
        machine, _ = drivers(sim)
        machine.connect()
        machine.move_to(0, 0.0)
        assert machine.status().step == 0
        machine.move_to(1, 0.001)
        assert machine.status().step == 0  # the device took the move, the echo is stuck
        machine.close()


def test_slow_replies_within_the_timeout_work_beyond_it_give_up(tmp_path):
    with device_sim(tmp_path, 'slow:delay=0.1') as sim:
        machine, _ = drivers(sim)
        machine.connect()
        assert machine.status().ready
        machine.close()
        machine = ModbusTestMachine(port=sim.port, timeout=0.05, reconnect_timeout=0.5)
        t0 = time.monotonic()
        with pytest.raises(DeviceError, match='no answer for 0.5 s') as err:
            machine.connect()
        assert err.value.transient
        assert time.monotonic() - t0 < 5.0
        machine.close()


def test_a_dropped_connection_is_reconnected_and_the_step_applied_once(tmp_path):
    with device_sim(tmp_path, 'drop:at_step=3,down=0.4') as sim:
        machine, _ = drivers(sim, backoff_max=0.1)
        machine.connect()
        for step in range(6):
            machine.move_to(step, step * 1e-3)  # step 3: reply lost, sent again after 0.4 s
            assert machine.status().step == step
        assert machine.reconnects >= 1
        machine.close()
    log = events(sim, 'move', 'repeat', 'drop', 'relisten')
    assert [e['step'] for e in log if e['event'] == 'move'] == list(range(6))
    assert [e['event'] for e in log if e.get('step') == 3] == ['move', 'drop', 'repeat']


def test_a_device_that_stays_away_gives_up_after_the_reconnect_timeout(tmp_path):
    with device_sim(tmp_path, 'drop:at_step=1,down=30') as sim:
        machine, _ = drivers(sim)
        machine.connect()
        machine.move_to(0, 0.0)
        t0 = time.monotonic()
        with pytest.raises(DeviceError, match=r'lost the test_machine .* no answer for 2 s'):
            machine.move_to(1, 0.001)
        assert 1.5 < time.monotonic() - t0 < 5.0
        machine.close()


def test_another_map_little_word_order_and_scaled_integers_end_to_end(tmp_path):
    data = _legacy_dict()
    data['word_order'] = 'little'
    regs = data['devices']['pressure_regulator']['registers']
    regs['setpoint'] = {'type': 'holding', 'address': 10, 'format': 'uint16', 'scale': 100.0,
                        'unit': 'Pa', 'range': [0.0, 1.0e6]}  # 1 count = 1 mbar
    regs['pressure'] = {'type': 'input', 'address': 10, 'format': 'int16', 'scale': 100.0,
                        'unit': 'Pa', 'range': [-1.0e5, 1.1e6]}
    data['devices']['pressure_regulator']['unit'] = 1  # one unit for both devices:
    for spec in regs.values():
        spec['address'] += 20  # the regulator's registers after the machine's
    path = tmp_path / 'lab.yaml'
    path.write_text(yaml.safe_dump(data))
    with device_sim(tmp_path, regmap=str(path)) as sim:
        machine, regulator = drivers(sim, regmap=str(path))
        machine.connect()
        regulator.connect()
        regulator.set_pressure_gauge(0, 123456.0)
        machine.move_to(0, -0.0123)
        assert regulator.status().step == 0
        assert regulator.read_pressure_gauge() == 123500.0  # quantized to 100 Pa
        assert machine.read_stroke() == pytest.approx(-0.0123, rel=1e-6)
        machine.close()
        regulator.close()
    assert events(sim, 'setpoint')[0]['pressure_gauge'] == 123500.0


# ----- transactions per step ---------------------------------------------------------------------
@pytest.mark.parametrize('legacy,per_device', [(False, 1), (True, 2)])
def test_a_step_costs_one_request_per_device_with_function_23(tmp_path, legacy, per_device):
    """The packaged map: one function-23 request per device and step (write, then read back);
    the per-register map with input registers: a write and a read. Counted by the server."""
    regmap = ''
    if legacy:
        regmap = str(tmp_path / 'legacy.yaml')
        (tmp_path / 'legacy.yaml').write_text(LEGACY_MAP)
    with device_sim(tmp_path, regmap=regmap) as sim:
        machine, regulator = drivers(sim, regmap=regmap)
        machine.connect()
        regulator.connect()
        before = sim.requests, machine.requests, regulator.requests
        for step in range(10):
            p = regulator.set_and_sample(step, 200000.0 + 1000.0 * step)
            m = machine.move_and_sample(step, 0.001 * step)
            assert p.status.step == step and p.status.done
            assert p.pressure_gauge == pytest.approx(200000.0 + 1000.0 * step, abs=1.0)
            assert m.status.step == step and m.status.done
            assert m.stroke == pytest.approx(0.001 * step, rel=1e-6)
            assert m.force == pytest.approx(
                sim.machine.spring.force_at_pressure(m.stroke, p.pressure_gauge), rel=1e-6)
        assert sim.requests - before[0] == 2 * 10 * per_device
        assert machine.requests - before[1] == 10 * per_device
        assert regulator.requests - before[2] == 10 * per_device
        machine.close()
        regulator.close()
    assert [e['step'] for e in events(sim, 'move')] == list(range(10))
    assert [e['step'] for e in events(sim, 'setpoint')] == list(range(10))


def test_a_checked_value_is_still_refused_before_the_exchange(tmp_path):
    with device_sim(tmp_path) as sim:
        machine, _ = drivers(sim)
        machine.connect()
        n = sim.requests
        with pytest.raises(DeviceError, match=r'command_stroke .*value 0.5 m is out of'):
            machine.move_and_sample(0, 0.5)
        assert sim.requests == n
        machine.close()
    assert events(sim, 'move', 'refused') == []


# ----- sessions: one device, any number of tests in a row ---------------------------------------
def test_tests_in_a_row_each_start_a_session_and_apply_each_step_once(tmp_path):
    with device_sim(tmp_path) as sim:
        first, _ = drivers(sim)
        assert 'session 1' in first.connect()
        for step in range(5):
            assert first.move_and_sample(step, 0.001 * step).status.step == step
        first.close()
        second, _ = drivers(sim)
        assert 'last step 4, session 2' in second.connect()  # the device's last step
        assert second.status().step == -1  # ... is not the second test's
        for step in range(3):  # a new test starts at step 0 again
            sample = second.move_and_sample(step, -0.001 * step)
            assert sample.status.step == step and sample.stroke == pytest.approx(-0.001 * step)
        second.move_and_sample(2, -0.002)  # a repeat within the session: not applied
        # The first test's driver, still around, is refused: its session is older.
        first.connect()
        first.session = 1
        first.move_to(5, 0.005)
        with pytest.raises(DeviceError, match=r'taken over by another test \(session 2, ours 1'):
            first.status()
        first.close()
        assert second.sample().stroke == pytest.approx(-0.002)
        # A bridge restarted within the second test re-sends the step the device last took:
        # a repeat under the new session, not a second move.
        third, _ = drivers(sim)
        third.connect()
        assert third.session == 3
        assert third.move_and_sample(2, -0.002).status.step == 2
        assert third.move_and_sample(3, -0.003).status.step == 3
        for d in (second, third):
            d.close()
    log = events(sim, 'move', 'repeat', 'stale', 'session')
    assert [(e['event'], e.get('step')) for e in log] == [
        ('session', None), *[('move', n) for n in range(5)],
        ('session', None), *[('move', n) for n in range(3)], ('repeat', 2),
        ('stale', 5),
        ('session', None), ('repeat', 2), ('move', 3)]
    sessions = [e for e in log if e['event'] == 'session']
    assert [(e['session'], e['continues']) for e in sessions] == [(1, False), (2, False),
                                                                 (3, True)]
