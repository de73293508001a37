"""A node process interrupted while its nodes are being built (a SIGINT shuts the ROS context
down; rcl then refuses the endpoints still to come) ends as on any SIGINT: exit code 0 and no
traceback. Any other failure to build a node is not hidden: it still raises."""

import subprocess
import sys

SCRIPT = '''
import sys
import rclpy
from rclpy.node import Node
from std_msgs.msg import Int64
import airspring_ros

def factory():
    node = Node('interrupted')
    if sys.argv[1] == 'sigint':
        rclpy.try_shutdown()  # what rclpy's SIGINT handler does
    else:
        raise RuntimeError('a real failure')
    node.create_publisher(Int64, 'after', 10)  # rcl: "node's context is invalid"
    return node

sys.exit(airspring_ros.run_nodes([factory]))
'''


def run(mode):
    return subprocess.run([sys.executable, '-c', SCRIPT, mode], capture_output=True, text=True,
                          timeout=60)


def test_a_shutdown_while_building_ends_the_process_cleanly():
    out = run('sigint')
    assert out.returncode == 0, out.stderr
    assert 'Traceback' not in out.stderr


def test_another_runtime_error_while_building_is_not_hidden():
    # (a node's crash: exit 70, not 1, which a test that aborted exits with)
    out = run('other')
    assert out.returncode == 70
    assert 'Traceback (most recent call last)' in out.stderr
    assert out.stderr.rstrip().endswith('error: RuntimeError: a real failure')
