"""Resuming a test: the committed part of the old bag copied unchanged into the new one, so that
the new bag alone is a complete record."""

from __future__ import annotations

from typing import Mapping

from airspring_integrator.bag.msgtypes import typestore
from airspring_integrator.bag.reader import read_raw


def copy_committed(source, writer, last_step: int, qos_by_topic: Mapping) -> int:
    """Copy the messages of steps 0..last_step of bag `source` into `writer`, unchanged.

    Used to resume a test: the new bag starts with the committed part of the old one, so it
    alone is a complete record. Messages without a step (parameters) are not copied; the
    resumed integrator publishes its own. Returns the number of messages copied.
    """
    store = typestore()
    n = 0
    for topic, type_name, ts, data in read_raw(source):
        matches = [n for n in qos_by_topic if topic == '/' + n or topic.endswith('/' + n)]
        if not matches:
            continue
        msg = store.deserialize_cdr(data, type_name)
        if not hasattr(msg, 'step') or int(msg.step) > last_step:
            continue
        writer.write(topic, type_name, qos_by_topic[max(matches, key=len)], ts, data)
        n += 1
    writer.commit()  # the copied steps are durable before the test goes on
    return n
