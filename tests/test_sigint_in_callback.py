"""A Ctrl-C that lands in `airspring run`'s status callback is raised after the executor has
returned, not inside the callback (where rclpy's executor would log it as a FATAL exception
with its traceback)."""

import sys
import types

import pytest
from airspring_msgs.msg import TestStatus as Status  # not "Test*": pytest would collect it
from rclpy.serialization import serialize_message

from airspring_integrator import run


def monitor_stub(progress):
    stub = types.SimpleNamespace(_last=None, _last_msg=None, _shown=(None, -float('inf')),
                                 _progress=progress, committed=-1)
    stub.last = None
    return stub


def status_bytes(step):
    msg = Status(state=Status.STATE_RUNNING, step=step)
    msg.header.stamp.sec = 1000
    return serialize_message(msg)


def test_a_sigint_inside_the_status_callback_is_counted_and_raised_after_it(monkeypatch):
    monkeypatch.setattr(run, 'SIGINTS', [0, 0])
    calls = []

    def progress(_):  # called by the callback: the handler runs with the callback on the stack
        calls.append(run._in_status_callback(sys._getframe()))
        run._on_sigint(2, sys._getframe())  # no KeyboardInterrupt here

    monitor = monitor_stub(progress)
    run._Monitor._on_status(monitor, status_bytes(3))
    assert calls == [True] and run.SIGINTS == [1, 0]
    assert monitor.committed == 3  # (the highest step a status named: run.RESTARTED)
    with pytest.raises(KeyboardInterrupt):
        run._raise_if_interrupted()
    assert run.SIGINTS == [1, 1]
    run._raise_if_interrupted()  # raised once only


def test_a_sigint_elsewhere_is_raised_at_once(monkeypatch):
    monkeypatch.setattr(run, 'SIGINTS', [0, 0])
    assert not run._in_status_callback(sys._getframe())
    with pytest.raises(KeyboardInterrupt):
        run._on_sigint(2, sys._getframe())
    assert run.SIGINTS == [1, 1]


def test_the_monitor_keeps_the_highest_step_a_status_named():
    # (run.RESTARTED is passed to a restarted bridge once it is 1 or more: a stranger's status
    # naming a lower step must not take it back)
    monitor = monitor_stub(lambda _: None)
    for step in (0, 4, 1):
        run._Monitor._on_status(monitor, status_bytes(step))
    assert monitor.committed == 4
