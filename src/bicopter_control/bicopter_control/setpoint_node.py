"""Node ``setpoint``: publishes ``setpoint/attitude`` (rad, FLU) and ``setpoint/throttle`` (µs).

``mode``: ``constant``, ``steps`` (square wave on ``axis``), ``sine`` (linear chirp on ``axis``
from ``f0`` to ``f1`` over ``sweep_duration``), ``excite`` (the bounded multisine on roll, pitch,
yaw and optionally the throttle that ``bicopter identify`` needs: ``setpoints.Excitation``), or
``joy`` (a gamepad on ``joy``, sensor_msgs/Joy). Real time: publishes at ``rate`` Hz, the
value at the node's clock since its first tick, stamped now. Lockstep (``lockstep:=true``):
publishes the values of sim times 0, 1/rate, 2/rate… up to ``LEAD_SAMPLES`` ahead of ``/clock``,
each stamped with its time; the PIDs apply them by stamp, so when they arrive does not change the
run (docs/lockstep.md). While sim time stands still (the plant paused or waiting) the window is
sent again every ``RESEND_S`` of wall time, for a node that subscribed after it went out.
"""

from collections import deque
import math

from geometry_msgs.msg import Vector3Stamped
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import Joy
from std_msgs.msg import Float64

from bicopter_common.board_units import MAXTHROTTLE
from bicopter_common.diagnostics import OK, WARN, Diagnostics
from bicopter_common.node_main import run_node
from bicopter_common.params import Param, Parameters
from bicopter_common.qos import RELIABLE, SENSOR
from bicopter_common.stamps import from_ns

from . import setpoints

LEAD_SAMPLES = 8  # lockstep: setpoints go out this many grid steps ahead of the clock
RESEND_S = 0.5  # lockstep: wall time without sim-time progress before the window is re-sent


MAX_ANGLE = math.radians(50.0)  # rad: the largest roll/pitch setpoint
#: Why the ranges are what they are (shown in the descriptors and in every refusal).
ANGLE = ('MultiWii\'s angle mode commands at most ±50° (constrain(2·rcCommand, ±500) in 0.1°), '
         'and the PIDs clamp a setpoint there')
HEADING = 'a heading, one turn: ±π'
RATE = ('setpoints per second: up to 1000 Hz, above the 357 Hz loop that takes them; down to '
        '0.1 Hz')
FREQUENCY = ('a chirp frequency: up to 100 Hz, below the 178 Hz Nyquist frequency of the 357 Hz '
             'loop and far beyond the attitude loop\'s few hertz')
DURATION = 'a time of at most an hour'
EXCITE_ANGLE = ('half the test bed\'s ±30° end stops, so an excursion with a tracking error on '
                'top stays off them')
EXCITE_YAW = 'yaw is free on the rig; ±45° keeps the cables and the fan\'s jet where they were'
EXCITE_THROTTLE = ('±150 µs around the test bed\'s 1650 µs keeps both rotors within 1500–1800 '
                   'µs, with thrust left either way for the attitude loop')
EXCITE_RATE = ('up to 300 °/s, a brisk stick movement, half the MG90S servo\'s 600 °/s and far '
               'inside the gyro\'s ±2000 °/s')
EXCITE_PERIOD = ('from 1 s to 10 min: the multisine\'s frequency resolution is 1/period, and a '
                 'run holds at least one period')


