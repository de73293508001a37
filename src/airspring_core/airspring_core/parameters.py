"""Parameter tables: name, default, unit, meaning and range of every test parameter (no ROS).

One table feeds the `airspring --set KEY=VALUE` command line, the case files and the ROS parameter
declarations of the nodes (`ros_params.declare`), so a name, unit or range is written once.
"""

import math
from dataclasses import dataclass
from typing import Any, Mapping, Optional, Sequence

from airspring_core import auth, interlock
from airspring_core.registry import RegistryNames
from airspring_core.rig.valve import DEFAULTS as VALVE
from airspring_core.schemes import SCHEMES
from airspring_core.roads import ISO8608_CLASSES, ROAD_DEFAULTS, ROAD_KINDS
from airspring_core.specimens.bellows import DEFAULTS as SPRING_DEFAULTS, MODELS
from airspring_core.specimens.gas import THERMAL_TIME_CONSTANT_DEFAULT
from airspring_core.structures import (CORNER_PARAMS, CORNERS, FULL_CAR_DEFAULTS,
                                       QUARTER_CAR_DEFAULTS)

REGULATORS = ('ideal', 'valve', 'off')


@dataclass(frozen=True)
class Param:
    """One node parameter: default value, unit, meaning and allowed range."""

    name: str
    default: Any
    unit: str
    description: str
    low: Optional[float] = None
    high: Optional[float] = None
    read_only: bool = True
    choices: Optional[Sequence[str]] = None

    def check(self, value: Any) -> Any:
        """Return `value` if allowed, else raise ValueError naming parameter, value and unit."""
        unit = f' {self.unit}' if self.unit else ''
        if isinstance(self.default, bool):
            if not isinstance(value, bool):
                raise ValueError(f'{self.name} must be true or false, got {value!r}')
            return value
        if isinstance(self.default, (int, float)):
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f'{self.name} must be a number{unit}, got {value!r}')
            if isinstance(self.default, float):
                value = float(value)
            if not math.isfinite(value):
                raise ValueError(f'{self.name} must be finite, got {value}{unit}')
            if self.low is not None and value < self.low:
                raise ValueError(f'{self.name} must be >= {self.low}{unit}, got {value}{unit}')
            if self.high is not None and value > self.high:
                raise ValueError(f'{self.name} must be <= {self.high}{unit}, got {value}{unit}')
            return value
        if not isinstance(value, str):
            raise ValueError(f'{self.name} must be text, got {value!r}')
        if self.choices is not None and value not in self.choices:
            raise ValueError(f'{self.name} must be one of {", ".join(self.choices)}, '
                             f'got {value!r}')
        return value

    def parse(self, text: str) -> Any:
        """Convert the text of `--set name=text` to this parameter's type and check it."""
        if isinstance(self.default, bool):
            low = text.strip().lower()
            if low not in ('true', 'false', '1', '0', 'yes', 'no'):
                raise ValueError(f'{self.name} must be true or false, got {text!r}')
            return self.check(low in ('true', '1', 'yes'))
        if isinstance(self.default, (int, float)):
            try:
                value = int(text) if isinstance(self.default, int) else float(text)
            except ValueError:
                unit = f' [{self.unit}]' if self.unit else ''
                kind = 'an integer' if isinstance(self.default, int) else 'a number'
                raise ValueError(f'{self.name} must be {kind}{unit}, got {text!r}') from None
            return self.check(value)
        return self.check(text)


def table_by_name(*tables: Sequence[Param]) -> dict:
    """Merge parameter tables into name -> Param (a name may appear in one table only)."""
    out = {}
    for table in tables:
        for p in table:
            if p.name in out:
                raise ValueError(f'parameter {p.name} is declared twice')
            out[p.name] = p
    return out


def pick(table: Sequence[Param], *names: str) -> tuple:
    """The parameters of `table` with the given names, in that order."""
    by_name = {p.name: p for p in table}
    return tuple(by_name[n] for n in names)


