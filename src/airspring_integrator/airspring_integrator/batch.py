"""`airspring batch`: many simulated tests, a few at a time, and one table of their figures.

The tests are every case given times every combination of the `--vary KEY=V1,V2,...` values,
with the `--set` items common to all. Each test is `airspring run` in a process of its own, on a
ROS domain of its own (`isolation.claim_domain`), so tests that run at the same time never see
each other; a simulated test's trajectory depends on its steps, not on their timing, so it is
the same whether it ran alone or beside others.

Every test is checked before the first one starts, as `airspring run` checks it: a bad value in
any of them is one line naming the test and the parameter (exit 2), and nothing is started or
created. The batch directory then holds:

    batch.csv, batch.json   one row per test: its varied values, exit code, final state, reason,
                            wall time and the summary's figures (a vehicle's per-corner figures
                            as key.fl, key.fr, ...); rewritten as each test ends
    <test>/                 the test's run directory (bag/, logs/, report.png with --plot)
    logs/<test>.log         what `airspring run` printed on its terminal
    logs/<test>.json        its summary, as `airspring run --json` prints it

Exit codes: 0 every test finished with a complete record; 1 one or more did not (their rows say
why); 2 bad input, nothing started; 130 interrupted: the running tests are stopped as Ctrl-C
stops `airspring run` (each aborts and keeps its bag), and the tests not started are listed as
such.
"""

import itertools
import json
import math
import os
import pathlib
import re
import signal
import time
from dataclasses import dataclass
from typing import Callable, Optional, Sequence

from airspring_integrator import config
from airspring_integrator.processes import NodeProcess, stop_all
from airspring_integrator.run import (BAG_OVERHEAD_BYTES, _default_dir, check_space,
                                      expected_bag_bytes, free_space, prepare)

# Summary entries that are not figures of the test (the series, paths, lists).
NOT_FIGURES = ('series', 'bag', 'run_dir', 'test_id', 'limit_events', 'restarts', 'case',
               'exit_code')
ROW_HEAD = ('test', 'case', 'exit_code', 'final_state', 'test_finished', 'record_complete',
            'reason', 'wall_s')
NOT_STARTED = 'NOT_STARTED'
# The most tests at a time: each claims a ROS domain, and there are 232 (isolation.py).
MAX_JOBS = 64
# [characters] a test's directory name at most (the index keeps names apart; the values are
# in the table)
MAX_NAME = 120
# [s] a running test's time to abort and report after Ctrl-C, before it is stopped harder (a
# second Ctrl-C stops it harder at once)
STOP_GRACE = 30.0


class BatchError(ValueError):
    """Bad input to the batch, found before anything started (exit code 2)."""


@dataclass(frozen=True)
class Planned:
    """One test of the batch: its case, its varied `--set` items and its directory name."""

    index: int
    case: Optional[str]
    varied: tuple  # ((key, text), ...)
    name: str

    def sets(self, common: Sequence[str]) -> list:
        return [*common, *(f'{k}={v}' for k, v in self.varied)]


def parse_vary(items: Sequence[str]) -> list:
    """`KEY=V1,V2,...` items -> [(key, [text, ...]), ...], each value checked as `--set` would
    check it; a key given twice, or with no value, is refused. (A value cannot hold a comma.)"""
    out, seen = [], set()
    for item in items:
        key, eq, text = item.partition('=')
        key = key.strip()
        values = [v.strip() for v in text.split(',')]
        if not eq or not key:
            raise BatchError(f'--vary expects KEY=V1,V2,..., got {item!r}')
        if key in seen:
            raise BatchError(f'--vary {key} is given twice; list all its values in one --vary')
        if not all(values):
            raise BatchError(f'--vary {key}: an empty value in {text!r} (values are separated '
                             'by commas)')
        for v in values:
            try:
                config.parse_sets([f'{key}={v}'])
            except ValueError as exc:
                raise BatchError(f'--vary {key}: {exc}'.replace(' in --set', '')) from None
        seen.add(key)
        out.append((key, values))
    return out


def _slug(text: str) -> str:
    return re.sub(r'[^A-Za-z0-9_.=+-]+', '_', text)


def _case_label(case: Optional[str]) -> str:
    """A case's name in a test's name: the name, or a case file's name without .yaml."""
    if not case:
        return 'custom'
    name = pathlib.Path(case).name
    return re.sub(r'\.ya?ml$', '', name)


def plan(cases: Sequence[Optional[str]], vary: Sequence[tuple]) -> list:
    """Every case times every combination of the varied values, in order (the last `--vary`
    changing fastest). A test's name is its index, case and values, cut to MAX_NAME
    characters."""
    keys = [k for k, _ in vary]
    tests = []
    for case in cases or [None]:
        for combo in itertools.product(*(values for _, values in vary)):
            index = len(tests) + 1
            varied = tuple(zip(keys, combo))
            name = '-'.join([f'{index:03d}', _case_label(case),
                             *(f'{k}={v}' for k, v in varied)])
            tests.append(Planned(index, case, varied, _slug(name)[:MAX_NAME]))
    return tests


