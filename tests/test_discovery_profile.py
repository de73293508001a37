"""airspring's Fast DDS profile (isolation.DISCOVERY_PROFILE): a participant started with the
environment of a claimed domain re-announces itself every 0.5 s, counted on the wire; a lab's
own profile is left alone.

The count: this test binds the metatraffic unicast port of participant 0 of a fresh domain on
127.0.0.1 (RTPS port mapping: 7400 + 250 domain + 10 + 2 participant) before starting one rclpy
process there. With ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST the process sends its participant
announcements (SPDP DATA(p), writer entity 0x000100c2) to that port. Fast DDS sends five 100 ms
apart, then one every lease announcement period: 0.5 s with the profile, 3 s without.
"""

import os
import pathlib
import socket
import subprocess
import sys
import time

import pytest

from airspring_integrator.isolation import (DEFAULT_PROFILE_FILE, DISCOVERY_PROFILE,
                                            PROFILE_VARIABLES, claim_domain, with_profile)

SPDP_WRITER = bytes.fromhex('000100c2')  # ENTITYID_SPDP_BUILTIN_RTPSParticipant_WRITER
WINDOW = 3.5  # [s] of announcements counted, from the first one
NODE = 'import rclpy, time; rclpy.init(); n = rclpy.create_node("announcer"); time.sleep(6)'


def announcement_times(env: dict) -> list:
    """The arrival times [s, from the first] of one rclpy process's participant announcements
    at participant 0's metatraffic port of `env`'s domain, over WINDOW seconds."""
    port = 7400 + 250 * int(env['ROS_DOMAIN_ID']) + 10
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(('127.0.0.1', port))
    sock.settimeout(0.05)
    proc = subprocess.Popen([sys.executable, '-c', NODE], env=env)
    times = []
    try:
        end = time.monotonic() + 15.0
        while time.monotonic() < end and (not times or time.monotonic() - times[0] < WINDOW):
            try:
                data, _ = sock.recvfrom(65536)
            except socket.timeout:
                continue
            if data[:4] == b'RTPS' and SPDP_WRITER in data:
                times.append(time.monotonic())
    finally:
        proc.kill()
        proc.wait()
        sock.close()
    return [t - times[0] for t in times] if times else []


@pytest.fixture
def fresh_domain():
    claim = claim_domain()
    yield claim
    claim.release()


def test_a_claimed_domain_announces_every_half_second(fresh_domain):
    env = fresh_domain.env()
    assert env['FASTRTPS_DEFAULT_PROFILES_FILE'] == str(DISCOVERY_PROFILE)
    times = announcement_times(env)
    # 5 initial ones in 0..0.4 s, then 0.5, 1.0, ... 3.5: 12 (a late one can fall out)
    assert len(times) >= 10, times
    gaps = [b - a for a, b in zip(times[5:], times[6:])]
    assert gaps and all(0.3 < g < 0.8 for g in gaps), times


def test_without_the_profile_fast_dds_announces_every_3_s(fresh_domain):
    env = {k: v for k, v in fresh_domain.env().items() if k not in PROFILE_VARIABLES}
    times = announcement_times(env)
    # the 5 initial ones, then the first periodic one ~3 s after the start
    assert 5 <= len(times) <= 7, times
    assert all(b - a > 2.0 for a, b in zip(times[5:], times[6:])), times


def test_a_lab_profile_is_kept(tmp_path):
    own = str(tmp_path / 'lab.xml')
    for var in PROFILE_VARIABLES:
        assert with_profile({var: own}, cwd=str(tmp_path)) == {var: own}
    (tmp_path / DEFAULT_PROFILE_FILE).write_text('<dds/>')
    assert with_profile({'A': '1'}, cwd=str(tmp_path)) == {'A': '1'}
    other = tmp_path / 'elsewhere'
    other.mkdir()
    assert with_profile({'A': '1'}, cwd=str(other)) == {
        'A': '1', 'FASTRTPS_DEFAULT_PROFILES_FILE': str(DISCOVERY_PROFILE)}


def test_the_profile_is_installed_for_lab_hosts():
    """share/airspring_integrator/fastdds.xml, the file docs/lab-network.md names."""
    candidates = [pathlib.Path(p) / 'share' / 'airspring_integrator' / 'fastdds.xml'
                  for p in os.environ['AMENT_PREFIX_PATH'].split(os.pathsep)]
    installed = [c for c in candidates if c.exists()]
    assert installed, f'no share/airspring_integrator/fastdds.xml under {candidates}'
    assert installed[0].read_bytes() == DISCOVERY_PROFILE.read_bytes()
    assert b'<nanosec>500000000</nanosec>' in DISCOVERY_PROFILE.read_bytes()
