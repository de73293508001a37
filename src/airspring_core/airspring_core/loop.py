"""The lockstep pseudo-dynamic loop as a state machine (no ROS), for k specimens.

One step: the loop proposes the stroke of step n of every specimen and its gas-law pressure
set-point; each rig holds its stroke and measures the reaction, each regulator settles its
pressure; when every specimen's reaction and pressure of step n are in, the stepper commits the
measured restoring forces and the loop proposes step n + 1. A measurement for any other step, a
second one for the same specimen, or one with a non-finite value, is ignored and counted. Safety
limits are checked per specimen before a command exists, so an offending command is never sent;
a trip names its specimen and holds or aborts the whole test.

The paper's SDOF (``structure`` = sdof) runs on :class:`~airspring_core.experiment.Experiment`
with one specimen (named ''); a structure of n DOFs (quarter car, full car) runs on
:class:`~airspring_core.experiment.StructureExperiment` and the case's scheme, one specimen per
physical substructure (named after it: 'corner', or 'fl', 'fr', 'rl', 'rr'). Fed the spring
models' forces, the loop is the pure simulation of either, bit for bit.

Step 0 is the initial hold at u0: each specimen's measured force is its static preload, the
reference that later readings are taken relative to (see experiment.py).

How good the test is, online: each commit steps the energy balance error of the structure
(comfort.EnergyBalance, the formula of run_quality) and records per specimen the tracking error,
commanded minus measured stroke [m]. `max_energy_error` [1] holds (or, by its policy, aborts)
the test after the first committed step whose |energy error| exceeds it.
"""

import math
from dataclasses import dataclass, field
from typing import Optional, Tuple

import numpy as np

from airspring_core.comfort import EnergyBalance
from airspring_core.experiment import Experiment, StructureExperiment
from airspring_core.interlock import LIMITS  # (parameter, unit), shared with the rig side
from airspring_core.interlock import TEST_LIMITS  # the integrator's own: max_energy_error
from airspring_core.parameters import VEHICLE_PARAMETERS
from airspring_core.schemes import algorithmic_energy

UNITS = dict(LIMITS + TEST_LIMITS)
_DEFAULTS = {p.name: p.default for p in VEHICLE_PARAMETERS
             if p.name in ('max_energy_error', 'max_energy_error_policy')}
from airspring_core.states import TestState

IDLE, RUNNING, PAUSED, HOLDING, ABORTED, DONE = TestState
STATE_NAMES = tuple(s.name for s in TestState)


@dataclass
class Command:
    """What is sent for one step: index, virtual time [s], and per specimen the stroke [m] and
    the pressure set-point [Pa gauge]."""

    step: int
    time: float
    strokes: Tuple[float, ...]
    pressures_gauge: Tuple[float, ...]

    @property
    def stroke(self) -> float:
        """The first (for the SDOF: the one) specimen's stroke [m]."""
        return self.strokes[0]

    @property
    def pressure_gauge(self) -> float:
        """The first specimen's set-point [Pa gauge]."""
        return self.pressures_gauge[0]


@dataclass
class LimitTrip:
    """A limit that stopped the loop; ``specimen`` names the specimen it tripped on ('' for
    the SDOF's one specimen or a limit of the whole test)."""

    step: int
    limit: str
    value: float
    threshold: float
    hold: bool
    reason: str
    specimen: str = ''


@dataclass
class Committed:
    """One committed step as recorded: index, time [s], and per specimen the commanded and the
    measured stroke [m], the measured force [N], the restoring force used by the integrator
    [N], the pressure set-point and the measured pressure [Pa gauge]; the running energy
    balance error of the structure after this step [1]."""

    step: int
    time: float
    strokes: Tuple[float, ...]
    measured_strokes: Tuple[float, ...]
    forces: Tuple[float, ...]
    restoring: Tuple[float, ...]
    pressure_setpoints: Tuple[float, ...]
    pressures: Tuple[float, ...]
    energy_error: float = 0.0

    @property
    def tracking(self) -> Tuple[float, ...]:
        """Per specimen the tracking error, commanded minus measured stroke [m]."""
        return tuple(c - m for c, m in zip(self.strokes, self.measured_strokes))

    @property
    def tracking_error(self) -> float:
        """The largest |commanded - measured stroke| over the specimens [m]."""
        return max(abs(e) for e in self.tracking)

    @property
    def stroke(self) -> float:
        return self.strokes[0]

    @property
    def measured_stroke(self) -> float:
        return self.measured_strokes[0]

    @property
    def force(self) -> float:
        return self.forces[0]

    @property
    def pressure_setpoint(self) -> float:
        return self.pressure_setpoints[0]

    @property
    def pressure(self) -> float:
        return self.pressures[0]


