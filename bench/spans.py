"""Where a step's time goes, from a bag's receive times: for each step, the time from its pressure
set-point to each of its other messages as the recorder received them, and from its reaction to
the next step's set-point (the integrator's turnaround); medians over the steps, in ms. It is a
benchmark, not a test: it asserts nothing.

    cd /work/main && . ./env.sh && python bench/spans.py BAG [BAG ...]
    python bench/spans.py BAG --skip 100        # steps left out at each end (default 100)

A one-specimen bag of `airspring run`, or of `bench/closed_loop.py --baseline-recorder bag`
(the baseline's recorder then writes the same topics). The receive times include the recorder's
own delay, the same for every topic of a step.
"""

import argparse
import statistics
import sys
from collections import defaultdict

from airspring_core import topology

# A step's messages, in the order the step makes them (the set-point first).
TOPICS = (topology.PRESSURE_SETPOINT, topology.DISPLACEMENT_COMMAND, topology.SPECIMEN_STROKE,
          topology.PRESSURE, topology.SPECIMEN_FORCE, topology.REACTION, topology.STATUS)
SETPOINT = TOPICS[0]


def receive_times(path) -> dict:
    """step -> topic -> the first receive time [ns] of that step's message on that topic."""
    from rosbags.rosbag2 import Reader

    from airspring_integrator.bag.msgtypes import typestore

    store = typestore()
    times = defaultdict(dict)
    with Reader(path) as reader:
        for connection, stamp, raw in reader.messages():
            topic = connection.topic.strip('/')
            if topic not in TOPICS:
                continue  # (commands filed as rejected, parameters, limit events)
            step = int(store.deserialize_cdr(raw, connection.msgtype).step)
            times[step].setdefault(topic, stamp)
    return times


def spans(times: dict, skip: int) -> dict:
    """The median spans [ms]: set-point -> each topic, reaction -> next set-point, the step."""
    last = max(times)
    steps = [s for s in times if skip <= s <= last - skip]
    out = {}

    def median(a, b, next_step=False):
        values = [(times[s + next_step][b] - times[s][a]) / 1e6 for s in steps
                  if a in times[s] and b in times.get(s + next_step, {})]
        return statistics.median(values) if values else float('nan')

    for topic in TOPICS[1:]:
        out[f'set-point -> {topic}'] = median(SETPOINT, topic)
    out['reaction -> next set-point'] = median(topology.REACTION, SETPOINT, True)
    out['step (set-point -> next set-point)'] = median(SETPOINT, SETPOINT, True)
    out['steps'] = len(steps)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('bags', nargs='+', help='bag directories')
    ap.add_argument('--skip', type=int, default=100, help='steps left out at each end')
    args = ap.parse_args(argv)
    for path in args.bags:
        result = spans(receive_times(path), args.skip)
        print(f'{path}: {result.pop("steps")} steps')
        for name, ms in result.items():
            print(f'  {name:36s} {ms:7.3f} ms')
    return 0


if __name__ == '__main__':
    sys.exit(main())
