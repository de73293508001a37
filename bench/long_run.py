"""Benchmark (not a test) of a long test: memory of every process and bag size against steps.

    cd /work/main && . ./env.sh && python bench/long_run.py [--steps 100000] [--interval 10]

Runs one full graph test through `airspring_integrator.run.run(...)` (exactly `airspring run`:
recorder, rig, bellows, pressure_controller and integrator as separate processes, the status
monitor in this process) on the sim rig: paper-malmedahl (linear spring 31.2 kN/m, 340 kg,
2.25 kN s/m) under a sine load of 2 kN at 1 Hz, dt = 1 ms, duration = steps * dt; the peak
stroke is ~89 mm and max_stroke is raised to 0.5 m, so no limit trips.

While it runs a sampler thread reads, every `--interval` seconds, VmRSS (/proc/<pid>/status) and
CPU time (/proc/<pid>/stat) of this process and of each of its child processes (found by
scanning /proc for ppid == this pid; no psutil), the step of the last status the monitor saw,
and the size of the bag directory (the .db3 plus its -wal/-shm files while the recorder runs).
At the end it prints, per process, RSS at the first sample with the test running and at the
last, the growth (also over the second half of the run), a least-squares slope in bytes per
step with its R^2 and a verdict (flat / bounded / linear growth / grows, not linear), and the
bag's bytes per step (final closed bag and during-run slope).
Samples go to <workdir>/samples.csv. The last line of output is one JSON object.
"""

import argparse
import csv
import json
import os
import pathlib
import platform
import tempfile
import threading
import time

CLK_TCK = os.sysconf('SC_CLK_TCK')
# Below this total growth a process counts as flat (allocator noise, caches warming up).
FLAT_KB = 2048


def children(pid: int) -> list:
    """PIDs whose parent is `pid` (scanning /proc)."""
    out = []
    for entry in os.listdir('/proc'):
        if not entry.isdigit():
            continue
        try:
            with open(f'/proc/{entry}/stat') as f:
                stat = f.read()
        except OSError:
            continue
        fields = stat[stat.rindex(')') + 2:].split()
        if int(fields[1]) == pid:
            out.append(int(entry))
    return out


def proc_name(pid: int) -> str:
    """The node executable of a child (python <venv>/... /lib/<pkg>/<exe> --ros-args ...)."""
    with open(f'/proc/{pid}/cmdline') as f:
        argv = [a for a in f.read().split('\0') if a]
    if not argv:
        return str(pid)
    if 'python' in os.path.basename(argv[0]) and len(argv) > 1:
        return os.path.basename(argv[1])
    return os.path.basename(argv[0])


def rss_kb(pid: int) -> int:
    with open(f'/proc/{pid}/status') as f:
        for line in f:
            if line.startswith('VmRSS:'):
                return int(line.split()[1])
    return 0


def cpu_s(pid: int) -> float:
    with open(f'/proc/{pid}/stat') as f:
        stat = f.read()
    fields = stat[stat.rindex(')') + 2:].split()
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def dir_bytes(path: pathlib.Path) -> int:
    try:
        return sum(p.stat().st_size for p in path.iterdir() if p.is_file())
    except OSError:
        return 0


def classify(growth_kb: int, second_half_kb: int, r2: float) -> str:
    """Verdict on an RSS series: flat, bounded (grew early, then levelled off), linear growth
    (a leak proportional to steps), or grows but not linearly."""
    if abs(growth_kb) < FLAT_KB:
        return 'flat'
    if abs(second_half_kb) < max(FLAT_KB / 4, 0.25 * abs(growth_kb)):
        return 'bounded (warm-up, then level)'
    if r2 >= 0.9:
        return 'linear growth'
    return 'grows, not linear'


def fit(xs, ys):
    """Least-squares slope, intercept and R^2 of ys against xs."""
    n = len(xs)
    if n < 2:
        return float('nan'), float('nan'), float('nan')
    mx, my = sum(xs) / n, sum(ys) / n
    sxx = sum((x - mx) ** 2 for x in xs)
    sxy = sum((x - mx) * (y - my) for x, y in zip(xs, ys))
    syy = sum((y - my) ** 2 for y in ys)
    if sxx == 0:
        return float('nan'), float('nan'), float('nan')
    slope = sxy / sxx
    r2 = (sxy * sxy) / (sxx * syy) if syy > 0 else 1.0
    return slope, my - slope * mx, r2


