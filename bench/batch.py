"""Benchmark (not a test) of `airspring batch`: tests per hour against the tests run at a time.

    cd /work/main && . ./env.sh && python bench/batch.py [--tests 8] [--jobs 1,2,3] [--rounds 2]
        [--case paper-step-10kN] [--set duration=0.2] [--separate]

Each round runs one batch of `--tests` tests for each `--jobs` value, in turn (1, 2, 3, 1, 2, 3,
...), in a scratch directory: `airspring batch --case CASE --vary damping=0,1,2,... --jobs N`,
one test per damping value (N s/m), each test composed unless --separate. Figures per batch:
the wall time of the whole command, tests per hour (tests / wall time), and the median of the
tests' own wall times (batch.csv's wall_s: `airspring run` start to exit). The load average is
taken at the start of each batch, and this machine's pure-Python speed at the start and the end
(closed_loop.python_speed). The last line is one JSON object with every figure.
"""

import argparse
import csv
import json
import os
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from closed_loop import python_speed  # noqa: E402


def one_batch(workdir: pathlib.Path, case: str, sets, tests: int, jobs: int,
              separate: bool, label: str) -> dict:
    out = workdir / label
    cmd = ['airspring', 'batch', '--case', case, *sum((['--set', s] for s in sets), []),
           '--vary', 'damping=' + ','.join(str(i) for i in range(tests)),
           '--jobs', str(jobs), '--out', str(out), *(['--separate'] if separate else [])]
    load = os.getloadavg()[0]
    t0 = time.monotonic()
    done = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.monotonic() - t0
    if done.returncode != 0:
        raise SystemExit(f'batch {label} exited {done.returncode}: {done.stderr[-2000:]}')
    with open(out / 'batch.csv', newline='') as f:
        rows = list(csv.DictReader(f))
    return {'jobs': jobs, 'wall_s': round(wall, 2), 'tests_per_hour': round(tests / wall * 3600),
            'test_wall_s_median': round(statistics.median(float(r['wall_s']) for r in rows), 2),
            'loadavg_start': round(load, 2)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--tests', type=int, default=8)
    ap.add_argument('--jobs', default='1,2,3')
    ap.add_argument('--rounds', type=int, default=2)
    ap.add_argument('--case', default='paper-step-10kN')
    ap.add_argument('--set', action='append', default=None)
    ap.add_argument('--separate', action='store_true')
    args = ap.parse_args(argv)
    sets = args.set or ['duration=0.2']
    jobs = [int(j) for j in args.jobs.split(',')]
    result = {'case': args.case, 'sets': sets, 'tests': args.tests,
              'separate': args.separate, 'cpus': os.cpu_count(),
              'python_loop_ms_start': python_speed(), 'runs': []}
    with tempfile.TemporaryDirectory(prefix='airspring-bench-batch-') as tmp:
        for r in range(args.rounds):
            for j in jobs:
                fig = one_batch(pathlib.Path(tmp), args.case, sets, args.tests, j,
                                args.separate, f'r{r}-j{j}')
                print(json.dumps(fig), flush=True)
                result['runs'].append(fig)
    result['python_loop_ms_end'] = python_speed()
    for j in jobs:
        mine = [f['tests_per_hour'] for f in result['runs'] if f['jobs'] == j]
        result[f'jobs{j}_tests_per_hour'] = statistics.median(mine)
        result[f'jobs{j}_tests_per_hour_runs'] = mine
    print(json.dumps(result))
    return 0


if __name__ == '__main__':
    sys.exit(main())
