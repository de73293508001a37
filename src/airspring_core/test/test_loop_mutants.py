"""The lockstep loop's state machine, path by path (the mutation run's survivors of loop.py,
docs/testing.md): operator actions (start, pause, resume, hold, abort, a trip from outside),
measurements that are ignored or unsettled, every limit checked before a command exists (stroke
increment, pressure set-point, the spring model's range, a scheme's stability bound), restore's
refusals and `recorded_run`'s fields. Each figure is checked against the uninterrupted run on
the spring model, a closed form, or the exact count."""

import math

import numpy as np
import pytest

from airspring_core import loop

from test_loop_quality import on_springs, paper_params
from test_loop_specimens import FULL, QUARTER, answer, params

SHORT = dict(duration=0.02)   # the paper case, 20 steps


def sdof(**extra):
    return on_springs(loop.PseudoDynamicLoop(paper_params(**{**SHORT, **extra})))


def uninterrupted(**extra):
    """The paper case's commanded strokes and committed steps, run to its end."""
    lp = sdof(**extra)
    cmd, strokes, rows = lp.start(), [], []
    while cmd is not None:
        strokes.append(cmd.stroke)
        cmd = answer(lp, cmd)
        rows.append(lp.last)
    assert lp.state == loop.DONE
    return strokes, rows


def to_step(lp, step):
    """Start (or resume) `lp` and answer on the spring model up to and including `step`;
    returns the command of step + 1."""
    cmd = lp.start() if lp.state == loop.IDLE else lp.resume()
    while cmd.step <= step:
        cmd = answer(lp, cmd)
    return cmd


def test_the_first_specimen_s_fields():
    lp = sdof()
    cmd = to_step(lp, 3)
    c = lp.last
    assert (cmd.stroke, cmd.pressure_gauge) == (cmd.strokes[0], cmd.pressures_gauge[0])
    assert (c.stroke, c.measured_stroke, c.force, c.pressure_setpoint, c.pressure) == (
        c.strokes[0], c.measured_strokes[0], c.forces[0], c.pressure_setpoints[0],
        c.pressures[0])
    # the set-point is the gas law at the stroke, the restoring force the reading minus the
    # hold's preload
    spring = lp.experiment.spring
    assert c.pressure_setpoint == float(spring.pressure_gauge(c.stroke)) > 2e5
    assert c.restoring[0] == c.force - lp.reference_force[0]
    assert lp.reference_force == (float(spring.force(0.0)),)


def test_operator_actions_refused_in_the_wrong_state():
    lp = sdof()
    with pytest.raises(RuntimeError, match='cannot pause: test is IDLE'):
        lp.pause()
    with pytest.raises(RuntimeError, match='cannot resume: test is IDLE'):
        lp.resume()
    lp.hold('watchdog')                       # only a running test holds
    assert lp.state == loop.IDLE and lp.reason == ''
    lp.start()
    with pytest.raises(RuntimeError, match='cannot start: test is RUNNING'):
        lp.start()
    with pytest.raises(RuntimeError, match='cannot resume: test is RUNNING'):
        lp.resume()


def test_pause_lands_after_the_awaited_step_and_resume_goes_on_as_the_uninterrupted_run():
    strokes, rows = uninterrupted()
    lp = sdof()
    cmd = to_step(lp, 2)
    lp.pause()
    assert lp.state == loop.RUNNING and cmd.step == 3
    assert answer(lp, cmd) is None             # step 3 committed, nothing further commanded
    assert (lp.state, lp.reason, lp.last.step) == (loop.PAUSED, 'paused after step 3', 3)
    lp.pause()                                  # pausing a paused test is allowed
    nxt = lp.resume()
    assert lp.state == loop.RUNNING and nxt.step == 4 and nxt.stroke == strokes[4]
    assert lp.reason == ''                      # a running test's statuses carry no reason
    # a pause taken back before the step is in: the step commits and the next is commanded
    lp.pause()
    assert lp.resume() is None and lp.state == loop.RUNNING
    after = answer(lp, nxt)
    assert after.step == 5 and after.stroke == strokes[5]
    while after is not None:
        after = answer(lp, after)
    assert lp.state == loop.DONE and lp.reason == '20 steps done'
    assert lp.last.energy_error == rows[-1].energy_error


