"""Writing, recovering and reading test bags (rosbag2 format through `rosbags`; no rclpy here).

A test bag is a rosbag2 directory (format version 9, message definitions and RIHS01 type hashes
embedded) that `ros2 bag info` / `ros2 bag play` read on a full ROS 2 install. The test's
parameters JSON and the software version go into the metadata's `custom_data`.

Kill safety: a recorder killed with SIGKILL must leave a bag readable up to its last message.
rosbags' own sqlite3 writer keeps one open transaction until `close()` (a kill loses every
message) and its mcap writer buffers 1 MiB chunks in memory and writes the summary only on close
(a kill leaves an unreadable file). So the sqlite3 backend here runs the database in WAL mode
with `synchronous=NORMAL` (rosbag2's "resilient" preset) and commits when told to
(`BagWriter.commit()`: the recorder commits once per step, when the step's status is in), and it
mirrors `custom_data` into a table of its own. A kill loses only the messages written since the
last commit, i.e. at most the step in flight. A bag without metadata.yaml (the writer died) is
rebuilt from the database by `reindex()`, like `ros2 bag reindex`. mcap bags are complete only
when closed cleanly; record with sqlite3 (the default) when a crash must not lose the test.
"""

from airspring_integrator.bag.msgtypes import MSG_PACKAGE, to_qos, typestore
from airspring_integrator.bag.reader import BagRecord, as_record, find_topic, read_bag, read_raw
from airspring_integrator.bag.recovery import reindex
from airspring_integrator.bag.resume import copy_committed
from airspring_integrator.bag.series import (STATE_NONE, STATUS_DONE, STATUS_HOLDING,
                                              STATUS_PAUSED, STATUS_RUNNING, BagSeries,
                                              bag_series)
from airspring_integrator.bag.specimens import SpecimenSeries, specimen_series
from airspring_integrator.bag.writer import (BAG_VERSION, KEY_SOFTWARE_VERSION,
                                              KEY_TEST_PARAMETERS, STORAGES, BagWriter)

__all__ = ['BAG_VERSION', 'KEY_SOFTWARE_VERSION', 'KEY_TEST_PARAMETERS', 'MSG_PACKAGE',
           'STATE_NONE', 'STATUS_DONE', 'STATUS_HOLDING', 'STATUS_PAUSED', 'STATUS_RUNNING',
           'STORAGES', 'BagRecord', 'BagSeries', 'BagWriter', 'SpecimenSeries', 'as_record',
           'bag_series', 'copy_committed', 'find_topic', 'read_bag', 'read_raw', 'reindex',
           'specimen_series', 'to_qos', 'typestore']