def resolve(table: Mapping[str, Param], values: Mapping[str, Any]) -> dict:
    """Defaults of `table` overridden by `values`, every value checked; unknown names refused."""
    unknown = sorted(set(values) - set(table))
    if unknown:
        raise ValueError(f'unknown parameter {unknown[0]!r} (known: {", ".join(sorted(table))})')
    return {name: p.check(values.get(name, p.default)) for name, p in table.items()}


SPRING_PARAMETERS = (
    Param('model', SPRING_DEFAULTS['model'], '', 'spring model: membrane (the paper\'s closed '
          'form, consistent signs), membrane_exact (the same mode integrated exactly), arc '
          '(circular-arc meridian of constant length), membrane_as_printed, table, linear, or '
          'another model registered in airspring_core.specimens.SPECIMENS',
          choices=MODELS),  # a live view of the registry
    Param('meridian_radius', SPRING_DEFAULTS['meridian_radius'], 'm',
          'meridian radius r of the toroidal bellows', low=1e-6),
    Param('ring_radius', SPRING_DEFAULTS['ring_radius'], 'm',
          'ring radius R of the toroidal bellows (axis to meridian centre)', low=1e-6),
    Param('p0_gauge', SPRING_DEFAULTS['p0_gauge'], 'Pa',
          'initial bellows pressure at zero stroke, gauge', low=-101325.0),
    Param('p_ambient', SPRING_DEFAULTS['p_ambient'], 'Pa',
          'ambient pressure, absolute; 0 applies the gas law to gauge pressure', low=0.0),
    Param('v0', SPRING_DEFAULTS['v0'], 'm^3',
          'chamber volume at zero stroke; 0 = the geometric volume of the model', low=0.0),
    Param('gamma', SPRING_DEFAULTS['gamma'], '1',
          'polytropic exponent n of p V^n = const (1 isothermal, 1.3 adiabatic)', low=1.0),
    Param('stiffness', SPRING_DEFAULTS['stiffness'], 'N/m', 'stiffness of the linear model',
          low=0.0),
    Param('table', SPRING_DEFAULTS['table'], '', 'CSV volume/force table for model table'),
    Param('include_shell', SPRING_DEFAULTS['include_shell'], '',
          'add the shell structural stiffness in parallel (membrane, membrane_exact, arc, '
          'membrane_as_printed)'),
)

# The simulated bellows' air (bellows node).
GAS_PARAMETERS = (
    Param('specimen_gas', 'imposed', '', 'simulated bellows: imposed (the force uses the '
          'regulator\'s pressure) or state (the air is a state of the bellows: mass and '
          'temperature, wall heat transfer, the gas law on absolute pressure)',
          choices=('imposed', 'state')),
    Param('thermal_time_constant', THERMAL_TIME_CONSTANT_DEFAULT, 's', 'specimen_gas=state: '
          'time constant of the wall heat transfer (Newton\'s law)', low=1e-3, high=1e6),
)

# The test's safety limits, checked by the integrator before it sends a command and again by
# every node that can move something (airspring_core.interlock), and the file of the test's id and
# secret that authenticates its commands (airspring_core.auth).
SAFETY_PARAMETERS = (
    Param('max_stroke', 0.1, 'm', 'safety limit: largest stroke commanded (compression or '
          'extension)', low=0.0),
    Param('max_stroke_increment', 0.01, 'm', 'safety limit: largest stroke change in one step',
          low=0.0),
    Param('max_force', 50000.0, 'N', 'safety limit: largest measured force magnitude (the '
          'paper\'s machine: 50 kN)', low=0.0),
    Param('max_pressure', 1.0e6, 'Pa', 'safety limit: largest pressure set-point, gauge (one '
          'below 0 trips it too)', low=0.0),
    Param('max_stroke_policy', 'abort', '', 'what max_stroke does when exceeded',
          choices=interlock.POLICIES),
    Param('max_stroke_increment_policy', 'abort', '', 'what max_stroke_increment does when '
          'exceeded', choices=interlock.POLICIES),
    Param('max_force_policy', 'abort', '', 'what max_force does when exceeded',
          choices=interlock.POLICIES),
    Param('max_pressure_policy', 'abort', '', 'what max_pressure does when exceeded',
          choices=interlock.POLICIES),
    Param(auth.PARAMETER, '', '', 'file holding the test id and secret that authenticate its '
          'commands (mode 0600; airspring run creates it); empty = no authentication'),
)

