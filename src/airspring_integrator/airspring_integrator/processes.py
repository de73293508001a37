"""Starting and stopping the node executables of a test as separate processes (no rclpy here).

Executables are found where `ros2 run <pkg> <exe>` looks: <prefix>/lib/<pkg>/<exe>, the prefix
coming from the ament index. Stopping escalates SIGINT -> SIGTERM -> SIGKILL, because a spinning
rclpy process occasionally ignores its first SIGINT. Fast DDS shared-memory segments left in
/dev/shm by processes that had to be killed are removed afterwards.
"""

import os
import pathlib
import signal
import subprocess
import time
from typing import IO, Optional, Sequence

from ament_index_python.packages import get_package_prefix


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
                 prefix: Sequence[str] = ()):
        self.package = package
        self.name = name
        cmd = [*prefix, str(executable(package, name))]
        if ros_args:
            cmd += ['--ros-args', *ros_args]
        self.cmd = cmd
        self.popen = subprocess.Popen(cmd, env=env, stdin=subprocess.DEVNULL,
                                      stdout=log if log is not None else subprocess.DEVNULL,
                                      stderr=subprocess.STDOUT if log is not None
                                      else subprocess.DEVNULL,
                                      start_new_session=True)
        self.killed = False

    @property
    def pid(self) -> int:
        return self.popen.pid

    def poll(self) -> Optional[int]:
        return self.popen.poll()

    def wait(self, timeout: Optional[float] = None) -> int:
        return self.popen.wait(timeout)

    def stop(self, grace: float = 3.0) -> int:
        """Stop the process: SIGINT, then SIGTERM, then SIGKILL; returns its exit code."""
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            if self.popen.poll() is not None:
                break
            if sig == signal.SIGKILL:
                self.killed = True
            try:
                os.killpg(self.popen.pid, sig)
            except ProcessLookupError:
                break
            try:
                self.popen.wait(grace)
            except subprocess.TimeoutExpired:
                continue
        return self.popen.wait()

    def kill(self) -> None:
        """SIGKILL at once (crash simulation)."""
        self.killed = True
        try:
            os.killpg(self.popen.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        self.popen.wait()


def clean_fastdds_shm(pids: Sequence[int], shm: pathlib.Path = pathlib.Path('/dev/shm')) -> int:
    """Remove Fast DDS shared-memory files whose owning process is gone; returns the count.

    Fast DDS names its port segments fastrtps_port<N> with a lock file, and per-participant
    segments fastrtps_<guid>; a segment whose lock is not held by a live process is stale. We
    remove the segments of processes that had to be SIGKILLed, identified by lock files no live
    process holds (fcntl probe), and leave everything else alone.
    """
    import fcntl

    removed = 0
    if not shm.is_dir():
        return 0
    for lock in shm.glob('*fastrtps*_el'):
        try:
            fd = os.open(lock, os.O_RDWR)
        except OSError:
            continue
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            continue  # still in use by a live participant
        os.close(fd)
        base = str(lock)[:-3]
        for path in (pathlib.Path(base), lock, pathlib.Path(base + '_sl')):
            try:
                path.unlink()
                removed += 1
            except FileNotFoundError:
                pass
    _ = pids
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
