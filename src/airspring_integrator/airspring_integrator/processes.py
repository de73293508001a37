"""Starting and stopping the node executables of a test as separate processes (no rclpy here).

Executables are found where `ros2 run <pkg> <exe>` looks: <prefix>/lib/<pkg>/<exe>, the prefix
coming from the ament index. Stopping escalates SIGINT -> SIGTERM -> SIGKILL, because a spinning
rclpy process occasionally ignores its first SIGINT. Fast DDS shared-memory segments left in
/dev/shm by processes that had to be killed are removed afterwards.
"""

import os
import pathlib
import re
import signal
import subprocess
import time
from typing import IO, Optional, Sequence

from ament_index_python.packages import get_package_prefix


try:  # loaded here, in the parent: a child between fork and exec only calls prctl
    import ctypes
    _PRCTL = ctypes.CDLL('libc.so.6', use_errno=True).prctl
except OSError:  # pragma: no cover - not Linux
    _PRCTL = None
PR_SET_PDEATHSIG = 1


def die_with_parent() -> None:
    """In the child: get SIGTERM when the process that started us dies (Linux prctl), so a
    killed `airspring run` does not leave its nodes running; and take SIGINT by default even if
    we were started with it ignored (a background job of a script), since SIGINT is how nodes
    are stopped cleanly."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    if _PRCTL is not None:
        _PRCTL(PR_SET_PDEATHSIG, signal.SIGTERM)


def executable(package: str, name: str) -> pathlib.Path:
    """Path of node executable `name` of `package`, as `ros2 run` resolves it."""
    path = pathlib.Path(get_package_prefix(package)) / 'lib' / package / name
    if not os.access(path, os.X_OK):
        raise FileNotFoundError(f'no executable {name!r} in package {package!r} (looked at {path})')
    return path


class NodeProcess:
    """One node executable running as a child process."""

    def __init__(self, package: str, name: str, ros_args: Sequence[str] = (),
                 env: Optional[dict] = None, log: Optional[IO] = None,
                 prefix: Sequence[str] = (), pass_fds: Sequence[int] = (),
                 args: Sequence[str] = (), stdout: Optional[IO] = None):
        """`args`: the executable's own arguments, before `--ros-args` and `ros_args`. Its
        output goes to `log` (stdout and stderr), or with `stdout` its stdout there and its
        stderr to `log`."""
        self.package = package
        self.name = name
        cmd = [*prefix, str(executable(package, name)), *args]
        if ros_args:
            cmd += ['--ros-args', *ros_args]
        self.cmd = cmd
        if stdout is not None:
            out, err = stdout, log if log is not None else subprocess.DEVNULL
        elif log is not None:
            out, err = log, subprocess.STDOUT
        else:
            out = err = subprocess.DEVNULL
        self.popen = subprocess.Popen(cmd, env=env, stdin=subprocess.DEVNULL,
                                      stdout=out, stderr=err,
                                      start_new_session=True, preexec_fn=die_with_parent,
                                      pass_fds=tuple(pass_fds))
        self.killed = False

    @property
    def pid(self) -> int:
        return self.popen.pid

    def poll(self) -> Optional[int]:
        return self.popen.poll()

    def wait(self, timeout: Optional[float] = None) -> int:
        return self.popen.wait(timeout)

    def send(self, sig: int) -> bool:
        """Send `sig` to the process's group if it still runs; False if it has exited."""
        if self.popen.poll() is not None:
            return False
        if sig == signal.SIGKILL:
            self.killed = True
        try:
            os.killpg(self.popen.pid, sig)
        except ProcessLookupError:
            return False
        return True

    def stop(self, grace: float = 3.0) -> int:
        """Stop the process: SIGINT, then SIGTERM, then SIGKILL; returns its exit code."""
        return stop_all([self], grace)[0]

    def kill(self) -> None:
        """SIGKILL at once (crash simulation)."""
        self.killed = True
        try:
            os.killpg(self.popen.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        self.popen.wait()


STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGKILL)