# The simulated test machine (rig node).
RIG_PARAMETERS = (
    Param('rate_limit', 0.05, 'm/s', 'actuator speed limit', low=1e-9),
    Param('settle_time', 0.05, 's', 'actuator settling time after a move', low=0.0),
    Param('time_scale', 0.0, 's/s', 'wall-clock seconds per simulated second of actuator moves '
          'and pressure settling (with specimen_gas=state: the valve\'s settling and hold_time; '
          '0 answers as fast as the graph allows)', low=0.0, high=10.0),
    Param('lvdt_resolution', 0.0, 'm', 'LVDT resolution (the paper\'s: 5e-6)', low=0.0),
    Param('lvdt_noise', 0.0, 'm', 'LVDT noise, standard deviation', low=0.0),
    Param('load_cell_noise', 0.0, 'N', 'load-cell noise, standard deviation', low=0.0),
    Param('load_cell_bias', 0.0, 'N', 'error injection: load-cell bias'),
    Param('load_cell_capacity', 50000.0, 'N', 'load-cell capacity (the paper\'s machine: 50 kN)',
          low=1e-9),
    Param('delay', 0.0, 's', 'error injection: extra wall-clock delay before each reaction',
          low=0.0, high=60.0),
    Param('undershoot', 0.0, '1', 'error injection: fraction of each move not done', low=0.0,
          high=0.99),
    Param('seed', 0, '', 'seed of the noise generator and of the ISO 8608 road', low=0),
    Param('hold_time', 0.0, 's', 'specimen_gas=state: lab time the stroke and pressure are '
          'held each step before the load cell is read (the valve keeps regulating)', low=0.0,
          high=3600.0),
)

# The simulated pressure regulator (pressure_controller node); it also takes p0_gauge and
# time_scale from the tables above.
REGULATOR_PARAMETERS = (
    Param('regulator', 'ideal', '', 'simulated regulator: ideal (first-order pressure, fast), '
          'valve (ISO 6358 valve with PI control on the bellows\' own air, needs '
          'specimen_gas=state) or off (bellows closed, no pressure control, needs '
          'specimen_gas=state)', choices=REGULATORS),
    Param('time_constant', 0.2, 's', 'first-order time constant of the pressure response',
          low=1e-6),
    Param('tolerance', 1.0, 'Pa', 'settled band around the set-point', low=1e-9),
    Param('max_settle_time', 10.0, 's', 'report unsettled after this long', low=1e-6),
    Param('max_pressure_gauge', 1.0e6, 'Pa', 'supply limit of the regulator, gauge', low=1.0),
    Param('start_pressure_gauge', -1.0, 'Pa', 'bellows pressure when the regulator starts, '
          'gauge; -1 = p0_gauge (a resumed test starts where the bellows was left)',
          low=-101325.0),
    Param('valve_sonic_conductance', VALVE['sonic_conductance'], 'm^3/(s Pa)',
          'regulator=valve: ISO 6358 sonic conductance C of each path, fully open', low=1e-15,
          high=1e-5),
    Param('valve_critical_pressure_ratio', VALVE['critical_pressure_ratio'], '1',
          'regulator=valve: ISO 6358 critical pressure ratio b', low=0.0, high=0.99),
    Param('valve_supply_pressure_gauge', VALVE['supply_pressure_gauge'], 'Pa',
          'regulator=valve: supply pressure, gauge', low=1.0, high=1e7),
    Param('valve_proportional_band', VALVE['proportional_band'], 'Pa',
          'regulator=valve: pressure error at which the valve is fully open (PI gain 1/band)',
          low=1e-3),
    Param('valve_integral_time', VALVE['integral_time'], 's',
          'regulator=valve: integral time of the PI controller', low=1e-6),
    Param('valve_deadband', 0.5, 'Pa', 'regulator=valve: the valve stays closed while '
          '|error| <= deadband; must be below tolerance', low=0.0),
    Param('valve_settle_window', VALVE['settle_window'], 's', 'regulator=valve: the error must '
          'stay within tolerance this long to count as settled', low=0.0, high=60.0),
    Param('valve_control_period', VALVE['control_period'], 's',
          'regulator=valve: sampling period of the PI controller', low=1e-5, high=1.0),
)

