"""Node ``ground_station``: the paper's PC GUI as a live web page, plus a Foxglove endpoint.

The page's topics are read without callbacks: depth-1 raw subscriptions on a helper node that no
executor spins, from which the HTTP threads (:mod:`.web_server`) take the newest sample once per
display frame. DDS drops everything in between, so the GUI's work follows the display rate (30
frames/s), not the graph's 357 Hz, and nothing in the rclpy executor runs per message. Those
subscriptions exist only while a page is open; Foxglove's (callbacks that forward every message's
bytes) only while a Foxglove client subscribes. A closed tab costs the graph nothing. All are best
effort (reliable where the interface table says so), so the GUI never slows a publisher. The HTTP
threads reach the graph through parameter services, the arm service, the recorder's services and
the setpoint topics.

What the page is served and the checks of its requests are :mod:`.station_state`'s (ROS-free);
this node wires them to the graph. Gains go through the nodes' own parameter services
(ListParameters, DescribeParameters, GetParameters, SetParameters) and ``/parameter_events``, so
``ros2 param set`` / ``bicopter param set`` and the page always agree, and a rejected value shows
the node's reason.
"""

import math
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Vector3Stamped
from rcl_interfaces.msg import ParameterEvent, ParameterType
from rcl_interfaces.srv import DescribeParameters, GetParameters, ListParameters, SetParameters
from rclpy.node import Node
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.serialization import deserialize_message
from std_msgs.msg import Float64
from std_srvs.srv import SetBool, Trigger

from bicopter_common.config import share_dir
from bicopter_common.diagnostics import OK, WARN, Diagnostics
from bicopter_common.msgtypes import message_class
from bicopter_common.node_main import run_node
from bicopter_common.params import ConfigError, Param, Parameters
from bicopter_common.qos import RELIABLE, SENSOR, keep_last

from .station_state import StationState, gain_order
from .telemetry import Telemetry, default_streams
from .web_server import GroundStationServer

SERVICE_TIMEOUT_S = 10.0
ARM_TIMEOUT_S = 30.0
"""The bridge arms a MultiWii board with RC sticks, which takes seconds."""
LATEST = {reliable: keep_last(1, reliable) for reliable in (False, True)}
"""Page subscriptions keep only the newest sample: the rest is dropped by DDS, not by Python."""
NUMERIC = (ParameterType.PARAMETER_DOUBLE, ParameterType.PARAMETER_INTEGER)


def _check_host(value):
    return None if value.strip() else 'host must not be empty (127.0.0.1 serves on loopback only)'


#: Why the ranges are what they are (shown in the descriptors and in every refusal).
TCP_PORT = '0 = any free port, else a TCP port (1–65535)'
DISPLAY_RATE = 'frames per second a page draws: 0.5 to 120, the fastest common display'

SPECS = [
    Param('host', '127.0.0.1', 'address the web page is served on; anything but loopback '
          'exposes arming and gains to the network', read_only=True, check=_check_host,
          why='an address, not empty'),
    Param('port', 8080, 'TCP port of the web page (0 = any free port, printed at start)',
          min=0, max=65535, read_only=True, why=TCP_PORT),
    Param('default_rate', 30.0, 'display rate a page gets unless it asks (?rate=)', 'frames/s',
          min=0.5, max=120.0, why=DISPLAY_RATE),
    Param('max_rate', 60.0, 'highest display rate a page may ask for', 'frames/s', min=1.0,
          max=120.0, read_only=True, why=DISPLAY_RATE),
    Param('foxglove', True, 'serve a Foxglove WebSocket endpoint', read_only=True),
    Param('foxglove_host', '127.0.0.1', 'address of the Foxglove endpoint', read_only=True,
          check=_check_host, why='an address, not empty'),
    Param('foxglove_port', 8765, 'TCP port of the Foxglove endpoint (0 = any free port)',
          min=0, max=65535, read_only=True, why=TCP_PORT),
    Param('foxglove_origins', ['https://app.foxglove.dev'], 'web sites (Origin) that may open '
          'the Foxglove endpoint besides this page; programs send no Origin and are let in',
          read_only=True),
    Param('gain_nodes', ['pid_roll', 'pid_pitch', 'pid_yaw', 'serial_bridge'],
          'nodes whose numeric parameters (gains) the page shows and edits', read_only=True),
    Param('arm_services', ['mixer/arm', 'serial_bridge/arm'],
          'std_srvs/SetBool arm services, first one present is used', read_only=True),
    Param('setpoint_rate', 10.0, 'once the page has sent a setpoint, it goes out again at this '
          'rate while a page is open, as an RC transmitter sends its sticks: the serial bridge '
          'and a board disarm on stale setpoints, so a closed page lets go (0: only on change)',
          'Hz', min=0.0, max=50.0, why='0 = only on change; at most 50 Hz, the frame rate '
          'of an RC transmitter (PPM: one frame per 20–22 ms)'),
    Param('refresh_period', 0.5, 'how often the graph is looked at for nodes, topics, services '
          'and watchers', 's', min=0.05, max=10.0, read_only=True,
          why='from 50 ms to 10 s: a new node or service shows after at most one period'),
]