def test_pause_at_step():
    lp = sdof(pause_at_step=5)
    cmd = lp.start()
    while cmd is not None:
        cmd = answer(lp, cmd)
    assert (lp.state, lp.reason, lp.last.step) == (loop.PAUSED, 'paused after step 5', 5)
    assert lp.resume().step == 6


def test_a_watchdog_hold_waits_for_the_awaited_step():
    strokes, _ = uninterrupted()
    lp = sdof()
    cmd = to_step(lp, 4)
    lp.hold('no reaction within 2 s')
    assert (lp.state, lp.reason) == (loop.HOLDING, 'no reaction within 2 s')
    again = lp.resume()                        # the operator re-sends the awaited step
    assert again is cmd and lp.state == loop.RUNNING
    lp.hold('no reaction within 2 s')
    # the late answers still complete the step: the test runs on, the hold's reason cleared
    nxt = answer(lp, cmd)
    assert (lp.state, lp.reason) == (loop.RUNNING, '')
    assert nxt.step == 6 and nxt.stroke == strokes[6]


def test_abort_and_a_finished_test():
    lp = sdof()
    to_step(lp, 1)
    lp.abort('operator')
    assert (lp.state, lp.reason) == (loop.ABORTED, 'operator')
    lp.abort('again')
    assert lp.reason == 'operator'
    done = sdof()
    cmd = to_step(done, 19)
    assert answer(done, cmd) is None and done.state == loop.DONE
    done.abort('late')
    done.trip_from_outside(loop.LimitTrip(20, 'max_stroke', 1.0, 0.1, True, 'late refusal'))
    assert (done.state, done.reason, done.trip) == (loop.DONE, '20 steps done', None)
    assert done.missing() == ()


def test_a_refusal_from_the_rig_side_holds_and_resume_proposes_the_next_step():
    strokes, _ = uninterrupted()
    lp = sdof()
    cmd = to_step(lp, 6)
    trip = loop.LimitTrip(7, 'max_stroke', 0.2, 0.1, True, 'rig refused step 7')
    lp.trip_from_outside(trip)
    assert (lp.state, lp.trip, lp.reason) == (loop.HOLDING, trip, 'rig refused step 7')
    # the answers of the step already sent still commit it; nothing further is commanded
    assert answer(lp, cmd) is None
    assert lp.last.step == 7 and lp.state == loop.HOLDING
    nxt = lp.resume()
    assert lp.trip is None and lp.state == loop.RUNNING
    assert nxt.step == 8 and nxt.stroke == strokes[8]
    abort = loop.LimitTrip(9, 'max_force', 1e6, 1e5, False, 'rig aborted')
    lp.trip_from_outside(abort)
    assert (lp.state, lp.reason) == (loop.ABORTED, 'rig aborted')


def test_a_hold_before_step_0_is_in_re_commands_the_hold_at_u0():
    lp = sdof()
    first = lp.start()
    lp.trip_from_outside(loop.LimitTrip(0, 'max_pressure', 3e6, 1e6, True, 'refused'))
    again = lp.resume()
    assert again.step == 0 and again.strokes == first.strokes == (0.0,)
    assert again.pressures_gauge == first.pressures_gauge == (2e5,)


def test_measurements_that_are_ignored_are_counted():
    lp = sdof()
    assert lp.missing() == ()
    assert lp.on_reaction(0, 0.0, 1.0) is None and lp.ignored == 1     # not started
    cmd = lp.start()
    assert lp.missing() == ((0, True, True),)
    assert lp.on_reaction(0, 0.0, math.nan) is None
    assert lp.on_reaction(0, math.inf, 1.0) is None
    assert lp.on_pressure(0, math.nan, True) is None
    assert lp.on_reaction(0, 0.0, 1.0, specimen=-1) is None
    assert lp.on_pressure(0, 2e5, True, specimen=1) is None
    assert lp.on_pressure(1, 2e5, True) is None                        # not the awaited step
    assert lp.ignored == 7
    assert lp.on_pressure(0, 2e5, True) is None
    assert lp.missing() == ((0, True, False),)
    assert lp.on_pressure(0, 2e5, True) is None and lp.ignored == 8   # a second one
    nxt = lp.on_reaction(0, 0.0, float(lp.experiment.spring.force(0.0)))
    assert nxt.step == 1 and lp.ignored == 8 and lp.last.step == 0
    assert lp.unsettled == 0


