"""Benchmark (not a test): the CPU time each process of a run spends per step, and what that
allows on this machine's cores.

    cd /work/main && . ./env.sh && python bench/cpu_per_step.py [--kinds graph,baseline]
                                                               [--steps 1000,4000]

Each kind is run twice, for the two step counts, exactly as bench/closed_loop.py runs it:
- graph: `airspring run` of closed_loop's case, separate processes (`closed_loop.run_graph`);
- composed: the same with `--compose`;
- baseline: closed_loop's five bare rclpy processes with the same hops (`closed_loop.run_baseline`);
- one, four: bench/specimens.py's quarter car and full car on the bump road (the CLI
  `airspring run`, separate processes); one-c, four-c: the same with `--compose`.
While a run lasts, a sampler reads the CPU time (user + system, /proc/<pid>/stat, every thread)
of every process started under this one, every 50 ms. A process's CPU per step is the
difference between the two runs divided by the difference of their steps, so that start-up and
shutdown, the same in both, drop out. Processes of one name (four corners' rigs) are summed.
This process's own time (closed_loop's runs keep `airspring run`'s monitor here) comes from
`os.times`.

Per kind it prints each process's µs/step, the total and, from the longer run's steps/s, how
many cores the run kept busy and the most steps/s that this much CPU allows on this machine:
the total spread over all cores, and no process faster than one core (the smaller of cores /
total and, for each name, its processes / its µs per step). Two rows are listed and left out
of the total: the `airspring` CLI of the specimens kinds, and this process, where closed_loop's
kinds keep `airspring run`'s monitor. Both also read the bag for their summary after the steps,
a cost per step recorded (the baseline's figure is computed without a bag). Both runs of a kind
must have the same processes, by name and number; else the script stops (a process that
restarted, for one). The last line is one JSON object with every figure, the load average at
the start of each run and the machine's core count.
"""

import argparse
import collections
import contextlib
import io
import json
import os
import pathlib
import sys
import tempfile
import threading
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import closed_loop  # noqa: E402
import specimens  # noqa: E402

KINDS = ('graph', 'composed', 'baseline', 'one', 'four', 'one-c', 'four-c')
# Not in a step's total: the CLI (specimens kinds) and this process (closed_loop's kinds, which
# run `airspring run` here) read the bag for their summary after the steps, per step recorded.
AFTER_THE_STEPS = ('airspring', 'this process')
HZ = os.sysconf('SC_CLK_TCK')
PERIOD = 0.05  # [s] between two readings of the tracked processes
SCAN = 0.3  # [s] between two looks for new processes


def _stat(pid: int):
    """(parent pid, CPU seconds, start time [clock ticks since boot]) of process `pid`."""
    with open(f'/proc/{pid}/stat') as f:
        fields = f.read().rsplit(')', 1)[1].split()
    return int(fields[1]), (int(fields[11]) + int(fields[12])) / HZ, int(fields[19])


def _name(pid: int) -> str:
    with open(f'/proc/{pid}/cmdline', 'rb') as f:
        argv = [a.decode(errors='replace') for a in f.read().split(b'\0') if a]
    if '--role' in argv:  # closed_loop's baseline processes
        return argv[argv.index('--role') + 1]
    for arg in argv:
        if '/lib/airspring' in arg:  # a node executable: install/<pkg>/lib/<pkg>/<name>
            return arg.rsplit('/', 1)[1]
    for arg in argv[:2]:
        if os.path.basename(arg) == 'airspring':
            return 'airspring'
    return os.path.basename(argv[0]) if argv else '?'


def _descends_from_us(pid: int, me: int) -> bool:
    for _ in range(5):
        pid = _stat(pid)[0]
        if pid == me:
            return True
        if pid <= 1:
            return False
    return False


class Sampler(threading.Thread):
    """The last reading of every process started under this one while it runs: its name (read
    again each time: a child caught between fork and exec still shows its parent's) and CPU
    seconds, per (pid, start time), so that a reused pid is another process."""

    def __init__(self):
        super().__init__(daemon=True)
        self.seen = {}  # (pid, start time) -> (name, CPU seconds)
        self._done = threading.Event()

    def run(self) -> None:
        me, tracked, scanned = os.getpid(), set(), -SCAN
        while not self._done.is_set():
            now = time.monotonic()
            if now - scanned >= SCAN:
                scanned = now
                for entry in os.listdir('/proc'):
                    if entry.isdigit() and int(entry) not in tracked:
                        with contextlib.suppress(OSError, IndexError, ValueError):
                            if _descends_from_us(int(entry), me):
                                tracked.add(int(entry))
            for pid in list(tracked):
                try:
                    _, cpu, start = _stat(pid)
                    name = _name(pid)
                    if name == '?' and (pid, start) in self.seen:
                        name = self.seen[(pid, start)][0]  # (a zombie has no command line)
                    self.seen[(pid, start)] = (name, cpu)
                except (OSError, IndexError, ValueError):
                    tracked.discard(pid)  # it ended (its last reading is kept)
            time.sleep(PERIOD)

    def stop(self) -> None:
        self._done.set()
        self.join()


