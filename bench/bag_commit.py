"""Benchmark (not a test): what a step's commit to an sqlite3 bag costs, by how the rows go in.

    cd /work/main && . ./env.sh && python bench/bag_commit.py [--steps 5000] [--messages 8]
                                                            [--bytes 150] [--repeats 3]
                                                            [--rest-us 0]

A step is `--messages` messages of `--bytes` bytes each, committed together, as the recorder
commits a step (its status the last message). Each way is timed over `--steps` steps, in
thread CPU time and in wall time per step, on a WAL-mode database with `synchronous=NORMAL` (the
recorder's), in a temporary directory on the disk of the working directory:
- `rosbags Writer.write`: rosbags' `Writer.write` of each message and one commit a step (what
  `BagWriter` did until 2026-12-18), rosbag2's index by time kept up to date;
- `per message, index`: one INSERT per message, the index kept up to date;
- `executemany, index`: one executemany per step, the index kept up to date (what `BagWriter`
  does now, below its Python calls);
- `executemany, index at close`: the same with the index built once at the end (what the index
  costs; the time to build it is printed apart);
- `BagWriter`: `airspring_integrator.bag.BagWriter.write` of each message and `commit()`, the
  recorder's calls, end to end;
- `BagWriter, no WAL flusher`: the same with its WAL flusher's thread asleep (it syncs the WAL
  every 20 ms, so that sqlite's checkpoint inside a commit finds it on the disk already).
`--rest-us` busy-waits that long between two steps, as the rest of a test's step keeps the CPU
(the flusher's syncs then overlap a step's work). Per way it prints the median CPU and wall time
a step (the wall time between the steps left out) and the longest step of each repeat.
The last line is one JSON object with every figure (median of the repeats) and the load average.
"""

import argparse
import json
import os
import pathlib
import statistics
import sys
import tempfile
import time

INSERT = 'INSERT INTO messages (topic_id, timestamp, data) VALUES(?, ?, ?)'
SCHEMA = ('CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, '
          'timestamp INTEGER NOT NULL, data BLOB NOT NULL)')
INDEX = 'CREATE INDEX timestamp_idx ON messages (timestamp ASC)'


def _database(where: pathlib.Path, index: bool):
    import sqlite3
    conn = sqlite3.connect(where / 'bag.db3')
    conn.execute(SCHEMA)
    if index:
        conn.execute(INDEX)
    conn.execute('PRAGMA journal_mode=WAL')
    conn.execute('PRAGMA synchronous=NORMAL')
    conn.commit()
    return conn


def _steps(steps: int, messages: int, size: int):
    data = os.urandom(size)
    stamp = time.time_ns()
    for _ in range(steps):
        rows = []
        for k in range(messages):
            stamp += 100_000
            rows.append((k + 1, stamp, data))
        yield rows


def _timed(steps, run_step, after=None, rest_us: float = 0.0) -> dict:
    cpu = wall = 0.0
    t_wall = time.perf_counter()
    done, longest = 0, 0.0
    for rows in steps:
        done += 1
        if rest_us:
            until = time.perf_counter() + rest_us * 1e-6
            while time.perf_counter() < until:
                pass
        t, w = time.thread_time(), time.perf_counter()
        run_step(rows)
        cpu += time.thread_time() - t
        longest = max(longest, time.perf_counter() - w)
    wall = time.perf_counter() - t_wall
    wall -= done * rest_us * 1e-6  # (the time between the commits)
    out = {'cpu_us': cpu, 'wall_us': wall, 'longest_ms': longest * 1e3}
    if after is not None:
        t = time.perf_counter()
        after()
        out['close_ms'] = (time.perf_counter() - t) * 1e3
    return out


def sqlite_way(name: str, args) -> dict:
    per_message = name == 'per message, index'
    index = name != 'executemany, index at close'
    with tempfile.TemporaryDirectory(prefix='bench-bag-', dir='.') as tmp:
        conn = _database(pathlib.Path(tmp), index)
        cur = conn.cursor()

        def step(rows):
            if per_message:
                for row in rows:
                    cur.execute(INSERT, row)
            else:
                cur.executemany(INSERT, rows)
            conn.commit()

        def close():
            if not index:
                conn.execute(INDEX)
                conn.commit()
        out = _timed(_steps(args.steps, args.messages, args.bytes), step, close, args.rest_us)
        conn.close()
    return out