def stop_all(procs: Sequence[NodeProcess], grace: float = 3.0) -> list:
    """Stop processes together: SIGINT to every one still running, up to `grace` s for all of
    them to exit, then SIGTERM to those left, then SIGKILL; their exit codes, in order."""
    for sig in STOP_SIGNALS:
        sent = [p for p in procs if p.send(sig)]
        if not sent:
            break
        deadline = time.monotonic() + grace
        for p in sent:
            try:
                p.popen.wait(max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
    return [p.popen.wait() for p in procs]


def _held_flock_inodes(locks: pathlib.Path = pathlib.Path('/proc/locks')) -> Optional[set]:
    """(device, inode) of every file some live process holds a flock on; None if unreadable."""
    held = set()
    try:
        text = locks.read_text()
    except OSError:
        return None
    for line in text.splitlines():
        fields = line.split()
        if '->' in fields:  # a waiter, not a holder
            continue
        try:
            kind, where = fields[1], fields[5]
            major, minor, inode = where.split(':')
        except (IndexError, ValueError):
            continue
        if kind == 'FLOCK':
            held.add((os.makedev(int(major, 16), int(minor, 16)), int(inode)))
    return held


def _lock_is_held(lock: pathlib.Path, held: Optional[set]) -> bool:
    """True when a live process holds a flock (shared or exclusive) on `lock`."""
    import fcntl

    try:
        st = lock.stat()
    except FileNotFoundError:
        return True  # gone meanwhile: nothing for us to decide
    if held is not None:
        return (st.st_dev, st.st_ino) in held
    try:  # no /proc/locks: probe (briefly takes the lock, as `fastdds shm clean` does)
        fd = os.open(lock, os.O_RDONLY)
    except OSError:
        return True
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return True
    finally:
        os.close(fd)
    return False


_SEGMENT_LOCK = re.compile(r'^fastrtps_[0-9a-f]{16}_el$')
_PORT_LOCK = re.compile(r'^fastrtps_port(\d{1,5})_el$')


def clean_fastdds_shm(pids: Sequence[int] = (), shm: pathlib.Path = pathlib.Path('/dev/shm'),
                      min_age: float = 1.0) -> int:
    """Remove the Fast DDS shared-memory files that no live process holds; returns the count.

    What a SIGKILLed rclpy process leaves in /dev/shm (Fast DDS 2.14, checked on the build VM):
    its participant segment ``fastrtps_<16 hex>`` with its lock ``fastrtps_<16 hex>_el``, and
    for each shared-memory port it listened on ``fastrtps_port<N>``, ``fastrtps_port<N>_el`` and
    the named semaphore ``sem.fastrtps_port<N>_mutex``. Every live owner holds a flock on the
    ``_el`` file (exclusive for segments, shared for ports) that the kernel drops when the process
    dies, so a lock file that nobody holds marks stale files -- the rule of `fastdds shm clean`.
    Held locks are read from /proc/locks, so a live participant is never disturbed (taking the
    lock to probe it could make a participant that opens the port at that instant fail).
    Lock files younger than `min_age` [s] are skipped: they may belong to a participant that
    has created but not yet locked them. Files without a lock file are left alone.

    :param pids: the processes that were killed (informational: Fast DDS names its files by a
        random id, not by pid, so staleness is decided by the locks alone).
    :param shm: the shared-memory directory.
    """
    _ = pids
    if not shm.is_dir():
        return 0
    held = _held_flock_inodes()
    now = time.time()
    removed = 0
    for lock in sorted(shm.iterdir()):
        name = lock.name
        port = _PORT_LOCK.match(name)
        if not (port or _SEGMENT_LOCK.match(name)):
            continue
        try:
            if now - lock.stat().st_mtime < min_age:
                continue
        except FileNotFoundError:
            continue
        if _lock_is_held(lock, held):
            continue
        base = name[:-3]
        files = [shm / base, lock]
        if port:
            files.append(shm / f'sem.{base}_mutex')
        for path in files:
            try:
                path.unlink()
                removed += 1
            except FileNotFoundError:
                pass
    return removed


def wait_for(predicate, timeout: float, interval: float = 0.05) -> bool:
    """Poll `predicate()` until true or `timeout` [s]; returns the last value."""
    deadline = time.monotonic() + timeout
    while True:
        if predicate():
            return True
        if time.monotonic() >= deadline:
            return False
        time.sleep(interval)
