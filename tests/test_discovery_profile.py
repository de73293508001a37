"""airspring's Fast DDS profile (isolation.DISCOVERY_PROFILE): a participant started with the
environment of a claimed domain re-announces itself every 0.5 s, counted on the wire; without
it, every 3 s; a lab's own profile is left alone.

The count: this test binds the metatraffic unicast port of participant 0 of a freshly claimed
domain on 127.0.0.1 (RTPS port mapping: 7400 + 250 domain + 10 + 2 participant) before starting
one rclpy process there. With ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST the process sends its
participant announcements (SPDP DATA(p), writer entity 0x000100c2) to that port. Only the
packets of the first announcer's GUID prefix (bytes 8..20 of the RTPS header) are counted, at
the kernel's receive time (SO_TIMESTAMPNS), so that a busy test process does not move them. Fast
DDS sends a burst 100 ms apart (the first announcement and five more), then one every lease
announcement period.
"""

import os
import pathlib
import socket
import statistics
import struct
import subprocess
import sys
import time

import pytest

from airspring_integrator.isolation import (DEFAULT_PROFILE_FILE, DISCOVERY_PROFILE,
                                            PROFILE_VARIABLE, claim_domain, with_profile)
from airspring_integrator.processes import clean_fastdds_shm

SPDP_WRITER = bytes.fromhex('000100c2')  # ENTITYID_SPDP_BUILTIN_RTPSParticipant_WRITER
BURST_GAP = 0.25  # [s] the initial announcements' gaps (0.1 s) are shorter; periodic ones longer
SO_TIMESTAMPNS = getattr(socket, 'SO_TIMESTAMPNS', 35)  # (35 on Linux)
# Variables that would send the announcements elsewhere or load another profile.
NOT_HERE = (PROFILE_VARIABLE, 'ROS_STATIC_PEERS', 'ROS_DISCOVERY_SERVER', 'ROS_SUPER_CLIENT')


def announcement_times(env: dict, window: float) -> list:
    """The arrival times [s, from the first] of one rclpy process's participant announcements
    at participant 0's metatraffic port of `env`'s domain, over `window` seconds."""
    port = 7400 + 250 * int(env['ROS_DOMAIN_ID']) + 10
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.bind(('127.0.0.1', port))
    except OSError as exc:
        sock.close()
        pytest.fail(f'participant 0\'s port {port} of the claimed domain is taken ({exc}): '
                    'a process outside airspring\'s domain claims is on that domain')
    sock.settimeout(0.05)
    sock.setsockopt(socket.SOL_SOCKET, SO_TIMESTAMPNS, 1)
    node = ('import rclpy, time; rclpy.init(); n = rclpy.create_node("announcer"); '
            f'time.sleep({window + 4.0})')
    proc = subprocess.Popen([sys.executable, '-c', node], env=env)
    times, sender = [], None
    try:
        end = time.monotonic() + window + 10.0
        while time.monotonic() < end and (not times or time.time() - times[0] < window):
            try:
                data, ancillary, _, _ = sock.recvmsg(65536, socket.CMSG_SPACE(16))
            except socket.timeout:
                continue
            if data[:4] != b'RTPS' or SPDP_WRITER not in data:
                continue
            sender = sender or data[8:20]
            if data[8:20] == sender:
                times.append(_received_at(ancillary))
    finally:
        proc.kill()
        proc.wait()
        sock.close()
        clean_fastdds_shm([proc.pid])
    return [t - times[0] for t in times if t - times[0] <= window] if times else []


def _received_at(ancillary) -> float:
    """The kernel's receive time of a datagram (CLOCK_REALTIME, like time.time())."""
    for level, kind, data in ancillary:
        if level == socket.SOL_SOCKET and kind == SO_TIMESTAMPNS:
            sec, nsec = struct.unpack('qq', data[:16])
            return sec + nsec * 1e-9
    return time.time()


@pytest.fixture
def fresh_env():
    """The environment `claim.env()` gives a freshly claimed domain's processes, built on this
    session's environment without a lab's profile or discovery peers."""
    claim = claim_domain()
    yield claim.env(base={k: v for k, v in os.environ.items() if k not in NOT_HERE})
    claim.release()


def burst_and_periodic(times: list) -> tuple:
    """How many announcements the initial burst had, and the gaps [s] after it."""
    gaps = [b - a for a, b in zip(times, times[1:])]
    first = next((i for i, g in enumerate(gaps) if g > BURST_GAP), len(gaps))
    return first + 1, gaps[first:]


def test_a_claimed_domain_announces_every_half_second(fresh_env):
    assert fresh_env[PROFILE_VARIABLE] == str(DISCOVERY_PROFILE)
    times = announcement_times(fresh_env, window=3.5)
    # the burst in 0..0.5 s, then one every 0.5 s to 3.5 s: 12 (a late one can fall out)
    burst, gaps = burst_and_periodic(times)
    assert 5 <= burst <= 7 and len(gaps) >= 4, times
    assert 0.4 < statistics.median(gaps) < 0.6 and max(gaps) < 1.5, times


def test_without_the_profile_fast_dds_announces_every_3_s(fresh_env):
    env = {k: v for k, v in fresh_env.items() if k != PROFILE_VARIABLE}
    times = announcement_times(env, window=7.0)
    # the burst in 0..0.5 s, then one about every 3 s: at about 3.5 and 6.5 s
    burst, gaps = burst_and_periodic(times)
    assert 5 <= burst <= 7 and 1 <= len(gaps) <= 2, times
    assert all(2.5 < g < 3.5 for g in gaps), times


def test_a_lab_profile_is_kept(tmp_path):
    own = str(tmp_path / 'lab.xml')
    assert with_profile({PROFILE_VARIABLE: own}, cwd=str(tmp_path)) == {PROFILE_VARIABLE: own}
    (tmp_path / DEFAULT_PROFILE_FILE).write_text('<dds/>')
    assert with_profile({'A': '1'}, cwd=str(tmp_path)) == {'A': '1'}
    other = tmp_path / 'elsewhere'
    other.mkdir()
    given = {'A': '1'}
    assert with_profile(given, cwd=str(other)) == {
        'A': '1', PROFILE_VARIABLE: str(DISCOVERY_PROFILE)}
    assert given == {'A': '1'}  # a copy: the caller's dict is not changed
    # Fast DDS 2.14 reads FASTRTPS_DEFAULT_PROFILES_FILE only: Fast DDS 3's variable alone is
    # no profile of the lab's here
    assert with_profile({'FASTDDS_DEFAULT_PROFILES_FILE': own}, cwd=str(other)) == {
        'FASTDDS_DEFAULT_PROFILES_FILE': own, PROFILE_VARIABLE: str(DISCOVERY_PROFILE)}


def test_the_profile_is_installed_for_lab_hosts():
    """share/airspring_integrator/fastdds.xml, the file docs/lab-network.md names."""
    candidates = [pathlib.Path(p) / 'share' / 'airspring_integrator' / 'fastdds.xml'
                  for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    installed = [c for c in candidates if c.exists()]
    assert installed, f'no share/airspring_integrator/fastdds.xml under {candidates}'
    assert installed[0].read_bytes() == DISCOVERY_PROFILE.read_bytes()
    assert b'<nanosec>500000000</nanosec>' in DISCOVERY_PROFILE.read_bytes()
