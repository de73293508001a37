"""The bellows with its own air in the graph of real processes: why the paper controls pressure.

`airspring run` of the 10 kN step case (`paper-step-10kN`) on the simulated rig with
specimen_gas=state: the air in the bellows node is a state (mass, temperature, wall heat transfer,
tau = 5 s), the actuator moves at a real rig's 1 mm/s and each step is held 2 s of lab time
before the load cell is read (lab time is virtual: a run takes seconds of wall time).

- regulator=off (closed bellows): ~10 min of lab time, the air exchanges heat with the wall
  throughout, and the response follows the isothermal numerical solution.
- regulator=valve (the ISO 6358 valve in the bellows node, set-point = the integrator's adiabatic
  gas-law pressure, gamma 1.4 on absolute pressure): the adiabatic numerical solution.
- a too-slow valve (small C): the pressure does not settle within max_settle_time, the step is
  held uncommitted, and the bag says so.

The numerical solutions are `airspring simulate` of the same case with gamma 1.0 and 1.4, the
same geometry, stiffness source and first tangent (the ideal gas-law spring, no specimen).
"""

import json
import signal
import subprocess

import pytest
from airspring_msgs.msg import TestStatus

from airspring_core import topology
from airspring_core.experiment import Experiment
from airspring_integrator import config
from airspring_integrator.bag import read_bag
from airspring_integrator.processes import executable

CASE = 'paper-step-10kN'
STEPS = 200
AIRSPRING = str(executable('airspring_integrator', 'airspring'))


def _k0() -> float:
    """The adiabatic tangent at u0, the first tangent of every run (the runs' own `k_initial`)."""
    params = config.test_parameters(CASE, extra={'p_ambient': 101325.0, 'gamma': 1.4})
    return float(Experiment(params).spring.stiffness(0.0))


def sets(gamma=1.4, **extra):
    values = {'p_ambient': 101325.0, 'gamma': gamma, 'stiffness_source': 'measured',
              'k_initial': _k0(), **extra}
    return [arg for k, v in values.items() for arg in ('--set', f'{k}={v}')]


GAS = {'specimen_gas': 'state', 'thermal_time_constant': 5.0, 'rate_limit': 0.001,
       'hold_time': 2.0}
VALVE = {**GAS, 'regulator': 'valve', 'tolerance': 100.0, 'valve_deadband': 50.0}


def airspring(*args, cwd, timeout=240):
    out = subprocess.run([AIRSPRING, *args], capture_output=True, text=True, timeout=timeout,
                         cwd=cwd)
    return out


@pytest.fixture(scope='module')
def runs(tmp_path_factory):
    cwd = tmp_path_factory.mktemp('gas')
    out = {}
    for name, args in (('isothermal', ('simulate', *sets(gamma=1.0))),
                       ('adiabatic', ('simulate', *sets())),
                       ('off', ('run', *sets(**GAS, regulator='off'))),
                       ('on', ('run', *sets(**VALVE)))):
        res = airspring(*args, '--case', CASE, '--json', cwd=cwd)
        assert res.returncode == 0, res.stderr
        out[name] = json.loads(res.stdout)
    for name, f in out.items():
        print(f"{name:>10}: peak {f['peak_displacement'] * 1e3:.3f} mm, "
              f"period {f['period'] * 1e3:.3f} ms")
    out['cwd'] = cwd
    return out


def _dev(a, b, key):
    return a[key] / b[key] - 1.0


def test_controller_off_at_rig_speed_follows_the_isothermal_solution(runs):
    off, iso, adi = runs['off'], runs['isothermal'], runs['adiabatic']
    assert off['steps'] == STEPS and off['final_state'] == 'DONE'
    # the references differ: adiabatic air is stiffer
    assert adi['peak_displacement'] < 0.85 * iso['peak_displacement']
    for key, near in (('peak_displacement', 0.03), ('period', 0.01)):
        assert abs(_dev(off, iso, key)) < near, key
        assert abs(_dev(off, iso, key)) < 0.15 * abs(_dev(off, adi, key)), key


def test_controller_on_gives_the_adiabatic_solution_within_one_percent(runs):
    on, adi = runs['on'], runs['adiabatic']
    assert on['steps'] == STEPS and on['final_state'] == 'DONE'
    for key in ('peak_displacement', 'period'):
        assert abs(_dev(on, adi, key)) < 0.01, key


def test_the_bag_holds_the_bellows_pressure_relayed_by_the_controller(runs):
    record = read_bag(runs['cwd'] / runs['on']['bag'])
    relayed = [(int(m.step), m.pressure_gauge, m.settled) for _, m in
               record.topic(topology.PRESSURE)]
    measured = [(int(m.step), m.pressure_gauge, m.settled) for _, m in
                record.topic(topology.SPECIMEN_PRESSURE)]
    assert relayed == measured and len(relayed) == STEPS + 1
    assert all(settled for _, _, settled in relayed)
    setpoints = {int(m.step): m.pressure_gauge for _, m in
                 record.topic(topology.SPECIMEN_PRESSURE_SETPOINT)}
    # each measured pressure is within the valve's settled band (100 Pa) of its set-point
    assert max(abs(p - setpoints[s]) for s, p, _ in relayed) <= 100.0
    assert record.parameters['regulator'] == 'valve'


