"""Each test session gets its own ROS domain; sessions on one machine never see each other."""

import os
import pathlib
import subprocess
import sys

from airspring_integrator.isolation import claim_domain

CHATTER = pathlib.Path(__file__).parent / 'helpers' / 'chatter.py'


def test_session_claimed_a_private_localhost_domain(domain_claim):
    assert os.environ['ROS_DOMAIN_ID'] == str(domain_claim.domain_id)
    assert 1 <= domain_claim.domain_id <= 232
    assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'


def test_concurrent_claims_get_different_domains(domain_claim):
    a = claim_domain()
    b = claim_domain()
    try:
        ids = {domain_claim.domain_id, a.domain_id, b.domain_id}
        assert len(ids) == 3
    finally:
        a.release()
        b.release()
    # A released id is free again.
    c = claim_domain()
    try:
        assert c.domain_id == a.domain_id
    finally:
        c.release()


def test_two_sessions_do_not_see_each_other(domain_claim):
    other = claim_domain()
    try:
        same_env = domain_claim.env()
        other_env = other.env()
        talker = subprocess.Popen([sys.executable, str(CHATTER), 'talk', '8'], env=same_env)
        try:
            listeners = {
                'same': subprocess.Popen([sys.executable, str(CHATTER), 'listen', '5'],
                                         env=same_env, stdout=subprocess.PIPE, text=True),
                'other': subprocess.Popen([sys.executable, str(CHATTER), 'listen', '5'],
                                          env=other_env, stdout=subprocess.PIPE, text=True),
            }
            counts = {k: int(p.communicate(timeout=60)[0].strip()) for k, p in listeners.items()}
        finally:
            talker.kill()
            talker.wait()
    finally:
        other.release()
    # 5 s at 50 Hz after discovery: the same-domain listener hears well over 50 messages.
    assert counts['same'] > 50
    assert counts['other'] == 0
