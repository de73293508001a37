"""pytest plugin: a test that hangs while holding the GIL still ends the run, with every stack.

pytest-timeout (pytest.ini: `timeout`, thread method) needs the GIL to act: its timer is a Python
thread. A test stuck inside a C call that keeps the GIL (rclpy or the RMW, e.g. a subscription
destroyed while a DDS thread holds a lock) stops that thread too, and the whole run hangs until
CI's own limit. faulthandler's watchdog is a C thread: `timeout` + `watchdog_margin` seconds
after a test starts it prints every thread's Python stack on the terminal and exits the run with
status 1, as a failing run does.
"""

import faulthandler
import os
import sys

import pytest

DEFAULT_MARGIN = 60.0  # [s] after pytest-timeout's own limit, which acts first when it can

_fd = None  # a copy of the terminal's stderr, taken before the tests' output is captured
_limit = 0.0  # [s], from the ini file at configure time


def pytest_addoption(parser):
    parser.addini('watchdog_margin', 'seconds after `timeout` at which faulthandler prints '
                  'every stack and exits the run (a hang that holds the GIL)',
                  default=str(DEFAULT_MARGIN))


def limit_s(config) -> float:
    """The watchdog's limit [s] for one test: pytest-timeout's `timeout` plus the margin; 0 (no
    watchdog) when no per-test timeout is set."""
    values = {}
    for name in ('timeout', 'watchdog_margin'):
        text = config.getini(name)
        try:
            values[name] = float(text or 0)
        except ValueError:
            raise pytest.UsageError(f'{name} = {text!r}: not a number of seconds') from None
    if values['watchdog_margin'] < 0:
        raise pytest.UsageError(f'watchdog_margin = {values["watchdog_margin"]} s: must be >= 0')
    return values['timeout'] + values['watchdog_margin'] if values['timeout'] > 0 else 0.0


def pytest_configure(config):
    global _fd, _limit
    _limit = limit_s(config)  # a bad value stops the run before any test
    _fd = os.dup(sys.__stderr__.fileno())


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    if _limit > 0:
        faulthandler.dump_traceback_later(_limit, exit=True, file=_fd)
    try:
        yield
    finally:
        if _limit > 0:
            faulthandler.cancel_dump_traceback_later()
