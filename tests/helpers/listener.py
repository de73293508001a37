"""A reader of a test's topics in a process of its own (a lab's monitor, `ros2 topic echo`).

    listener.py OUT_JSON TOPIC...

Subscribes to each TOPIC (a recorded topic's name, e.g. displacement_command), with the
publishers' QoS, prints 'ready' once subscribed, and on SIGTERM or SIGINT writes OUT_JSON:
{topic: [[step, {field: value}], ...]} in arrival order, with the message's stroke, force and
pressure_gauge fields that it has. The ROS domain comes from the environment (ROS_DOMAIN_ID).
"""

import json
import signal
import sys

import rclpy
from rclpy.executors import ExternalShutdownException

from airspring_core import topology
from airspring_integrator.recorder_node import message_class
from airspring_ros import qos

FIELDS = ('stroke', 'force', 'pressure_gauge')


def main():
    out, topics = sys.argv[1], sys.argv[2:]
    rclpy.init()
    node = rclpy.create_node('listener')
    got = {t: [] for t in topics}
    specs = {name: (type_name, spec) for name, type_name, spec in topology.RECORDED_TOPICS}

    def callback(topic):
        def on(msg):
            got[topic].append([int(msg.step), {f: getattr(msg, f) for f in FIELDS
                                               if hasattr(msg, f)}])
        return on

    for t in topics:
        type_name, spec = specs[t]
        node.create_subscription(message_class(type_name), t, callback(t), qos(spec))
    signal.signal(signal.SIGTERM, lambda *_: rclpy.try_shutdown())
    print('ready', flush=True)
    try:
        while rclpy.ok():
            rclpy.spin_once(node, timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    with open(out, 'w') as f:
        json.dump(got, f)


if __name__ == '__main__':
    main()