def test_a_too_slow_valve_holds_the_step_uncommitted_and_the_bag_says_so(tmp_path):
    run = subprocess.Popen([AIRSPRING, 'run', '--case', CASE, *sets(
        **VALVE, valve_sonic_conductance=1e-11, max_settle_time=0.5), '--bag', 'slow'],
        cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines = []
    try:
        for line in run.stderr:
            lines.append(line)
            if line.startswith('HOLDING'):
                break
        run.send_signal(signal.SIGINT)  # the operator ends the held test
        rest = run.communicate(timeout=120)[1]
    finally:
        if run.poll() is None:
            run.kill()
    held = [line for line in lines if line.startswith('HOLDING')]
    assert held, ''.join(lines) + rest
    assert run.returncode == 130
    record = read_bag(tmp_path / 'slow')
    events = [m for _, m in record.topic(topology.LIMIT_EVENT) if m.limit == 'pressure_settle']
    assert len(events) == 1
    ev = events[0]
    n = int(ev.step)
    assert 1 <= n <= 10 and ev.node == 'integrator'
    assert ev.reason.startswith(f'pressure not settled at step {n}: ')
    assert 'max_settle_time = 0.5 s' in ev.reason and 'not committed' in ev.reason
    assert abs(ev.threshold - ev.value) > 100.0  # set-point minus pressure: out of the band
    pressures = {int(m.step): m for _, m in record.topic(topology.PRESSURE)}
    assert not pressures[n].settled and all(pressures[s].settled for s in range(n))
    assert pressures[n].pressure_gauge == ev.value
    status = [m for _, m in record.topic(topology.STATUS)]
    holding = [m for m in status if m.state == TestStatus.STATE_HOLDING]
    # (under load a watchdog hold of a slow start can come first: another reason)
    assert any(m.reason == ev.reason for m in holding), [m.reason for m in holding]
    # committed steps end at n - 1: no status reports step n, and nothing after it was commanded
    assert max(int(m.step) for m in status) == n - 1
    assert max(int(m.step) for _, m in record.topic(topology.DISPLACEMENT_COMMAND)) == n


@pytest.mark.parametrize('extra, message', [
    ({'regulator': 'valve'}, 'regulator=valve acts on the bellows\' own air: it needs '
     'specimen_gas=state, got specimen_gas=imposed'),
    ({'specimen_gas': 'state', 'p_ambient': 0.0, 'regulator': 'off'},
     'specimen_gas=state needs p_ambient > 0 Pa'),
    ({'specimen_gas': 'state'}, 'specimen_gas=state needs regulator=valve or regulator=off'),
    ({**VALVE, 'valve_deadband': 200.0}, 'valve_deadband must be below tolerance = 100.0 Pa, '
     'got 200.0 Pa'),
])
def test_a_regulator_and_gas_that_cannot_act_on_one_air_volume_are_refused(tmp_path, extra,
                                                                            message):
    out = airspring('run', '--case', CASE, *sets(**extra), cwd=tmp_path)
    assert out.returncode == 2
    assert out.stderr.count('\n') == 1 and message in out.stderr, out.stderr
    assert not (tmp_path / 'runs').exists()


def test_compare_plots_the_pair_with_both_numerical_solutions_and_gives_their_figures(runs):
    cwd = runs['cwd']
    out = airspring('compare', runs['off']['bag'], str(cwd / runs['on']['bag']).rsplit('/', 1)[0],
                    '--simulate', f'{CASE}:gamma=1.0', '--simulate', f'{CASE}:gamma=1.4',
                    *sets(), '--reference', '3', '--label', 'off', '--label', 'on',
                    '--plot', 'pair.png', '--json', cwd=cwd)
    assert out.returncode == 0, out.stderr
    figs = json.loads(out.stdout)
    assert figs['reference'] == f'Newmark {CASE} (gamma=1.4)'
    by = {f['label']: f for f in figs['curves']}
    assert list(by) == ['off', 'on', f'Newmark {CASE} (gamma=1.0)', f'Newmark {CASE} (gamma=1.4)']
    # the bags' figures are the runs' own, the numerical ones `airspring simulate`'s
    for label, name in (('off', 'off'), ('on', 'on'), (f'Newmark {CASE} (gamma=1.0)', 'isothermal'),
                        (f'Newmark {CASE} (gamma=1.4)', 'adiabatic')):
        for key in ('peak_displacement', 'period', 'steps'):
            assert by[label][key] == pytest.approx(runs[name][key], rel=1e-12), (label, key)
    adi = by[f'Newmark {CASE} (gamma=1.4)']
    assert adi['peak_displacement_deviation'] == 0.0 and adi['max_stroke_difference'] == 0.0
    assert by['on']['peak_displacement_deviation'] == pytest.approx(
        _dev(runs['on'], runs['adiabatic'], 'peak_displacement'), rel=1e-9)
    assert by['on']['max_stroke_difference_relative'] < 0.01  # the whole trajectory, not a peak
    assert by['off']['max_stroke_difference_relative'] > 0.5
    assert (cwd / 'pair.png').stat().st_size > 10_000


def test_compare_refuses_a_path_that_holds_no_bag(tmp_path):
    out = airspring('compare', str(tmp_path), cwd=tmp_path)
    assert out.returncode == 2
    assert out.stderr == f'airspring: error: {tmp_path} is neither a bag nor a run directory ' \
        'holding one\n'
