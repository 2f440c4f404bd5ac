"""Node ``setpoint``: publishes ``setpoint/attitude`` (rad, FLU) and ``setpoint/throttle`` (µs).

``mode``: ``constant``, ``steps`` (square wave on ``axis``), ``sine`` (linear chirp on ``axis``
from ``f0`` to ``f1`` over ``sweep_duration``), or ``joy`` (a gamepad on ``joy``,
sensor_msgs/Joy). Publishes at ``rate`` Hz of wall time (so it also runs while a lockstep plant
waits for its first command); the time-varying modes read the node's clock (sim time in
lockstep).
"""

import math

from geometry_msgs.msg import Vector3Stamped
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import Joy
from std_msgs.msg import Float64

from bicopter_common.diagnostics import OK, WARN, Diagnostics
from bicopter_common.node_main import run_node
from bicopter_common.params import Param, Parameters
from bicopter_common.qos import RELIABLE, SENSOR

from . import setpoints


def _specs():
    return [
        Param('mode', 'constant', 'setpoint source', choices=('constant', 'steps', 'sine', 'joy'),
              read_only=True),
        Param('roll', 0.0, 'roll setpoint (base of steps/sine)', 'rad', min=-1.0, max=1.0),
        Param('pitch', 0.0, 'pitch setpoint (base of steps/sine)', 'rad', min=-1.0, max=1.0),
        Param('yaw', 0.0, 'yaw setpoint (base of steps/sine)', 'rad', min=-math.pi, max=math.pi),
        Param('throttle', 1000.0, 'throttle setpoint', 'µs', min=800.0, max=2200.0),
        Param('axis', 'roll', 'axis of steps/sine', choices=('roll', 'pitch', 'yaw')),
        Param('amplitude', math.radians(5.0), 'steps/sine amplitude', 'rad', min=0.0, max=1.0),
        Param('period', 4.0, 'steps period', 's', min=0.01, max=3600.0),
        Param('f0', 0.1, 'sine sweep start frequency', 'Hz', min=0.0, max=100.0),
        Param('f1', 2.0, 'sine sweep end frequency', 'Hz', min=0.0, max=100.0),
        Param('sweep_duration', 20.0, 'sine sweep length (then repeats)', 's', min=0.1,
              max=3600.0),
        Param('rate', 50.0, 'publish rate (wall clock)', 'Hz', min=0.1, max=1000.0),
        Param('joy_max_angle', math.radians(25.0), 'joy: roll/pitch at full stick', 'rad',
              min=0.0, max=1.0),
        Param('joy_max_yaw_rate', math.radians(90.0), 'joy: yaw rate at full stick', 'rad/s',
              min=0.0, max=10.0),
    ]


class SetpointNode(Node):
    def __init__(self, **node_kwargs):
        super().__init__('setpoint', **node_kwargs)
        self.params = Parameters(self, _specs())
        self.mode = self.params['mode']
        self.pub_att = self.create_publisher(Vector3Stamped, 'setpoint/attitude', RELIABLE)
        self.pub_thr = self.create_publisher(Float64, 'setpoint/throttle', RELIABLE)
        self.start = None
        self.joy_sp = None
        self.joy_count = 0
        self.bad = 0
        self.last_joy_time = None
        if self.mode == 'joy':
            self.create_subscription(Joy, 'joy', self._on_joy, SENSOR)
        self.create_timer(1.0 / self.params['rate'], self._tick,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.diagnostics = Diagnostics(self, 'setpoint')
        self.diagnostics.add('source', self._status)

    def _base(self):
        p = self.params
        return setpoints.Setpoint(p['roll'], p['pitch'], p['yaw'], p['throttle'])

    def _source(self):
        p = self.params
        if self.mode == 'steps':
            return setpoints.steps(self._base(), p['axis'], p['amplitude'], p['period'])
        if self.mode == 'sine':
            return setpoints.sine_sweep(self._base(), p['axis'], p['amplitude'], p['f0'], p['f1'],
                                        p['sweep_duration'])
        return setpoints.constant(self._base())

    def _on_joy(self, msg):
        now = self.get_clock().now().nanoseconds * 1e-9
        dt = 0.0 if self.last_joy_time is None else min(0.5, max(0.0, now - self.last_joy_time))
        self.last_joy_time = now
        if not all(math.isfinite(a) for a in msg.axes):
            self.bad += 1
        p = self.params
        mapping = setpoints.JoyMapping(max_angle=p['joy_max_angle'],
                                       max_yaw_rate=p['joy_max_yaw_rate'],
                                       throttle_max=1850.0)
        yaw = self.joy_sp.yaw if self.joy_sp is not None else p['yaw']
        self.joy_sp = mapping.apply(list(msg.axes), yaw, dt)
        self.joy_count += 1

    def _tick(self):
        now = self.get_clock().now()
        t_now = now.nanoseconds * 1e-9
        if self.start is None:
            self.start = t_now
        if self.mode == 'joy':
            sp = self.joy_sp or self._base()
        else:
            sp = self._source()(t_now - self.start)
        msg = Vector3Stamped()
        msg.header.stamp = now.to_msg()
        msg.header.frame_id = 'base_link'
        msg.vector.x, msg.vector.y, msg.vector.z = sp.roll, sp.pitch, sp.yaw
        self.pub_att.publish(msg)
        self.pub_thr.publish(Float64(data=float(sp.throttle)))

    def _status(self):
        values = {'mode': self.mode, 'joy_messages': self.joy_count, 'bad_joy': self.bad}
        if self.mode == 'joy' and self.joy_sp is None:
            return WARN, 'no joy messages yet: publishing the base setpoint', values
        return OK, self.mode, values


def main(args=None):
    run_node(SetpointNode, args)


if __name__ == '__main__':
    main()
