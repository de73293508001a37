"""One ROS domain per test run, so concurrent runs on one machine never see each other.

`claim_domain()` takes an exclusive `flock` on /tmp/airspring-domains/<id>.lock for the first free
id of 1..232 (Fast DDS accepts 0..232; 0 is left to whatever else runs on the machine) and holds it
for as long as the returned object lives; the lock disappears with the process, even on SIGKILL.
Discovery is restricted to localhost unless the caller asks otherwise, and every participant
re-announces itself every 0.5 s instead of Fast DDS's 3 s (`DISCOVERY_PROFILE`; `with_profile`).
"""

import fcntl
import os
import pathlib
from dataclasses import dataclass
from typing import Optional

LOCK_DIR = pathlib.Path(os.environ.get('AIRSPRING_DOMAIN_LOCK_DIR', '/tmp/airspring-domains'))
FIRST_DOMAIN = 1
LAST_DOMAIN = 232

# airspring's Fast DDS participant profile (its comment says what it sets and why), installed
# as share/airspring_integrator/fastdds.xml too, for lab hosts.
DISCOVERY_PROFILE = pathlib.Path(__file__).resolve().with_name('fastdds.xml')
# What makes Fast DDS 2.14 load a profile of the lab's own: the one variable it reads (Fast DDS
# 3's FASTDDS_DEFAULT_PROFILES_FILE it does not), or the default file in the working directory,
# which it loads as well (unless SKIP_DEFAULT_XML_FILE=1).
PROFILE_VARIABLE = 'FASTRTPS_DEFAULT_PROFILES_FILE'
DEFAULT_PROFILE_FILE = 'DEFAULT_FASTRTPS_PROFILES.xml'


def with_profile(env: dict, cwd: Optional[str] = None) -> dict:
    """A copy of `env` with FASTRTPS_DEFAULT_PROFILES_FILE set to `DISCOVERY_PROFILE`, unless it
    names a profile already (a lab's own, which is left as it is) or `cwd` (default: this
    process's) holds a DEFAULT_FASTRTPS_PROFILES.xml, whose default profile would compete with
    this one."""
    env = dict(env)
    try:
        here = pathlib.Path(cwd or os.getcwd(), DEFAULT_PROFILE_FILE).exists()
    except OSError:  # (a working directory that was removed)
        here = False
    if not env.get(PROFILE_VARIABLE) and not here:
        env[PROFILE_VARIABLE] = str(DISCOVERY_PROFILE)
    return env


@dataclass
class DomainClaim:
    """A claimed ROS domain id; keep the object alive while the domain is in use."""

    domain_id: int
    _fd: int

    def env(self, localhost_only: bool = True, base: Optional[dict] = None) -> dict:
        """An environment for child processes on this domain, with airspring's discovery
        profile (`with_profile`)."""
        env = with_profile(dict(os.environ if base is None else base))
        env['ROS_DOMAIN_ID'] = str(self.domain_id)
        if localhost_only:
            env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        return env

    @property
    def fd(self) -> int:
        """The lock's file descriptor: pass it to child processes (`pass_fds`) and the domain
        stays claimed for as long as any of them lives, even if their parent is killed."""
        return self._fd

    def release(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1


def claim_domain(start: int = FIRST_DOMAIN) -> DomainClaim:
    """Claim the first free ROS domain id at or after `start`; RuntimeError when none is free."""
    LOCK_DIR.mkdir(parents=True, exist_ok=True)
    for domain in range(start, LAST_DOMAIN + 1):
        fd = os.open(LOCK_DIR / f'{domain}.lock', os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            continue
        os.set_inheritable(fd, False)
        return DomainClaim(domain, fd)
    raise RuntimeError(f'no free ROS domain id in {start}..{LAST_DOMAIN} '
                       f'(locks in {LOCK_DIR})')