class Sampler(threading.Thread):
    """Samples RSS/CPU of this process and its children, the step and the bag size."""

    def __init__(self, bag: pathlib.Path, interval: float):
        super().__init__(daemon=True)
        self.bag = bag
        self.interval = interval
        self.step = -1          # last status step seen by the monitor (set from run.run)
        self.samples = []       # dicts: t, step, bag_bytes, db3_bytes, {name: (rss_kb, cpu_s)}
        self.names = {os.getpid(): 'airspring_run (monitor)'}
        self._halt = threading.Event()
        self._t0 = time.monotonic()

    def sample(self) -> None:
        me = os.getpid()
        procs = {}
        for pid in [me, *children(me)]:
            try:
                if pid not in self.names:
                    self.names[pid] = proc_name(pid)
                procs[self.names[pid]] = (rss_kb(pid), cpu_s(pid))
            except (OSError, ValueError):
                continue  # exited between the scan and the read
        db3 = sum(p.stat().st_size for p in self.bag.glob('*.db3')) if self.bag.is_dir() else 0
        self.samples.append({'t': time.monotonic() - self._t0, 'step': self.step,
                             'bag_bytes': dir_bytes(self.bag), 'db3_bytes': db3,
                             'procs': procs})

    def run(self) -> None:
        while not self._halt.wait(self.interval):
            self.sample()

    def stop(self) -> None:
        self._halt.set()
        self.join()


