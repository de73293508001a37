"""The live view: a test's topics over the Foxglove WebSocket protocol (foxglove-sdk).

A small rclpy node of its own process (`airspring run --live` and `airspring replay --live`
start it like the test's other nodes, on the test's ROS domain) subscribes to the test's topics
and logs every message as JSON, with a JSON Schema built from the message definition, on a
Foxglove channel of the same name; Foxglove and Lichtblick decode JSON channels with no ROS
installed. A process of its own keeps the WebSocket server's threads and the serialisation out of
`airspring run`'s monitor loop, and a crash of the view never stops the test.

With the test's secret (`auth_file`), it offers `pause_test`, `resume_test` and `abort_test` as
Foxglove services that call the integrator's services of the same names (airspring_integrator.
operator_requests: a resume is tagged under the secret, as the integrator requires). A
request must carry the test's live token ({"token": "..."}; see auth.live_token); any other
request is refused with an error and calls nothing. Because it can pause or abort a test, the
server binds to 127.0.0.1 unless `live_host` says otherwise.
"""

import importlib
import json
import math
import sys
import threading
import time
from typing import Optional, Sequence

from airspring_core import auth, topology

# The live view's topics: the test's step loop and its events.
TOPICS = topology.NODES['live'].subscribes
SERVICES = ('pause_test', 'resume_test', 'abort_test')
DEFAULT_PORT = 8765
DEFAULT_HOST = '127.0.0.1'
CALL_TIMEOUT = 5.0  # s, for the integrator's services

_JSON_TYPES = {'boolean': 'boolean', 'float': 'number', 'double': 'number', 'string': 'string',
               'char': 'integer', 'octet': 'integer'}


def _msg_class(name: str):
    """'pkg/Type' or 'pkg/msg/Type' -> the generated message class."""
    parts = name.split('/')
    return getattr(importlib.import_module(f'{parts[0]}.msg'), parts[-1])


def _field_schema(kind: str) -> dict:
    if kind.startswith('sequence<') or kind.endswith(']'):
        inner = kind[len('sequence<'):-1] if kind.startswith('sequence<') else \
            kind[:kind.index('[')]
        inner = inner.split(',')[0]
        return {'type': 'array', 'items': _field_schema(inner)}
    if kind in _JSON_TYPES:
        return {'type': _JSON_TYPES[kind]}
    if kind.startswith(('int', 'uint', 'byte')):
        return {'type': 'integer'}
    if kind.startswith(('string', 'wstring')):
        return {'type': 'string'}
    return json_schema(_msg_class(kind))


def json_schema(cls) -> dict:
    """A JSON Schema (draft 2020-12 subset) of a generated ROS message class."""
    fields = cls.get_fields_and_field_types()
    return {'type': 'object', 'title': _type_name(cls),
            'properties': {f: _field_schema(k) for f, k in fields.items()},
            'required': list(fields)}


def _type_name(cls) -> str:
    module = cls.__module__.split('.')
    return f'{module[0]}/msg/{cls.__name__}'


def to_dict(msg) -> dict:
    """A ROS message as JSON-ready values (non-finite floats as null)."""
    out = {}
    for field in msg.get_fields_and_field_types():
        out[field] = _value(getattr(msg, field))
    return out


def _value(v):
    if hasattr(v, 'get_fields_and_field_types'):
        return to_dict(v)
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, (bytes, bytearray)):
        return list(v)
    if isinstance(v, (list, tuple)) or hasattr(v, 'tolist'):
        return [_value(x) for x in (v.tolist() if hasattr(v, 'tolist') else v)]
    return v


