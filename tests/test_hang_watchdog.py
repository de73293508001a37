"""The watchdog of tests/helpers/hang_watchdog.py: a test that hangs in a C call holding the GIL
ends the run with its stack and exit status 1, where pytest-timeout alone cannot end it."""

import os
import pathlib
import re
import subprocess
import sys
import time

import pytest

HELPERS = pathlib.Path(__file__).parent / 'helpers'
TIMEOUT_BANNER = '+ Timeout +'  # what pytest-timeout prints when it acts

# re's matcher is C code that keeps the GIL: 2**40 backtracking steps never finish here.
SUITE = '''
import pathlib, re, time
import pytest

def test_fast():
    pathlib.Path('ran-fast').touch()

{marker}
def test_hang_with_gil():
    re.match(r'(a+)+$', 'a' * 40 + 'b')

def test_after():
    pathlib.Path('ran-after').touch()

@pytest.fixture
def hangs_in_teardown():
    yield
    re.match(r'(a+)+$', 'a' * 40 + 'b')

def test_fails_then_its_teardown_hangs(hangs_in_teardown):
    pathlib.Path('ran-failing').touch()
    assert False, 'the test fails first'

def test_sleeps():
    time.sleep(60)  # (releases the GIL: pytest-timeout ends it)
'''


def _suite(tmp_path, margin='1', marker='', ini=''):
    (tmp_path / 'pytest.ini').write_text(
        '[pytest]\naddopts = -p no:cacheprovider -q\ntimeout = 1\ntimeout_method = thread\n'
        f'watchdog_margin = {margin}\n{ini}')
    (tmp_path / 'test_suite.py').write_text(SUITE.format(marker=marker))
    return dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(HELPERS)] + [p for p in os.environ.get('PYTHONPATH', '').split(os.pathsep) if p]))


def _pytest(tmp_path, env, *args, watchdog=True):
    return subprocess.run([sys.executable, '-m', 'pytest', *(['-p', 'hang_watchdog'] * watchdog),
                           *args], cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=120)


def _armed_for(out: str) -> float:
    """The time [s] faulthandler was last armed for, from its 'Timeout (0:00:01.99)!' line."""
    found = re.search(r'Timeout \(0:(\d\d):(\d\d(?:\.\d+)?)\)!', out)
    assert found, out
    return 60 * int(found.group(1)) + float(found.group(2))


@pytest.mark.parametrize('args, marker, limit', [
    ((), '', 2.0),  # the ini's timeout 1 s + the margin 1 s
    (('--timeout', '2'), '', 3.0),  # pytest-timeout's option wins over the ini
    ((), '@pytest.mark.timeout(3)', 4.0),  # and the test's own marker over both
])
def test_a_hang_holding_the_gil_ends_the_run_with_its_stack_and_status_1(tmp_path, args, marker,
                                                                         limit):
    done = _pytest(tmp_path, _suite(tmp_path, marker=marker), '-k', 'fast or gil or after', *args)
    out = done.stdout + done.stderr
    assert done.returncode == 1, out
    # armed at the call for what was left of the limit after the setup (a few ms at most here)
    assert limit - 0.5 < _armed_for(out) <= limit
    assert 'in test_hang_with_gil' in out and 'test_suite.py", line 10' in out
    assert TIMEOUT_BANNER not in out  # pytest-timeout never got to act
    assert (tmp_path / 'ran-fast').exists()  # the test before ran under the armed watchdog
    assert not (tmp_path / 'ran-after').exists()  # the run ended at the hang


def test_the_teardown_after_a_failure_is_watched_too(tmp_path):
    # (pytest cancels faulthandler's timer when a test fails: the teardown arms it again)
    done = _pytest(tmp_path, _suite(tmp_path), '-k', 'fails_then')
    out = done.stdout + done.stderr
    assert done.returncode == 1, out
    assert (tmp_path / 'ran-failing').exists()
    assert 0 < _armed_for(out) <= 2.0 and 'in hangs_in_teardown' in out, out


def test_without_the_watchdog_pytest_timeout_alone_does_not_end_that_hang(tmp_path):
    env = _suite(tmp_path)
    proc = subprocess.Popen([sys.executable, '-m', 'pytest', '-k', 'fast or gil or after'],
                            cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        started = time.monotonic()
        while not (tmp_path / 'ran-fast').exists() and time.monotonic() - started < 60:
            time.sleep(0.05)  # (the hang starts right after test_fast)
        assert (tmp_path / 'ran-fast').exists()
        with pytest.raises(subprocess.TimeoutExpired):
            proc.wait(timeout=6)  # six times pytest-timeout's 1 s, counted from the hang
    finally:
        proc.kill()
        out = proc.communicate()[0]
    assert TIMEOUT_BANNER not in out, out
    assert not (tmp_path / 'ran-after').exists()


def test_pytest_timeout_is_active_in_that_suite_and_ends_a_hang_without_the_gil(tmp_path):
    # The control of the test above: the same suite, a sleep instead of the regex.
    done = _pytest(tmp_path, _suite(tmp_path), '-k', 'sleeps', watchdog=False)
    out = done.stdout + done.stderr
    assert done.returncode == 1, out
    assert TIMEOUT_BANNER in out and 'in test_sleeps' in out


def test_without_pytest_timeout_the_watchdog_stays_out_of_the_way(tmp_path):
    done = _pytest(tmp_path, _suite(tmp_path), '-p', 'no:timeout', '-k', 'fast')
    assert done.returncode == 0, done.stdout + done.stderr
    assert (tmp_path / 'ran-fast').exists()


@pytest.mark.parametrize('margin, ini, says', [
    ('soon', '', "watchdog_margin = 'soon': not a number"),
    ('-5', '', 'watchdog_margin = -5.0 s: must be >= 0'),
    ('nan', '', 'watchdog_margin = nan s: must be >= 0'),
    ('1', 'faulthandler_timeout = 10\n', 'faulthandler_timeout and the hang watchdog'),
])
def test_a_bad_setting_is_a_one_line_usage_error(tmp_path, margin, ini, says):
    done = _pytest(tmp_path, _suite(tmp_path, margin, ini=ini))
    assert done.returncode == 4, done.stdout + done.stderr  # pytest's usage error
    assert says in done.stderr
    assert not (tmp_path / 'ran-fast').exists()