def check(tests: Sequence[Planned], common: Sequence[str], vary: Sequence[tuple],
          out: pathlib.Path, jobs: int = 1) -> None:
    """Every test's parameters and pre-flight checks, as `airspring run` makes them, the
    batch directory's name and the free space of all the bags (`jobs` written at a time); the
    first failure as a BatchError naming the test."""
    both = sorted({k for k, _ in vary} & {item.partition('=')[0].strip() for item in common})
    if both:
        raise BatchError(f'{both[0]} is given in both --set and --vary; give it in one')
    if out.exists():
        raise BatchError(f'batch directory {out} already exists (refusing to overwrite)')
    steps = []
    for t in tests:
        try:
            params = config.test_parameters(t.case, t.sets(common))
            prepare(params, None, 'sim', str(out / t.name))
            steps.append(int(round(params['duration'] / params['dt'])))
            check_space(out / t.name / 'bag', steps[-1])
        except (ValueError, OSError) as exc:
            text = ' '.join(str(exc).split())
            raise BatchError(f'test {t.name}: {text}') from None
    # Every test's bag is kept; a bag's SQLite WAL only while it is written (BagWriter.close
    # folds it in), so `jobs` of them at a time.
    wal = BAG_OVERHEAD_BYTES
    need = sum(expected_bag_bytes(n) - wal for n in steps) + min(jobs, len(steps)) * wal
    free = free_space(out)
    if free < need:
        raise BatchError(f'not enough free space for the bags of the {len(tests)} tests in '
                         f'{out}: {free} bytes free, {need} needed ({sum(steps)} steps in all, '
                         f'and the WAL of {min(jobs, len(steps))} bags written at a time)')


def default_dir() -> pathlib.Path:
    """runs/batch-<timestamp>"""
    return _default_dir('batch')


def _flat(summary: dict) -> dict:
    """The summary's figures: scalars as they are, a per-specimen mapping as key.name."""
    out = {}
    for key, value in summary.items():
        if key in NOT_FIGURES or key in ROW_HEAD:
            continue
        if isinstance(value, dict):
            for sub, v in value.items():
                if not isinstance(v, (dict, list)):
                    out[f'{key}.{sub}'] = v
        elif not isinstance(value, list):
            out[key] = value
    return out


def read_summary(path: pathlib.Path) -> dict:
    """The summary `airspring run --json` printed: the last line of its stdout that is a JSON
    object ({} if none)."""
    try:
        lines = path.read_text(errors='replace').splitlines()
    except OSError:
        return {}
    for line in reversed(lines):
        line = line.strip()
        if line.startswith('{'):
            try:
                found = json.loads(line)
            except json.JSONDecodeError:
                continue
            if isinstance(found, dict):
                return found
    return {}


def _row(t: Planned, code: Optional[int], summary: dict, wall: Optional[float],
         log: pathlib.Path) -> dict:
    row = {'test': t.name, 'case': t.case or '', **dict(t.varied)}
    if code is None:
        row.update(exit_code='', final_state=NOT_STARTED, test_finished=False,
                   record_complete=False, reason='not started (the batch was interrupted)',
                   wall_s='')
        return row
    reason = summary.get('reason', '')
    if not summary:  # no summary: the run failed before it had one; its last words say why
        lines = [ln for ln in log.read_text(errors='replace').splitlines() if ln.strip()] \
            if log.exists() else []
        reason = lines[-1] if lines else f'airspring run exited with code {code}'
    row.update(exit_code=code, final_state=summary.get('final_state', 'FAILED'),
               test_finished=summary.get('test_finished', False),
               record_complete=summary.get('record_complete', False), reason=reason,
               wall_s=round(wall, 3))
    row.update(_flat(summary))
    return row


def _value(v) -> str:
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, float):
        return '' if not math.isfinite(v) else repr(v)
    return '' if v is None else str(v)


def write_tables(out: pathlib.Path, rows: Sequence[dict]) -> None:
    """batch.csv and batch.json, written whole to temporary names and renamed over the old."""
    import csv
    columns = []
    for row in rows:
        columns += [k for k in row if k not in columns]
    tmp = out / '.batch.csv.tmp'
    with open(tmp, 'w', newline='') as f:
        w = csv.writer(f)
        w.writerow(columns)
        for row in rows:
            w.writerow([_value(row.get(c)) for c in columns])
    tmp.replace(out / 'batch.csv')
    tmp = out / '.batch.json.tmp'
    from airspring_integrator.report import to_json
    tmp.write_text(to_json(list(rows), indent=1) + '\n')
    tmp.replace(out / 'batch.json')