def test_an_unsettled_pressure_holds_the_step_uncommitted():
    lp = on_springs(loop.PseudoDynamicLoop({**paper_params(**SHORT), 'max_settle_time': 4.0}))
    cmd = to_step(lp, 2)
    before = lp.stepper.state
    spring = lp.experiment.spring
    assert lp.on_reaction(cmd.step, cmd.stroke, float(spring.force(cmd.stroke))) is None
    assert lp.on_pressure(cmd.step, 2.1e5, False) is None
    assert lp.unsettled == 1 and lp.state == loop.HOLDING
    t = lp.trip
    assert (t.step, t.limit, t.value, t.threshold, t.hold, t.specimen) == (
        3, 'pressure_settle', 2.1e5, cmd.pressure_gauge, True, '')
    assert lp.reason == (f'pressure not settled at step 3: 210000 Pa gauge, set-point '
                         f'{cmd.pressure_gauge:.6g} Pa gauge, within max_settle_time = 4 s; '
                         'the step is held, not committed')
    assert lp.last.step == 2 and lp.stepper.state == before and lp.stepper.n_steps == 2
    again = lp.resume()
    assert again.step == 3 and again.strokes == cmd.strokes
    assert lp.missing() == ((0, True, True),)
    assert answer(lp, again).step == 4


def test_a_force_at_the_limit_is_committed_one_above_it_is_not():
    lp = sdof(max_force=30000.0, max_energy_error=1e9)
    cmd = to_step(lp, 1)
    lp.on_pressure(cmd.step, cmd.pressure_gauge, True)
    assert lp.on_reaction(cmd.step, cmd.stroke, -30000.0).step == 3   # |F| = the limit
    assert lp.last.force == -30000.0
    lp2 = sdof(max_force=30000.0, max_energy_error=1e9)
    cmd = to_step(lp2, 1)
    lp2.on_pressure(cmd.step, cmd.pressure_gauge, True)
    assert lp2.on_reaction(cmd.step, cmd.stroke, math.nextafter(-30000.0, -1e9)) is None
    assert lp2.state == loop.ABORTED and lp2.last.step == 1


def test_the_stroke_increment_limit_trips_before_the_command_exists():
    strokes, _ = uninterrupted()
    increments = np.abs(np.diff(strokes))
    limit = 0.5 * float(increments.max())
    first = int(np.flatnonzero(increments > limit)[0]) + 1
    lp = sdof(max_stroke_increment=limit, max_stroke_increment_policy='hold')
    cmd = lp.start()
    issued = []
    while cmd is not None:
        issued.append(cmd.step)
        cmd = answer(lp, cmd)
    assert issued == list(range(first))        # never commanded
    t = lp.trip
    assert (t.step, t.limit, t.hold, t.threshold) == (first, 'max_stroke_increment', True, limit)
    assert t.value == pytest.approx(increments[first - 1], rel=1e-12)
    assert lp.reason == (f'max_stroke_increment exceeded at step {first}: {t.value:.6g} m > '
                         f'{limit:.6g} m')
    assert lp.state == loop.HOLDING


def test_the_pressure_limit_trips_on_the_gas_law_set_point():
    _, rows = uninterrupted()
    setpoints = np.array([c.pressure_setpoint for c in rows])
    limit = 0.5 * (setpoints[0] + setpoints.max())
    first = int(np.flatnonzero(setpoints > limit)[0])
    lp = sdof(max_pressure=limit)
    cmd = lp.start()
    while cmd is not None:
        cmd = answer(lp, cmd)
    t = lp.trip
    assert (t.step, t.limit, t.value, t.hold) == (first, 'max_pressure', setpoints[first], False)
    assert lp.state == loop.ABORTED and lp.last.step == first - 1
    assert lp.reason.startswith(f'max_pressure exceeded at step {first}: '
                                f'{setpoints[first]:.6g} Pa gauge > ')


