"""Start one rclpy node on the environment's ROS domain and print the UDP ports it bound.

    domain_probe.py

Prints `init` once `rclpy.init()` has returned, then creates a node (that is when Fast DDS
creates the domain participant and opens its ports) and prints one JSON line,
`{"domain": ..., "udp_ports": [...]}`: the local port of every UDP socket this process holds
(from /proc/self/fd and /proc/self/net/udp{,6}). The ROS domain and the discovery range come from
the environment (ROS_DOMAIN_ID, ROS_AUTOMATIC_DISCOVERY_RANGE).
"""

import json
import os

import rclpy


def udp_ports() -> list:
    """The local ports of this process's UDP sockets, sorted."""
    inodes = set()
    for fd in os.listdir('/proc/self/fd'):
        try:
            target = os.readlink(f'/proc/self/fd/{fd}')
        except OSError:  # closed meanwhile (e.g. the fd listing itself)
            continue
        if target.startswith('socket:['):
            inodes.add(target[len('socket:['):-1])
    ports = set()
    for table in ('/proc/self/net/udp', '/proc/self/net/udp6'):
        with open(table) as f:
            for line in f.readlines()[1:]:
                cells = line.split()
                if cells[9] in inodes:  # local_address is ADDR:PORT in hex; inode is column 10
                    ports.add(int(cells[1].rpartition(':')[2], 16))
    return sorted(ports)


def main():
    rclpy.init()
    print('init', flush=True)
    node = rclpy.create_node('domain_probe')
    print(json.dumps({'domain': os.environ.get('ROS_DOMAIN_ID'), 'udp_ports': udp_ports()}),
          flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == '__main__':
    main()
