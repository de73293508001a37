"""The simulated test machine: actuator, LVDT and load cell, with error injection (no ROS).

Like OpenFresco's simulated controls, the rig can inject errors, all off by default: a delay
before the reaction is reported, measurement noise, a load-cell bias and an actuator undershoot.
Random numbers come from a seeded generator, so a noisy run is reproducible.
"""

import math
from dataclasses import dataclass

import numpy as np

from airspring_rig_sim import _checks


@dataclass
class Hold:
    """Where the actuator holds for one command: true stroke [m] and time to get there [s]."""

    stroke: float
    move_time: float


class Actuator:
    """Moves to the commanded stroke at a limited rate, settles, holds.

    :param rate_limit: largest actuator speed [m/s], > 0
    :param settle_time: time to settle after the move [s], >= 0
    :param undershoot: error injection, fraction of the move not done (0 = exact) [-]
    :param stroke: initial stroke [m]
    """

    def __init__(self, rate_limit=0.05, settle_time=0.05, undershoot=0.0, stroke=0.0):
        self.rate_limit = _checks.positive('rate_limit', rate_limit, 'm/s')
        self.settle_time = _checks.non_negative('settle_time', settle_time, 's')
        self.undershoot = _checks.finite('undershoot', undershoot, '1')
        if not 0.0 <= self.undershoot < 1.0:
            raise ValueError(f'undershoot must be in [0, 1), got {self.undershoot}')
        self.stroke = _checks.finite('stroke', stroke, 'm')

    def move(self, target) -> Hold:
        target = _checks.finite('stroke', target, 'm')
        reached = self.stroke + (1.0 - self.undershoot) * (target - self.stroke)
        t = abs(reached - self.stroke) / self.rate_limit + self.settle_time
        self.stroke = reached
        return Hold(reached, t)


class Sensor:
    """A transducer: value + bias + Gaussian noise, quantized to `resolution`, clipped to range.

    :param noise: standard deviation of the noise [unit]
    :param bias: constant offset [unit]
    :param resolution: quantization step [unit]; 0 = none
    :param capacity: full-scale magnitude [unit]; readings beyond are saturated
    """

    def __init__(self, name, unit, noise=0.0, bias=0.0, resolution=0.0, capacity=math.inf,
                 rng=None):
        self.name = name
        self.unit = unit
        self.noise = _checks.non_negative(f'{name}_noise', noise, unit)
        self.bias = _checks.finite(f'{name}_bias', bias, unit)
        self.resolution = _checks.non_negative(f'{name}_resolution', resolution, unit)
        if not (capacity > 0.0):
            raise ValueError(f'{name}_capacity must be positive, got {capacity} {unit}')
        self.capacity = float(capacity)
        self.rng = rng if rng is not None else np.random.default_rng(0)

    def read(self, true_value: float) -> tuple:
        """(reading, saturated) for the true value."""
        x = float(true_value) + self.bias
        if self.noise > 0.0:
            x += self.noise * float(self.rng.standard_normal())
        if self.resolution > 0.0:
            x = self.resolution * round(x / self.resolution)
        saturated = abs(x) > self.capacity
        if saturated:
            x = math.copysign(self.capacity, x)
        return x, saturated