#: regulator=valve: the node parameter of each ValveRegulator argument.
VALVE_ARGUMENTS = {
    'sonic_conductance': 'valve_sonic_conductance',
    'critical_pressure_ratio': 'valve_critical_pressure_ratio',
    'supply_pressure_gauge': 'valve_supply_pressure_gauge',
    'proportional_band': 'valve_proportional_band',
    'integral_time': 'valve_integral_time',
    'deadband': 'valve_deadband',
    'tolerance': 'tolerance',
    'settle_window': 'valve_settle_window',
    'max_settle_time': 'max_settle_time',
    'control_period': 'valve_control_period',
}


def check_gas(cfg: Mapping) -> None:
    """Refuse a regulator and specimen_gas that cannot act on one air volume (ValueError).

    `cfg` holds whichever of the names a node declares (regulator, specimen_gas, p_ambient,
    valve_deadband, tolerance); the checks apply to the names present.
    """
    reg, gas = cfg.get('regulator'), cfg.get('specimen_gas')
    if reg in ('valve', 'off') and gas == 'imposed':
        raise ValueError(f'regulator={reg} acts on the bellows\' own air: it needs '
                         'specimen_gas=state, got specimen_gas=imposed')
    if reg == 'ideal' and gas == 'state':
        raise ValueError('specimen_gas=state needs regulator=valve or regulator=off (the ideal '
                         'regulator imposes the pressure), got regulator=ideal')
    if gas == 'state' and cfg.get('p_ambient', 1.0) <= 0.0:
        raise ValueError('specimen_gas=state needs p_ambient > 0 Pa (the air obeys the gas law '
                         f'on absolute pressure), got p_ambient={cfg["p_ambient"]} Pa')
    if reg == 'valve' and 'valve_deadband' in cfg and 'tolerance' in cfg \
            and cfg['valve_deadband'] >= cfg['tolerance']:
        raise ValueError(f'valve_deadband must be below tolerance = {cfg["tolerance"]} Pa, got '
                         f'{cfg["valve_deadband"]} Pa')


def valve_arguments(cfg: Mapping) -> dict:
    """The ValveRegulator keyword arguments of a node's parameters."""
    return {arg: cfg[name] for arg, name in VALVE_ARGUMENTS.items()}

# The lifecycle of the rig-side nodes, sim and hardware alike.
LIFECYCLE_PARAMETERS = (
    Param('autostart_lifecycle', True, '', 'the rig-side nodes (sim and hardware) configure and '
          'activate themselves at start (no lifecycle manager needed; with the test\'s secret a '
          'node that does not is activated by `airspring operator activate` only)'),
    Param('autostart_held', False, '', 'with autostart_lifecycle, configure only: the node stays '
          'inactive (held) until `airspring operator activate` releases it (`airspring run` '
          'sets it when it restarts a node that had been deactivated during the test)'),
)