class LiveView:
    """The rclpy node and the Foxglove server of one test's live view."""

    def __init__(self, node, host: str, port: int, token: Optional[str], signer=None):
        """:param signer: the test's signer (auth.Signer), for the requests that let the test
            move (resume_test); with `token`"""
        import foxglove
        from std_srvs.srv import Trigger

        from airspring_integrator import operator_requests
        from airspring_ros import MatchReport, qos

        self.node = node
        self._token = token
        self._signer = signer
        self._requests = operator_requests
        self.channels = {}
        self.sent = 0
        for topic in TOPICS:
            cls = _msg_class(topology.TOPIC_TYPES[topic])
            schema = json_schema(cls)
            self.channels[topic] = foxglove.Channel(
                channel_name(topic), message_encoding='json',
                schema=foxglove.Schema(name=_type_name(cls), encoding='jsonschema',
                                       data=json.dumps(schema).encode()))
            node.create_subscription(cls, topic, self._forward(topic),
                                     qos(topology.reader_qos(topology.TOPIC_QOS[topic])))
        # What its readers have matched: the test starts once the rig's writers have matched
        # them too (topology.MATCHED), so they do not stand in for the integrator's.
        self._match_report = MatchReport(node, topology.MATCH_REPORT)
        services = []
        capabilities = []
        if token is not None:
            self._clients = {name: node.create_client(operator_requests.service_type(name),
                                                      name) for name in SERVICES}
            request = foxglove.MessageSchema(encoding='json', schema=foxglove.Schema(
                name='airspring/LiveTriggerRequest', encoding='jsonschema',
                data=json.dumps({'type': 'object', 'properties': {'token': {'type': 'string'}},
                                 'required': ['token']}).encode()))
            response = foxglove.MessageSchema(encoding='json', schema=foxglove.Schema(
                name='std_srvs/srv/Trigger_Response', encoding='jsonschema',
                data=json.dumps(json_schema(Trigger.Response)).encode()))
            for name in SERVICES:
                services.append(foxglove.Service(
                    name=name, schema=foxglove.ServiceSchema(name=f'airspring/{name}',
                                                             request=request,
                                                             response=response),
                    handler=self._handler(name)))
            capabilities.append(foxglove.Capability.Services)
        self.server = foxglove.start_server(name='airspring live view', host=host, port=port,
                                            capabilities=capabilities, services=services,
                                            supported_encodings=['json'])

    def _forward(self, topic):
        channel = self.channels[topic]

        def log(msg) -> None:
            channel.log(to_dict(msg), log_time=time.time_ns())
            self.sent += 1
        return log

    def _handler(self, name):
        def handle(request) -> bytes:
            try:
                token = json.loads(bytes(request.payload) or b'{}').get('token', '')
            except (ValueError, AttributeError):
                token = ''
            if not isinstance(token, str) or not auth.token_matches(self._token, token):
                self.node.get_logger().warning(f'{name}: refused a request with a wrong token '
                                               f'(client {request.client_id})')
                raise PermissionError(f'{name}: wrong token; the test\'s live token is printed '
                                      'by `airspring run --live`')
            client = self._clients[name]
            if not client.wait_for_service(timeout_sec=CALL_TIMEOUT):
                raise RuntimeError(f'{name}: the integrator does not answer')
            future = client.call_async(self._requests.request(name, client.service_name,
                                                              self._signer))
            deadline = time.monotonic() + CALL_TIMEOUT
            while not future.done() and time.monotonic() < deadline:
                time.sleep(0.01)  # the executor thread completes it
            if not future.done():
                raise RuntimeError(f'{name}: no answer within {CALL_TIMEOUT} s')
            result = future.result()
            self.node.get_logger().info(f'{name} from the live view: {result.message}')
            return json.dumps({'success': bool(result.success),
                               'message': result.message}).encode()
        return handle

    def close(self) -> None:
        self.server.stop()


def channel_name(topic: str) -> str:
    """The Foxglove channel of a test topic: its absolute ROS name, as Foxglove's message
    paths (/topic.field) expect."""
    return '/' + topic


# The layout shipped for Foxglove/Lichtblick (docs/live-view-layout.json, written by `layout`):
# (panel title, [(series label, y path)]) against the receive time, and force against stroke.
TIME_PLOTS = (
    ('stroke [m] vs time', (('commanded stroke', '/displacement_command.stroke'),
                            ('measured stroke', '/reaction.stroke'))),
    ('force [N] vs time (load cell)', (('measured force', '/reaction.force'),)),
    ('pressure [Pa gauge] vs time', (('set-point', '/pressure_setpoint.pressure_gauge'),
                                     ('measured', '/pressure.pressure_gauge'))),
)
FORCE_STROKE = ('force [N] vs stroke [m]', '/reaction.stroke', '/reaction.force')


