"""Benchmark (not a test) of a whole test's wall time: `airspring run` from the command to its
exit, as someone running many short tests a day sees it.

    cd /work/main && . ./env.sh && python bench/run_wall.py [--case paper-step-10kN] [--runs 5]
                                                            [--no-plot] [--set KEY=VALUE ...]

Each run is exactly the CLI, `airspring run --case CASE --bag ...` (separate processes) and the
same with `--compose`, alternating, in a fresh directory. Per run it prints the wall time from
the command to its exit and where it went, from the run's own logs (their ROS time stamps, the
same clock as this script's `time.time()`):
- start: to the last node's "active" (process starts, imports, parameters, lifecycle);
- test: from there to the integrator's "test DONE" (discovery, the start, the steps, the end);
- stop: from there to the recorder's "closed" (stopping the nodes, closing the bag);
- report: from there to the exit (the summary and report.png from the bag; with --no-plot,
  `airspring run --no-plot`, the summary only).
The last line is one JSON object with the medians per mode, every run's figures and the load
average at the start of each run.
"""

import argparse
import json
import os
import pathlib
import re
import statistics
import subprocess
import tempfile
import time

# (a corner's node logs as 'fl.rig')
LOG_LINE = re.compile(r'\[INFO\] \[(\d+\.\d+)\] \[([\w.]+)\]: (.*)')
MODES = {'separate': [], 'composed': ['--compose']}


def marks(run_dir: pathlib.Path) -> dict:
    """The log times (time.time() seconds) of the phases' ends in one run directory."""
    active, done, closed = [], None, None
    for log in (run_dir / 'logs').glob('*.log'):
        for line in log.read_text().splitlines():
            m = LOG_LINE.match(line)
            if not m:
                continue
            t, node, text = float(m[1]), m[2], m[3]
            if text.startswith('active') or text.startswith('recording'):
                active.append(t)
            elif node == 'integrator' and text.startswith('test '):
                done = t
            elif node == 'recorder' and text.startswith('closed'):
                closed = t
    if not active or done is None or closed is None:
        raise RuntimeError(f'{run_dir}: the logs lack a phase (active {len(active)}, '
                           f'done {done}, closed {closed})')
    return {'active': max(active), 'done': done, 'closed': closed}


def one_run(case: str, mode: str, workdir: pathlib.Path, extra=()) -> dict:
    workdir.mkdir(parents=True)
    load = os.getloadavg()[0]
    t0 = time.time()
    out = subprocess.run(['airspring', 'run', '--case', case, *MODES[mode], *extra, '--bag',
                          'bag', '--json'], cwd=workdir, capture_output=True, text=True)
    t1 = time.time()
    if out.returncode != 0:
        raise RuntimeError(f'{mode} run failed (exit {out.returncode}): {out.stderr[-500:]}')
    summary = json.loads(out.stdout)
    m = marks(workdir / summary['run_dir'])
    return {'mode': mode, 'wall_s': t1 - t0, 'start_s': m['active'] - t0,
            'test_s': m['done'] - m['active'], 'stop_s': m['closed'] - m['done'],
            'report_s': t1 - m['closed'], 'steps': summary['steps'],
            'steps_per_s': summary['steps_per_second'], 'loadavg_start': load}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--case', default='paper-step-10kN')
    ap.add_argument('--runs', type=int, default=5, help='runs of each mode (default 5)')
    ap.add_argument('--workdir', help='where the runs go (default a new temporary directory)')
    ap.add_argument('--no-plot', action='store_true', help='airspring run --no-plot')
    ap.add_argument('--set', action='append', default=[], metavar='KEY=VALUE',
                    help="airspring run's --set (repeatable), e.g. duration=0.5")
    args = ap.parse_args()
    if args.runs < 1:
        ap.error(f'--runs {args.runs}: at least 1')
    root = pathlib.Path(args.workdir or tempfile.mkdtemp(prefix='airspring-run-wall-'))
    runs = []
    for i in range(args.runs):
        for mode in MODES:
            extra = ['--no-plot'] * args.no_plot + [a for kv in args.set for a in ('--set', kv)]
            r = one_run(args.case, mode, root / f'{mode}-{i}', extra)
            runs.append(r)
            print(f'{mode:9s} run {i}: {r["wall_s"]:5.2f} s wall = start {r["start_s"]:4.2f} + '
                  f'test {r["test_s"]:4.2f} + stop {r["stop_s"]:4.2f} + report '
                  f'{r["report_s"]:4.2f} ({r["steps"]} steps, {r["steps_per_s"]:.0f} steps/s; '
                  f'load {r["loadavg_start"]:.2f})', flush=True)
    result = {'case': args.case, 'runs_per_mode': args.runs, 'no_plot': args.no_plot,
              'sets': args.set}
    for mode in MODES:
        mine = [r for r in runs if r['mode'] == mode]
        for key in ('wall_s', 'start_s', 'test_s', 'stop_s', 'report_s'):
            result[f'{mode}_{key}'] = statistics.median(r[key] for r in mine)
        result[f'{mode}_tests_per_hour'] = 3600.0 / result[f'{mode}_wall_s']
    result['runs'] = runs
    print(json.dumps(result))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