def test_a_stroke_beyond_the_spring_model_aborts_naming_it():
    # 2 MN pushes the paper's bellows past its 0.1 m stroke range at step 3
    lp = sdof(force=2e6, max_stroke=1.0, max_stroke_increment=1.0, max_force=1e9,
              max_pressure=1e12, max_energy_error=1e9)
    cmd = lp.start()
    while cmd is not None:
        cmd = answer(lp, cmd)
    t = lp.trip
    assert (t.step, t.limit, t.hold) == (3, 'model', False) and math.isnan(t.threshold)
    assert t.value > lp.experiment.spring.max_stroke
    assert lp.reason == (f'step 3: stroke {t.value:.6g} m: stroke must be within '
                         f'[-0.025, 0.1] m, got {t.value:.6g} m')
    assert lp.state == loop.ABORTED and lp.last.step == 2


def test_an_explicit_scheme_holds_before_its_stability_bound():
    # explicit_newmark's ratio is omega dt / 2 with omega^2 = K / M at the first step's tangent
    lp = sdof(scheme='explicit_newmark', max_energy_error=1e9)
    k0, m, dt = lp.experiment.k_initial(), 50.0, 1e-3
    ratio = math.sqrt(k0 / m) * dt / 2.0
    lp = sdof(scheme='explicit_newmark', max_energy_error=1e9,
              stability_hold_ratio=0.9 * ratio)
    first = lp.start()
    assert answer(lp, first) is None and lp.last.step == 0
    t = lp.trip
    assert (t.step, t.limit, t.hold, t.threshold) == (1, 'stability', True, 0.9 * ratio)
    assert t.value == pytest.approx(ratio, rel=1e-12)
    assert lp.reason == (f'step 1: explicit_newmark stability ratio {ratio:.4g}: measured '
                         f'tangent {k0:.6g} N/m against the omega dt = 2 (omega_max dt = '
                         f'{2 * ratio:.4g}), dt = 0.001 s; held at stability_hold_ratio '
                         f'{0.9 * ratio:g}')
    # at the bound itself the step is taken (the hold is at ratio >= threshold)
    lp = sdof(scheme='explicit_newmark', max_energy_error=1e9, stability_hold_ratio=ratio * 1.01)
    assert answer(lp, lp.start()).step == 1


def test_a_vehicle_s_stability_hold_names_the_tangents():
    lp = loop.PseudoDynamicLoop(params(QUARTER, scheme='explicit_newmark',
                                       stability_hold_ratio=1e-3, max_energy_error=1e9))
    assert answer(lp, lp.start()) is None
    scheme = lp.stepper
    ratio = float(scheme.stability_ratio)
    t = lp.trip
    assert (t.step, t.limit, t.value) == (1, 'stability', ratio) and ratio > 1e-3
    assert lp.reason == (f'step 1: explicit_newmark stability ratio {ratio:.4g} with measured '
                         f'tangents {np.array2string(scheme.state.k)} N/m, dt = 0.001 s; held '
                         'at stability_hold_ratio 0.001')
    assert scheme.state.k[0] == lp.experiment.k_initial()[0]


def test_newmark_is_never_held_for_stability():
    lp = loop.PseudoDynamicLoop(params(QUARTER, stability_hold_ratio=1e-3))
    cmd = lp.start()
    assert answer(lp, cmd).step == 1 and math.isnan(lp._numbers.ratio(lp.stepper))


def test_restore_refusals():
    _, rows = uninterrupted()
    steps = [c.step for c in rows]
    times = [c.time for c in rows]
    strokes = [c.strokes for c in rows]
    forces = [c.forces for c in rows]
    pressures = [c.pressures for c in rows]
    for bad in ([], [1, 2], [0, 2], [0, 1, 1]):
        with pytest.raises(ValueError, match=r'^a resumable record holds steps 0, 1, 2, \.\.\. '
                           'without gaps$'):
            sdof().restore(bad, times[:len(bad)], strokes[:len(bad)], forces[:len(bad)],
                           pressures[:len(bad)])
    started = sdof()
    started.start()
    with pytest.raises(RuntimeError, match='^restore needs a fresh loop$'):
        started.restore(steps, times, strokes, forces, pressures)
    restored = sdof()
    restored.restore(steps[:3], times[:3], strokes[:3], forces[:3], pressures[:3])
    with pytest.raises(RuntimeError, match='restore needs a fresh loop'):
        restored.restore(steps[:3], times[:3], strokes[:3], forces[:3], pressures[:3])
    # the SDOF's one specimen is not named
    moved = [list(s) for s in strokes]
    moved[5][0] *= 1.0 + 1e-9
    with pytest.raises(ValueError, match=r'the record does not match its parameters: step 5 '
                       r'commanded \S+ m, replay gives \S+ m$'):
        sdof().restore(steps, times, moved, forces, pressures)
    # a command equal to the replay within round-off (1e-13 relative) is the same command,
    # one 1e-10 off is not
    close = [list(s) for s in strokes]
    close[5][0] *= 1.0 + 1e-13
    assert sdof().restore(steps, times, close, forces, pressures) == 20
    close[5][0] *= 1.0 + 1e-10
    with pytest.raises(ValueError, match='step 5 commanded'):
        sdof().restore(steps, times, close, forces, pressures)
    # at rest (the command 0.0 m) within 1e-15 m absolute
    rest = [list(s) for s in strokes]
    rest[0][0] = 5e-16
    assert sdof().restore(steps, times, rest, forces, pressures) == 20