def _specs():
    return [
        Param('mode', 'constant', 'setpoint source',
              choices=('constant', 'steps', 'sine', 'excite', 'joy'), read_only=True),
        Param('roll', 0.0, 'roll setpoint (base of steps/sine)', 'rad', min=-MAX_ANGLE,
              max=MAX_ANGLE, why=ANGLE),
        Param('pitch', 0.0, 'pitch setpoint (base of steps/sine)', 'rad', min=-MAX_ANGLE,
              max=MAX_ANGLE, why=ANGLE),
        Param('yaw', 0.0, 'yaw setpoint (base of steps/sine)', 'rad', min=-math.pi, max=math.pi,
              why=HEADING),
        Param('throttle', 1000.0, 'throttle setpoint', 'µs', min=1000.0, max=2000.0,
              why='a throttle is an RC pulse of 1000–2000 µs'),
        Param('axis', 'roll', 'axis of steps/sine', choices=('roll', 'pitch', 'yaw')),
        Param('amplitude', math.radians(5.0), 'steps/sine amplitude', 'rad', min=0.0,
              max=MAX_ANGLE, why=ANGLE + '; on roll and pitch the base ± amplitude too'),
        Param('period', 4.0, 'steps period', 's', min=0.01, max=3600.0, why=DURATION),
        Param('f0', 0.1, 'sine sweep start frequency; excite: lowest harmonic', 'Hz', min=0.0,
              max=100.0, why=FREQUENCY),
        Param('f1', 2.0, 'sine sweep end frequency; excite: highest harmonic', 'Hz', min=0.0,
              max=100.0, why=FREQUENCY),
        Param('sweep_duration', 20.0, 'sine sweep length (then repeats)', 's', min=0.1,
              max=3600.0, why=DURATION),
        Param('excite_angle', math.radians(5.0), 'excite: peak of the roll and the pitch '
              'multisine around their base', 'rad', min=0.0, max=math.radians(15.0),
              why=EXCITE_ANGLE),
        Param('excite_yaw_angle', math.radians(10.0), 'excite: peak of the yaw multisine', 'rad',
              min=0.0, max=math.radians(45.0), why=EXCITE_YAW),
        Param('excite_throttle', 0.0, 'excite: peak of the throttle multisine around throttle',
              'µs', min=0.0, max=150.0, why=EXCITE_THROTTLE),
        Param('excite_max_rate', math.radians(120.0), 'excite: fastest change of a roll, pitch '
              'or yaw setpoint (the throttle in proportion)', 'rad/s', min=0.0,
              max=math.radians(300.0), why=EXCITE_RATE),
        Param('excite_period', 20.0, 'excite: period of the multisine (harmonics k/period in '
              'f0…f1)', 's', min=1.0, max=600.0, why=EXCITE_PERIOD),
        Param('excite_start', 4.0, 'excite: time (since the first setpoint; lockstep: sim time) '
              'at which the excitation starts, faded in over 1 s', 's', min=0.0, max=3600.0,
              why=DURATION),
        Param('rate', 50.0, 'publish rate (real time: of the wall clock; lockstep: setpoints '
              'per second of sim time)', 'Hz', min=0.1, max=1000.0, why=RATE),
        Param('lockstep', False, 'lockstep clock mode: setpoints on a grid of sim time, stamped '
              'and sent ahead', read_only=True),
        Param('joy_max_angle', math.radians(25.0), 'joy: roll/pitch at full stick', 'rad',
              min=0.0, max=MAX_ANGLE, why=ANGLE),
        Param('joy_max_yaw_rate', math.radians(90.0), 'joy: yaw rate at full stick', 'rad/s',
              min=0.0, max=10.0, why='up to 573 °/s, about Betaflight\'s default full-stick '
              'rate (670 °/s) and inside the gyro\'s ±2000 °/s'),
    ]


def _cross_check(values):
    """Steps and sweeps move the base by ± amplitude: on roll and pitch both ends stay inside
    the angle the PIDs take; the excitation's throttle stays an RC pulse and has a band."""
    if values['mode'] in ('steps', 'sine') and values['axis'] in ('roll', 'pitch'):
        reach = abs(values[values['axis']]) + values['amplitude']
        if reach > MAX_ANGLE + 1e-12:
            return (f'{values["axis"]} ± amplitude reaches {math.degrees(reach):.1f}°: at most '
                    f'50° ({ANGLE})')
    if values['mode'] == 'excite':
        for axis in ('roll', 'pitch'):
            reach = abs(values[axis]) + values['excite_angle']
            if reach > MAX_ANGLE + 1e-12:
                return (f'{axis} ± excite_angle reaches {math.degrees(reach):.1f}°: at most 50° '
                        f'({ANGLE})')
        lo = values['throttle'] - values['excite_throttle']
        hi = values['throttle'] + values['excite_throttle']
        if lo < 1000.0 or hi > 2000.0:
            return (f'throttle ± excite_throttle spans {lo:g}…{hi:g} µs: a throttle is an RC '
                    'pulse of 1000–2000 µs')
        period = values['excite_period']
        if math.floor(values['f1'] * period + 1e-9) < max(1, math.ceil(values['f0'] * period
                                                                       - 1e-9)):
            return (f'excite: no harmonic k/excite_period in f0…f1 = {values["f0"]:g}…'
                    f'{values["f1"]:g} Hz with excite_period {values["excite_period"]:g} s; '
                    'raise f1 or excite_period')
    return None


