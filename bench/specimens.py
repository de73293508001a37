"""Steps per second of the node graph with one specimen against four (issue 11).

Runs `airspring run` (real processes, real DDS, real bag, the sim backend) of the quarter car
(one corner: one rig, bellows and pressure controller) and of the full car (four corners: four
of each, in namespaces fl, fr, rl, rr, under one integrator), both on the bump road for the same
number of steps, and prints each run's steps/s as the run's summary measures it (from the
recorded command times), plus the ratio. It is a benchmark, not a test: it asserts nothing.

    cd /work/main && . ./env.sh && python bench/specimens.py              # 500 steps, 2 repeats
    python bench/specimens.py --steps 200 --repeats 1                     # quick look

The last line of output is one JSON object: `one_corner_steps_per_s`, `four_corner_steps_per_s`
(the best of the repeats), `ratio`, `steps`, `repeats`, `cpus`, and the load average before
the first run (the figures are noisy on a shared machine; bench/README.md).
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile

CASES = {'one_corner': 'quarter-car-iso8608-C', 'four_corner': 'full-car-bump'}


def steps_per_second(case: str, steps: int, cwd: str, compose: bool = False) -> float:
    """One `airspring run` of `case` for `steps` steps of 1 ms (`--compose` with `compose`;
    `--no-plot`: nothing but the test in its process while the steps are timed); its summary's
    steps/s."""
    out = subprocess.run(['airspring', 'run', '--case', case, '--set', f'duration={steps / 1000}',
                          '--set', 'road=bump', '--set', 'bump_start=3.2', '--bag',
                          os.path.join(cwd, f'{case}-bag'), '--json', '--no-plot']
                         + (['--compose'] if compose else []),
                         capture_output=True, text=True, timeout=600, cwd=cwd)
    if out.returncode != 0:
        raise SystemExit(f'airspring run --case {case} failed: {out.stderr.strip()[-500:]}')
    summary = json.loads(out.stdout)
    if summary['steps'] != steps:
        raise SystemExit(f'{case}: {summary["steps"]} steps recorded, {steps} expected')
    return float(summary['steps_per_second'])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--steps', type=int, default=500, help='steps per run (dt = 1 ms)')
    ap.add_argument('--repeats', type=int, default=2, help='runs per graph; the best is kept')
    args = ap.parse_args(argv)
    load = os.getloadavg()[0]
    best = {}
    for i in range(args.repeats):
        for name, case in CASES.items():
            with tempfile.TemporaryDirectory(prefix='bench-specimens-') as cwd:
                rate = steps_per_second(case, args.steps, cwd)
            print(f'{name:12s} {case:24s} run {i + 1}: {rate:8.1f} steps/s', flush=True)
            best[name] = max(best.get(name, 0.0), rate)
    result = {'one_corner_steps_per_s': round(best['one_corner'], 1),
              'four_corner_steps_per_s': round(best['four_corner'], 1),
              'ratio': round(best['four_corner'] / best['one_corner'], 3),
              'steps': args.steps, 'repeats': args.repeats, 'cpus': os.cpu_count(),
              'load_average_before': round(load, 2)}
    print(json.dumps(result))
    return 0


if __name__ == '__main__':
    sys.exit(main())
