"""The watchdog of tests/helpers/hang_watchdog.py: a test that hangs in a C call holding the GIL
ends the run with its stack and exit status 1, where pytest-timeout alone cannot end it."""

import os
import pathlib
import subprocess
import sys

import pytest

HELPERS = pathlib.Path(__file__).parent / 'helpers'

# re's matcher is C code that keeps the GIL: 2**40 backtracking steps never finish here.
SUITE = '''
import pathlib, re
import pytest

def test_fast():
    pathlib.Path('ran-fast').touch()

{marker}
def test_hang_with_gil():
    re.match(r'(a+)+$', 'a' * 40 + 'b')

def test_after():
    pathlib.Path('ran-after').touch()
'''


def _suite(tmp_path, margin='1', marker=''):
    (tmp_path / 'pytest.ini').write_text(
        '[pytest]\naddopts = -p no:cacheprovider -q\ntimeout = 1\ntimeout_method = thread\n'
        f'watchdog_margin = {margin}\n')
    (tmp_path / 'test_suite.py').write_text(SUITE.format(marker=marker))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(HELPERS)] + [p for p in os.environ.get('PYTHONPATH', '').split(os.pathsep) if p]))
    return env


@pytest.mark.parametrize('args, marker, fired', [
    ((), '', 'Timeout (0:00:02)!'),  # the ini's timeout 1 s + the margin 1 s
    (('--timeout', '2'), '', 'Timeout (0:00:03)!'),  # pytest-timeout's option wins over the ini
    ((), '@pytest.mark.timeout(3)', 'Timeout (0:00:04)!'),  # and the test's own marker over both
])
def test_a_hang_holding_the_gil_ends_the_run_with_its_stack_and_status_1(tmp_path, args, marker,
                                                                         fired):
    env = _suite(tmp_path, marker=marker)
    done = subprocess.run([sys.executable, '-m', 'pytest', '-p', 'hang_watchdog', *args],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
    out = done.stdout + done.stderr
    assert done.returncode == 1, out
    assert fired in out
    assert 'in test_hang_with_gil' in out and 'test_suite.py", line 10' in out
    assert (tmp_path / 'ran-fast').exists()  # the test before ran under the armed watchdog
    assert not (tmp_path / 'ran-after').exists()  # the run ended at the hang


def test_without_the_watchdog_pytest_timeout_alone_does_not_end_that_hang(tmp_path):
    env = _suite(tmp_path)
    proc = subprocess.Popen([sys.executable, '-m', 'pytest'], cwd=tmp_path, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        with pytest.raises(subprocess.TimeoutExpired):
            proc.wait(timeout=6)  # six times pytest-timeout's 1 s
    finally:
        proc.kill()
        proc.wait()
    assert (tmp_path / 'ran-fast').exists() and not (tmp_path / 'ran-after').exists()


@pytest.mark.parametrize('margin, says', [('soon', "watchdog_margin = 'soon': not a number"),
                                          ('-5', 'watchdog_margin = -5.0 s: must be >= 0'),
                                          ('nan', 'watchdog_margin = nan s: must be >= 0')])
def test_a_bad_margin_is_a_one_line_usage_error(tmp_path, margin, says):
    env = _suite(tmp_path, margin)
    done = subprocess.run([sys.executable, '-m', 'pytest', '-p', 'hang_watchdog'], cwd=tmp_path,
                          env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 4, done.stdout + done.stderr  # pytest's usage error
    assert says in done.stderr
    assert not (tmp_path / 'ran-fast').exists()