# The hardware bridge (airspring_hw_bridge rig and pressure_controller): where the devices are and
# how they are talked to. Names with a dot are ordinary ROS parameter names.
HW_PARAMETERS = (
    Param('hw.driver', 'modbus', '', 'device driver (airspring_hw_bridge.drivers.DRIVERS)',
          choices=('modbus',)),
    Param('hw.host', '127.0.0.1', '', 'address of the devices (a map entry may name its own)'),
    Param('hw.port', 502, '', 'TCP port of the devices (a map entry may name its own)', low=1,
          high=65535),
    Param('hw.map', '', '', 'register map YAML (docs/hardware.md); empty = the packaged '
          'default map'),
    Param('hw.timeout', 0.5, 's', 'response timeout of one request', low=1e-3, high=60.0),
    Param('hw.connect_timeout', 5.0, 's', 'autostart: keep trying to connect this long before '
          'the node gives up (exit code 1)', low=0.0),
    Param('hw.poll_period', 0.001, 's', 'polling period while a device finishes a step',
          low=0.0, high=1.0),
    Param('hw.heartbeat_period', 0.5, 's', 'status poll period while idle (detects a lost '
          'device between steps)', low=0.01, high=60.0),
    Param('hw.settle_timeout', 10.0, 's', 'a device must finish a move or set-point within this',
          low=1e-3),
    Param('hw.reconnect_timeout', 5.0, 's', 'give up (abort) when a lost connection has not '
          'come back within this', low=1e-3),
    Param('hw.backoff_max', 0.5, 's', 'longest wait between reconnection attempts (exponential '
          'back-off from 20 ms)', low=1e-3),
    Param('hw.stroke_tolerance', 5e-4, 'm', 'largest accepted difference between the measured '
          'and the commanded stroke (following error)', low=0.0),
    Param('hw.wait_for_pressure', True, '', 'rig: read the force only once the pressure of the '
          'same step has been measured'),
    Param('restarted', False, '', 'set by airspring run when it starts the node again after a '
          'crash: the rig\'s first command, even a step 0, is a move from the actuator\'s '
          'measured stroke, limited by max_stroke_increment'),
    *LIFECYCLE_PARAMETERS,
)

# The virtual structure and its integration scheme. The vehicle builders' defaults
# (airspring_core.structures) and the road's (airspring_core.roads) are the defaults here;
# `damping` (the suspension damper of every corner) and `seed` (the road realisation) are the
# test's and the rig's parameters of the same name.
STRUCTURE_KINDS = ('sdof', 'quarter_car', 'full_car')
SCHEME_NAMES = RegistryNames(SCHEMES)  # live: a scheme registered later is a choice too
UNSET = -1.0      # a per-corner parameter left at UNSET takes the unprefixed value

VEHICLE_PARAMETERS = (
    Param('structure', 'sdof', '', 'virtual structure: sdof (the paper\'s mass M on the '
          'spring), quarter_car (body and wheel, one spring), full_car (heave, pitch, roll and '
          'four wheels, a spring per corner)', choices=STRUCTURE_KINDS),
    Param('scheme', 'newmark', '', 'integration scheme: newmark (average acceleration with the '
          'tangent), alpha_os (alpha operator splitting), explicit_newmark (central difference), '
          'or another scheme registered in airspring_core.schemes.SCHEMES',
          choices=SCHEME_NAMES),
    Param('alpha', 0.0, '1', 'alpha of alpha_os, HHT convention (0: trapezoidal rule)',
          low=-1.0 / 3.0, high=0.0),
    Param('stability_hold_ratio', 0.95, '1', 'hold the test before a conditionally stable '
          'scheme (alpha_os, explicit_newmark) takes a step whose stability ratio (measured '
          'tangent against the bound) reaches this', low=1e-3, high=1.0),
    Param('max_energy_error', 1e-2, '1', 'limit of the test: largest |energy balance error| '
          'of a committed step (input work against kinetic, dissipated and restoring work, over '
          'the largest input work so far); the shipped cases peak at 7e-5', low=0.0),
    Param('max_energy_error_policy', 'hold', '', 'what max_energy_error does when exceeded',
          choices=interlock.POLICIES),
    Param('level_springs', False, '', 'vehicles: set each corner\'s p0_gauge so that its spring '
          'carries the corner\'s static load at u0 (what a levelling valve does)'),
    Param('sprung_mass', QUARTER_CAR_DEFAULTS['sprung_mass'], 'kg',
          'quarter car: sprung (body) mass of the corner', low=1e-9),
    Param('unsprung_mass', QUARTER_CAR_DEFAULTS['unsprung_mass'], 'kg',
          'unsprung mass of a corner (wheel, hub, brake, half the link masses)', low=1e-9),
    Param('tyre_stiffness', QUARTER_CAR_DEFAULTS['tyre_stiffness'], 'N/m',
          'vertical tyre stiffness of a corner', low=1e-9),
    Param('tyre_damping', QUARTER_CAR_DEFAULTS['tyre_damping'], 'N s/m',
          'vertical tyre damping of a corner', low=0.0),
    Param('body_mass', FULL_CAR_DEFAULTS['body_mass'], 'kg', 'full car: sprung mass', low=1e-9),
    Param('pitch_inertia', FULL_CAR_DEFAULTS['pitch_inertia'], 'kg m^2',
          'full car: pitch moment of inertia of the body about its centre of gravity', low=1e-9),
    Param('roll_inertia', FULL_CAR_DEFAULTS['roll_inertia'], 'kg m^2',
          'full car: roll moment of inertia of the body about its centre of gravity', low=1e-9),
    Param('cg_to_front_axle', FULL_CAR_DEFAULTS['cg_to_front_axle'], 'm',
          'full car: distance from the centre of gravity to the front axle', low=1e-9),
    Param('cg_to_rear_axle', FULL_CAR_DEFAULTS['cg_to_rear_axle'], 'm',
          'full car: distance from the centre of gravity to the rear axle', low=1e-9),
    Param('track_front', FULL_CAR_DEFAULTS['track_front'], 'm', 'full car: front track width',
          low=1e-9),
    Param('track_rear', FULL_CAR_DEFAULTS['track_rear'], 'm', 'full car: rear track width',
          low=1e-9),
    Param('anti_roll_front', FULL_CAR_DEFAULTS['anti_roll_front'], 'N/m',
          'full car: front anti-roll bar rate on the left-right stroke difference', low=0.0),
    Param('anti_roll_rear', FULL_CAR_DEFAULTS['anti_roll_rear'], 'N/m',
          'full car: rear anti-roll bar rate on the left-right stroke difference', low=0.0),
) + tuple(
    Param(f'{corner}.{name}', UNSET, unit, f'full car, corner {corner}: {name} '
          f'({UNSET:g} = the unprefixed {name})', low=UNSET)
    for corner in CORNERS for name, unit, _ in CORNER_PARAMS)

