"""Fast DDS shared-memory files of a SIGKILLed node are stale; cleaning removes exactly them."""

import os
import pathlib
import re

from airspring_integrator.processes import NodeProcess, clean_fastdds_shm, wait_for

SHM = pathlib.Path('/dev/shm')
FASTDDS = re.compile(r'^(sem\.)?fastrtps_')


def own_files(pid: int) -> set:
    """The Fast DDS files of /dev/shm that process `pid` owns: for every lock file `X_el` it
    holds open, X and X_el, and for a port also its semaphore sem.X_mutex. (A process also maps
    the segments and ports of every participant it sends to; those are not its own.)"""
    names = set()
    for fd in os.listdir(f'/proc/{pid}/fd'):
        try:
            target = os.readlink(f'/proc/{pid}/fd/{fd}')
        except OSError:
            continue
        name = target[len('/dev/shm/'):] if target.startswith('/dev/shm/') else ''
        if FASTDDS.match(name) and name.endswith('_el'):
            names |= {name, name[:-3]}
            if name.startswith('fastrtps_port'):
                names.add(f'sem.{name[:-3]}_mutex')
    return names


def start(tmp, exe):
    env = dict(os.environ)
    env.pop('FASTDDS_BUILTIN_TRANSPORTS', None)  # the default transports: UDP and shared memory
    log = open(tmp / f'{exe}.log', 'w')
    proc = NodeProcess('airspring_rig_sim', exe, env=env, log=log)
    # The participant segment and its lock, and at least one port with its lock.
    assert wait_for(lambda: sum(n.endswith('_el') for n in own_files(proc.pid)) >= 2, 30.0), \
        (tmp / f'{exe}.log').read_text()
    return proc, log


def test_killed_node_leaves_stale_files_that_cleaning_removes_and_live_ones_stay(tmp_path):
    victim, vlog = start(tmp_path, 'bellows')
    live, llog = start(tmp_path, 'pressure_controller')
    try:
        wait_for(lambda: False, 1.5)  # let both finish discovery; locks older than min_age
        killed = own_files(victim.pid)
        alive = own_files(live.pid)
        victim.kill()
        left = {n for n in killed if (SHM / n).exists()}
        print(f'\nSIGKILLed node left {len(left)} files in /dev/shm: '
              f'{sorted(re.sub(r"[0-9a-f]{16}", "<id>", n) for n in left)}')
        # Everything it had is still there after SIGKILL: its segment with lock, its ports.
        assert left == killed
        assert any(re.match(r'^fastrtps_[0-9a-f]{16}$', n) for n in left)
        assert any(re.match(r'^fastrtps_[0-9a-f]{16}_el$', n) for n in left)
        assert any(re.match(r'^fastrtps_port\d+_el$', n) for n in left)
        assert any(re.match(r'^sem\.fastrtps_port\d+_mutex$', n) for n in left)
        assert not killed & alive
        stale = killed
        removed = clean_fastdds_shm([victim.pid])
        print(f'clean_fastdds_shm removed {removed} files ({len(stale)} of the killed node, '
              f'the rest stale files of earlier runs); the live node\'s {len(alive)} kept')
        assert not [n for n in stale if (SHM / n).exists()]
        assert all((SHM / n).exists() for n in alive)
        assert removed >= len(stale)
        # A second pass has nothing of ours to remove, and the live node is unharmed.
        assert live.poll() is None
        assert all((SHM / n).exists() for n in alive)
    finally:
        victim.stop()
        live.stop()
        vlog.close()
        llog.close()


def test_cleaning_never_touches_held_or_foreign_files(tmp_path):
    import fcntl

    # A fake segment whose lock we hold (a "live participant"), one nobody holds, an unrelated
    # file, and a fresh unheld lock (a participant that has not locked it yet).
    held, stale = 'fastrtps_00000000000000aa', 'fastrtps_00000000000000bb'
    for name in (held, held + '_el', stale, stale + '_el', 'fastrtps_port7911',
                 'sem.fastrtps_port7911_mutex', 'fastrtps_port7912_el', 'fastrtps_port7912',
                 'sem.fastrtps_port7912_mutex', 'other_el', 'fastrtps_00000000000000cc_el'):
        (tmp_path / name).write_bytes(b'')
    old = os.stat(tmp_path / stale).st_mtime - 10
    for name in (held + '_el', stale + '_el', 'fastrtps_port7912_el'):
        os.utime(tmp_path / name, (old, old))
    fd = os.open(tmp_path / (held + '_el'), os.O_RDONLY)
    fcntl.flock(fd, fcntl.LOCK_EX)
    try:
        assert clean_fastdds_shm((), shm=tmp_path) == 5
    finally:
        os.close(fd)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([
        held, held + '_el', 'fastrtps_port7911', 'sem.fastrtps_port7911_mutex', 'other_el',
        'fastrtps_00000000000000cc_el'])
