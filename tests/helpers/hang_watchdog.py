"""pytest plugin: a test that hangs while holding the GIL still ends the run, with every stack.

pytest-timeout (pytest.ini: `timeout`, thread method) needs the GIL to act: its timer is a Python
thread. A test stuck inside a C call that keeps the GIL (rclpy or the RMW, e.g. a subscription
destroyed while a DDS thread holds a lock) stops that thread too, and the whole run hangs until
CI's own limit. faulthandler's watchdog is a C thread: the test's pytest-timeout limit +
`watchdog_margin` seconds after the test starts, it prints every thread's Python stack on the
terminal and exits the run with status 1, as a failing run does.
"""

import faulthandler
import os
import sys
import time

import pytest

DEFAULT_MARGIN = 60.0  # [s] after pytest-timeout's own limit, which acts first when it can

_fd = None  # a copy of the terminal's stderr, taken before the tests' output is captured
_margin = DEFAULT_MARGIN  # [s], from the ini file at configure time
_ARMED = pytest.StashKey()  # item -> (limit [s], func_only, deadline [monotonic s]) or None


def pytest_addoption(parser):
    parser.addini('watchdog_margin', 'seconds after `timeout` at which faulthandler prints '
                  'every stack and exits the run (a hang that holds the GIL)',
                  default=str(DEFAULT_MARGIN))


def margin_s(config) -> float:
    """`watchdog_margin` [s] of the ini file; a bad value is a usage error naming it."""
    text = config.getini('watchdog_margin')
    try:
        margin = float(text)
    except ValueError:
        raise pytest.UsageError(f'watchdog_margin = {text!r}: not a number of seconds') from None
    if not margin >= 0:
        raise pytest.UsageError(f'watchdog_margin = {margin} s: must be >= 0')
    return margin


def settings(item) -> tuple:
    """(limit [s], func_only) of the watchdog for `item`: its pytest-timeout limit (a `timeout`
    marker, else --timeout, else the ini's `timeout`, as pytest-timeout itself resolves them)
    plus the margin, and whether that limit covers the test function only; limit 0 (no
    watchdog) for a test without a limit, or when pytest-timeout is not loaded."""
    if not item.config.pluginmanager.hasplugin('timeout'):
        return 0.0, False
    import pytest_timeout
    timing = pytest_timeout._get_item_settings(item)
    if not timing.timeout or timing.timeout <= 0:
        return 0.0, False
    return timing.timeout + _margin, bool(timing.func_only)


def pytest_configure(config):
    global _fd, _margin
    _margin = margin_s(config)  # a bad value stops the run before any test
    if config.pluginmanager.hasplugin('faulthandler') and \
            float(config.getini('faulthandler_timeout') or 0) > 0:
        # (pytest's own faulthandler timer is the same single slot of faulthandler)
        raise pytest.UsageError('faulthandler_timeout and the hang watchdog '
                                '(tests/helpers/hang_watchdog.py) exclude each other: unset '
                                'faulthandler_timeout')
    _fd = os.dup(sys.__stderr__.fileno())


def _arm(item, phase: str) -> None:
    """Arm faulthandler for the rest of `item`'s time at the start of `phase`. Each phase arms
    it again: pytest cancels it when a phase raises (its faulthandler plugin's
    pytest_exception_interact), and the teardown after a failure must still be watched."""
    armed = item.stash.get(_ARMED, None)
    if armed is None:
        return
    limit, func_only, deadline = armed
    if func_only:
        if phase != 'call':
            return
        deadline = time.monotonic() + limit  # pytest-timeout's func_only: the call alone
    faulthandler.dump_traceback_later(max(deadline - time.monotonic(), 0.001), exit=True,
                                      file=_fd)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    limit, func_only = settings(item)
    item.stash[_ARMED] = (limit, func_only, time.monotonic() + limit) if limit > 0 else None
    try:
        yield
    finally:
        faulthandler.cancel_dump_traceback_later()


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_setup(item):
    _arm(item, 'setup')
    yield


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_call(item):
    _arm(item, 'call')
    try:
        yield
    finally:
        if (item.stash.get(_ARMED, None) or (0.0, False, 0.0))[1]:
            faulthandler.cancel_dump_traceback_later()  # func_only: the call is over


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_teardown(item, nextitem):
    _arm(item, 'teardown')
    yield
