"""Workspace-wide pytest set-up: one private ROS domain per test session, localhost discovery,
and a watchdog for a test that hangs inside a C call (tests/helpers/hang_watchdog.py).

The domain is claimed (see airspring_integrator.isolation) before any test imports rclpy, so two
`make test` runs at once on one machine never see each other.
"""

import os
import pathlib
import sys

import pytest

# tests/helpers/hang_watchdog.py: a test that hangs holding the GIL still ends the run.
sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent / 'tests' / 'helpers'))
pytest_plugins = ('hang_watchdog',)

_claim = None


def pytest_configure(config):
    global _claim
    from airspring_integrator.isolation import claim_domain, with_profile

    _claim = claim_domain()
    os.environ['ROS_DOMAIN_ID'] = str(_claim.domain_id)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
    # Fast DDS re-announcing every 0.5 s, as in `airspring run` (isolation.DISCOVERY_PROFILE)
    os.environ.update(with_profile(dict(os.environ)))
    # airspring_msgs/TestStatus is a message, not a test class.
    from airspring_msgs.msg import TestStatus
    TestStatus.__test__ = False


def pytest_report_header(config):
    return f'ROS_DOMAIN_ID={os.environ.get("ROS_DOMAIN_ID")} (claimed for this session), ' \
           f'discovery LOCALHOST'


def pytest_unconfigure(config):
    if _claim is not None:
        _claim.release()


@pytest.fixture
def domain_claim():
    """The session's claimed domain."""
    return _claim