def run_batch(tests: Sequence[Planned], common: Sequence[str], out: pathlib.Path, jobs: int,
              compose: bool = True, plot: bool = False,
              progress: Optional[Callable[[str], None]] = None) -> list:
    """Run `tests`, at most `jobs` at a time; returns their rows (in the tests' order).

    A Ctrl-C (SIGINT; only counted while this runs, so that it cannot land between a test's
    start and its bookkeeping) stops the running tests as Ctrl-C stops `airspring run`: they
    abort and keep their bags, within STOP_GRACE s or at once on a second Ctrl-C. The tables
    then list the tests not started as such, and KeyboardInterrupt is raised. On any other
    error the running tests are stopped too, and the tables written, before it is raised."""
    logs = out / 'logs'
    logs.mkdir(parents=True, exist_ok=True)
    rows: dict = {}
    pending = list(tests)
    running: dict = {}  # NodeProcess -> (test, start time, files)
    interrupts = [0]

    def finish(proc: NodeProcess, code: int) -> None:
        t, start, files = running[proc]
        for f in files:
            f.close()
        rows[t.index] = _row(t, code, read_summary(logs / f'{t.name}.json'),
                             time.monotonic() - start, logs / f'{t.name}.log')
        del running[proc]
        write_tables(out, [rows[k] for k in sorted(rows)])
        if progress is not None:
            row = rows[t.index]
            why = f': {row["reason"]}' if row['reason'] else ''
            progress(f'[{len(rows)}/{len(tests)}] {t.name}: {row["final_state"]} '
                     f'(exit {code}) in {row["wall_s"]:.1f} s{why}')

    def stop_running() -> None:
        procs = list(running)
        for proc in procs:
            proc.send(signal.SIGINT)
        deadline = time.monotonic() + STOP_GRACE
        seen = interrupts[0]
        while any(p.poll() is None for p in procs) and time.monotonic() < deadline and \
                interrupts[0] <= seen:
            time.sleep(0.05)
        for proc, code in zip(procs, stop_all(procs, grace=3.0)):
            finish(proc, code)

    def on_sigint(signum, frame):
        interrupts[0] += 1

    previous = signal.signal(signal.SIGINT, on_sigint)
    try:
        while (pending or running) and not interrupts[0]:
            while pending and len(running) < jobs and not interrupts[0]:
                t = pending[0]
                args = ['run', *(['--case', t.case] if t.case else []),
                        *itertools.chain.from_iterable(('--set', s) for s in t.sets(common)),
                        '--run-dir', str(out / t.name), '--json',
                        *(['--compose'] if compose else []), *([] if plot else ['--no-plot'])]
                files = (open(logs / f'{t.name}.json', 'w'), open(logs / f'{t.name}.log', 'w'))
                try:
                    proc = NodeProcess('airspring_integrator', 'airspring', args=args,
                                       log=files[1], stdout=files[0])
                except BaseException:
                    for f in files:
                        f.close()
                    raise
                running[proc] = (t, time.monotonic(), files)
                pending.pop(0)
            for proc in list(running):
                code = proc.poll()
                if code is not None:
                    finish(proc, code)
            time.sleep(0.05)
    finally:
        try:
            if running:
                stop_running()
            for t in tests:
                if t.index not in rows:
                    rows[t.index] = _row(t, None, {}, None, logs / f'{t.name}.log')
            write_tables(out, [rows[k] for k in sorted(rows)])
        finally:
            signal.signal(signal.SIGINT, previous)
    if interrupts[0]:
        raise KeyboardInterrupt
    return [rows[k] for k in sorted(rows)]


def make_dir(path: pathlib.Path) -> pathlib.Path:
    """Create the batch directory (refused if it exists)."""
    try:
        path.mkdir(parents=True)
    except FileExistsError:
        raise BatchError(f'batch directory {path} already exists (refusing to overwrite)') \
            from None
    except OSError as exc:
        raise BatchError(f'cannot create the batch directory {path}: {exc.strerror}') from None
    return path


def validate_jobs(jobs: int) -> int:
    if not 1 <= jobs <= MAX_JOBS:
        raise BatchError(f'--jobs {jobs}: the tests run at a time must be 1..{MAX_JOBS}')
    return jobs


def default_jobs() -> int:
    """The CPUs this process may run on, at most MAX_JOBS."""
    try:
        cpus = len(os.sched_getaffinity(0))
    except AttributeError:  # (not Linux)
        cpus = os.cpu_count() or 1
    return max(1, min(cpus, MAX_JOBS))


def exit_code(rows: Sequence[dict]) -> int:
    """0 when every test finished with a complete record, else 1."""
    return 0 if rows and all(r['exit_code'] == 0 and r['test_finished'] and r['record_complete']
                             for r in rows) else 1