def test_a_restored_finished_record_starts_as_done():
    _, rows = uninterrupted()
    lp = sdof()
    m = lp.restore([c.step for c in rows], [c.time for c in rows], [c.stroke for c in rows],
                   [c.force for c in rows], [c.pressure for c in rows])   # 1-D: one specimen
    assert m == 20 and lp.last == rows[-1]
    assert lp.command.step == 20 and lp.command.strokes == rows[-1].strokes
    assert lp.missing() == ()
    assert lp.start() is None
    assert (lp.state, lp.reason) == (loop.DONE, '20 steps done')


def test_a_restored_record_s_steps_are_the_committed_ones():
    _, rows = uninterrupted()
    lp = sdof()
    lp.restore([c.step for c in rows[:8]], [c.time for c in rows[:8]],
               [c.strokes for c in rows[:8]], [c.forces for c in rows[:8]],
               [c.pressures for c in rows[:8]])
    assert lp.last == rows[7]                      # every field, energy error included
    assert lp.reference_force == rows[0].forces
    assert lp.start().stroke == rows[8].stroke


def test_specimen_index_and_names():
    lp = loop.PseudoDynamicLoop(params(FULL))
    assert [lp.specimen_index(n) for n in ('fl', 'fr', 'rl', 'rr')] == [0, 1, 2, 3]
    with pytest.raises(ValueError, match=r"specimen must be one of \['fl', 'fr', 'rl', 'rr'\], "
                       r"got 'xx'"):
        lp.specimen_index('xx')
    assert loop.specimen_names(paper_params()) == ('',)
    p = dict(paper_params())
    del p['structure']                             # the SDOF is the default structure
    assert loop.specimen_names(p) == ('',) and loop.PseudoDynamicLoop(p).specimens == ('',)
    assert loop.specimen_names(params(QUARTER)) == ('corner',)


def quarter_record(p, short=0.01):
    """A quarter-car test on a rig that stops `short` of each commanded stroke from u0 (the
    force read there): its strokes, measured strokes and forces (1-D: one specimen)."""
    lp = loop.PseudoDynamicLoop(p)
    springs = lp.experiment.springs
    u0 = lp.experiment.u0
    cmd, rows = lp.start(), []
    while cmd is not None:
        u = cmd.strokes[0]
        lp.on_pressure(cmd.step, float(springs[0].pressure_gauge(u)), True)
        reached = u - short * (u - u0)
        cmd = lp.on_reaction(cmd.step, reached, float(springs[0].force(reached)))
        rows.append((lp.last.stroke, lp.last.measured_stroke, lp.last.force))
    assert lp.state == loop.DONE
    return tuple(np.array(x) for x in zip(*rows))