def params_for(steps: int, dt: float) -> dict:
    from airspring_integrator import config
    return config.test_parameters('paper-malmedahl', extra={
        'case': 'bench-long-run', 'load': 'sine', 'force': 2000.0, 'frequency': 1.0,
        'dt': dt, 'duration': steps * dt, 'max_stroke': 0.5})


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--steps', type=int, default=100_000, help='steps (default 100000)')
    ap.add_argument('--dt', type=float, default=0.001, help='time step [s] (default 1 ms)')
    ap.add_argument('--interval', type=float, default=10.0,
                    help='sampling interval [s] (default 10)')
    ap.add_argument('--workdir', help='where the run goes (default: a new temp dir)')
    args = ap.parse_args(argv)

    from airspring_integrator import run as runmod

    work = pathlib.Path(args.workdir or tempfile.mkdtemp(prefix='airspring-long-'))
    work.mkdir(parents=True, exist_ok=True)
    bag = work / 'bag'
    sampler = Sampler(bag, args.interval)

    # Hook the run's progress printer to learn the step of each status the monitor receives.
    printer = runmod._printer

    def hooked(total, stream=None):
        show = printer(total)

        def progress(msg):
            sampler.step = int(msg.step)
            show(msg)
        return progress
    runmod._printer = hooked

    print(f'long run: {args.steps} steps, dt {args.dt} s, sampling every {args.interval} s, '
          f'work dir {work}', flush=True)
    load0 = os.getloadavg()  # other processes on the machine make every figure noisier
    cwd = os.getcwd()
    os.chdir(work)
    t0 = time.monotonic()
    sampler.start()
    try:
        summary = runmod.run(params_for(args.steps, args.dt), bag=str(bag), quiet=False)
    finally:
        sampler.stop()
        runmod._printer = printer
        os.chdir(cwd)
    wall = time.monotonic() - t0
    final_bag = dir_bytes(bag)

    # The running window: samples with the test under way and every process present.
    names = sorted({n for s in sampler.samples for n in s['procs']})
    running = [s for s in sampler.samples if 0 < s['step'] < args.steps
               and all(n in s['procs'] for n in names)]
    if len(running) < 2:
        raise SystemExit(f'only {len(running)} samples while running; lower --interval')
    first, last = running[0], running[-1]
    with open(work / 'samples.csv', 'w', newline='') as f:
        w = csv.writer(f)
        w.writerow(['t_s', 'step', 'bag_bytes', 'db3_bytes',
                    *[f'{n}_rss_kb' for n in names], *[f'{n}_cpu_s' for n in names]])
        for s in sampler.samples:
            w.writerow([f'{s["t"]:.2f}', s['step'], s['bag_bytes'], s['db3_bytes'],
                        *[s['procs'].get(n, ('', ''))[0] for n in names],
                        *[s['procs'].get(n, ('', ''))[1] for n in names]])

    steps_seen = last['step'] - first['step']
    seconds = last['t'] - first['t']
    out_procs = {}
    print(f'\n{len(running)} samples while running, steps {first["step"]}..{last["step"]} '
          f'({seconds:.0f} s)')
    print(f'{"process":26s} {"RSS start":>10s} {"RSS end":>10s} {"growth":>9s} '
          f'{"2nd half":>9s} {"B/step":>8s} {"R^2":>5s} {"CPU %":>6s}  verdict')
    for n in names:
        xs = [s['step'] for s in running]
        ys = [s['procs'][n][0] * 1024 for s in running]
        slope, _, r2 = fit(xs, ys)
        growth_kb = last['procs'][n][0] - first['procs'][n][0]
        half_kb = last['procs'][n][0] - running[len(running) // 2]['procs'][n][0]
        cpu = 100 * (last['procs'][n][1] - first['procs'][n][1]) / seconds
        verdict = classify(growth_kb, half_kb, r2)
        out_procs[n] = {'rss_start_kb': first['procs'][n][0], 'rss_end_kb': last['procs'][n][0],
                        'rss_growth_kb': growth_kb, 'rss_growth_second_half_kb': half_kb,
                        'rss_bytes_per_step': slope,
                        'rss_r2': r2, 'cpu_percent': cpu, 'verdict': verdict,
                        'rss_kb_samples': [s['procs'][n][0] for s in running]}
        print(f'{n:26s} {first["procs"][n][0]:8d}kB {last["procs"][n][0]:8d}kB '
              f'{growth_kb:+7d}kB {half_kb:+7d}kB {slope:8.2f} {r2:5.2f} {cpu:6.1f}  {verdict}')

    bxs = [s['step'] for s in running]
    bag_slope, _, bag_r2 = fit(bxs, [s['bag_bytes'] for s in running])
    db3_slope, _, db3_r2 = fit(bxs, [s['db3_bytes'] for s in running])
    committed = int(summary.get('steps', 0))
    per_step = final_bag / max(committed, 1)
    print(f'\nbag: {final_bag} bytes closed for {committed} steps = {per_step:.1f} bytes/step; '
          f'during the run {bag_slope:.1f} bytes/step (R^2 {bag_r2:.4f}; .db3 alone '
          f'{db3_slope:.1f} bytes/step, R^2 {db3_r2:.4f})')
    print(f'run: {summary.get("final_state")}, {summary.get("steps_per_second", 0):.1f} steps/s, '
          f'{wall:.0f} s wall, {summary.get("ignored_messages")} ignored messages')
    out = {'steps': committed, 'steps_requested': args.steps, 'dt': args.dt,
           'final_state': summary.get('final_state'), 'exit_code': summary.get('exit_code'),
           'steps_per_second': summary.get('steps_per_second'), 'wall_s': wall,
           'ignored_messages': summary.get('ignored_messages'),
           'samples_running': len(running), 'interval_s': args.interval,
           'window_steps': [first['step'], last['step']],
           'processes': out_procs,
           'bag_bytes_final': final_bag, 'bag_bytes_per_step': per_step,
           'bag_bytes_per_step_during_run': bag_slope, 'bag_r2': bag_r2,
           'db3_bytes_per_step_during_run': db3_slope, 'db3_r2': db3_r2,
           'bag_samples': [[s['step'], s['bag_bytes']] for s in running],
           'workdir': str(work), 'cpus': os.cpu_count(), 'python': platform.python_version(),
           'date': time.strftime('%Y-%m-%d'), 'loadavg_start': load0,
           'loadavg_end': os.getloadavg()}
    print(json.dumps(out))
    return 0 if summary.get('exit_code') == 0 else 1


if __name__ == '__main__':
    raise SystemExit(main())
