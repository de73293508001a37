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

import pytest

DEFAULT_MARGIN = 60.0  # [s] after pytest-timeout's own limit, which acts first when it can

_fd = None  # a copy of the terminal's stderr, taken before the tests' output is captured
_margin = DEFAULT_MARGIN  # [s], from the ini file at configure time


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


def limit_s(item) -> float:
    """The watchdog's limit [s] for `item`: its pytest-timeout limit (a `timeout` marker, else
    --timeout, else the ini's `timeout`, as pytest-timeout itself resolves it) plus the margin;
    0 (no watchdog) when the test has no limit."""
    import pytest_timeout
    timeout = pytest_timeout._get_item_settings(item).timeout
    return timeout + _margin if timeout and timeout > 0 else 0.0


def pytest_configure(config):
    global _fd, _margin
    _margin = margin_s(config)  # a bad value stops the run before any test
    _fd = os.dup(sys.__stderr__.fileno())


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    limit = limit_s(item)
    if limit > 0:
        faulthandler.dump_traceback_later(limit, exit=True, file=_fd)
    try:
        yield
    finally:
        if limit > 0:
            faulthandler.cancel_dump_traceback_later()