@dataclass
class _Awaited:
    """The measurements of the awaited step that are in, per specimen (None: not yet)."""

    k: int
    reactions: list = field(default_factory=list)
    pressures: list = field(default_factory=list)

    def __post_init__(self):
        self.reactions = [None] * self.k
        self.pressures = [None] * self.k

    @property
    def complete(self) -> bool:
        return all(r is not None for r in self.reactions) and \
            all(p is not None for p in self.pressures)


class _Sdof:
    """The paper's SDOF: one specimen, the NewmarkStepper of Experiment (any scheme)."""

    def __init__(self, params: dict):
        self.experiment = Experiment(params)
        self.names = ('',)
        self.u0 = (self.experiment.u0,)

    def stepper(self):
        return self.experiment.stepper(r0=0.0)

    @staticmethod
    def propose(stepper) -> tuple:
        return (stepper.propose(),)

    @staticmethod
    def commit(stepper, restoring) -> None:
        stepper.commit(restoring[0])

    def pressure(self, j: int, stroke: float) -> float:
        return self.experiment.pressure_setpoint(stroke)

    @staticmethod
    def ratio(stepper) -> float:
        return stepper.stability_ratio

    @staticmethod
    def reason(stepper) -> str:
        return stepper.stability_reason()

    @staticmethod
    def time(stepper) -> float:
        return stepper.scheme.state.t

    @staticmethod
    def energy(stepper) -> EnergyBalance:
        """The energy balance of the stepper's structure from its initial state."""
        return _Structure.energy(stepper.scheme)

    @staticmethod
    def balance(stepper, energy: EnergyBalance) -> float:
        return _Structure.balance(stepper.scheme, energy)


class _Structure:
    """A structure of n DOFs: k specimens, the case's scheme on StructureExperiment. The scheme
    works in strokes from static equilibrium; the specimens are commanded u0 + those."""

    def __init__(self, params: dict):
        self.experiment = StructureExperiment(params)
        self.names = tuple(self.experiment.specimens)
        self.u0 = (self.experiment.u0,) * len(self.names)

    def stepper(self):
        return self.experiment.scheme()

    def propose(self, scheme) -> tuple:
        u0 = self.experiment.u0
        return tuple(u0 + float(x) for x in scheme.propose())

    @staticmethod
    def commit(scheme, restoring) -> None:
        scheme.commit(np.array(restoring, dtype=float))

    def pressure(self, j: int, stroke: float) -> float:
        return float(self.experiment.springs[j].pressure_gauge(stroke))

    @staticmethod
    def ratio(scheme) -> float:
        ratio = getattr(scheme, 'stability_ratio', None)
        return math.nan if ratio is None else float(ratio)

    @staticmethod
    def reason(scheme) -> str:
        st = scheme.state
        return (f'step {st.n + 1}: {scheme.name} stability ratio {float(scheme.stability_ratio):.4g}'
                f' with measured tangents {np.array2string(st.k)} N/m, dt = {scheme.dt:g} s')

    @staticmethod
    def time(scheme) -> float:
        return scheme.state.t

    @staticmethod
    def energy(scheme) -> EnergyBalance:
        """The energy balance of the scheme's structure from its initial state, with the
        scheme's own stored energy (schemes.algorithmic_energy)."""
        st = scheme.state
        return EnergyBalance(scheme.structure, st.t, st.u, st.v, st.r, a0=st.a,
                             algorithmic=algorithmic_energy(scheme, scheme.dt))

    @staticmethod
    def balance(scheme, energy: EnergyBalance) -> float:
        st = scheme.state
        return energy.add(st.t, st.u, st.v, st.r, st.a)


def _as_rows(values, n: int, k: int, what: str) -> np.ndarray:
    """Recorded values as (n, k): a 1-D column is the one specimen's."""
    a = np.asarray(values, dtype=float)
    if a.ndim == 1:
        a = a.reshape(-1, 1)
    if a.shape != (n, k):
        raise ValueError(f'the record holds {what} of shape {a.shape}, the test needs {(n, k)} '
                         f'({n} steps, {k} specimens)')
    return a