def test_recorded_run_of_a_quarter_car_every_field():
    # the bump from t = 0, the test at u0 = 10 mm: strokes, forces and references all differ
    p = params(QUARTER, duration=0.1, bump_start=0.0, u0=0.01)
    u0 = 0.01
    strokes, measured, forces = quarter_record(p)
    assert np.ptp(strokes) > 0.02 and strokes[0] == u0
    run = loop.recorded_run(p, strokes, measured, forces)
    assert run.status == 'done' and run.reason == ''
    np.testing.assert_array_equal(run.command[:, 0], strokes - u0)
    np.testing.assert_array_equal(run.measured[:, 0], measured - u0)
    np.testing.assert_array_equal(run.force[:, 0], forces - forces[0])
    np.testing.assert_array_equal(run.r[:, 0], forces - forces[0])
    assert run.force.shape == (101, 1) and np.all(np.isnan(run.stability_ratio))
    assert len(run.stability_ratio) == 101
    part = loop.recorded_run(p, strokes[:40], measured[:40], forces[:40])
    assert (part.status, part.reason) == ('partial', '39 of 100 steps recorded')
    last = loop.recorded_run(p, strokes[:-1], measured[:-1], forces[:-1])
    assert (last.status, last.reason) == ('partial', '99 of 100 steps recorded')
    hold = loop.recorded_run(p, strokes[:1], measured[:1], forces[:1])   # only the hold
    assert (hold.status, len(hold.t), hold.reason) == ('partial', 1, '0 of 100 steps recorded')
    with pytest.raises(ValueError, match='^the record holds no committed step$'):
        loop.recorded_run(p, [], [], [])
    for i, what in enumerate(('strokes', 'measured strokes', 'forces')):
        rows = [strokes, measured, forces]
        rows[i] = np.stack([rows[i], rows[i]], axis=1)
        with pytest.raises(ValueError, match=rf'^the record holds {what} of shape \(101, 2\), '
                           r'the test needs \(101, 1\) \(101 steps, 1 specimens\)$'):
            loop.recorded_run(p, *rows)
    moved = strokes.copy()
    moved[7] += 1e-9
    with pytest.raises(ValueError, match=r'step 7 commanded \S+ m of specimen corner, replay '
                       r'gives \S+ m'):
        loop.recorded_run(p, moved, measured, forces)
    close = strokes.copy()
    close[7] *= 1.0 + 1e-13
    assert loop.recorded_run(p, close, measured, forces).status == 'done'
    close[7] *= 1.0 + 1e-10
    with pytest.raises(ValueError, match='step 7 commanded'):
        loop.recorded_run(p, close, measured, forces)


def test_recorded_run_at_rest_takes_round_off_of_a_zero_stroke():
    # before the bump the quarter car is at rest at u0 = 0: every command is 0.0 m
    p = params(QUARTER, duration=0.02)
    strokes, measured, forces = quarter_record(p)
    assert np.all(strokes == 0.0)
    rest = strokes.copy()
    rest[3] = 5e-16                 # within 1e-15 m of the replay's 0.0
    assert loop.recorded_run(p, rest, measured, forces).status == 'done'
    rest[3] = 5e-15
    with pytest.raises(ValueError, match='step 3 commanded'):
        loop.recorded_run(p, rest, measured, forces)


def test_an_sdof_test_away_from_zero_stroke_is_the_simulation():
    # at u0 = 10 mm the preload is the hold's reading: the stepper starts from r = 0 there
    lp = sdof(u0=0.01)
    cmd, strokes = lp.start(), []
    while cmd is not None:
        strokes.append(cmd.stroke)
        cmd = answer(lp, cmd)
    run = lp.experiment.simulate()
    np.testing.assert_array_equal(strokes, run.u)
    assert strokes[0] == 0.01 and lp.last.restoring[0] == run.r[-1]


def test_recorded_run_keeps_a_scheme_s_stability_ratio():
    p = params(QUARTER, duration=0.05, scheme='alpha_os', alpha=-0.1)
    lp = loop.PseudoDynamicLoop(p)
    cmd, rows, ratios = lp.start(), [], []
    while cmd is not None:
        cmd = answer(lp, cmd)
        rows.append((lp.last.strokes, lp.last.measured_strokes, lp.last.forces))
        ratios.append(float(lp.stepper.stability_ratio))
    strokes, measured, forces = (np.array(x) for x in zip(*rows))
    run = loop.recorded_run(p, strokes, measured, forces)
    np.testing.assert_array_equal(run.stability_ratio[1:], ratios[1:])
    assert np.all(np.isfinite(run.stability_ratio))


