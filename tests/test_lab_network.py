"""docs/lab-network.md, "ROS domain" and "Firewalls": the domain range and the UDP ports, against
real Fast DDS participants (one rclpy node per process, tests/helpers/domain_probe.py).

The port rule is the RTPS specification's default port mapping (RTPS 2.2, Sec. 9.6.1.1), whose
constants are Fast DDS's `PortParameters` defaults; they are written here as data, from the
specification, not from the document under test.
"""

import json
import os
import pathlib
import re
import subprocess
import sys
import time

import pytest

from airspring_integrator.isolation import LAST_DOMAIN, claim_domain

ROOT = pathlib.Path(__file__).resolve().parents[1]
PROBE = pathlib.Path(__file__).parent / 'helpers' / 'domain_probe.py'
DOC = (ROOT / 'docs' / 'lab-network.md').read_text()

# Port base, domain gain, participant gain and the offsets d0..d3 (RTPS 2.2 Sec. 9.6.1.1).
PB, DG, PG, D0, D1, D2, D3 = 7400, 250, 2, 0, 10, 1, 11
HIGHEST_PORT = 65535


def discovery_multicast(d):
    return PB + DG * d + D0


def user_multicast(d):
    return PB + DG * d + D2


def discovery_unicast(d, p):
    return PB + DG * d + D1 + PG * p


def user_unicast(d, p):
    return PB + DG * d + D3 + PG * p


def probe(domain, discovery_range):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain),
               ROS_AUTOMATIC_DISCOVERY_RANGE=discovery_range)
    env.pop('ROS_STATIC_PEERS', None)
    return subprocess.run([sys.executable, str(PROBE)], env=env, capture_output=True, text=True,
                          timeout=120)


def claim(domain, wait=60.0):
    """Claim exactly `domain` (no other airspring run or test may be on it meanwhile)."""
    deadline = time.monotonic() + wait
    while True:
        try:
            return claim_domain(domain)  # the first free id at or after `domain`: LAST_DOMAIN
        except RuntimeError:
            if time.monotonic() > deadline:
                pytest.fail(f'ROS domain {domain} stayed claimed by another run for {wait} s')
            time.sleep(0.5)


@pytest.mark.parametrize('discovery_range', ['LOCALHOST', 'SUBNET'])
def test_domain_232_starts_and_listens_on_the_well_known_ports(discovery_range):
    """The highest domain (232) starts a node; its participant listens on the discovery and the
    user-data unicast port of one participant index p, and on the discovery multicast port
    only with SUBNET (the doc's table: "discovery multicast (SUBNET only)"), never on the
    user-data multicast port."""
    d = 232
    assert d == LAST_DOMAIN  # so claim_domain(d) can only give d
    held = claim(d)
    assert held.domain_id == d
    try:
        out = probe(d, discovery_range)
    finally:
        held.release()
    assert out.returncode == 0, out.stdout + out.stderr
    ports = set(json.loads(out.stdout.splitlines()[-1])['udp_ports'])
    indices = [p for p in range(64) if discovery_unicast(d, p) in ports]
    assert len(indices) == 1, sorted(ports)
    p, = indices
    assert user_unicast(d, p) in ports, sorted(ports)
    assert user_unicast(d, p) <= HIGHEST_PORT
    assert (discovery_multicast(d) in ports) == (discovery_range == 'SUBNET'), sorted(ports)
    assert user_multicast(d) not in ports  # the rule reserves it; a ROS node does not listen
    assert discovery_multicast(d) == 65400


@pytest.mark.parametrize('domain', [233, 250])
def test_domain_233_and_above_ends_the_process_at_its_first_node(domain):
    """233 and above: `rclpy.init()` returns, and creating the first node ends the process with
    exit status 1 and Fast DDS's message (no Python exception to catch), because the multicast
    port would pass 65535."""
    assert discovery_multicast(domain) > HIGHEST_PORT
    out = probe(domain, 'LOCALHOST')
    assert out.returncode == 1, out.stdout + out.stderr
    lines = out.stdout.splitlines()
    assert lines[0] == 'init', out.stdout
    assert 'Calculated port number is too high' in out.stdout
    assert 'udp_ports' not in out.stdout and 'Traceback' not in out.stderr


def test_drift_check_lab_network_domain_range_and_ports():
    """The document's figures are the rule's arithmetic: the domain range, the table's four
    expressions, the domain-42 example, the firewall block and the ports seen on domain 207."""
    text = ' '.join(DOC.split())
    lo, hi, first_bad = map(int, re.search(
        r'\((\d+)–(\d+) with Fast DDS; (\d+) and above', text).groups())
    assert (lo, hi, first_bad) == (0, max(d for d in range(300)
                                          if user_unicast(d, 0) <= HIGHEST_PORT), hi + 1)
    assert discovery_multicast(first_bad) > HIGHEST_PORT
    assert f'`PB = {PB}`, `DG = {DG}`, `PG = {PG}`' in text
    for row, expression in [
            ('discovery multicast (SUBNET only)', f'{PB + D0} + {DG}·d'),
            ('user-data multicast', f'{PB + D2} + {DG}·d'),
            ('discovery unicast of participant `p`', f'{PB + D1} + {DG}·d + {PG}·p'),
            ('user-data unicast of participant `p`', f'{PB + D3} + {DG}·d + {PG}·p')]:
        assert f'| {row} | `{expression}`' in text, row
    # "domain 42, a PC running 5 node processes needs UDP 17900 ... and 17910–17919"
    mc, uc_lo, uc_hi = map(int, re.search(
        r'domain 42, a PC running 5 node processes needs UDP (\d+) \(discovery multicast, only '
        r'for `SUBNET`\) and (\d+)–(\d+)', text).groups())
    assert mc == discovery_multicast(42)
    assert (uc_lo, uc_hi) == (discovery_unicast(42, 0), user_unicast(42, 4))
    # the whole block of the domain, in the nft and the ufw line
    assert f'`{PB} + {DG}·d` to `{PB} + {DG}·d + {DG - 1}`' in text
    block = (PB + DG * 42, PB + DG * 42 + DG - 1)
    assert f'udp dport {block[0]}-{block[1]} accept' in text
    assert f'port {block[0]}:{block[1]}' in text
    # "domain 207: the nodes' ports were 59161 and 59163 = 7410 + 51750 + 2·p + 1 for p = 0, 1"
    a, b, base, gain = map(int, re.search(
        r'domain 207: the nodes\' ports were (\d+) and (\d+) = (\d+) \+ (\d+) \+ 2·p \+ 1 for '
        r'p = 0, 1', text).groups())
    assert (base, gain) == (PB + D1, DG * 207)
    assert (a, b) == (user_unicast(207, 0), user_unicast(207, 1))
