"""Talk or listen on the `isolation_probe` topic with airspring_msgs/PressureSetpoint.

    chatter.py talk SECONDS      publish step 1, 2, ... every 20 ms for SECONDS
    chatter.py listen SECONDS    print the number of messages received in SECONDS, then exit
The ROS domain comes from the environment (ROS_DOMAIN_ID).
"""

import sys
import time

import rclpy
from airspring_msgs.msg import PressureSetpoint


def main():
    mode, seconds = sys.argv[1], float(sys.argv[2])
    rclpy.init()
    node = rclpy.create_node('isolation_' + mode)
    received = []
    if mode == 'talk':
        pub = node.create_publisher(PressureSetpoint, 'isolation_probe', 10)
        count = [0]

        def tick():
            count[0] += 1
            pub.publish(PressureSetpoint(step=count[0], pressure_gauge=2e5))
        node.create_timer(0.02, tick)
    else:
        node.create_subscription(PressureSetpoint, 'isolation_probe',
                                 lambda m: received.append(m.step), 10)
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    if mode == 'listen':
        print(len(received), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == '__main__':
    main()