class PseudoDynamicLoop:
    """The test's state machine; the node feeds it messages and publishes what it returns.

    :param params: resolved test parameters (config.test_parameters)
    """

    def __init__(self, params: dict):
        self.params = {**_DEFAULTS, **params}
        kind = self.params.get('structure', 'sdof')
        self._numbers = _Sdof(self.params) if kind == 'sdof' else _Structure(self.params)
        self.experiment = self._numbers.experiment
        self.specimens: Tuple[str, ...] = self._numbers.names
        self.k = len(self.specimens)
        self.n_steps = self.experiment.n_steps
        self.state = IDLE
        self.reason = ''
        self.ignored = 0
        self.unsettled = 0
        self.command: Optional[Command] = None
        self.stepper = None
        self.reference_force: Optional[Tuple[float, ...]] = None
        self.last: Optional[Committed] = None
        self.trip: Optional[LimitTrip] = None
        self.energy: Optional[EnergyBalance] = None
        self._awaited = _Awaited(self.k)
        self._pause_requested = False

    def specimen_index(self, name: str) -> int:
        """Index of the specimen ``name``; ValueError lists the known ones."""
        try:
            return self.specimens.index(name)
        except ValueError:
            raise ValueError(f'specimen must be one of {list(self.specimens)}, '
                             f'got {name!r}') from None

    def _pressures(self, strokes) -> tuple:
        return tuple(self._numbers.pressure(j, u) for j, u in enumerate(strokes))

    # ----- resuming --------------------------------------------------------------------------
    def restore(self, steps, times, strokes, forces, pressures) -> int:
        """Rebuild the state after committed steps 0..m of a recorded test; returns m.

        ``strokes`` (commanded), ``forces`` and ``pressures`` are (m + 1, k) arrays, or 1-D for
        one specimen. The stepper is replayed through the recorded measured forces (its full
        state, velocity and acceleration included, follows from them); every stroke it
        proposes must equal the recorded command, else the record does not belong to these
        parameters.
        """
        if self.state != IDLE or self.last is not None:
            raise RuntimeError('restore needs a fresh loop')
        if len(steps) < 1 or steps[0] != 0 or list(steps) != list(range(len(steps))):
            raise ValueError('a resumable record holds steps 0, 1, 2, ... without gaps')
        n, k = len(steps), self.k
        strokes = _as_rows(strokes, n, k, 'strokes')
        forces = _as_rows(forces, n, k, 'forces')
        pressures = _as_rows(pressures, n, k, 'pressures')
        self.reference_force = tuple(float(f) for f in forces[0])
        self.stepper = self._numbers.stepper()
        self.energy = self._numbers.energy(self.stepper)
        u0 = self._numbers.u0
        zero = (0.0,) * k
        self.last = Committed(0, 0.0, u0, u0, self.reference_force, zero, self._pressures(u0),
                              tuple(float(p) for p in pressures[0]))
        for i in range(1, n):
            u = self._numbers.propose(self.stepper)
            for j, name in enumerate(self.specimens):
                if not math.isclose(u[j], strokes[i, j], rel_tol=1e-12, abs_tol=1e-15):
                    who = f' of specimen {name}' if name else ''
                    raise ValueError(f'the record does not match its parameters: step {i} '
                                     f'commanded {float(strokes[i, j])!r} m{who}, replay '
                                     f'gives {u[j]!r} m')
            f = tuple(float(x) for x in forces[i])
            r = tuple(fj - f0 for fj, f0 in zip(f, self.reference_force))
            self._numbers.commit(self.stepper, r)
            self.last = Committed(i, float(times[i]), u, u, f, r, self._pressures(u),
                                  tuple(float(p) for p in pressures[i]),
                                  self._numbers.balance(self.stepper, self.energy))
        self.command = Command(self.last.step, self.last.time, self.last.strokes,
                               self.last.pressure_setpoints)
        return self.last.step

    # ----- operator actions ------------------------------------------------------------------
    def start(self) -> Optional[Command]:
        """Start the test: the command of step 0 (the hold at u0), or, after `restore`, of the
        step after the last committed one."""
        if self.state != IDLE:
            raise RuntimeError(f'cannot start: test is {STATE_NAMES[self.state]}')
        self.state = RUNNING
        if self.last is not None:
            if self.last.step >= self.n_steps:
                self.state = DONE
                self.reason = f'{self.n_steps} steps done'
                return None
            return self._propose()
        return self._first_command()

    def _first_command(self) -> Optional[Command]:
        u0 = self._numbers.u0
        p = self._pressures(u0)
        for j in range(self.k):
            # (no step to hold at before step 0: a set-point out of range aborts the test)
            trip = self._named(j, self._check('max_pressure', abs(p[j]), 0)
                               or self._below_ambient(p[j], 0))
            if trip is not None:
                trip.hold = False
                trip.reason += ' (step 0: the test aborts)'
                return self._trip(trip)
        return self._issue(Command(0, 0.0, u0, p))

    def pause(self) -> None:
        """Pause at the next step boundary (the awaited step is completed first)."""
        if self.state not in (RUNNING, PAUSED):
            raise RuntimeError(f'cannot pause: test is {STATE_NAMES[self.state]}')
        self._pause_requested = True

    def resume(self) -> Optional[Command]:
        """Resume a paused or holding test; returns the command to send (or None)."""
        if self.state == RUNNING and self._pause_requested:
            self._pause_requested = False
            return None
        if self.state == HOLDING and self.command is not None and self.trip is None:
            self.state = RUNNING  # watchdog hold: the awaited step is still outstanding
            self.reason = ''
            return self.command
        if self.state not in (PAUSED, HOLDING):
            raise RuntimeError(f'cannot resume: test is {STATE_NAMES[self.state]}')
        self._pause_requested = False
        self.state = RUNNING
        self.reason = ''  # (a running test's statuses carry no reason)
        self.trip = None
        return self._propose() if self.last is not None else self._first_command()

    def abort(self, reason: str) -> None:
        if self.state in (DONE, ABORTED):
            return
        self.state = ABORTED
        self.reason = reason

    def hold(self, reason: str) -> None:
        """Hold the awaited step (watchdog): nothing new is commanded until it is answered."""
        if self.state == RUNNING:
            self.state = HOLDING
            self.reason = reason

    def trip_from_outside(self, trip: LimitTrip) -> None:
        """A limit tripped outside the loop (a rig-side node refused a command): hold or abort
        by `trip.hold`; nothing new is commanded until the operator resumes."""
        if self.state not in (DONE, ABORTED):
            self._trip(trip)

    # ----- measurements ----------------------------------------------------------------------
    def missing(self) -> Tuple[Tuple[int, bool, bool], ...]:
        """Per specimen still unanswered for the awaited step: (index, reaction missing,
        pressure missing); empty when nothing is awaited."""
        if self.command is None or (self.last is not None
                                    and self.last.step == self.command.step):
            return ()
        a = self._awaited
        return tuple((j, a.reactions[j] is None, a.pressures[j] is None) for j in range(self.k)
                     if a.reactions[j] is None or a.pressures[j] is None)

    def _accept(self, step: int, values, specimen: int, already) -> bool:
        """True for the first finite measurement of the awaited step; else count it ignored."""
        if (self.command is None or self.state not in (RUNNING, HOLDING)
                or step != self.command.step or not 0 <= specimen < self.k
                or already[specimen] is not None
                or not all(math.isfinite(v) for v in values)):
            self.ignored += 1
            return False
        return True

    def on_reaction(self, step: int, stroke: float, force: float,
                    specimen: int = 0) -> Optional[Command]:
        """A ReactionMeasurement of specimen index ``specimen``; returns the next command when
        the step completes."""
        if not self._accept(step, (stroke, force), specimen, self._awaited.reactions):
            return None
        self._awaited.reactions[specimen] = (stroke, force)
        return self._maybe_commit()

    def on_pressure(self, step: int, pressure_gauge: float, settled: bool,
                    specimen: int = 0) -> Optional[Command]:
        """A PressureMeasurement of specimen index ``specimen``; returns the next command when
        the step completes."""
        if not self._accept(step, (pressure_gauge,), specimen, self._awaited.pressures):
            return None
        if not settled:
            self.unsettled += 1
        self._awaited.pressures[specimen] = (pressure_gauge, settled)
        return self._maybe_commit()

    # ----- internals -------------------------------------------------------------------------
    def _named(self, j: int, trip: Optional[LimitTrip]) -> Optional[LimitTrip]:
        """``trip`` of specimen j: named in the trip and, with several specimens, its reason."""
        if trip is None:
            return None
        name = self.specimens[j]
        trip.specimen = name
        if name:
            trip.reason = f'specimen {name}: {trip.reason}'
        return trip

    def _maybe_commit(self) -> Optional[Command]:
        if not self._awaited.complete:
            return None
        cmd = self.command
        reactions, pressures = self._awaited.reactions, self._awaited.pressures
        trip = None
        for j in range(self.k):
            (_, force), (pressure, settled) = reactions[j], pressures[j]
            trip = self._named(j, self._check('max_force', abs(force), cmd.step))
            if trip is None and not settled:
                sp = cmd.pressures_gauge[j]
                trip = self._named(j, LimitTrip(
                    cmd.step, 'pressure_settle', pressure, sp, True,
                    f'pressure not settled at step {cmd.step}: {pressure:.6g} Pa gauge, '
                    f'set-point {sp:.6g} Pa gauge, within max_settle_time = '
                    f'{self.params.get("max_settle_time", math.nan):g} s; the step is held, '
                    'not committed'))
            if trip is not None:
                break
        if trip is not None:
            # An over-limit force, or a force read at an unsettled pressure, is never applied:
            # the step stays uncommitted (a resumed hold re-commands the same step), the test
            # holds or aborts.
            self._awaited = _Awaited(self.k)
            return self._trip(trip)
        forces = tuple(f for _, f in reactions)
        measured = tuple(s for s, _ in reactions)
        if cmd.step == 0:
            self.reference_force = forces
            self.stepper = self._numbers.stepper()
            self.energy = self._numbers.energy(self.stepper)
            restoring = (0.0,) * self.k
            energy = 0.0
        else:
            restoring = tuple(f - f0 for f, f0 in zip(forces, self.reference_force))
            self._numbers.commit(self.stepper, restoring)
            energy = self._numbers.balance(self.stepper, self.energy)
        self.last = Committed(cmd.step, cmd.time, cmd.strokes, measured, forces, restoring,
                              cmd.pressures_gauge, tuple(p for p, _ in pressures), energy)
        if self.state == HOLDING and self.trip is None:
            self.state = RUNNING
            self.reason = ''
        if cmd.step >= self.n_steps:
            self.state = DONE
            self.reason = f'{self.n_steps} steps done'
            return None
        if self.trip is not None:
            return None  # holding on a limit (e.g. a rig's refusal): resume proposes the next
        # the step is committed (its energy error is that of the committed state): a trip holds
        # (or aborts) after it; resume proposes the next step
        trip = self._check('max_energy_error', abs(energy), cmd.step)
        if trip is not None:
            trip.reason = (f'{trip.reason} (energy balance error after the committed step; '
                           'nothing further is commanded)')
            return self._trip(trip)
        if self._pause_requested or (cmd.step == self.params.get('pause_at_step', 0) > 0):
            self._pause_requested = False
            self.state = PAUSED
            self.reason = f'paused after step {cmd.step}'
            return None
        return self._propose()

    def _propose(self) -> Optional[Command]:
        numbers = self._numbers
        u = numbers.propose(self.stepper)
        step = self.last.step + 1
        # a conditionally stable scheme (alpha_os on a hardening specimen, explicit_newmark):
        # hold before the step whose measured tangent would cross the scheme's bound
        ratio = numbers.ratio(self.stepper)
        threshold = self.params.get('stability_hold_ratio', 0.95)
        if ratio >= threshold:
            return self._trip(LimitTrip(step, 'stability', ratio, threshold, True,
                                        f'{numbers.reason(self.stepper)}; held at '
                                        f'stability_hold_ratio {threshold:g}'))
        t = numbers.time(self.stepper) + self.experiment.dt
        for j in range(self.k):
            for trip in (self._check('max_stroke', abs(u[j]), step),
                         self._check('max_stroke_increment', abs(u[j] - self.last.strokes[j]),
                                     step)):
                if trip is not None:
                    return self._trip(self._named(j, trip))
        p = []
        for j in range(self.k):
            try:
                p.append(numbers.pressure(j, u[j]))
            except ValueError as exc:
                return self._trip(self._named(j, LimitTrip(
                    step, 'model', u[j], math.nan, False,
                    f'step {step}: stroke {u[j]:.6g} m: {exc}')))
            trip = self._named(j, self._check('max_pressure', abs(p[j]), step)
                               or self._below_ambient(p[j], step))
            if trip is not None:
                return self._trip(trip)
        return self._issue(Command(step, t, u, tuple(p)))

    def _issue(self, cmd: Command) -> Command:
        self.command = cmd
        self._awaited = _Awaited(self.k)
        return cmd

    def _check(self, limit: str, value: float, step: int) -> Optional[LimitTrip]:
        threshold = self.params[limit]
        if value <= threshold:
            return None
        unit = UNITS[limit]
        hold = self.params[f'{limit}_policy'] == 'hold'
        return LimitTrip(step, limit, value, threshold, hold,
                         f'{limit} exceeded at step {step}: {value:.6g} {unit} > '
                         f'{threshold:.6g} {unit}')

    def _below_ambient(self, pressure_gauge: float, step: int) -> Optional[LimitTrip]:
        """A set-point below 0 Pa gauge trips `max_pressure` too (its policy): a regulator
        cannot draw the bellows to a vacuum, and the rig side refuses it (interlock). Not with
        `regulator=off` (a sealed bellows on its own air, whose set-point nothing acts on)."""
        if pressure_gauge >= 0.0 or self.params.get('regulator') == 'off':
            return None
        return LimitTrip(step, 'max_pressure', pressure_gauge, 0.0,
                         self.params['max_pressure_policy'] == 'hold',
                         f'pressure set-point at step {step}: {pressure_gauge:.6g} Pa gauge is '
                         'below 0 Pa gauge: a regulator cannot draw a vacuum')

    def _trip(self, trip: LimitTrip) -> None:
        self.trip = trip
        self.reason = trip.reason
        self.state = HOLDING if trip.hold else ABORTED
        return None


