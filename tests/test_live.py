"""The live view: a real WebSocket client on the Foxglove protocol during a real
`airspring run --live`: it subscribes, decodes the test's messages, pauses and resumes the test
with its token, and is refused with a wrong one."""

import asyncio
import json
import os
import re
import socket
import struct
import subprocess
import threading

import pytest
import websockets

from airspring_integrator.processes import executable

CASE = 'paper-step-10kN'
STEPS = 1500  # duration 1.5 s at dt = 1 ms: long enough to pause it mid-way
STATE_PAUSED = 2
STATE_RUNNING = 1
STATE_DONE = 5


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


class Client:
    """A Foxglove WebSocket protocol client (foxglove.websocket.v1), decoding JSON channels."""

    def __init__(self, ws):
        self.ws = ws
        self.channels = {}   # topic -> channel
        self.services = {}   # name -> service
        self.subs = {}       # subscription id -> topic
        self.messages = {}   # topic -> [decoded message]
        self.responses = {}  # call id -> (ok, payload or message)
        self._call = 0

    async def pump(self, until, timeout=60.0):
        """Read frames until `until()` holds."""
        async def loop():
            while not until():
                self.handle(await self.ws.recv())
        await asyncio.wait_for(loop(), timeout)

    def handle(self, frame) -> None:
        if isinstance(frame, str):
            msg = json.loads(frame)
            if msg['op'] == 'advertise':
                for ch in msg['channels']:
                    self.channels[ch['topic']] = ch
            elif msg['op'] == 'advertiseServices':
                for sv in msg['services']:
                    self.services[sv['name']] = sv
            elif msg['op'] == 'serviceCallFailure':
                self.responses[msg['callId']] = (False, msg['message'])
            return
        op = frame[0]
        if op == 1:  # message data: subscription id u32, log time u64, payload
            sub_id, _ = struct.unpack_from('<IQ', frame, 1)
            topic = self.subs[sub_id]
            self.messages.setdefault(topic, []).append(json.loads(frame[13:]))
        elif op == 3:  # service call response: service id, call id, encoding, payload
            _, call_id, n = struct.unpack_from('<III', frame, 1)
            self.responses[call_id] = (True, json.loads(frame[13 + n:]))

    async def subscribe(self, topics) -> None:
        subs = []
        for i, topic in enumerate(topics, start=1):
            self.subs[i] = topic
            subs.append({'id': i, 'channelId': self.channels[topic]['id']})
        await self.ws.send(json.dumps({'op': 'subscribe', 'subscriptions': subs}))

    async def call(self, name, request: dict):
        self._call += 1
        call_id = self._call
        payload = json.dumps(request).encode()
        await self.ws.send(struct.pack('<BIII', 2, self.services[name]['id'], call_id, 4)
                           + b'json' + payload)
        await self.pump(lambda: call_id in self.responses, timeout=20)
        return self.responses[call_id]

    def steps(self, topic='/status'):
        return [m['step'] for m in self.messages.get(topic, [])]