ROAD_PARAMETERS = (
    Param('road', ROAD_DEFAULTS['road'], '', 'road input of a vehicle: flat, iso8608 (a random '
          'road of road_class), sine, bump, profile (CSV)', choices=ROAD_KINDS),
    Param('speed', ROAD_DEFAULTS['speed'], 'm/s', 'driving speed', low=1e-9),
    Param('road_class', ROAD_DEFAULTS['road_class'], '', 'ISO 8608 road class',
          choices=tuple(ISO8608_CLASSES)),
    Param('road_waviness', ROAD_DEFAULTS['road_waviness'], '1', 'ISO 8608 waviness w',
          low=1e-9),
    Param('road_n_min', ROAD_DEFAULTS['road_n_min'], 'cycles/m', 'ISO 8608 band: lowest '
          'spatial frequency', low=1e-9),
    Param('road_n_max', ROAD_DEFAULTS['road_n_max'], 'cycles/m', 'ISO 8608 band: highest '
          'spatial frequency', low=1e-9),
    Param('road_length', ROAD_DEFAULTS['road_length'], 'm', 'ISO 8608: length after which the '
          'realisation repeats', low=1e-9),
    Param('road_amplitude', ROAD_DEFAULTS['road_amplitude'], 'm', 'sine road: amplitude',
          low=0.0),
    Param('road_frequency', ROAD_DEFAULTS['road_frequency'], 'Hz', 'sine road: frequency a '
          'wheel sees', low=1e-9),
    Param('bump_height', ROAD_DEFAULTS['bump_height'], 'm', 'bump road: height of the cosine '
          'bump', low=0.0),
    Param('bump_length', ROAD_DEFAULTS['bump_length'], 'm', 'bump road: length of the bump',
          low=1e-9),
    Param('bump_start', ROAD_DEFAULTS['bump_start'], 'm', 'bump road: distance of the bump '
          'ahead of the rear axle at t = 0'),
    Param('road_profile', ROAD_DEFAULTS['road_profile'], '', 'profile road: CSV of distance '
          '[m], left and (optionally) right elevation [m]'),
)