class GroundStation(Node):
    """The ground-station node; also the backend of :class:`~.web_server.GroundStationServer`."""

    def __init__(self):
        super().__init__('ground_station')
        self.web = None
        self.params = Parameters(self, SPECS, on_change=self._on_change, cross_check=_cross_check)
        p = self.params
        streams = default_streams()
        self.telemetry = Telemetry(streams, self._decode,
                                   {s.type_name: message_class(s.type_name) for s in streams})
        self._page_topics = {}  # absolute topic -> (relative topic, type name, reliable)
        for st in self.telemetry.streams:
            name = self.resolve_topic_name(st.topic)
            self._page_topics.setdefault(name, (st.topic, st.type_name, st.reliable))
        self._subs = {}  # Foxglove: absolute topic -> (type name, subscription with callback)
        self._page_subs = {}  # page: absolute topic -> (relative topic, subscription to take from)
        self._page_lock = threading.Lock()
        # Not added to any executor: its subscriptions are only read by take() in HTTP threads.
        # No global arguments, so a `-r __node:=…` of this process does not rename it too.
        self._sampler = Node(f'{self.get_name()}_sampler', namespace=self.get_namespace(),
                             context=self.context, use_global_arguments=False,
                             enable_rosout=False, start_parameter_services=False)
        self.station = StationState(p['gain_nodes'], self.get_namespace())
        self._gain_clients = {}  # node name -> {'list','describe','get','set': client}
        self._loading = set()
        self._resent = 0
        self._arm_clients = {n: self.create_client(SetBool, n) for n in p['arm_services']}
        self._rec_clients = {a: self.create_client(Trigger, f'recorder/{a}')
                             for a in ('start', 'stop')}
        self._pub_attitude = self.create_publisher(Vector3Stamped, 'setpoint/attitude', RELIABLE)
        self._pub_throttle = self.create_publisher(Float64, 'setpoint/throttle', RELIABLE)
        self.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics, RELIABLE)
        self.create_subscription(ParameterEvent, '/parameter_events', self._on_parameter_event,
                                 RELIABLE)

        self.foxglove, self.web, refused = None, None, []
        if p['foxglove']:
            from .foxglove_endpoint import FoxgloveEndpoint
            try:
                self.foxglove = FoxgloveEndpoint(p['foxglove_host'], p['foxglove_port'],
                                                 name=self.get_fully_qualified_name(),
                                                 allowed_origins=p['foxglove_origins'])
            except Exception as exc:  # port in use, bad address: a user's mistake
                refused.append(f'start the Foxglove endpoint on '
                               f'{p["foxglove_host"]}:{p["foxglove_port"]}: {exc}')
        try:
            self.web = GroundStationServer(
                self, share_dir('bicopter_ground_station') / 'web', p['host'], p['port'],
                p['default_rate'], p['max_rate'])
        except OSError as exc:
            refused.insert(0, f'serve the page on {p["host"]}:{p["port"]}: {exc}')
        if refused:  # both ports are tried, so one line names every one that is taken
            for started in (self.foxglove, self.web):
                if started is not None:
                    started.stop()
            raise ConfigError('cannot ' + '; and cannot '.join(refused))
        self.web.start()
        if self.foxglove is not None:  # the page itself may talk to the endpoint
            self.station.foxglove_url = self.foxglove.url
            web_host, web_port = self.web.address
            for name in {web_host, '127.0.0.1', 'localhost'}:
                self.foxglove.guard.allow(f'http://{name}:{web_port}')
        msg = f'ground station on {self.web.url}'
        if self.foxglove is not None:
            msg += f' ; Foxglove endpoint {self.foxglove.url}'
        self.get_logger().info(msg)

        self.diag = Diagnostics(self, hardware_id='ground_station')
        self.diag.add('web page', self._diag_web)
        self.create_timer(p['refresh_period'], self._refresh)
        self._hold_timer = self.create_timer(0.02, self._hold_setpoints)
        self._last_hold = 0.0

    def _on_change(self, changed):
        if 'default_rate' in changed and self.web is not None:
            self.web.default_rate = float(changed['default_rate'])  # for pages opened from now

    # -- shutdown --------------------------------------------------------------------------------
    def close(self):
        self.web.stop()
        if self.foxglove is not None:
            self.foxglove.stop()
        with self._page_lock:
            self._page_subs.clear()
            self._sampler.destroy_node()

    # -- helpers ---------------------------------------------------------------------------------
    def _decode(self, msg_type, data):
        return deserialize_message(data, msg_type)

    def _wait(self, future, what, timeout=SERVICE_TIMEOUT_S):
        """Block an HTTP thread until ``future`` is done; (None, reason) on timeout."""
        done = threading.Event()
        future.add_done_callback(lambda _: done.set())
        if not done.wait(timeout):
            future.cancel()
            return None, f'{what} did not answer within {timeout:g} s'
        if future.exception() is not None:
            return None, f'{what} failed: {future.exception()}'
        return future.result(), ''

    # -- graph discovery (executor thread) ------------------------------------------------------
    def _refresh(self):
        topics = dict((n, t[0]) for n, t in self.get_topic_names_and_types() if t)
        self._reconcile_subscriptions(topics)
        self._refresh_gain_nodes()
        # a client of ours makes a service name appear in the graph: ask for a matched server
        arm = next((c.srv_name for c in self._arm_clients.values() if c.service_is_ready()), None)
        self.station.set_services(arm, self._rec_clients['start'].service_is_ready())
        if self.foxglove is not None:
            self.foxglove.broadcast_time(self.get_clock().now().nanoseconds)

    def _reconcile_page_subscriptions(self):
        with self._page_lock:
            if self.web.clients == 0:
                for _, sub in self._page_subs.values():
                    self._sampler.destroy_subscription(sub)
                self._page_subs.clear()
                return
            for name, (relative, type_name, reliable) in self._page_topics.items():
                if name not in self._page_subs:
                    sub = self._sampler.create_subscription(
                        message_class(type_name), name, _never_called, LATEST[reliable], raw=True)
                    self._page_subs[name] = (relative, sub)

    def _reconcile_subscriptions(self, topics):
        self._reconcile_page_subscriptions()
        wanted = {}
        if self.foxglove is not None:
            for name in list(self.foxglove.channels):
                if name not in topics:
                    self.foxglove.unadvertise(name)
            for name, type_name in topics.items():
                if name in self._page_topics and self._page_topics[name][1] != type_name:
                    continue  # a publisher of the wrong type: the page's type wins
                self.foxglove.advertise(name, type_name)
            for name, type_name in self.foxglove.wanted().items():
                wanted.setdefault(name, (type_name, False))
        for name in list(self._subs):
            if name not in wanted or wanted[name][0] != self._subs[name][0]:
                self.destroy_subscription(self._subs.pop(name)[1])
        for name, (type_name, reliable) in wanted.items():
            if name in self._subs:
                continue
            try:
                cls = message_class(type_name)
            except LookupError:
                continue  # a type this environment has no Python class for
            sub = self.create_subscription(cls, name, self._forward(name),
                                           RELIABLE if reliable else SENSOR, raw=True)
            self._subs[name] = (type_name, sub)

    def _forward(self, topic):
        fox = self.foxglove

        def callback(data):
            fox.log(topic, data, time.time_ns())
        return callback

    # -- gains -----------------------------------------------------------------------------------
    def _node_names(self):
        ns = self.get_namespace().rstrip('/')
        present = {f'{n_ns.rstrip("/")}/{n}' for n, n_ns in self.get_node_names_and_namespaces()}
        return {name: f'{ns}/{name}' in present for name in self.params['gain_nodes']}

    def _refresh_gain_nodes(self):
        for name, present in self._node_names().items():
            if not present:
                self.station.set_node_gains(name, None)
                continue
            if name in self.station.gains or name in self._loading:
                continue
            clients = self._gain_clients.get(name)
            if clients is None:
                clients = {
                    'list': self.create_client(ListParameters, f'{name}/list_parameters'),
                    'describe': self.create_client(DescribeParameters,
                                                   f'{name}/describe_parameters'),
                    'get': self.create_client(GetParameters, f'{name}/get_parameters'),
                    'set': self.create_client(SetParameters, f'{name}/set_parameters'),
                }
                self._gain_clients[name] = clients
            if all(c.service_is_ready() for c in clients.values()):
                self._loading.add(name)
                self._load_gains(name, clients)

    def _load_gains(self, name, clients):
        """List, describe and read ``name``'s parameters asynchronously (executor thread)."""
        def failed():
            self._loading.discard(name)

        def on_list(future):
            if future.result() is None:
                return failed()
            names = sorted(future.result().result.names, key=gain_order)
            describe = clients['describe'].call_async(DescribeParameters.Request(names=names))
            describe.add_done_callback(lambda f: on_describe(f, names))

        def on_describe(future, names):
            if future.result() is None:
                return failed()
            descriptors = [d for d in future.result().descriptors
                           if d.type in NUMERIC and not d.read_only]
            keep = [d.name for d in descriptors]
            get = clients['get'].call_async(GetParameters.Request(names=keep))
            get.add_done_callback(lambda f: on_get(f, descriptors))

        def on_get(future, descriptors):
            self._loading.discard(name)
            if future.result() is None:
                return
            table = {}
            for d, v in zip(descriptors, future.result().values):
                table[d.name] = _describe(d, parameter_value_to_python(v))
            self.station.set_node_gains(name, table)

        clients['list'].call_async(ListParameters.Request(depth=0)).add_done_callback(on_list)

    def _on_parameter_event(self, event):
        name = event.node.rsplit('/', 1)[-1]
        ns = event.node[:-len(name)].rstrip('/')
        if ns != self.get_namespace().rstrip('/') or name not in self.station.gains:
            return
        for p in list(event.changed_parameters) + list(event.new_parameters):
            self.station.set_gain_value(name, p.name, parameter_value_to_python(p.value))

    # -- diagnostics -----------------------------------------------------------------------------
    def _on_diagnostics(self, msg):
        self.station.add_diagnostics([
            {'name': s.name, 'level': int.from_bytes(s.level, 'little')
             if isinstance(s.level, bytes) else int(s.level),
             'message': s.message, 'hardware_id': s.hardware_id,
             'values': {kv.key: kv.value for kv in s.values}} for s in msg.status],
            time.monotonic())

    def _diag_web(self):
        values = {'clients': self.web.clients,
                  'subscriptions': len(self._subs) + len(self._page_subs),
                  'undecodable samples': self.telemetry.bad_samples, 'url': self.web.url}
        if self.foxglove is not None:
            values['foxglove'] = self.foxglove.url
            values['foxglove channels'] = len(self.foxglove.channels)
            if self.foxglove.unknown_types:  # topics Foxglove cannot be offered (no definition)
                values['types without definition'] = ', '.join(sorted(self.foxglove.unknown_types))
        if self.telemetry.bad_samples:
            return WARN, f'{self.telemetry.bad_samples} samples could not be decoded', values
        sent = self.station.sent
        values['setpoints held'] = ', '.join(sorted(sent)) if sent and self.web.clients else 'no'
        values['setpoints re-sent'] = self._resent
        return OK, f'{self.web.clients} page(s) open', values

    # -- backend of the web server (HTTP threads) -------------------------------------------------
    def frame(self, seen, signs='rep103'):
        self._take_latest()
        return self.telemetry.frame(seen, signs=signs)

    def _take_latest(self):
        """Move the newest sample of each page subscription into its buffer (HTTP thread)."""
        now = time.monotonic()
        with self._page_lock:
            for relative, sub in self._page_subs.values():
                try:
                    with sub.handle:
                        taken = sub.handle.take_message(sub.msg_type, True)
                except Exception:  # InvalidHandle / RCLError while the node shuts down
                    continue
                if taken is not None:
                    data, info = taken
                    self.telemetry.buffers[relative].put(
                        data, now, info.get('publication_sequence_number'))

    def state(self):
        return self.station.state(time.monotonic())

    def set_parameter(self, node, name, value):
        clients = self._gain_clients.get(node)
        value, reason = self.station.check_parameter(node, name, value)
        if reason or clients is None:
            return False, reason or f'node {node} is not running (or not among gain_nodes)'
        req = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
        resp, reason = self._wait(clients['set'].call_async(req), f'{node}/set_parameters')
        if resp is None:
            return False, reason
        result = resp.results[0]
        if result.successful:
            self.station.set_gain_value(node, name, value)
            return True, ''
        return False, result.reason or f'{node} rejected {name} = {value}'

    def arm(self, on):
        service = self.station.graph_services['arm']
        if service is None:
            return False, 'no arm service in the graph (' + ', '.join(
                self.params['arm_services']) + ')'
        client = next(c for c in self._arm_clients.values() if c.srv_name == service)
        resp, reason = self._wait(client.call_async(SetBool.Request(data=bool(on))), service,
                                  ARM_TIMEOUT_S)
        if resp is None:
            return False, reason
        if resp.success:
            self.station.accept_arm(on)
        return resp.success, resp.message

    def setpoint(self, fields):
        stamp = self.get_clock().now().to_msg()
        sent = self.station.take_setpoint(fields)
        if sent.attitude is not None:
            msg = Vector3Stamped()
            msg.header.stamp = stamp
            msg.header.frame_id = 'base_link'
            msg.vector.x, msg.vector.y, msg.vector.z = sent.attitude
            self._pub_attitude.publish(msg)
        if sent.throttle is not None:
            self._pub_throttle.publish(Float64(data=sent.throttle))
        return True, ''

    def _hold_setpoints(self):
        """Re-send the page's last setpoints at ``setpoint_rate`` while a page is open."""
        rate = self.params['setpoint_rate']
        now = time.monotonic()
        if not self.station.sent or rate <= 0.0 or not self.web.clients or now - self._last_hold < (
                1.0 / rate):
            return
        self._last_hold = now
        sent = dict(self.station.sent)
        if 'attitude' in sent:
            msg = Vector3Stamped()
            msg.header.stamp = self.get_clock().now().to_msg()
            msg.header.frame_id = 'base_link'
            msg.vector.x, msg.vector.y, msg.vector.z = sent['attitude']
            self._pub_attitude.publish(msg)
        if 'throttle' in sent:
            self._pub_throttle.publish(Float64(data=sent['throttle']))
        self._resent += 1

    def record(self, action):
        client = self._rec_clients[action]
        if not client.service_is_ready():
            return False, f'no recorder in the graph ({self.resolve_service_name(client.srv_name)})'
        resp, reason = self._wait(client.call_async(Trigger.Request()), f'recorder/{action}')
        if resp is None:
            return False, reason
        return resp.success, resp.message


def _cross_check(values):
    if values['default_rate'] > values['max_rate']:
        return (f'default_rate {values["default_rate"]:g} is above max_rate '
                f'{values["max_rate"]:g} frames/s')
    return None


def _never_called(_):
    """Callback of the page subscriptions, which no executor spins (they are read by take)."""


def _describe(d, value):
    entry = {'value': value, 'description': d.description,
             'type': 'integer' if d.type == ParameterType.PARAMETER_INTEGER else 'double',
             'min': None, 'max': None}
    if d.floating_point_range:
        r = d.floating_point_range[0]
        entry['min'], entry['max'] = _finite(r.from_value), _finite(r.to_value)
    elif d.integer_range:
        r = d.integer_range[0]
        entry['min'], entry['max'] = r.from_value, r.to_value
    return entry


def _finite(x):
    return x if math.isfinite(x) else None


def main(args=None):
    run_node(GroundStation, args)
