"""Foxglove WebSocket endpoint: the live graph's topics as CDR channels, like our MCAP bags.

Each ROS topic becomes a Foxglove channel with message encoding ``cdr`` and a ``ros2msg`` schema
(the concatenated message definitions, as rosbag2 writes them into MCAP), so Foxglove's app shows
the live graph with the same panels and layouts as a recorded bag. Messages are forwarded as the
serialized bytes rclpy received: no decoding, no re-encoding.

ROS-free: the node tells it which topics exist (:meth:`advertise` / :meth:`unadvertise`) and hands
it bytes (:meth:`log`); it tells the node which topics some Foxglove client is subscribed to
(:meth:`wanted`), so the node subscribes to a topic only while someone watches it.

foxglove-sdk's server checks no ``Origin``, so any web page the user opens could read the live
telemetry through it: the SDK's server listens on a private loopback port and an
:class:`~.origin_guard.OriginGuard` on the public address lets through only handshakes without
an ``Origin`` (programs) or from ``allowed_origins`` (the Foxglove web app, the ground-station
page), at most 32 connections at a time.
"""

from collections import Counter
import threading

import foxglove
from foxglove.websocket import Capability

from bicopter_common.msgtypes import message_definition

from .origin_guard import OriginGuard


class FoxgloveEndpoint:
    """A Foxglove WebSocket server on ``host:port`` (port 0 = any free one) in its own context."""

    def __init__(self, host='127.0.0.1', port=8765, name='bicopter', allowed_origins=()):
        self.host = host
        self.context = foxglove.Context()
        self.channels = {}  # topic -> (type name, Channel)
        self.unknown_types = set()
        self._subscribers = Counter()  # channel id -> subscribed clients
        self._lock = threading.Lock()
        self.server = foxglove.start_server(
            name=name, host='127.0.0.1', port=0, context=self.context, server_listener=self,
            capabilities=[Capability.Time])
        try:
            self.guard = OriginGuard(host, port, self.server.port, allowed_origins)
        except OSError:
            self.server.stop()
            raise

    @property
    def port(self):
        return self.guard.port

    @property
    def url(self):
        return f'ws://{self.host}:{self.port}'

    def advertise(self, topic, type_name):
        """Offer ``topic`` (absolute ROS name) of ``type_name``; False if its schema is unknown."""
        with self._lock:
            current = self.channels.get(topic)
            if current is not None and current[0] == type_name:
                return True
        try:
            text, _ = message_definition(type_name)
        except (LookupError, ValueError):  # a type with no definition installed here
            self.unknown_types.add(type_name)
            return False
        schema = foxglove.Schema(name=type_name, encoding='ros2msg', data=text.encode('utf-8'))
        channel = foxglove.Channel(topic, message_encoding='cdr', schema=schema,
                                   context=self.context)
        with self._lock:
            old = self.channels.pop(topic, None)
            self.channels[topic] = (type_name, channel)
        if old is not None:
            old[1].close()
        return True

    def unadvertise(self, topic):
        """Withdraw ``topic`` (it left the graph)."""
        with self._lock:
            entry = self.channels.pop(topic, None)
        if entry is not None:
            self._subscribers.pop(entry[1].id(), None)
            entry[1].close()

    def wanted(self):
        """``{topic: type name}`` of the channels at least one client is subscribed to."""
        with self._lock:
            return {topic: type_name for topic, (type_name, ch) in self.channels.items()
                    if self._subscribers.get(ch.id(), 0) > 0}

    def log(self, topic, data, log_time_ns):
        """Forward serialized message ``data`` on ``topic`` (dropped when nobody listens)."""
        entry = self.channels.get(topic)
        if entry is not None and entry[1].has_sinks():
            entry[1].log(data, log_time=log_time_ns)

    def broadcast_time(self, time_ns):
        """Tell clients the graph's current time (sim time in lockstep)."""
        self.server.broadcast_time(time_ns)

    def stop(self):
        self.guard.stop()
        self.server.stop()

    # -- foxglove.websocket.ServerListener --------------------------------------------------------
    def on_subscribe(self, client, channel):
        with self._lock:
            self._subscribers[channel.id] += 1

    def on_unsubscribe(self, client, channel):
        with self._lock:
            if self._subscribers[channel.id] > 0:
                self._subscribers[channel.id] -= 1