class SetpointNode(Node):
    def __init__(self, **node_kwargs):
        super().__init__('setpoint', **node_kwargs)
        self.params = Parameters(self, _specs(), self._on_change, _cross_check)
        self.mode = self.params['mode']
        self.lockstep = self.params['lockstep']
        self.pub_att = self.create_publisher(Vector3Stamped, 'setpoint/attitude', RELIABLE)
        self.pub_thr = self.create_publisher(Float64, 'setpoint/throttle', RELIABLE)
        self.start = None  # real time: the node's clock (s) at its first tick, t = 0
        self.next_ns = 0  # lockstep: stamp of the next setpoint to send
        self.sent = deque(maxlen=LEAD_SAMPLES + 2)  # lockstep: (stamp ns, Setpoint) sent last
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self._progress = (None, 0)  # lockstep: (sim time ns seen, wall ns when it changed)
        self._excite_key = self._excite = None
        self.joy_sp = None
        self.joy_count = 0
        self.bad = 0
        self.resent = 0
        self.last_joy_time = None
        if self.mode == 'joy':
            self.create_subscription(Joy, 'joy', self._on_joy, SENSOR)
        self._timer = self._make_timer()
        self.diagnostics = Diagnostics(self, 'setpoint')
        self.diagnostics.add('source', self._status)

    def _make_timer(self):
        return self.create_timer(1.0 / self.params['rate'], self._tick, clock=self._wall)

    def _on_change(self, changed):
        if 'rate' in changed:  # the next tick comes at the new rate
            self.destroy_timer(self._timer)
            self._timer = self._make_timer()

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
        if self.mode == 'excite':
            return self._excitation()
        return setpoints.constant(self._base())

    def _excitation(self):
        """The excitation's source; its harmonics are computed once per setting."""
        p = self.params
        key = tuple(p[k] for k in ('excite_angle', 'excite_yaw_angle', 'excite_throttle',
                                   'excite_max_rate', 'f0', 'f1', 'excite_period',
                                   'excite_start'))
        base = self._base()
        if self._excite_key != (key, base):
            self._excite_key = (key, base)
            self._excite = setpoints.Excitation(*key).source(base)
        return self._excite

    def _on_joy(self, msg):
        now = self.get_clock().now().nanoseconds * 1e-9
        dt = 0.0 if self.last_joy_time is None else min(0.5, max(0.0, now - self.last_joy_time))
        self.last_joy_time = now
        if not all(math.isfinite(a) for a in msg.axes):
            self.bad += 1
        p = self.params
        mapping = setpoints.JoyMapping(max_angle=p['joy_max_angle'],
                                       max_yaw_rate=p['joy_max_yaw_rate'],
                                       throttle_max=float(MAXTHROTTLE))
        yaw = self.joy_sp.yaw if self.joy_sp is not None else p['yaw']
        self.joy_sp = mapping.apply(list(msg.axes), yaw, dt)
        self.joy_count += 1

    def _tick(self):
        if self.lockstep:
            self._send_ahead()
            return
        now = self.get_clock().now().nanoseconds
        if self.start is None:
            self.start = now * 1e-9
        self._send(now, self._value(now * 1e-9 - self.start))

    def _send_ahead(self):
        """Lockstep: every setpoint of the sim-time grid up to ``LEAD_SAMPLES`` ahead of the
        clock not sent yet; the window again (same stamps, same values) while time stands."""
        step = round(1e9 / self.params['rate'])
        now = self.get_clock().now().nanoseconds
        for _ in range(LEAD_SAMPLES + 1):
            if self.next_ns > now + LEAD_SAMPLES * step:
                break
            sp = self._value(self.next_ns * 1e-9)
            self._send(self.next_ns, sp)
            self.sent.append((self.next_ns, sp))
            self.next_ns += step
        wall = self._wall.now().nanoseconds
        if now != self._progress[0]:
            self._progress = (now, wall)
        elif wall - self._progress[1] >= RESEND_S * 1e9:
            self._progress = (now, wall)
            current = max((t for t, _ in self.sent if t <= now), default=0)
            for stamp_ns, sp in self.sent:
                if stamp_ns >= current:
                    self._send(stamp_ns, sp)
                    self.resent += 1

    def _value(self, t):
        """The setpoint for ``t`` s since the start (lockstep: since sim time 0)."""
        if self.mode == 'joy':
            return self.joy_sp or self._base()
        return self._source()(t)

    def _send(self, stamp_ns, sp):
        msg = Vector3Stamped()
        msg.header.stamp = from_ns(stamp_ns)
        msg.header.frame_id = 'base_link'
        msg.vector.x, msg.vector.y, msg.vector.z = sp.roll, sp.pitch, sp.yaw
        self.pub_att.publish(msg)
        self.pub_thr.publish(Float64(data=float(sp.throttle)))

    def _status(self):
        values = {'mode': self.mode, 'joy_messages': self.joy_count, 'bad_joy': self.bad,
                  'resent': self.resent}
        if self.mode == 'joy' and self.joy_sp is None:
            return WARN, 'no joy messages yet: publishing the base setpoint', values
        return OK, self.mode, values


def main(args=None):
    run_node(SetpointNode, args)


if __name__ == '__main__':
    main()