def test_restore_of_the_hold_alone_and_the_command_it_leaves():
    strokes, rows = uninterrupted()
    lp = sdof()
    assert lp.restore([0], [0.0], [rows[0].strokes], [rows[0].forces],
                      [rows[0].pressures]) == 0
    assert lp.last == rows[0]                 # step 0: time 0, no restoring force, the set-point
    assert lp.command == loop.Command(0, 0.0, (0.0,), rows[0].pressure_setpoints)
    assert lp.start().stroke == strokes[1]
    again = sdof()
    again.restore([c.step for c in rows[:6]], [c.time for c in rows[:6]],
                  [c.strokes for c in rows[:6]], [c.forces for c in rows[:6]],
                  [c.pressures for c in rows[:6]])
    c = rows[5]
    assert again.command == loop.Command(5, c.time, c.strokes, c.pressure_setpoints)
    for i, what in enumerate(('strokes', 'forces', 'pressures')):
        cols = [[c.strokes for c in rows], [c.forces for c in rows], [c.pressures for c in rows]]
        cols[i] = [x * 2 for x in cols[i]]
        with pytest.raises(ValueError, match=rf'^the record holds {what} of shape \(21, 2\), '
                           r'the test needs \(21, 1\) \(21 steps, 1 specimens\)$'):
            sdof().restore([c.step for c in rows], [c.time for c in rows], *cols)


def test_measurements_after_an_abort_are_ignored():
    lp = sdof(max_force=30000.0)
    cmd = to_step(lp, 1)
    lp.on_pressure(cmd.step, cmd.pressure_gauge, True)
    lp.on_reaction(cmd.step, cmd.stroke, 4e4)
    assert lp.state == loop.ABORTED and lp.last.step == 1
    ignored = lp.ignored
    spring = lp.experiment.spring
    assert lp.on_pressure(cmd.step, cmd.pressure_gauge, True) is None
    assert lp.on_reaction(cmd.step, cmd.stroke, float(spring.force(cmd.stroke))) is None
    assert lp.ignored == ignored + 2 and lp.last.step == 1 and lp.state == loop.ABORTED


def test_unsettled_pressures_are_counted_and_an_unknown_settle_time_is_said_so():
    p = dict(paper_params(**SHORT))
    p.pop('max_settle_time', None)             # the integrator's table sets it; here unknown
    lp = on_springs(loop.PseudoDynamicLoop(p))
    cmd = to_step(lp, 1)
    for _ in range(2):
        lp.on_reaction(cmd.step, cmd.stroke, float(lp.experiment.spring.force(cmd.stroke)))
        lp.on_pressure(cmd.step, 2.1e5, False)
        assert lp.state == loop.HOLDING
        assert lp.reason.endswith('within max_settle_time = nan s; the step is held, '
                                  'not committed')
        cmd = lp.resume()
    assert lp.unsettled == 2


def test_pause_at_step_1_and_no_pause_without_the_parameter():
    lp = sdof(pause_at_step=1)
    cmd = lp.start()
    while cmd is not None:
        cmd = answer(lp, cmd)
    assert (lp.state, lp.last.step) == (loop.PAUSED, 1)
    p = dict(paper_params(**SHORT))
    del p['pause_at_step']
    lp = on_springs(loop.PseudoDynamicLoop(p))
    cmd = lp.start()
    while cmd is not None:
        cmd = answer(lp, cmd)
    assert lp.state == loop.DONE


def test_the_energy_trip_s_whole_reason():
    lp = sdof(max_energy_error=1e-7)
    cmd = lp.start()
    while cmd is not None:
        cmd = answer(lp, cmd)
    t = lp.trip
    assert t.limit == 'max_energy_error' and lp.state == loop.HOLDING
    assert lp.reason == (f'max_energy_error exceeded at step {t.step}: {t.value:.6g} 1 > '
                         '1e-07 1 (energy balance error after the committed step; nothing '
                         'further is commanded)')


def test_restore_at_rest_takes_round_off_of_a_zero_stroke():
    p = params(QUARTER, duration=0.02)
    lp = loop.PseudoDynamicLoop(p)
    cmd, rows = lp.start(), []
    while cmd is not None:
        cmd = answer(lp, cmd)
        rows.append(lp.last)
    cols = [[c.step for c in rows], [c.time for c in rows], [list(c.strokes) for c in rows],
            [c.forces for c in rows], [c.pressures for c in rows]]
    assert all(s == [0.0] for s in cols[2])
    cols[2][3] = [5e-16]                      # within 1e-15 m of the replay's 0.0
    assert loop.PseudoDynamicLoop(p).restore(*cols) == 20
    cols[2][3] = [5e-15]
    with pytest.raises(ValueError, match='step 3 commanded'):
        loop.PseudoDynamicLoop(p).restore(*cols)


