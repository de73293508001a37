"""A pseudo-dynamic test case as numbers: spring, load, virtual structure, stepper (no ROS).

The integrator node and `airspring simulate` both build their stepper here, so a noise-free
pseudo-dynamic run and the pure simulation follow the same arithmetic.

The test starts at static equilibrium at stroke u0: the spring's force there (the preload, which
carries the static sprung weight) is balanced, and F(t) is the load added to it. The restoring force
of the SDOF equation M u'' + C u' + R(u) = F(t) is therefore the spring force minus its value at u0;
in a pseudo-dynamic test the load cell's reading at the hold of step 0 is that reference.
"""

from dataclasses import dataclass
from typing import Mapping

import numpy as np

from airspring_core.comfort import run_quality, vehicle_metrics
from airspring_core.loads import make_load
from airspring_core.schemes import SCHEMES, algorithmic_energy, make_scheme
from airspring_core.schemes.newmark import NewmarkStepper
from airspring_core.simulation import run_scheme, simulate
from airspring_core.specimens.bellows import make_spring
from airspring_core.parameters import SPRING_PARAMETERS

SPRING_KEYS = tuple(p.name for p in SPRING_PARAMETERS)


def spring_from(params: Mapping):
    """The spring model named by the spring parameters of `params`."""
    return make_spring({k: params[k] for k in SPRING_KEYS if k in params})


@dataclass
class Experiment:
    """Everything numeric about one test, from a resolved parameter mapping."""

    params: dict

    def __post_init__(self):
        p = self.params
        self.spring = spring_from(p)
        self.load = make_load(p)
        self.mass = p['mass']
        self.damping = p['damping']
        self.dt = p['dt']
        self.duration = p['duration']
        self.u0 = p['u0']
        self.preload = float(self.spring.force(self.u0))
        self.n_steps = int(round(self.duration / self.dt))
        if self.n_steps < 1:
            raise ValueError(f'duration must be at least one dt ({self.dt} s), '
                             f'got {self.duration} s')

    def restoring(self, stroke):
        """Restoring force relative to the static equilibrium at u0 [N]."""
        return self.spring.force(stroke) - self.preload

    def stiffness(self, stroke):
        """Tangent stiffness of the spring model [N/m]."""
        return self.spring.stiffness(stroke)

    def pressure_setpoint(self, stroke) -> float:
        """Gas-law gauge pressure for `stroke` [Pa gauge]."""
        return float(self.spring.pressure_gauge(stroke))

    def k_initial(self) -> float:
        k = self.params['k_initial']
        return float(k) if k > 0.0 else float(self.stiffness(self.u0))

    def stepper_kwargs(self) -> dict:
        p = self.params
        return dict(stiffness_source=p['stiffness_source'], stiffness=self.stiffness,
                    k_min_increment=p['k_min_increment'], k_max_ratio=p['k_max_ratio'])

    def stepper(self, r0: float = 0.0) -> NewmarkStepper:
        """The SDOF stepper of the case's ``scheme`` at the initial state; `r0` is the
        restoring force at u0 [N]."""
        p = self.params
        options = {'alpha': p['alpha']} if p.get('scheme') == 'alpha_os' else None
        return NewmarkStepper(self.mass, self.damping, self.dt, self.load, self.k_initial(),
                              u0=self.u0, v0=0.0, r0=r0, t0=0.0, **self.stepper_kwargs(),
                              scheme=p.get('scheme', 'newmark'), scheme_options=options)

    def quality(self, series) -> dict:
        """run_quality of an SDOF series of this case (t, u, v, r; the pure simulation, whose
        measured stroke is the commanded one): energy balance error NRMS and peak [1], tracking
        error of the one specimen ('spring') [1, m]."""
        from types import SimpleNamespace
        from airspring_core.structures import sdof

        def one(x):
            return np.asarray(x, dtype=float).reshape(-1, 1)
        structure = sdof({'mass': self.mass, 'damping': self.damping}, self.load)
        run = SimpleNamespace(t=series.t, u=one(series.u), v=one(series.v), a=one(series.a),
                              r=one(series.r), command=one(series.u), measured=one(series.u))
        return run_quality(structure, run, algorithmic=self.algorithmic_energy())

    def algorithmic_energy(self) -> float:
        """The case's scheme's stored-energy factor c [s^2] (schemes.algorithmic_energy)."""
        return algorithmic_energy(SCHEMES[self.params.get('scheme', 'newmark')], self.dt)

    def simulate(self):
        """The pure numerical solution: Newmark with the spring model as the specimen."""
        return simulate(self.mass, self.damping, self.dt, self.n_steps * self.dt, self.load,
                        self.restoring, self.stiffness, k_initial=self.k_initial(), u0=self.u0,
                        **{k: v for k, v in self.stepper_kwargs().items() if k != 'stiffness'})


