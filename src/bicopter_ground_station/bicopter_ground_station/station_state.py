"""What the ground-station page is served, ROS-free: the state behind ``/api/state`` and the
checks of the page's requests before they reach the graph.

:class:`StationState` holds the gain tables, the diagnostics seen, the graph's services, the
armed state and the page's setpoints, with a version that every change bumps (a page asks once
per display frame; the state is built once per change). Tables are replaced, never mutated
(copy on write under the lock), so HTTP threads read them while the executor thread writes.
The node (:mod:`.ground_station_node`) feeds it from the graph and sends what it decides.
HTTP routes, body parsing and the stream are :mod:`.web_server`'s.
"""

from dataclasses import dataclass
import math
import threading

from bicopter_common.conventions import AIRCRAFT_SIGNS

AXES = ('roll', 'pitch', 'yaw')


@dataclass(frozen=True)
class Setpoints:
    """What a setpoint request sends: the attitude (rad, FLU roll, pitch, yaw) and the throttle
    (µs); None where the request does not set it."""

    attitude: tuple = None
    throttle: float = None


class StationState:
    """The page's state (module docstring). ``gain_nodes``: the nodes whose gains it shows, in
    that order; ``namespace`` and ``foxglove_url`` (or None) are shown as they are."""

    def __init__(self, gain_nodes, namespace='/', foxglove_url=None):
        self.gain_nodes = list(gain_nodes)
        self.namespace = namespace
        self.foxglove_url = foxglove_url
        self._lock = threading.Lock()
        self._version = 0
        self._cache = None
        self.gains = {}  # node name -> {param: {'value', 'type', 'description', 'min', 'max'}}
        self.diagnostics_seen = {}  # status name -> dict (with 'time', monotonic s)
        self.graph_services = {'arm': None, 'recorder': False}
        self.armed = None  # the last accepted arm/disarm call's, None before one
        self.setpoint = [0.0, 0.0, 0.0]  # rad, FLU
        self.sent = {}  # 'attitude' / 'throttle' -> the page's last value (held while open)

    def bump(self):
        """Something shown changed: the next :meth:`state` is built afresh."""
        with self._lock:
            self._version += 1

    # -- what the graph tells ---------------------------------------------------------------------
    def set_services(self, arm, recorder):
        """The arm service found (its name or None) and whether a recorder is there."""
        if arm != self.graph_services['arm'] or recorder != self.graph_services['recorder']:
            self.graph_services = {'arm': arm, 'recorder': recorder}
            self.bump()

    def set_node_gains(self, node, table):
        """``node``'s gain table (``{param: entry}``), or None when the node has gone."""
        with self._lock:
            if table is None:
                if node not in self.gains:
                    return
                self.gains = {k: v for k, v in self.gains.items() if k != node}
            else:
                self.gains = {**self.gains, node: table}
        self.bump()

    def set_gain_value(self, node, name, value):
        """A new value of a gain shown (a parameter event, an accepted set); others are ignored."""
        with self._lock:
            table = self.gains.get(node)
            if table is None or name not in table:
                return
            table = {**table, name: {**table[name], 'value': value}}
            self.gains = {**self.gains, node: table}
        self.bump()

    def add_diagnostics(self, statuses, now):
        """Statuses of one ``/diagnostics`` message as dicts (name, level int, message,
        hardware_id, values dict), seen at monotonic ``now`` (s)."""
        seen = dict(self.diagnostics_seen)
        for s in statuses:
            seen[s['name']] = {**s, 'time': now}
        self.diagnostics_seen = seen
        self.bump()

    # -- what the page is shown -------------------------------------------------------------------
    def state(self, now):
        """(version, the ``/api/state`` dict), built once per change; ``now`` monotonic s."""
        with self._lock:
            version = self._version
            cached = self._cache
        if cached is not None and cached[0] == version:
            return cached
        diagnostics = [dict(d, age=round(now - d['time'], 1)) for d in
                       sorted(self.diagnostics_seen.values(), key=lambda d: d['name'])]
        for d in diagnostics:
            del d['time']
        state = version, {
            'gains': {n: self.gains[n] for n in self.gain_nodes if n in self.gains},
            'diagnostics': diagnostics,
            'services': dict(self.graph_services),
            'armed': self.armed_state(),
            'loop': loop_state(diagnostics),
            'setpoint': [math.degrees(v) for v in self.setpoint],
            'foxglove': self.foxglove_url,
            'namespace': self.namespace,
        }
        with self._lock:
            self._cache = state
        return state

    def armed_state(self):
        """Armed as the arming node reports it on /diagnostics (value ``armed``), else as the
        last accepted arm/disarm call left it, else None (unknown)."""
        service = self.graph_services['arm']
        if service is not None:
            owner = service.strip('/').split('/')[0]
            for d in self.diagnostics_seen.values():
                if d['name'].startswith(owner + ':') and 'armed' in d['values']:
                    return d['values']['armed'] == 'True'
        return self.armed

    # -- the page's requests ----------------------------------------------------------------------
    def check_parameter(self, node, name, value):
        """(value as the parameter's type, '') for a gain the page may set, else (None, reason)."""
        table = self.gains.get(node)
        if table is None:
            return None, f'node {node} is not running (or not among gain_nodes)'
        entry = table.get(name)
        if entry is None:
            return None, f'{node} has no writable numeric parameter {name}'
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return None, f'{name} must be a number, got {value!r}'
        if entry['type'] == 'integer':
            if float(value) != int(value):
                return None, f'{name} is an integer parameter, got {value}'
            return int(value), ''
        return float(value), ''

    def take_setpoint(self, fields):
        """The :class:`Setpoints` a request's ``fields`` (degrees, ``signs`` 'aircraft' or REP
        103; throttle µs, as :func:`.web_server.parse_setpoint` checked them) send; the held
        attitude keeps the axes a request leaves out."""
        attitude = throttle = None
        if any(k in fields for k in AXES):
            aircraft = fields.get('signs') == 'aircraft'
            for i, k in enumerate(AXES):
                if k in fields:  # AIRCRAFT_SIGNS is its own inverse
                    sign = AIRCRAFT_SIGNS[i] if aircraft else 1.0
                    self.setpoint[i] = math.radians(fields[k] * sign)
            attitude = tuple(self.setpoint)
            self.sent['attitude'] = attitude
        if 'throttle' in fields:
            throttle = fields['throttle']
            self.sent['throttle'] = throttle
        self.bump()
        return Setpoints(attitude, throttle)

    def accept_arm(self, on):
        """An arm/disarm call was accepted."""
        self.armed = bool(on)
        self.bump()


def loop_state(diagnostics):
    """The worst ``<node>: loop health`` status (the mixer's: docs/control.md) among
    ``diagnostics`` (dicts) as ``{name, level, message}``, None while no node reports one."""
    reports = [d for d in diagnostics if d['name'].endswith(': loop health')]
    if not reports:
        return None
    worst = max(reports, key=lambda d: d['level'])
    return {k: worst[k] for k in ('name', 'level', 'message')}


def gain_order(name):
    """Sort key putting ``kp, ki, kd`` (also ``roll.kp`` …) first, in that order."""
    last = name.rsplit('.', 1)[-1]
    prefix = name[:-len(last)]
    return (prefix, {'kp': 0, 'ki': 1, 'kd': 2}.get(last, 3), last)
