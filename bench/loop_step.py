"""Benchmark (not a test) of the integrator's per-step work: `PseudoDynamicLoop` without ROS.

    cd /work/main && . ./env.sh && python bench/loop_step.py              # 3,000 steps, 5 runs
    python bench/loop_step.py --steps 1000 --repeats 3 --cases sdof

The integrator node calls `on_pressure` and `on_reaction` of `airspring_core.loop` for each
step of each specimen; the last reaction of a step commits it (scheme, energy balance, checks)
and proposes the next command. This drives the loop in a tight loop, answering every command
with the case's own spring model (its force at the commanded stroke; the pressure at its
set-point, settled), and times those calls only, with `time.perf_counter` (wall) and
`time.thread_time` (CPU of this thread). Cases:

- sdof: paper-malmedahl with damping 6,500 N s/m and max_stroke 1 m (bench/closed_loop.py's);
- quarter: quarter-car-iso8608-C (2 DOFs, one spring, the ISO 8608 class C road);
- full: full-car-bump (7 DOFs, four springs, the bump road).

Each runs to DONE. The last line of output is one JSON object: per case the median and the runs
of the thread-CPU microseconds per step (`<case>_us_per_step`, `<case>_runs`), with the steps,
the repeats, the load average at the start and the machine.
"""

import argparse
import json
import os
import platform
import statistics
import time

CASES = {
    'sdof': ('paper-malmedahl', {'damping': 6500.0, 'max_stroke': 1.0}),
    'quarter': ('quarter-car-iso8608-C', {}),
    'full': ('full-car-bump', {}),
}


def run_case(case: str, steps: int) -> float:
    """Thread-CPU microseconds per step of one run of `case` to DONE."""
    from airspring_core import loop
    from airspring_integrator import config

    name, extra = CASES[case]
    params = config.test_parameters(name, extra={'dt': 1e-3, 'duration': steps * 1e-3,
                                                 'case': 'bench-loop-step', **extra})
    test = loop.PseudoDynamicLoop({**{k: p.default for k, p in config.PARAMETERS.items()},
                                   **params})
    springs = [test.experiment.spring] if case == 'sdof' else test.experiment.springs
    cmd = test.start()
    n, cpu = 0, 0.0
    while cmd is not None:
        forces = [float(springs[j].force(cmd.strokes[j])) for j in range(test.k)]
        c0 = time.thread_time()
        out = None
        for j in range(test.k):
            out = test.on_pressure(cmd.step, cmd.pressures_gauge[j], True, j) or out
        for j in range(test.k):
            out = test.on_reaction(cmd.step, cmd.strokes[j], forces[j], j) or out
        cpu += time.thread_time() - c0
        cmd, n = out, n + 1
    if test.state != loop.DONE:
        raise SystemExit(f'{case}: the loop ended {loop.STATE_NAMES[test.state]} at step {n}: '
                         f'{test.reason}')
    return cpu / n * 1e6


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--steps', type=int, default=3000, help='steps per run (dt = 1 ms)')
    ap.add_argument('--repeats', type=int, default=5, help='runs per case; the median is kept')
    ap.add_argument('--cases', default=','.join(CASES), help='comma-separated: sdof,quarter,full')
    args = ap.parse_args(argv)
    cases = [c.strip() for c in args.cases.split(',') if c.strip()]
    unknown = [c for c in cases if c not in CASES]
    if unknown:
        ap.error(f'--cases: {unknown[0]!r} is not one of {", ".join(CASES)}')
    result = {'steps': args.steps, 'repeats': args.repeats,
              'loadavg_start': list(os.getloadavg()), 'cpus': os.cpu_count(),
              'python': platform.python_version()}
    for case in cases:
        runs = []
        for i in range(args.repeats):
            runs.append(run_case(case, args.steps))
            print(f'  {case:8s} run {i}: {runs[-1]:7.1f} us/step (thread CPU)', flush=True)
        result[f'{case}_us_per_step'] = statistics.median(runs)
        result[f'{case}_runs'] = runs
        print(f'{case}: median {statistics.median(runs):.1f} us/step', flush=True)
    print(json.dumps(result))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
