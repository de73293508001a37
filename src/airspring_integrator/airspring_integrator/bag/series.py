"""A recorded test as time series: one row per committed step (command, reaction, pressures,
state), as the report, the comparison and `--resume` read it."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from airspring_core.states import TestState
from airspring_integrator.bag.reader import as_record


STATE_NONE = -1


@dataclasses.dataclass
class BagSeries:
    """One row per committed step of a recorded test; NaN (STATE_NONE for `state`) if missing.

    :ivar step: step index.
    :ivar t: virtual time of the step [s].
    :ivar stroke_command: commanded stroke [m].
    :ivar stroke: measured stroke [m].
    :ivar force: measured restoring force [N].
    :ivar pressure_setpoint: pressure set-point, gauge [Pa].
    :ivar pressure: measured pressure, gauge [Pa].
    :ivar state: TestStatus state reported for the step (last status with that step).
    :ivar parameters: the test parameters.
    :ivar complete: False when the bag was not closed cleanly.
    :ivar energy_error: the integrator's energy balance error after the step [1].
    :ivar tracking_error: the integrator's largest |commanded - measured stroke| over the
        specimens at the step [m].
    """

    step: np.ndarray
    t: np.ndarray
    stroke_command: np.ndarray
    stroke: np.ndarray
    force: np.ndarray
    pressure_setpoint: np.ndarray
    pressure: np.ndarray
    state: np.ndarray
    parameters: dict
    complete: bool
    energy_error: np.ndarray = None
    tracking_error: np.ndarray = None

    def __len__(self) -> int:
        return len(self.step)


STATUS_RUNNING, STATUS_PAUSED, STATUS_HOLDING, STATUS_DONE = (
    TestState.RUNNING, TestState.PAUSED, TestState.HOLDING, TestState.DONE)


@dataclasses.dataclass
class _StatusReaction:
    """A reaction rebuilt from a status: step, measured stroke unknown (NaN), force [N]."""

    step: int
    stroke: float
    force: float


def _finite(msg) -> bool:
    return all(math.isfinite(getattr(msg, f)) for f in ('stroke', 'force', 'pressure_gauge',
                                                         'time') if hasattr(msg, f))


def _first_by_step(messages: list) -> dict:
    """step -> first finite message of that step: the one the integrator used (it ignores
    non-finite values and later duplicates, see loop.PseudoDynamicLoop)."""
    out: dict = {}
    for _, msg in messages:
        if _finite(msg):
            out.setdefault(int(msg.step), msg)
    return out


def reported_statuses(statuses) -> dict:
    """step -> the first status of the integrator that reports the step committed (running,
    paused, holding or done at that step): it carries the force used and the step's energy
    and tracking errors."""
    reported: dict = {}
    for _, msg in statuses:
        if int(msg.state) in (STATUS_RUNNING, STATUS_PAUSED, STATUS_HOLDING, STATUS_DONE):
            reported.setdefault(int(msg.step), msg)
    return reported


def quality_columns(statuses, steps) -> dict:
    """``energy_error`` [1] and ``tracking_error`` [m] per step of `steps`, as the integrator's
    status reported them (NaN where none did, or in a bag recorded before the fields)."""
    reported = reported_statuses(statuses)
    return {name: np.array([getattr(reported[n], name, math.nan) if n in reported
                            else math.nan for n in steps], dtype=float)
            for name in ('energy_error', 'tracking_error')}


def bag_series(path) -> BagSeries:
    """The committed steps of a recorded test as arrays, plus its parameters.

    A step is committed when both its displacement command and its reaction are in the bag and,
    if the bag holds status messages, the integrator has reported it (status step >= it), so a
    step cut off by a crash is left out. `path` may also be the bag's BagRecord (read_bag).
    """
    record = as_record(path)
    commands = _first_by_step(record.topic('displacement_command'))
    reactions = _first_by_step(record.topic('reaction'))
    setpoints = _first_by_step(record.topic('pressure_setpoint'))
    pressures = _first_by_step(record.topic('pressure'))
    statuses = record.topic('status')
    state: dict = {}
    for _, msg in statuses:
        state[int(msg.step)] = int(msg.state)  # the last status of a step wins
    reported = reported_statuses(statuses)  # step -> status that reported it committed
    # The recorder may receive a stranger's duplicate of a step before the rig's own reaction
    # (DDS orders one writer's messages, not several writers'): where the integrator's status
    # reports the force it committed, the reaction is the one that carries that force.
    for _, msg in record.topic('reaction'):
        n = int(msg.step)
        if n in reported and _finite(msg) and msg.force == reported[n].force:
            reactions[n] = msg
    # A reaction the recorder missed (a rig restarted before the recorder discovered it) is
    # taken from the integrator's status of that step: the force it committed.
    for n, msg in reported.items():
        if n not in reactions and n in commands and math.isfinite(msg.force):
            reactions[n] = _StatusReaction(msg.step, math.nan, msg.force)
    steps = sorted(set(commands) & set(reactions))
    if statuses:
        last = max(state)
        steps = [n for n in steps if n <= last]

    def column(table: dict, field: str) -> np.ndarray:
        return np.array([getattr(table[n], field) if n in table else math.nan for n in steps],
                        dtype=float)

    return BagSeries(
        step=np.array(steps, dtype=np.int64),
        t=column(commands, 'time'),
        stroke_command=column(commands, 'stroke'),
        stroke=column(reactions, 'stroke'),
        force=column(reactions, 'force'),
        pressure_setpoint=column(setpoints, 'pressure_gauge'),
        pressure=column(pressures, 'pressure_gauge'),
        state=np.array([state.get(n, STATE_NONE) for n in steps], dtype=np.int64),
        parameters=record.parameters,
        complete=record.complete,
        **quality_columns(statuses, steps),
    )
