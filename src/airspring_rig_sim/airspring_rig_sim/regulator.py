"""First-order electro-pneumatic pressure regulator (pure Python, no ROS).

The simulated regulator drives the bellows' gauge pressure towards the set-point as
p(t) = p_sp + (p_start - p_sp)·exp(-t/τ); it reports once the pressure is within `tolerance` of the
set-point, or after `max_settle_time` with settled = False.
"""

import math
from dataclasses import dataclass


@dataclass
class SettleResult:
    """Outcome of one set-point: measured gauge pressure [Pa], settled flag, settling time [s]."""

    pressure_gauge: float
    settled: bool
    settle_time: float


def _finite(name: str, value: float, unit: str) -> float:
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f'{name} must be finite, got {value} {unit}')
    return value


class FirstOrderRegulator:
    """A regulator with first-order pressure dynamics.

    :param time_constant: time constant τ of the pressure response [s], > 0
    :param tolerance: settled band around the set-point [Pa], > 0
    :param max_settle_time: give up waiting after this long [s], > 0
    :param initial_pressure_gauge: bellows pressure before the first set-point, gauge [Pa]
    :param max_pressure_gauge: regulator's supply limit, gauge [Pa]; set-points above it saturate
    """

    def __init__(self, time_constant: float = 0.2, tolerance: float = 1.0,
                 max_settle_time: float = 10.0, initial_pressure_gauge: float = 0.0,
                 max_pressure_gauge: float = 1.0e6):
        self.time_constant = _finite('time_constant', time_constant, 's')
        self.tolerance = _finite('tolerance', tolerance, 'Pa')
        self.max_settle_time = _finite('max_settle_time', max_settle_time, 's')
        self.max_pressure_gauge = _finite('max_pressure_gauge', max_pressure_gauge, 'Pa')
        for name, value, unit in (('time_constant', self.time_constant, 's'),
                                  ('tolerance', self.tolerance, 'Pa'),
                                  ('max_settle_time', self.max_settle_time, 's'),
                                  ('max_pressure_gauge', self.max_pressure_gauge, 'Pa')):
            if value <= 0.0:
                raise ValueError(f'{name} must be positive, got {value} {unit}')
        self.pressure_gauge = _finite('initial_pressure_gauge', initial_pressure_gauge, 'Pa')

    def settle(self, setpoint_gauge: float) -> SettleResult:
        """Drive the pressure to `setpoint_gauge` [Pa gauge] and return where it settled."""
        setpoint = _finite('pressure_gauge', setpoint_gauge, 'Pa')
        target = min(setpoint, self.max_pressure_gauge)
        error = abs(self.pressure_gauge - target)
        if error <= self.tolerance:
            t_settle = 0.0
        else:
            t_settle = self.time_constant * math.log(error / self.tolerance)
        t = min(t_settle, self.max_settle_time)
        p = target + (self.pressure_gauge - target) * math.exp(-t / self.time_constant)
        self.pressure_gauge = p
        settled = abs(p - setpoint) <= self.tolerance
        return SettleResult(pressure_gauge=p, settled=settled, settle_time=t)