def rosbags_writer(args) -> dict:
    from rosbags.rosbag2 import StoragePlugin, Writer

    from airspring_core import topology
    from airspring_integrator.bag import typestore
    from airspring_integrator.bag.msgtypes import to_qos
    from airspring_ros import qos
    store = typestore()
    with tempfile.TemporaryDirectory(prefix='bench-bag-', dir='.') as tmp:
        writer = Writer(pathlib.Path(tmp) / 'bag', version=9,
                        storage_plugin=StoragePlugin.SQLITE3)
        writer.open()
        conn = writer.storage.conn
        conn.execute('PRAGMA journal_mode=WAL')
        conn.execute('PRAGMA synchronous=NORMAL')
        connections = [writer.add_connection('/' + name, type_name, typestore=store,
                                             offered_qos_profiles=[to_qos(qos(spec))])
                       for name, type_name, spec in topology.RECORDED_TOPICS][:args.messages]
        conn.commit()

        def step(rows):
            for connection, (_, stamp, data) in zip(connections, rows):
                writer.write(connection, stamp, data)
            conn.commit()
        out = _timed(_steps(args.steps, len(connections), args.bytes), step, writer.close,
                     args.rest_us)
    return out


def bag_writer(args, flusher: bool = True) -> dict:
    from airspring_core import topology
    from airspring_integrator.bag import BagWriter, writer as bag_writer_module
    from airspring_ros import qos
    topics = [('/' + name, type_name, qos(spec))
              for name, type_name, spec in topology.RECORDED_TOPICS][:args.messages]
    flusher_class = bag_writer_module._WalFlusher
    with tempfile.TemporaryDirectory(prefix='bench-bag-', dir='.') as tmp:
        period = flusher_class.PERIOD
        if not flusher:
            flusher_class.PERIOD = 1e9  # [s]: asleep
        try:
            writer = BagWriter(pathlib.Path(tmp) / 'bag')
        finally:
            flusher_class.PERIOD = period

        def step(rows):
            for (topic, type_name, q), (_, stamp, data) in zip(topics, rows):
                writer.write(topic, type_name, q, stamp, data)
            writer.commit()
        out = _timed(_steps(args.steps, len(topics), args.bytes), step, writer.close,
                     args.rest_us)
    return out


WAYS = ('rosbags Writer.write', 'per message, index', 'executemany, index',
        'executemany, index at close', 'BagWriter', 'BagWriter, no WAL flusher')
RUNNERS = {'rosbags Writer.write': rosbags_writer, 'BagWriter': bag_writer,
           'BagWriter, no WAL flusher': lambda args: bag_writer(args, flusher=False)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--steps', type=int, default=5000)
    ap.add_argument('--messages', type=int, default=8, help='messages per step (default 8)')
    ap.add_argument('--bytes', type=int, default=150, help='bytes per message (default 150)')
    ap.add_argument('--repeats', type=int, default=3)
    ap.add_argument('--rest-us', type=float, default=0.0,
                    help='µs busy-waiting between two steps (wall clock, on the CPU; default 0)')
    args = ap.parse_args(argv)
    load = os.getloadavg()[0]
    print(f'bag commit: {args.steps} steps of {args.messages} messages of {args.bytes} B, '
          f'{args.repeats} repeats, load {load:.2f}', file=sys.stderr)
    result = {'steps': args.steps, 'messages': args.messages, 'bytes': args.bytes,
              'rest_us': args.rest_us, 'loadavg_start': load}
    runs = {way: [] for way in WAYS}
    for _ in range(args.repeats):  # (the ways alternated, so a slower minute hits each)
        for way in WAYS:
            runs[way].append(RUNNERS[way](args) if way in RUNNERS else sqlite_way(way, args))
    for way in WAYS:
        cpu = statistics.median(r['cpu_us'] for r in runs[way]) / args.steps * 1e6
        wall = statistics.median(r['wall_us'] for r in runs[way]) / args.steps * 1e6
        close = statistics.median(r.get('close_ms', 0.0) for r in runs[way])
        longest = [round(r['longest_ms'], 1) for r in runs[way]]
        print(f'  {way:30s} {cpu:6.1f} µs CPU, {wall:6.1f} µs wall per step; longest step '
              f'{min(longest)}-{max(longest)} ms; close {close:.1f} ms', file=sys.stderr)
        result[way] = {'cpu_us_per_step': round(cpu, 1), 'wall_us_per_step': round(wall, 1),
                       'longest_step_ms': longest, 'close_ms': round(close, 1)}
    result['loadavg_end'] = os.getloadavg()[0]
    print(json.dumps(result))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