def layout() -> str:
    """The Foxglove layout (JSON) of the live view: stroke, force and pressure against time,
    force against stroke, the test's state and the pause/resume/abort buttons."""
    from foxglove import layouts as L

    def plot(title, series, x_path=None):
        config = L.PlotConfig(
            paths=[L.PlotSeries(label=label, value=value, timestamp_method='receiveTime',
                                **({'x_value_path': x_path} if x_path else {}))
                   for label, value in series],
            show_legend=True, time_window_mode='automatic',
            **({'x_axis_val': 'custom', 'x_axis_path': L.PlotXAxisPath(value=x_path),
                'x_axis_label': 'stroke [m]'} if x_path else {'x_axis_val': 'timestamp'}))
        return L.PlotPanel(title=title, config=config)

    def button(name, color):
        return L.ServiceCallPanel(title=name, config=L.ServiceCallConfig(
            service_name=name, request_payload='{"token": "<token printed by airspring run>"}',
            button_text=name.replace('_test', ''), button_color=color, layout='horizontal'))

    times = [L.SplitItem(content=plot(title, series)) for title, series in TIME_PLOTS]
    title, x_path, y_path = FORCE_STROKE
    right = [L.SplitItem(proportion=2, content=plot(title, (('reaction', y_path),), x_path)),
             L.SplitItem(content=L.StateTransitionsPanel(
                 title='test state', config=L.StateTransitionsConfig(paths=[
                     L.StateTransitionsSeries(value='/status.state', label='state')]))),
             L.SplitItem(content=L.SplitContainer(direction='row', items=[
                 L.SplitItem(content=button(name, color)) for name, color in
                 (('pause_test', '#d9a400'), ('resume_test', '#2e9e44'),
                  ('abort_test', '#c62828'))]))]
    content = L.SplitContainer(direction='row', items=[
        L.SplitItem(content=L.SplitContainer(direction='column', items=times)),
        L.SplitItem(content=L.SplitContainer(direction='column', items=right))])
    return L.Layout(content=content).to_json()


def wait_ready(ready_file, exited, timeout: float = 30.0) -> bool:
    """True once the live node has written `ready_file` (its server is listening); False if
    `exited()` says its process ended first or `timeout` [s] passed. (A TCP probe of the port
    would be fooled by another program listening there.)"""
    import os

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if os.path.exists(ready_file):
            return True
        if exited():
            return False
        time.sleep(0.05)
    return False


def url(host: str, port: int) -> str:
    return f'ws://{host}:{port}'


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Node executable `live` (parameters live_host, live_port, auth_file, live_ready_file); `live --layout FILE`
    writes the layout instead."""
    argv = list(sys.argv if argv is None else argv)
    if len(argv) == 3 and argv[1] == '--layout':
        with open(argv[2], 'w') as f:
            f.write(json.dumps(json.loads(layout()), indent=2) + '\n')
        return 0
    import rclpy
    from rclpy.executors import ExternalShutdownException

    rclpy.init(args=argv)
    node = rclpy.create_node('live')
    host = node.declare_parameter('live_host', DEFAULT_HOST).value
    port = int(node.declare_parameter('live_port', DEFAULT_PORT).value)
    auth_file = node.declare_parameter(auth.PARAMETER, '').value
    ready_file = node.declare_parameter('live_ready_file', '').value
    view = None
    try:
        credentials = auth.read_credentials(auth_file) if auth_file else None
        token = auth.live_token(credentials) if credentials else None
        view = LiveView(node, host, port, token,
                        auth.Signer(credentials) if credentials else None)
        node.get_logger().info(f'live view on {url(host, view.server.port)} ({len(TOPICS)} '
                               f'channels, services {"on" if token else "off"})')
        if ready_file:
            with open(ready_file, 'w') as f:
                f.write(f'{view.server.port}\n')
        rclpy.spin(node)
    except (ValueError, RuntimeError, OSError) as exc:
        print(f'live: error: {" ".join(str(exc).split())}', file=sys.stderr)
        return 1
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if view is not None:
            view.close()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