# --- a structure of n DOFs on the chosen scheme ----------------------------------------------

VEHICLE_BUILDERS = {'quarter_car': 'quarter-car', 'full_car': 'full-car'}


def structure_params(params: Mapping) -> dict:
    """The builder's parameters of a resolved case: its vehicle and road names, the per-corner
    ones that are set (not UNSET), gravity off (forces are deviations from static equilibrium,
    the specimen's static load being its preload at u0)."""
    from airspring_core.parameters import ROAD_PARAMETERS, UNSET, VEHICLE_PARAMETERS
    from airspring_core.structures import FULL_CAR_DEFAULTS, QUARTER_CAR_DEFAULTS
    kind = params['structure']
    known = set(QUARTER_CAR_DEFAULTS if kind == 'quarter_car' else FULL_CAR_DEFAULTS)
    out = {'gravity': False}
    for p in VEHICLE_PARAMETERS + ROAD_PARAMETERS:
        name = p.name
        if name not in params:
            continue
        if '.' in name:
            if params[name] == UNSET:
                continue
            if kind != 'full_car':
                raise ValueError(f'{name} = {params[name]:g} applies to structure=full_car '
                                 f'only, not {kind}')
            out[name] = params[name]
        elif name in known or p in ROAD_PARAMETERS:
            out[name] = params[name]
    for name in ('damping', 'seed'):
        out[name] = params[name]
    return out


def levelled_pressure(spring_params: Mapping, u0: float, load: float) -> float:
    """The p0_gauge [Pa gauge] at which the spring of ``spring_params`` carries ``load`` [N] at
    stroke u0 [m] (a levelling valve's pressure), by bracketing and Brent's method."""
    from airspring_core.roots import brent

    def excess(p0):
        return float(spring_from({**spring_params, 'p0_gauge': p0}).force(u0)) - load
    low, high = 2e4, 1e5      # a bellows below 0.2 bar gauge is unstable (K <= 0)
    while excess(high) < 0.0:
        high *= 2.0
        if high > 1e8:
            raise ValueError(f'no p0_gauge up to 1e8 Pa gauge carries the static load {load:g} N '
                             f'at u0 = {u0:g} m')
    return brent(excess, low, high, xtol=1e-9, rtol=1e-13)


