"""Replaying a test bag onto the ROS graph, like `ros2 bag play`.

Every message is republished as the recorded CDR bytes (`Publisher.publish(bytes)`) on its
recorded topic, with the recorded inter-message timing divided by `rate`, each topic with its QoS
from `topology.RECORDED_TOPICS` (topics not listed there: reliable, volatile, depth 10).
"""

import os
import sys
import time
from typing import Optional, Sequence

import rclpy
from rclpy.duration import Duration
from rclpy.qos import QoSProfile
from rclpy.utilities import remove_ros_args

from airspring_core.arguments import ArgumentParser
from airspring_integrator.bag import find_topic, read_raw
from airspring_integrator.recorder_node import message_class
from airspring_core.topology import EXIT_INTERRUPTED, RECORDED_TOPICS
from airspring_ros import qos as rclpy_qos

DISCOVERY_WAIT = 1.0  # [s] before the first message, so subscribers can match
ACK_WAIT = 2.0  # [s] at most, after the last message, for the subscribers' acknowledgements
SUBSCRIBER_TIMEOUT = 30.0  # [s] the longest wait for --wait-for-subscribers


def _qos(topic: str):
    for name, _, spec in RECORDED_TOPICS:
        if find_topic([topic], name) is not None:
            return rclpy_qos(spec)
    return QoSProfile(depth=10)


def replay(bag, rate: float = 1.0, topics: Optional[Sequence[str]] = None,
           args: Optional[Sequence[str]] = None, discovery_wait: float = DISCOVERY_WAIT,
           wait_for_subscribers: int = 0) -> int:
    """Republish the messages of `bag` with their timing scaled by `rate`; returns the count.

    :param bag: bag directory.
    :param rate: playback rate (2.0: twice as fast); must be positive.
    :param topics: only these topics (relative or absolute names); None: all.
    :param args: ROS arguments for the node (e.g. ['--ros-args', '-r', '__ns:=/cell2']).
    :param discovery_wait: time given to discovery before the first message [s].
    :param wait_for_subscribers: before the first message, also wait (up to
        SUBSCRIBER_TIMEOUT) until every replayed topic has at least this many matched
        subscriptions; a volatile subscriber matched late would miss the first messages.
    :raises FileNotFoundError, ValueError: no bag, bad bag, unknown topic, bad rate.
    :raises TimeoutError: the subscribers did not match in time (nothing was published).
    """
    if not rate > 0:
        raise ValueError(f'rate must be positive, got {rate}')
    if wait_for_subscribers < 0:
        raise ValueError(f'wait_for_subscribers must be >= 0, got {wait_for_subscribers}')
    messages = read_raw(bag, topics)
    context = rclpy.Context()
    rclpy.init(args=args, context=context)
    node = rclpy.create_node('replay', context=context)
    published = 0
    try:
        publishers = {}
        for topic, type_name, _, _ in messages:
            if topic not in publishers:
                publishers[topic] = node.create_publisher(message_class(type_name), topic,
                                                          _qos(topic))
        node.get_logger().info(f'replaying {len(messages)} messages on {len(publishers)} topics '
                               f'from {bag} at rate {rate}')
        time.sleep(discovery_wait)
        deadline = time.monotonic() + SUBSCRIBER_TIMEOUT
        while wait_for_subscribers and context.ok() and any(
                pub.get_subscription_count() < wait_for_subscribers
                for pub in publishers.values()):
            if time.monotonic() > deadline:
                short = sorted(t for t, pub in publishers.items()
                               if pub.get_subscription_count() < wait_for_subscribers)
                raise TimeoutError(f'{", ".join(short)}: fewer than {wait_for_subscribers} '
                                   f'subscribers matched in {SUBSCRIBER_TIMEOUT:g} s '
                                   f'(--wait-for-subscribers); nothing was replayed')
            time.sleep(0.02)
        if messages:
            t0_bag = messages[0][2]
            t0 = time.monotonic()
            for topic, _, stamp, data in messages:
                if not context.ok():
                    break
                due = t0 + (stamp - t0_bag) * 1e-9 / rate
                while context.ok() and (delay := due - time.monotonic()) > 0:
                    time.sleep(min(delay, 0.1))  # short naps: a shutdown is noticed quickly
                if not context.ok():
                    break
                publishers[topic].publish(data)
                published += 1
        # Reliable topics: let the last messages reach the subscribers, at most ACK_WAIT s in
        # all (acknowledgements come with Fast DDS's periodic heartbeat, not at once).
        deadline = time.monotonic() + ACK_WAIT
        for publisher in publishers.values():
            left = deadline - time.monotonic()
            if not context.ok() or left <= 0:
                break
            publisher.wait_for_all_acked(Duration(seconds=left))
        node.get_logger().info(f'replayed {published} messages')
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    return published


def with_live_view(live: tuple, play, prog: str = 'replay') -> int:
    """Run `play()` (a replay) with the live view (live.py) serving its topics on
    live = (host, port); the view has no services (a replay has no test to pause). An error
    is one line, "<prog>: error: ..."."""
    from airspring_integrator import live as livemod
    from airspring_integrator.processes import NodeProcess

    import tempfile

    host, port = live
    with tempfile.TemporaryDirectory(prefix='airspring-live-') as where:
        ready = os.path.join(where, 'ready')
        with open(os.path.join(where, 'live.log'), 'w+') as log:
            view = NodeProcess('airspring_integrator', 'live', ros_args=[
                '-p', f'live_host:={host}', '-p', f'live_port:={port}',
                '-p', f'live_ready_file:={ready}'], env=dict(os.environ), log=log)
            try:
                if not livemod.wait_ready(ready, lambda: view.poll() is not None):
                    log.seek(0)
                    why = [ln.split('error: ', 1)[1] for ln in log.read().splitlines()
                           if 'error: ' in ln]
                    print(f'{prog}: error: the live view did not start on '
                          f'{livemod.url(host, port)}: '
                          f'{why[-1] if why else f"exit code {view.poll()}"}', file=sys.stderr)
                    return 2  # nothing was replayed
                print(f'replay: live view {livemod.url(host, port)} (Foxglove WebSocket)',
                      file=sys.stderr, flush=True)
                return play()
            finally:
                view.stop()


def main(argv: Optional[Sequence[str]] = None, prog: str = 'replay') -> int:
    """Console script: `replay BAG [--rate X] [--topics T ...] [--ros-args ...]`. An error is
    one line, "<prog>: error: ..." (`airspring replay` passes prog 'airspring'), exit 2."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = ArgumentParser(prog='replay', description='Replay an airspring test bag.')
    parser.add_argument('bag', metavar='BAG', help='bag directory')
    parser.add_argument('--rate', type=float, default=1.0, help='playback rate (default 1.0)')
    parser.add_argument('--topics', nargs='+', metavar='T', help='only these topics')
    parser.add_argument('--wait-for-subscribers', type=int, default=0, metavar='N',
                        help='wait until every topic has N matched subscribers (default 0)')
    options = parser.parse_args(remove_ros_args(['replay', *argv])[1:])
    try:
        replay(options.bag, options.rate, options.topics, args=['replay', *argv],
               wait_for_subscribers=options.wait_for_subscribers)
    except (FileNotFoundError, ValueError, TimeoutError) as exc:
        print(f'{prog}: error: {exc}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # (as every command's Ctrl-C: nothing more is published)
        return EXIT_INTERRUPTED
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