def specimen_names(params: dict) -> Tuple[str, ...]:
    """The specimens of a test, as the loop names them: ('',) for the SDOF, the structure's
    physical substructures otherwise ('corner'; 'fl', 'fr', 'rl', 'rr')."""
    if params.get('structure', 'sdof') == 'sdof':
        return ('',)
    return tuple(StructureExperiment(dict(params)).specimens)


def recorded_run(params: dict, strokes, measured, forces):
    """The structure's trajectory of a recorded test of n DOFs, from its record alone.

    The scheme is replayed through the recorded forces (k specimens, rows = steps 0..m), as
    `PseudoDynamicLoop.restore` does; every stroke it proposes must equal the recorded command.
    Returns a :class:`~airspring_core.simulation.Run` in the scheme's strokes (from static
    equilibrium), the committed restoring forces as ``force``; ``status`` 'done' when the
    record holds every step of the test, else 'partial'.
    """
    from airspring_core.simulation import Run
    numbers = _Structure(dict(params))
    exp = numbers.experiment
    k = len(numbers.names)
    strokes = np.asarray(strokes, dtype=float)
    n = len(strokes)
    strokes = _as_rows(strokes, n, k, 'strokes')
    measured = _as_rows(measured, n, k, 'measured strokes')
    forces = _as_rows(forces, n, k, 'forces')
    if n < 1:
        raise ValueError('the record holds no committed step')
    scheme = numbers.stepper()
    st = scheme.state
    rows = {key: [getattr(st, key)] for key in ('t', 'u', 'v', 'a', 'r')}
    ratio = [numbers.ratio(scheme)]
    restoring = forces - forces[0]
    for i in range(1, n):
        u = numbers.propose(scheme)
        for j, name in enumerate(numbers.names):
            if not math.isclose(u[j], strokes[i, j], rel_tol=1e-12, abs_tol=1e-15):
                raise ValueError(f'the record does not match its parameters: step {i} '
                                 f'commanded {float(strokes[i, j])!r} m of specimen {name}, '
                                 f'replay gives {u[j]!r} m')
        st = scheme.commit(restoring[i].copy())
        for key in rows:
            rows[key].append(getattr(st, key))
        ratio.append(numbers.ratio(scheme))
    status = 'done' if n - 1 >= exp.n_steps else 'partial'
    return Run(t=np.array(rows['t']), u=np.array(rows['u']), v=np.array(rows['v']),
               a=np.array(rows['a']), r=np.array(rows['r']), command=strokes - exp.u0,
               measured=measured - exp.u0, force=restoring, stability_ratio=np.array(ratio),
               status=status, reason='' if status == 'done' else
               f'{n - 1} of {exp.n_steps} steps recorded')