@dataclass
class StructureExperiment:
    """A case on a structure of n DOFs (``structure`` = quarter_car, full_car, or sdof with a
    scheme) with the spring model as every specimen, integrated by ``scheme``."""

    params: dict

    def __post_init__(self):
        from airspring_core.structures import build, sdof
        p = self.params
        self.dt = p['dt']
        self.duration = p['duration']
        self.u0 = p['u0']
        self.n_steps = int(round(self.duration / self.dt))
        if self.n_steps < 1:
            raise ValueError(f'duration must be at least one dt ({self.dt} s), '
                             f'got {self.duration} s')
        if p['structure'] == 'sdof':
            self.vehicle = None
            load = make_load(p)
            self.structure = sdof({'mass': p['mass'], 'damping': p['damping']}, load)
            static = [None]
        else:
            self.vehicle = build(VEHICLE_BUILDERS[p['structure']], structure_params(p),
                                 strict=False)
            self.structure = self.vehicle.structure
            static = self.vehicle.static_spring_load
        spring_params = {k: p[k] for k in SPRING_KEYS if k in p}
        self.springs = []
        self.spring_params = []  # per specimen: its spring parameters (levelled p0_gauge)
        for load in static:
            sp = dict(spring_params)
            if load is not None and p['level_springs']:
                sp['p0_gauge'] = levelled_pressure(sp, self.u0, float(load))
            self.spring_params.append(sp)
            self.springs.append(spring_from(sp))
        self.p0_gauge = np.array([s.pressure_gauge(self.u0) for s in self.springs], float)
        self.preload = np.array([float(s.force(self.u0)) for s in self.springs])

    @property
    def specimens(self):
        return self.structure.specimens

    def restoring(self, strokes) -> np.ndarray:
        """Specimen forces (k,) [N] at strokes (k,) [m] from static equilibrium, relative to the
        static load each spring carries at u0."""
        return np.array([float(s.force(self.u0 + x)) for s, x in zip(self.springs, strokes)]) \
            - self.preload

    def stiffness(self, strokes) -> np.ndarray:
        """Tangent stiffnesses (k,) [N/m] of the spring models."""
        return np.array([float(s.stiffness(self.u0 + x)) for s, x in zip(self.springs, strokes)])

    def pressure_setpoint(self, strokes) -> np.ndarray:
        """Gas-law gauge pressures (k,) [Pa gauge]."""
        return np.array([float(s.pressure_gauge(self.u0 + x))
                         for s, x in zip(self.springs, strokes)])

    def k_initial(self) -> np.ndarray:
        k = self.params['k_initial']
        zero = np.zeros(self.structure.n_specimens)
        return np.full(len(zero), float(k)) if k > 0.0 else self.stiffness(zero)

    def scheme(self):
        """The integration scheme of the case at the initial state (rest at static equilibrium)."""
        return make_case_scheme(self.params, self.structure, self.k_initial(), self.stiffness)

    def simulate(self):
        """The pure numerical solution: the scheme with the spring models as the specimens; a
        conditionally stable scheme holds before it crosses its bound (``status`` held)."""
        return run_scheme(self.scheme(), self.restoring, self.n_steps * self.dt,
                          hold_ratio=self.params['stability_hold_ratio'])

    def sdof_series(self, run):
        """The SDOF run as the paper's series (t, u, v, a, r, k; k the model's tangent along
        the path) for :func:`summary`."""
        from airspring_core.simulation import Series
        k = np.array([self.stiffness(s)[0] for s in run.measured])
        return Series(run.t, run.u[:, 0], run.v[:, 0], run.a[:, 0], run.r[:, 0], k)

    def algorithmic_energy(self) -> float:
        """The case's scheme's stored-energy factor c [s^2] (schemes.algorithmic_energy)."""
        return algorithmic_energy(SCHEMES[self.params['scheme']], self.params['dt'])

    def figures(self, run) -> dict:
        """The suspension engineer's figures (vehicles), the energy balance and tracking errors,
        the static load check, and the run's status, JSON-ready."""
        out = {'structure': self.params['structure'], 'scheme': self.params['scheme'],
               'status': run.status, 'reason': run.reason, 'steps': int(len(run.t) - 1)}
        names = list(self.specimens)
        if self.vehicle is not None:
            out.update(vehicle_metrics(self.vehicle, run))
            out['static_spring_load'] = dict(zip(names, map(float,
                                                            self.vehicle.static_spring_load)))
        out['spring_static_force'] = dict(zip(names, map(float, self.preload)))
        out['p0_gauge'] = dict(zip(names, map(float, self.p0_gauge)))
        out.update(run_quality(self.structure, run, algorithmic=self.algorithmic_energy()))
        ratio = run.stability_ratio
        out['stability_ratio_peak'] = (float(np.nanmax(ratio)) if np.any(np.isfinite(ratio))
                                       else None)
        return out


def make_case_scheme(params: Mapping, structure, k_initial, stiffness, **state):
    """The scheme named by ``params['scheme']`` with the case's options; ``state`` (u0, v0, r0)
    the initial state (default rest)."""
    name = params['scheme']
    if name == 'newmark':
        options = dict(stiffness_source=params['stiffness_source'], stiffness=stiffness,
                       k_min_increment=params['k_min_increment'],
                       k_max_ratio=params['k_max_ratio'])
    elif name == 'alpha_os':
        options = dict(alpha=params['alpha'], min_increment=params['k_min_increment'])
    else:
        options = dict(min_increment=params['k_min_increment'])
    return make_scheme(name, structure, params['dt'], k_initial=k_initial, **options, **state)


def make_experiment(params: Mapping):
    """The case's numbers: :class:`Experiment` for the paper's SDOF on Newmark (the loop's and
    the paper cases' path), :class:`StructureExperiment` otherwise."""
    if params.get('structure', 'sdof') == 'sdof' and params.get('scheme', 'newmark') == 'newmark':
        return Experiment(dict(params))
    return StructureExperiment(dict(params))