def run_kind(kind: str, steps: int) -> tuple:
    """One run of `kind`: (steps/s, {process name: CPU seconds}, load average at the start)."""
    load = os.getloadavg()[0]
    sampler = Sampler()
    sampler.start()
    before = os.times()
    with tempfile.TemporaryDirectory(prefix='bench-cpu-') as tmp:
        workdir = pathlib.Path(tmp)
        with contextlib.redirect_stdout(io.StringIO()):
            if kind in ('graph', 'composed'):
                rate = closed_loop.run_graph(steps, closed_loop.DT, closed_loop.DAMPING, workdir,
                                             compose=kind == 'composed')['steps_per_second']
            elif kind == 'baseline':
                rate = closed_loop.run_baseline(steps, workdir)['steps_per_second']
            else:
                case = specimens.CASES['one_corner' if kind.startswith('one') else 'four_corner']
                rate = specimens.steps_per_second(case, steps, tmp, compose=kind.endswith('-c'))
    after = os.times()
    sampler.stop()
    cpu, count = collections.defaultdict(float), collections.Counter()
    for name, seconds in sampler.seen.values():
        cpu[name] += seconds
        count[name] += 1
    cpu['this process'] = after.user + after.system - before.user - before.system
    count['this process'] = 1
    return float(rate), dict(cpu), dict(count), load


def step_total(us: dict) -> int:
    """The µs of CPU per step of the steps themselves: `us` (by name) without AFTER_THE_STEPS."""
    return sum(v for name, v in us.items() if name not in AFTER_THE_STEPS)


def most_steps_per_s(us: dict, processes: dict, cores: int):
    """The most steps/s that `us` [µs of CPU per step, by name] allows: all of it spread over
    `cores`, and no process faster than one core (a name's `processes` share its time)."""
    total = step_total(us)
    bounds = [cores / (total * 1e-6)] if total > 0 else []
    bounds += [processes[name] / (v * 1e-6) for name, v in us.items()
               if name not in AFTER_THE_STEPS and v > 0]
    return round(min(bounds), 1) if bounds else None


def per_step(kind: str, short: int, long: int) -> dict:
    rate_a, cpu_a, count_a, load_a = run_kind(kind, short)
    rate_b, cpu_b, count_b, load_b = run_kind(kind, long)
    names = sorted(set(cpu_a) | set(cpu_b))
    if any(count_a.get(n) != count_b.get(n) for n in names):
        raise SystemExit(f'{kind}: the two runs had other processes: {count_a} and {count_b}')
    us = {name: round((cpu_b.get(name, 0.0) - cpu_a.get(name, 0.0)) / (long - short) * 1e6)
          for name in names}
    total = step_total(us)
    return {'steps': [short, long], 'steps_per_s': [round(rate_a, 1), round(rate_b, 1)],
            'us_per_step': us, 'processes': count_b, 'total_us_per_step': total,
            'cores_busy': round(total * 1e-6 * rate_b, 2),
            'most_steps_per_s_on_these_cores': most_steps_per_s(us, count_b, os.cpu_count() or 1),
            'loadavg_start': [round(load_a, 2), round(load_b, 2)]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--kinds', default='graph,baseline',
                    help=f'comma-separated, of {", ".join(KINDS)} (default: graph,baseline)')
    ap.add_argument('--steps', default='1000,4000',
                    help='the two step counts of each kind, short,long (default: 1000,4000)')
    args = ap.parse_args(argv)
    kinds = [k for k in args.kinds.split(',') if k]
    unknown = [k for k in kinds if k not in KINDS]
    if unknown or not kinds:
        ap.error(f'--kinds {args.kinds!r}: {", ".join(unknown) or "none"} not of '
                 f'{", ".join(KINDS)}')
    try:
        short, long = (int(s) for s in args.steps.split(','))
    except ValueError:
        ap.error(f'--steps {args.steps!r}: two whole numbers of steps, short,long')
    if not 0 < short < long:
        ap.error(f'--steps {args.steps!r}: need 0 < short < long [steps]')
    if any(k in ('graph', 'composed', 'baseline') for k in kinds):
        # Their runs are made in this process: its one-time imports must not fall in the first.
        import rclpy  # noqa: F401
        import airspring_integrator.run  # noqa: F401
        import airspring_msgs.msg  # noqa: F401
    result = {'cpus': os.cpu_count(), 'loadavg_start': round(os.getloadavg()[0], 2)}
    for kind in kinds:
        figures = per_step(kind, short, long)
        result[kind] = figures
        print(f'{kind}: {figures["steps_per_s"][0]:.0f} and {figures["steps_per_s"][1]:.0f} '
              f'steps/s ({short} and {long} steps; load {figures["loadavg_start"][0]:.1f}, '
              f'{figures["loadavg_start"][1]:.1f})', flush=True)
        for name, us in figures['us_per_step'].items():
            many = figures['processes'].get(name, 1)
            name = f'{name} (x{many})' if many > 1 else name
            note = '  (with its summary from the bag after the steps; not in the total)' \
                if name in AFTER_THE_STEPS else ''
            print(f'  {name:24s} {us:6d} µs/step{note}')
        print(f'  total {figures["total_us_per_step"]} µs/step: {figures["cores_busy"]} of '
              f'{result["cpus"]} cores busy; at most {figures["most_steps_per_s_on_these_cores"]}'
              ' steps/s on these cores', flush=True)
    result['loadavg_end'] = round(os.getloadavg()[0], 2)
    print(json.dumps(result))
    return 0


if __name__ == '__main__':
    sys.exit(main())
