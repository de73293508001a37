"""The committed steps of a recorded test of k specimens as (steps, k) arrays (no rclpy).

A vehicle test records each specimen's topics in its namespace (/fl/displacement_command,
/fl/reaction, ...; topology.specimen_topic). A step is committed when every specimen's command
and reaction of it are in the bag and the integrator's status has reported it. The SDOF's one
specimen ('') is read by :func:`airspring_integrator.bag.series.bag_series`, whose columns become the
one column here.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Optional, Sequence, Tuple

import numpy as np

from airspring_core import topology
from airspring_core.loop import specimen_names
from airspring_core.states import TestState
from airspring_integrator.bag.reader import as_record
from airspring_integrator.bag.series import STATE_NONE, bag_series, quality_columns


@dataclasses.dataclass
class SpecimenSeries:
    """One row per committed step; per specimen one column (NaN where a value is missing).

    :ivar specimens: specimen names, in column order.
    :ivar step: step index (n,).
    :ivar t: virtual time [s] (n,).
    :ivar stroke_command: commanded stroke [m] (n, k).
    :ivar stroke: measured stroke [m] (n, k).
    :ivar force: measured force [N] (n, k).
    :ivar pressure_setpoint: set-point [Pa gauge] (n, k).
    :ivar pressure: measured pressure [Pa gauge] (n, k).
    :ivar state: TestStatus state reported for the step (n,).
    :ivar parameters: the test parameters.
    :ivar complete: False when the bag was not closed cleanly.
    :ivar energy_error: the integrator's energy balance error after the step [1] (n,).
    :ivar tracking_error: its largest |commanded - measured stroke| over the specimens [m] (n,).
    """

    specimens: Tuple[str, ...]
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

    def head(self, n: int) -> 'SpecimenSeries':
        """The first `n` rows."""
        return dataclasses.replace(self, **{
            f.name: getattr(self, f.name)[:n] for f in dataclasses.fields(self)
            if isinstance(getattr(self, f.name), np.ndarray)})


def _by_step(messages) -> dict:
    """step -> the first finite message of that step (the one the integrator used)."""
    out: dict = {}
    for _, msg in messages:
        values = [getattr(msg, f) for f in ('stroke', 'force', 'pressure_gauge', 'time')
                  if hasattr(msg, f)]
        if all(math.isfinite(v) for v in values):
            out.setdefault(int(msg.step), msg)
    return out


def missing_steps(record, specimens: Sequence[str] = ('',)) -> dict:
    """The steps the integrator committed whose command or reaction of a specimen the bag
    lacks: {specimen: [step, ...]}, only for the specimens that lack any; empty for a record
    that holds every committed step of every specimen.

    A step is committed when a status of it other than IDLE is in the bag: the integrator's
    status carries the last step it committed, whatever the state (a limit's HOLDING or
    ABORTED after a committed step carries that step; a force over its limit or an unsettled
    pressure leaves the step uncommitted, and the status carries the one before). Step 0 counts
    only when a later step does: before step 0 is answered, the statuses (the start's, an
    operator's pause, an abort) carry step 0 too. Topics are found as
    :meth:`BagRecord.topic` finds them, so the graph of one specimen run in a namespace
    (``__ns:=/cell2``) is checked as well (a vehicle's series, :func:`specimen_series`, are
    read from the root namespace only). `record` a BagRecord (:func:`as_record`); `specimens` as the test names
    them (('',): the SDOF's un-namespaced topics).
    """
    committed = {int(m.step) for _, m in record.topic(topology.STATUS)
                 if m.state != TestState.IDLE}
    if committed and max(committed) == 0:
        committed.clear()
    out = {}
    for s in specimens:
        held = [{int(m.step) for _, m in record.topic(topology.specimen_topic(s, n))}
                for n in (topology.DISPLACEMENT_COMMAND, topology.REACTION)]
        lacking = sorted(committed - set.intersection(*held))
        if lacking:
            out[s] = lacking
    return out


def before_missing(series: 'SpecimenSeries', missing: dict) -> 'SpecimenSeries':
    """The rows of `series` before the first step that `missing` (:func:`missing_steps`) names
    for any specimen: what can be replayed or resumed of a bag with holes. `series` itself
    when nothing is missing."""
    if not missing:
        return series
    first = min(int(steps[0]) for steps in missing.values())
    return series.head(int(np.searchsorted(series.step, first)))


def step_ranges(steps: Sequence[int]) -> str:
    """'3, 57-66' for [3, 57, 58, ..., 66]: sorted steps as ranges, for a message."""
    parts = []
    for n in steps:
        if parts and parts[-1][1] == n - 1:
            parts[-1][1] = n
        else:
            parts.append([n, n])
    return ', '.join(f'{a}' if a == b else f'{a}-{b}' for a, b in parts)


def specimen_series(path, specimens: Optional[Sequence[str]] = None) -> SpecimenSeries:
    """The committed steps of the test in bag `path` (or its BagRecord), every specimen a
    column.

    :param specimens: the specimen names; default: those of the bag's test parameters
        (loop.specimen_names).
    """
    record = as_record(path)  # read once
    if specimens is None:
        specimens = specimen_names(record.parameters or {})
    specimens = tuple(specimens)
    if specimens == ('',):
        rec = bag_series(record)

        def col(a):
            return np.asarray(a, dtype=float).reshape(-1, 1)
        return SpecimenSeries(specimens, rec.step, rec.t, col(rec.stroke_command),
                              col(rec.stroke), col(rec.force), col(rec.pressure_setpoint),
                              col(rec.pressure), rec.state, rec.parameters, rec.complete,
                              rec.energy_error, rec.tracking_error)
    topic = topology.specimen_topic
    tables = {}
    for s in specimens:
        names = {name: topic(s, name) for name in (
            topology.DISPLACEMENT_COMMAND, topology.REACTION, topology.PRESSURE_SETPOINT,
            topology.PRESSURE)}
        if '/' + names[topology.DISPLACEMENT_COMMAND] not in record.topics:
            raise ValueError(f'bag {record.path} holds no '
                             f'/{names[topology.DISPLACEMENT_COMMAND]}: it is not a record of '
                             f'specimen {s}')
        tables[s] = {name: _by_step(record.topics.get('/' + full, []))
                     for name, full in names.items()}
    state: dict = {}
    statuses = record.topics.get('/' + topology.STATUS, [])
    for _, msg in statuses:
        state[int(msg.step)] = int(msg.state)
    steps = set.intersection(*(set(tables[s][topology.DISPLACEMENT_COMMAND])
                               & set(tables[s][topology.REACTION]) for s in specimens))
    steps = sorted(steps)
    if state:
        last = max(state)
        steps = [n for n in steps if n <= last]

    def column(name: str, field: str) -> np.ndarray:
        return np.array([[getattr(tables[s][name][n], field) if n in tables[s][name]
                          else math.nan for s in specimens] for n in steps],
                        dtype=float).reshape(len(steps), len(specimens))

    first = tables[specimens[0]][topology.DISPLACEMENT_COMMAND]
    return SpecimenSeries(
        specimens=specimens,
        step=np.array(steps, dtype=np.int64),
        t=np.array([first[n].time for n in steps], dtype=float),
        stroke_command=column(topology.DISPLACEMENT_COMMAND, 'stroke'),
        stroke=column(topology.REACTION, 'stroke'),
        force=column(topology.REACTION, 'force'),
        pressure_setpoint=column(topology.PRESSURE_SETPOINT, 'pressure_gauge'),
        pressure=column(topology.PRESSURE, 'pressure_gauge'),
        state=np.array([state.get(n, STATE_NONE) for n in steps], dtype=np.int64),
        parameters=record.parameters,
        complete=record.complete,
        **quality_columns(statuses, steps),
    )
