"""Benchmark (not a test): what one `publish` costs the publishing process, against the number
of reader processes.

    cd /work/main && . ./env.sh && python bench/publish_cost.py [--readers 0,1,2] [--count 3000]

One rclpy node publishes PressureSetpoint on `pressure_setpoint` with the graph's QoS
(`topology.STEP_QOS`: reliable, keep all, volatile), one message every 1 ms as in a test of 1 ms
steps at 1 kHz, without and with a test id and a 32-byte tag (the fields of a signed command;
the tag itself is computed before `publish`, not timed here), the two alternating in order. Its
readers are raw subscriptions in other processes (`--role reader`, rclpy's events executor):
for each entry N of --readers, N processes with one subscription each, and with
`--same-process`, also N subscriptions in one process. Each publication is timed with
`perf_counter_ns` around `publish` alone; the figure is the median and the 90th percentile, in
µs. FASTDDS_BUILTIN_TRANSPORTS set in the environment (UDPv4, SHM) applies to every process.
The last line is one JSON object with every figure, the load average and the transports.
"""

import argparse
import json
import os
import signal
import subprocess
import sys
import time

TOPIC = 'pressure_setpoint'
GAP = 0.001  # [s] between two publications, as in a test of 1 ms steps at 1 kHz


def reader(count: int) -> int:
    import rclpy
    from airspring_msgs.msg import PressureSetpoint
    from airspring_core import topology
    from airspring_ros import qos
    rclpy.init()
    node = rclpy.create_node('publish_cost_reader')
    for _ in range(count):
        node.create_subscription(PressureSetpoint, TOPIC, lambda data: None,
                                 qos(topology.STEP_QOS), raw=True)
    from rclpy.experimental import EventsExecutor
    executor = EventsExecutor()
    executor.add_node(node)
    try:
        while rclpy.ok():  # (spin_once: the events executor's spin() is broken in rclpy 7.1.6)
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    return 0


def _stop(readers, pub, node) -> None:
    """End the reader processes with SIGINT (their participants say goodbye), SIGKILL after 10 s,
    and wait until the publisher has lost them: a reliable keep-all writer keeps every sample
    for a matched reader that never acknowledges it, so a dead reader would fill its history."""
    import rclpy
    for p in readers:
        p.send_signal(signal.SIGINT)
    for p in readers:
        try:
            p.wait(timeout=10.0)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
    deadline = time.monotonic() + 30.0
    while pub.get_subscription_count() > 0 and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
    if pub.get_subscription_count() > 0:
        raise SystemExit(f'publish_cost: {pub.get_subscription_count()} readers still matched '
                         '30 s after their processes ended')


def timed(pub, msg, count: int) -> dict:
    times = []
    for i in range(count):
        msg.step = i
        start = time.perf_counter_ns()
        pub.publish(msg)
        times.append(time.perf_counter_ns() - start)
        time.sleep(GAP)
    times.sort()
    return {'median_us': round(times[len(times) // 2] / 1e3, 1),
            'p90_us': round(times[int(len(times) * 0.9)] / 1e3, 1)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--role', choices=('publisher', 'reader'), default='publisher',
                    help=argparse.SUPPRESS)
    ap.add_argument('--subscriptions', type=int, default=1, help=argparse.SUPPRESS)
    ap.add_argument('--readers', default='0,1,2',
                    help='reader process counts to measure, comma-separated (default 0,1,2)')
    ap.add_argument('--same-process', action='store_true',
                    help='also N subscriptions in one reader process, for each N of --readers')
    ap.add_argument('--count', type=int, default=3000, help='publications per figure')
    args = ap.parse_args(argv)
    if args.role == 'reader':
        return reader(args.subscriptions)
    try:
        counts = [int(n) for n in args.readers.split(',')]
    except ValueError:
        ap.error(f'--readers {args.readers!r}: whole numbers of processes, comma-separated')
    if any(n < 0 for n in counts) or args.count < 10:
        ap.error(f'--readers {args.readers!r} --count {args.count}: need readers >= 0 and '
                 'count >= 10')

    import numpy as np
    import rclpy
    from airspring_msgs.msg import PressureSetpoint
    from airspring_core import topology
    from airspring_ros import qos
    from airspring_integrator.isolation import claim_domain

    claim = claim_domain()
    os.environ['ROS_DOMAIN_ID'] = str(claim.domain_id)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    rclpy.init()
    node = rclpy.create_node('publish_cost')
    pub = node.create_publisher(PressureSetpoint, TOPIC, qos(topology.STEP_QOS))
    layouts = [(n, 1) for n in counts] + [(1, n) for n in counts if args.same_process and n > 1]
    result = {'loadavg_start': round(os.getloadavg()[0], 2), 'cpus': os.cpu_count(),
              'transports': os.environ.get('FASTDDS_BUILTIN_TRANSPORTS', 'DEFAULT'),
              'runs': []}
    try:
        for processes, subscriptions in layouts:
            readers = [subprocess.Popen([sys.executable, __file__, '--role', 'reader',
                                         '--subscriptions', str(subscriptions)])
                       for _ in range(processes)]
            try:
                deadline = time.monotonic() + 30.0
                while pub.get_subscription_count() < processes * subscriptions:
                    if time.monotonic() > deadline:
                        raise SystemExit(f'publish_cost: {pub.get_subscription_count()} of '
                                         f'{processes * subscriptions} readers matched in 30 s')
                    rclpy.spin_once(node, timeout_sec=0.1)
                time.sleep(0.5)
                order = (False, True) if len(result['runs']) % 4 == 0 else (True, False)
                for tagged in order:  # (alternated: neither always comes first)
                    msg = PressureSetpoint(step=0, pressure_gauge=2.0e5)
                    if tagged:
                        msg.test_id = 'x' * 36
                        msg.tag = np.frombuffer(os.urandom(32), dtype=np.uint8).copy()
                    figure = dict(timed(pub, msg, args.count), processes=processes,
                                  subscriptions_each=subscriptions, test_id_and_tag=tagged)
                    result['runs'].append(figure)
                    print(f'{processes} reader process(es) x {subscriptions} subscription(s), '
                          f'{"with" if tagged else "without"} test id and tag: median '
                          f'{figure["median_us"]} '
                          f'µs, 90th percentile {figure["p90_us"]} µs', flush=True)
            finally:
                _stop(readers, pub, node)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        claim.release()
    result['loadavg_end'] = round(os.getloadavg()[0], 2)
    print(json.dumps(result))
    return 0


if __name__ == '__main__':
    sys.exit(main())