def test_live_view_streams_the_test_and_pauses_it_with_its_token(tmp_path):
    port = _free_port()
    proc = subprocess.Popen(
        [str(executable('airspring_integrator', 'airspring')), 'run', '--case', CASE,
         '--set', f'duration={STEPS / 1000}', '--set', 'delay=0.003',  # >= 4.5 s: the
         '--json', '--live', str(port)],  # session pauses it mid-way, however fast the graph
        cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    err_lines = []
    started = threading.Event()

    def read_err():
        for line in proc.stderr:
            err_lines.append(line)
            if 'live view' in line:
                started.set()
    reader = threading.Thread(target=read_err, daemon=True)
    reader.start()
    try:
        assert started.wait(120), ''.join(err_lines)
        line = next(x for x in err_lines if 'live view' in x)
        assert f'ws://127.0.0.1:{port}' in line
        token = re.search(r'token ([0-9a-f]{32})', line).group(1)
        secret = json.loads(next(tmp_path.glob('runs/*/test.secret')).read_text())['secret']
        assert secret not in ''.join(err_lines)  # the token is printed, never the secret
        asyncio.run(_session(port, token))
        out, _ = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    reader.join(5)
    assert proc.returncode == 0, ''.join(err_lines)
    summary = json.loads(out)
    assert summary['final_state'] == 'DONE' and summary['steps'] == STEPS


async def _session(port, token):
    for _ in range(100):
        try:
            ws = await websockets.connect(f'ws://127.0.0.1:{port}',
                                          subprotocols=['foxglove.sdk.v1', 'foxglove.websocket.v1'],
                                          max_size=None)
            break
        except OSError:
            await asyncio.sleep(0.2)
    async with ws:
        assert ws.subprotocol == 'foxglove.sdk.v1'
        c = Client(ws)
        topics = ('/displacement_command', '/reaction', '/pressure_setpoint', '/pressure',
                  '/status', '/limit_event')
        await c.pump(lambda: set(topics) <= set(c.channels)
                     and {'pause_test', 'resume_test', 'abort_test'} <= set(c.services))
        for t in topics:
            assert c.channels[t]['encoding'] == 'json'
            assert c.channels[t]['schemaEncoding'] == 'jsonschema'
            assert 'stroke' in json.loads(c.channels['/reaction']['schema'])['properties']
        await c.subscribe(topics)
        # Steps go on: 20 distinct running steps, increasing.
        await c.pump(lambda: len({s for s in c.steps() if s > 0}) >= 20)
        running = [m['step'] for m in c.messages['/status'] if m['state'] == STATE_RUNNING]
        assert running == sorted(running) and running[-1] > running[0]
        # The rig holds the commanded stroke: a reaction's stroke is its step's command.
        commands = {m['step']: m['stroke'] for m in c.messages['/displacement_command']}
        await c.pump(lambda: any(m['step'] in commands and m['step'] > 0
                                 for m in c.messages.get('/reaction', [])))
        both = [m for m in c.messages['/reaction'] if m['step'] in commands and m['step'] > 0]
        for m in both:
            assert m['stroke'] == pytest.approx(commands[m['step']], rel=1e-12, abs=1e-15)
        assert any(commands[m['step']] > 1e-4 for m in both)  # a real stroke, not the start

        # A wrong token is refused, and the test goes on.
        ok, message = await c.call('pause_test', {'token': '0' * 32})
        assert not ok and 'wrong token' in message
        ok, message = await c.call('abort_test', {})
        assert not ok and 'wrong token' in message
        n = max(c.steps())
        await c.pump(lambda: max(c.steps()) >= n + 5)
        assert not any(m['state'] == STATE_PAUSED for m in c.messages['/status'])

        # Pause with the token: the test is PAUSED and its step stops.
        ok, response = await c.call('pause_test', {'token': token})
        assert ok and response['success'], response
        await c.pump(lambda: c.messages['/status'][-1]['state'] == STATE_PAUSED)
        paused_at = c.messages['/status'][-1]['step']
        assert paused_at < STEPS
        ok, response = await c.call('resume_test', {'token': token})
        assert ok and response['success'], response
        await c.pump(lambda: any(m['state'] == STATE_RUNNING and m['step'] > paused_at
                                 for m in c.messages['/status']))
        await c.pump(lambda: c.messages['/status'][-1]['state'] == STATE_DONE, timeout=120)
        assert c.messages['/status'][-1]['step'] == STEPS


def _paths(node):
    if isinstance(node, dict):
        for k, v in node.items():
            if k in ('value', 'xValuePath') and isinstance(v, str) and v.startswith('/'):
                yield v
            else:
                yield from _paths(v)
    elif isinstance(node, list):
        for v in node:
            yield from _paths(v)


def test_shipped_layout_is_the_generated_one_and_its_paths_are_live_fields():
    import pathlib

    from airspring_core import topology
    from airspring_integrator import live

    shipped = pathlib.Path(__file__).parents[1] / 'docs' / 'live-view-layout.json'
    data = json.loads(shipped.read_text())
    assert data == json.loads(live.layout())
    paths = set(_paths(data))
    # Stroke, force and pressure against time, force against stroke, the test's state.
    assert {'/displacement_command.stroke', '/reaction.stroke', '/reaction.force',
            '/pressure_setpoint.pressure_gauge', '/pressure.pressure_gauge',
            '/status.state'} <= paths
    for path in paths:
        channel, field = path[1:].split('.', 1)
        schema = live.json_schema(live._msg_class(topology.TOPIC_TYPES[channel]))
        assert field in schema['properties'], path
        assert schema['properties'][field]['type'] in ('number', 'integer'), path
    buttons = [p['config']['serviceName'] for p in _panels(data) if p['panelType'] ==
               'ServiceCall']
    assert sorted(buttons) == sorted(live.SERVICES)


def _panels(node):
    if isinstance(node, dict):
        if node.get('type') == 'panel':
            yield node
        for v in node.values():
            yield from _panels(v)
    elif isinstance(node, list):
        for v in node:
            yield from _panels(v)


def test_live_view_that_cannot_listen_stops_the_run_before_the_test(tmp_path):
    with socket.socket() as other:  # another program holds the port
        other.bind(('127.0.0.1', 0))
        other.listen()
        port = other.getsockname()[1]
        out = subprocess.run([str(executable('airspring_integrator', 'airspring')), 'run',
                              '--case', CASE, '--live', str(port)],
                             cwd=tmp_path, capture_output=True, text=True, timeout=300)
    # Refused before anything is made (it was exit 1 once the live node had failed, leaving
    # the run directory with its secret): one line, exit 2.
    assert (out.returncode, out.stderr) == (2, f'airspring: error: --live {port}: the live view '
                                               f'cannot listen on 127.0.0.1:{port}: Address '
                                               'already in use\n'), out.stderr
    assert os.listdir(tmp_path) == []
    out = subprocess.run([str(executable('airspring_integrator', 'airspring')), 'run',
                          '--case', CASE, '--live-host', '0.0.0.0'],
                         cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and '--live-host needs --live' in out.stderr


def test_a_replays_live_view_that_cannot_listen_says_why_and_replays_nothing(tmp_path):
    """`airspring replay --live PORT` on a port another program holds: exit 2 (nothing was
    published), one line with the live view's own reason; it said only "exit code 1". The
    view's temporary directory (its ready file and log) is removed: one was left per replay."""
    from test_bad_input import good_bag

    bag = good_bag(tmp_path / 'bag')
    scratch = tmp_path / 'tmp'
    scratch.mkdir()
    with socket.socket() as other:
        other.bind(('127.0.0.1', 0))
        other.listen()
        port = other.getsockname()[1]
        out = subprocess.run([str(executable('airspring_integrator', 'airspring')), 'replay',
                              str(bag), '--live', str(port)],
                             cwd=tmp_path, capture_output=True, text=True, timeout=120,
                             env={**os.environ, 'TMPDIR': str(scratch)})
    assert out.returncode == 2, out.stderr
    assert os.listdir(scratch) == []
    assert out.stderr.count('\n') == 1 and out.stderr.startswith(
        f'airspring: error: the live view did not start on ws://127.0.0.1:{port}: '), out.stderr
    assert 'Address already in use' in out.stderr