def test_each_command_carries_its_step_s_time():
    """A command's time is the time the step reaches, t_n = n dt from t0 = 0 (the record's
    time base): the paper case's 20 commands and the quarter car's."""
    lp = sdof()
    cmd, times = lp.start(), []
    while cmd is not None:
        times.append((cmd.step, cmd.time))
        cmd = answer(lp, cmd)
    dt = paper_params(**SHORT)['dt']
    assert [s for s, _ in times] == list(range(21))
    np.testing.assert_allclose([t for _, t in times], np.arange(21) * dt, rtol=0, atol=1e-15)
    lp = loop.PseudoDynamicLoop(params(QUARTER, duration=0.01))
    cmd = lp.start()
    for n in range(1, 5):
        cmd = answer(lp, cmd)
        assert cmd.step == n and cmd.time == pytest.approx(n * lp.experiment.dt, abs=1e-15)


def test_a_set_point_below_ambient_trips_the_pressure_limit_before_it_is_sent():
    # 1 kPa gauge in the bellows, 101,325 Pa ambient, and a 2 kN pull: the spring extends, its
    # gas expands and the gas-law set-point falls below ambient, which no regulator can make.
    lp = sdof(p_ambient=101325.0, p0_gauge=1000.0, force=-2000.0, duration=0.2,
              max_stroke=0.05, max_stroke_increment=0.05)
    cmd, sent = lp.start(), []
    while cmd is not None:
        sent.append(cmd.pressure_gauge)
        cmd = answer(lp, cmd)
    t = lp.trip
    assert (t.limit, t.threshold, t.hold) == ('max_pressure', 0.0, False)
    assert -101325.0 < t.value < 0.0                     # sub-ambient, above a full vacuum
    assert min(sent) >= 0.0 and len(sent) == t.step      # never sent; steps 0 .. t.step - 1
    assert lp.state == loop.ABORTED and lp.last.step == t.step - 1 and lp.last.strokes[0] < 0.0
    assert lp.reason == (f'pressure set-point at step {t.step}: {t.value:.6g} Pa gauge is below '
                         '0 Pa gauge: a regulator cannot draw a vacuum')


def test_a_step_0_set_point_out_of_range_aborts_before_anything_is_sent():
    # Step 0's set-point is the initial pressure: below ambient, or above max_pressure, the
    # test aborts at start whatever the policy (there is no step to hold at).
    for extra, value, threshold in ((dict(p_ambient=101325.0, p0_gauge=-1000.0), -1000.0, 0.0),
                                    (dict(p0_gauge=2.0e6, max_pressure_policy='hold'), 2.0e6,
                                     1.0e6)):
        lp = sdof(**extra)
        assert lp.start() is None and lp.command is None
        t = lp.trip
        assert (t.step, t.limit, t.value, t.threshold, t.hold) == (0, 'max_pressure', value,
                                                                  threshold, False)
        assert lp.state == loop.ABORTED and lp.reason.endswith('(step 0: the test aborts)')


def test_a_sealed_bellows_set_point_may_fall_below_ambient():
    # With regulator=off nothing acts on the set-point: the extension of the test above runs on
    # past the step where a regulated test aborts, its set-points below ambient.
    common = dict(p_ambient=101325.0, p0_gauge=1000.0, force=-2000.0, duration=0.2,
                  max_stroke=0.05, max_stroke_increment=0.05)
    regulated = sdof(**common)
    cmd = regulated.start()
    while cmd is not None:
        cmd = answer(regulated, cmd)
    # (regulator is a rig-side parameter: the integrator's table has it, this core one not)
    sealed = on_springs(loop.PseudoDynamicLoop({**paper_params(**{**SHORT, **common}),
                                                'regulator': 'off'}))
    cmd, sent = sealed.start(), []
    while cmd is not None and cmd.step <= regulated.trip.step:
        sent.append(cmd.pressure_gauge)
        cmd = answer(sealed, cmd)
    assert sealed.trip is None and len(sent) == regulated.trip.step + 1 and sent[-1] < 0.0
