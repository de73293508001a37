"""How far apart a new writer reaches two readers: what a restarted node's answers face.

Two reader processes stay up; a writer process is started `--starts` times on the same topic
(the graph's STEP_QOS: reliable, keep-all, volatile) and publishes a counter every
`--period` s from its start. Each reader prints the first counter it got from each writer.
A start where the two first counters differ is one where the writer reached one reader before
the other: every message in between reached only the first (a volatile reader gets nothing
published before it matched). In a test, those are a restarted rig's answers that the
integrator took and the recorder never saw; airspring_core.receipts is the answer to that.

    python bench/match_gap.py --starts 15

prints one line per start (the first counter at each reader, the gap in messages and in
seconds), then a JSON summary. Run it on an otherwise idle ROS domain (ROS_DOMAIN_ID).
"""

import argparse
import json
import os
import subprocess
import sys
import time

READER = '''
import sys, rclpy
from std_msgs.msg import Int64
sys.path.insert(0, sys.argv[1])
from airspring_core import topology
from airspring_ros import qos
rclpy.init()
node = rclpy.create_node(sys.argv[2])
seen = set()
def on_message(msg):
    start, count = divmod(msg.data, 1_000_000)
    if start not in seen:
        seen.add(start)
        print(start, count, flush=True)
node.create_subscription(Int64, 'match_gap', on_message, qos(topology.STEP_QOS))
try:
    rclpy.spin(node)
except KeyboardInterrupt:
    pass
'''

WRITER = '''
import sys, time, rclpy
from std_msgs.msg import Int64
from airspring_core import topology
from airspring_ros import qos
rclpy.init()
node = rclpy.create_node('match_gap_writer')
pub = node.create_publisher(Int64, 'match_gap', qos(topology.STEP_QOS))
start, count, period = int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3])
for i in range(count):
    pub.publish(Int64(data=start * 1_000_000 + i))
    time.sleep(period)
'''


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--starts', type=int, default=15, help='writer starts (default 15)')
    ap.add_argument('--period', type=float, default=0.002,
                    help='[s] between the writer\'s messages (default 0.002)')
    ap.add_argument('--seconds', type=float, default=4.0,
                    help='[s] each writer runs (default 4)')
    args = ap.parse_args()
    here = os.path.dirname(os.path.abspath(__file__))
    readers = [subprocess.Popen([sys.executable, '-c', READER, here, f'match_gap_{k}'],
                                stdout=subprocess.PIPE, text=True) for k in 'ab']
    time.sleep(3.0)  # the readers up and discovered each other
    count = int(args.seconds / args.period)
    for start in range(1, args.starts + 1):
        writer = subprocess.Popen([sys.executable, '-c', WRITER, str(start), str(count),
                                   str(args.period)])
        time.sleep(args.seconds + 0.5)
        writer.kill()
        writer.wait()
    first = []
    for r in readers:
        r.send_signal(2)
        out = r.communicate(timeout=30)[0]
        first.append({int(a): int(b) for a, b in (ln.split() for ln in out.splitlines() if ln)})
    gaps = []
    for start in range(1, args.starts + 1):
        a, b = first[0].get(start), first[1].get(start)
        gap = None if a is None or b is None else abs(a - b)
        gaps.append(gap)
        shown = '-' if gap is None else f'{gap} messages, {gap * args.period:.3f} s'
        print(f'start {start:3d}: first message at reader a {a}, at reader b {b}; gap {shown}')
    known = [g for g in gaps if g is not None]
    print(json.dumps({'starts': args.starts, 'period_s': args.period,
                      'starts_with_a_gap': sum(1 for g in known if g > 0),
                      'largest_gap_messages': max(known, default=None),
                      'largest_gap_s': None if not known else max(known) * args.period,
                      'starts_not_seen': len(gaps) - len(known)}))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
