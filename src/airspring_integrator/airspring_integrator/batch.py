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

import datetime
import itertools
import json
import math
import pathlib
import re
import time
from dataclasses import dataclass
from typing import Callable, Optional, Sequence

from airspring_integrator import config
from airspring_integrator.processes import NodeProcess, stop_all
from airspring_integrator.run import prepare

# Summary entries that are not figures of the test (the series, paths, lists).
NOT_FIGURES = ('series', 'bag', 'run_dir', 'test_id', 'limit_events', 'restarts', 'case',
               'exit_code')
HEAD = ('test', 'case', 'exit_code', 'final_state', 'test_finished', 'record_complete',
        'reason', 'wall_s')
NOT_STARTED = 'NOT_STARTED'
# The most tests at a time: each claims a ROS domain, and there are 232 (isolation.py).
MAX_JOBS = 64


class BatchError(ValueError):
    """Bad input to the batch, found before anything started (exit code 2)."""


@dataclass(frozen=True)
class Test:
    """One test of the batch: its case, its varied `--set` items and its directory name."""

    index: int
    case: Optional[str]
    varied: tuple  # ((key, text), ...)
    name: str

    def sets(self, common: Sequence[str]) -> list:
        return [*common, *(f'{k}={v}' for k, v in self.varied)]


def parse_vary(items: Sequence[str]) -> list:
    """`KEY=V1,V2,...` items -> [(key, [text, ...]), ...], each value checked as `--set` would
    check it; a key given twice, or with no value, is refused."""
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


def plan(cases: Sequence[Optional[str]], vary: Sequence[tuple]) -> list:
    """Every case times every combination of the varied values, in order (the last `--vary`
    changing fastest)."""
    keys = [k for k, _ in vary]
    tests = []
    for case in cases or [None]:
        stem = pathlib.Path(case).stem if case else 'custom'
        for combo in itertools.product(*(values for _, values in vary)):
            index = len(tests) + 1
            varied = tuple(zip(keys, combo))
            name = '-'.join([f'{index:03d}', stem, *(f'{k}={v}' for k, v in varied)])
            tests.append(Test(index, case, varied, _slug(name)))
    return tests


def check(tests: Sequence[Test], common: Sequence[str], vary: Sequence[tuple],
          out: pathlib.Path) -> None:
    """Every test's parameters and pre-flight checks, as `airspring run` makes them, and the
    batch directory's name; the first failure as a BatchError naming the test."""
    both = sorted({k for k, _ in vary} & set(config.parse_sets(common)))
    if both:
        raise BatchError(f'{both[0]} is given in both --set and --vary; give it in one')
    if out.exists():
        raise BatchError(f'batch directory {out} already exists (refusing to overwrite)')
    for t in tests:
        try:
            params = config.test_parameters(t.case, t.sets(common))
            prepare(params, None, 'sim', str(out / t.name))
        except (ValueError, OSError) as exc:
            text = ' '.join(str(exc).split())
            raise BatchError(f'test {t.name}: {text}') from None


def default_dir() -> pathlib.Path:
    stamp = datetime.datetime.now().strftime('%Y%m%d-%H%M%S')
    return pathlib.Path('runs') / f'batch-{stamp}'


def _flat(summary: dict) -> dict:
    """The summary's figures: scalars as they are, a per-specimen mapping as key.name."""
    out = {}
    for key, value in summary.items():
        if key in NOT_FIGURES or key in HEAD:
            continue
        if isinstance(value, dict):
            for sub, v in value.items():
                if not isinstance(v, (dict, list)):
                    out[f'{key}.{sub}'] = v
        elif not isinstance(value, list):
            out[key] = value
    return out


def _row(t: Test, code: Optional[int], summary: dict, wall: Optional[float],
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


def run_batch(tests: Sequence[Test], common: Sequence[str], out: pathlib.Path, jobs: int,
              compose: bool = True, plot: bool = False,
              progress: Optional[Callable[[str], None]] = None) -> list:
    """Run `tests`, at most `jobs` at a time; returns their rows (in the tests' order).

    A KeyboardInterrupt stops the running tests (SIGINT, as Ctrl-C stops `airspring run`),
    writes the tables with the tests not started marked so, and is raised again."""
    logs = out / 'logs'
    logs.mkdir(parents=True, exist_ok=True)
    rows: dict = {}
    pending = list(tests)
    running: dict = {}  # NodeProcess -> (test, start time, files)
    done = 0

    def finish(proc: NodeProcess, code: int) -> None:
        nonlocal done
        t, start, files = running.pop(proc)
        for f in files:
            f.close()
        try:
            summary = json.loads((logs / f'{t.name}.json').read_text() or '{}')
        except json.JSONDecodeError:
            summary = {}
        rows[t.index] = _row(t, code, summary, time.monotonic() - start,
                             logs / f'{t.name}.log')
        done += 1
        write_tables(out, [rows[k] for k in sorted(rows)])
        if progress is not None:
            row = rows[t.index]
            why = f': {row["reason"]}' if row['reason'] else ''
            progress(f'[{done}/{len(tests)}] {t.name}: {row["final_state"]} '
                     f'(exit {code}) in {row["wall_s"]:.1f} s{why}')

    try:
        while pending or running:
            while pending and len(running) < jobs:
                t = pending.pop(0)
                args = ['run', *(['--case', t.case] if t.case else []),
                        *itertools.chain.from_iterable(('--set', s) for s in t.sets(common)),
                        '--run-dir', str(out / t.name), '--json',
                        *(['--compose'] if compose else []), *([] if plot else ['--no-plot'])]
                stdout = open(logs / f'{t.name}.json', 'w')
                log = open(logs / f'{t.name}.log', 'w')
                proc = NodeProcess('airspring_integrator', 'airspring', args=args, log=log,
                                   stdout=stdout)
                running[proc] = (t, time.monotonic(), (stdout, log))
            for proc in list(running):
                code = proc.poll()
                if code is not None:
                    finish(proc, code)
            time.sleep(0.05)
    except KeyboardInterrupt:
        # the tests running stop as `airspring run` does on Ctrl-C: they abort and keep their
        # bags (a grace long enough for the abort and the report)
        procs = list(running)
        for proc, code in zip(procs, stop_all(procs, grace=30.0)):
            finish(proc, code)
        for t in pending:
            rows[t.index] = _row(t, None, {}, None, logs / f'{t.name}.log')
        write_tables(out, [rows[k] for k in sorted(rows)])
        raise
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


def exit_code(rows: Sequence[dict]) -> int:
    """0 when every test finished with a complete record, else 1."""
    return 0 if rows and all(r['exit_code'] == 0 for r in rows) else 1

