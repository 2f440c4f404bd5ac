"""Node ``pid`` (started as ``pid_roll``, ``pid_pitch``, ``pid_yaw``): one attitude axis.

Subscribes ``imu/data`` (orientation → this axis's ZYX Euler angle, body rate),
``setpoint/attitude`` and ``setpoint/throttle``; publishes ``control/<axis>`` (JointState:
position = error measured − setpoint in rad, effort = output in µs, FLU torque demand) and
``control/<axis>/terms`` (Vector3Stamped: P, I, D in µs), both stamped with the IMU sample's
stamp. In lockstep a setpoint applies by its stamp (the latest stamped at or before the sample),
and a sample waits for a setpoint and a throttle (docs/lockstep.md).

Each sample goes through :mod:`bicopter_control.pid_channel`, the rules the in-process and
compiled loops apply too: stamp order, dt from stamps, the integrators held below
``i_reset_throttle``, inputs clamped to their physical range before any arithmetic and counted
(``clamped_inputs``): roll and pitch setpoints to ±50° (MultiWii's angle mode commands at most
that: ``constrain(2·rcCommand, ±500)`` in 0.1°), the yaw setpoint wrapped to ±π, the throttle to
an RC pulse of 1000–2000 µs, the body rate to the MPU6050's full scale of ±2000 °/s. The node
normalises the orientation and takes this axis's ZYX angle from it.
``/diagnostics`` says ERROR (task ``input publishers``) while ``imu/data`` has more than one
publisher (:mod:`bicopter_common.sole_publisher`).

``form`` picks the textbook PID (gains in µs/rad, µs/(rad·s), µs·s/rad) or MultiWii 2.4's angle
mode (gains as MultiWii's GUI shows them: kp = P8/10, ki = I8/1000, kd = D8; LEVEL gains
``level_kp/ki/kd`` likewise). Gains change at runtime, bumplessly, on the next sample.
"""

import math
import time

from geometry_msgs.msg import Vector3Stamped
from rclpy.node import Node
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64

from bicopter_common import cdr, local_bus
from bicopter_common.diagnostics import OK, WARN, Diagnostics
from bicopter_common.node_main import load_kernels_later, run_node
from bicopter_common.params import Param, Parameters
from bicopter_common.qos import RELIABLE, loop_qos
from bicopter_common.rotations import quat_to_rpy
from bicopter_common.sole_publisher import SolePublisherCheck
from bicopter_common.stamps import to_ns

from .pid import MultiWiiGains, MultiWiiSI, TextbookGains, TextbookPid, gui_to_u8, load_kernels
from .pid_channel import (ORDER_OLD, ORDER_REPEATED, ORDER_REWOUND, STEP_BAD, STEP_OK,
                          THROTTLE_RANGE, PidChannel, clamp_input, clamp_setpoint)
from .pid_params import gain_specs
from .setpoints import Schedule

#: Lockstep: wall seconds a sample waits for the setpoint stream to reach its stamp before it
#: goes on with the latest setpoint (a source that does not run ahead of the clock)
SETPOINT_WAIT_S = 2.0



def _structural_specs():
    return [
        Param('axis', 'roll', 'attitude axis this node controls', choices=('roll', 'pitch', 'yaw'),
              read_only=True),
        Param('form', 'multiwii', 'PID form: textbook (paper pid_diskrit) or multiwii (2.4 angle '
              'mode, the paper board)', choices=('textbook', 'multiwii'), read_only=True),
        Param('lockstep', False, 'lockstep clock mode: reliable loop QoS, repeated stamps '
              're-publish the cached output', read_only=True),
    ]


class PidNode(Node):
    def __init__(self, **node_kwargs):
        super().__init__('pid', **node_kwargs)
        self.structural = Parameters(self, _structural_specs())
        self.axis = self.structural['axis']
        self.form = self.structural['form']
        self.lockstep = self.structural['lockstep']
        self.params = Parameters(self, gain_specs(self.axis, self.form), self._on_change,
                                 self._cross_check)
        self.index = {'roll': 0, 'pitch': 1, 'yaw': 2}[self.axis]
        self.controller = self._make_controller()
        self.channel = PidChannel(self.controller, self.axis == 'yaw', self.params['period'],
                                  self.params['i_reset_throttle'], follow_rewind=self.lockstep)
        load_kernels_later(self, lambda: load_kernels(self.form))
        self.setpoint = None
        self.schedule = Schedule() if self.lockstep else None  # lockstep: setpoints by stamp
        self.throttle = None
        self.cached = None
        self.counts = {'samples': 0, 'repeated': 0, 'old': 0, 'rewound': 0, 'bad': 0,
                       'clamped_inputs': 0, 'saturated': 0, 'late_setpoints': 0,
                       'setpoint_waits': 0}
        self._pending = None  # lockstep: (stamp, message, wall s) of a sample waiting
        self._source_ahead = True  # lockstep: setpoints come stamped ahead of the samples
        self.last_result = None

        qos = loop_qos(self.lockstep)
        self.pub = local_bus.publisher(self, JointState, f'control/{self.axis}', qos)
        self.pub_terms = self.create_publisher(Vector3Stamped, f'control/{self.axis}/terms', qos)
        sub = local_bus.subscription(self, Imu, 'imu/data', cdr.taking(
            cdr.decode_imu, self._on_imu, self.counts, 'bad'), qos)
        self._names = (self.axis,)
        self.create_subscription(Vector3Stamped, 'setpoint/attitude', self._on_setpoint, RELIABLE)
        self.create_subscription(Float64, 'setpoint/throttle', self._on_throttle, RELIABLE)
        self.diagnostics = Diagnostics(self, 'pid')
        self.diagnostics.add('loop', self._status)
        self.sole = SolePublisherCheck(self, self.diagnostics, (), {'imu/data': sub})

    # -- parameters ---------------------------------------------------------------------------
    def _cross_check(self, values):
        if self.form != 'multiwii':
            return None
        try:
            gui_to_u8(values['kp'], values['ki'], values['kd'])
            gui_to_u8(values['level_kp'], values['level_ki'], values['level_kd'])
        except ValueError as exc:
            return f'multiwii form: {exc}'
        return None

    def _multiwii_gains(self):
        p = self.params
        p8, i8, d8 = gui_to_u8(p['kp'], p['ki'], p['kd'])
        lp, li, ld = gui_to_u8(p['level_kp'], p['level_ki'], p['level_kd'])
        return MultiWiiGains(p8, i8, d8, lp, li, ld, p['dyn_thr_pid'], p['mag_kp'])

    def _textbook_gains(self):
        p = self.params
        return TextbookGains(p['kp'], p['ki'], p['kd'], p['i_limit'], p['out_limit'],
                             p['d_source'], p['d_lpf_hz'], wrap=self.axis == 'yaw')

    def _make_controller(self):
        if self.form == 'multiwii':
            return MultiWiiSI(self.axis, self._multiwii_gains(), self.params['heading_hold'],
                              self.params['out_limit'])
        return TextbookPid(self._textbook_gains())

    def _on_change(self, changed):
        if self.form == 'multiwii':
            self.controller.set_gains(self._multiwii_gains())
            self.controller.core.heading_hold = self.params['heading_hold']
            self.controller.out_limit = self.params['out_limit']
        else:
            self.controller.set_gains(self._textbook_gains())
        self.channel.configure(self.params['period'], self.params['i_reset_throttle'])

    # -- inputs -------------------------------------------------------------------------------
    def _on_setpoint(self, msg):
        v = (msg.vector.x, msg.vector.y, msg.vector.z)
        if not all(math.isfinite(x) for x in v):
            self.counts['bad'] += 1
            return
        # clamped (and counted) once per message here; the channel's clamp then finds it in range
        value, clamped = clamp_setpoint(self.axis == 'yaw', v[self.index])
        self.counts['clamped_inputs'] += clamped
        if self.schedule is None:
            self.setpoint = value
        else:
            stamp = to_ns(msg.header.stamp)
            if self.schedule.add(stamp, value):
                self.counts['late_setpoints'] += 1
            last = self.channel.last_stamp
            if last is None or stamp > last:
                self._source_ahead = True
            pending = self._pending
            if pending is not None and self.schedule.covers(pending[0]):
                self._pending = None
                self._on_imu(pending[1])

    def _on_throttle(self, msg):
        if math.isfinite(msg.data):
            self.throttle, clamped = clamp_input(msg.data, *THROTTLE_RANGE)
            self.counts['clamped_inputs'] += clamped
        else:
            self.counts['bad'] += 1

    def _on_imu(self, msg):
        stamp = msg.stamp_ns
        order = self.channel.order(stamp)
        if order == ORDER_REPEATED and self.cached is not None:
            self.counts['repeated'] += 1
            self.pub.publish(self.cached[0])
            if self.cached[1] is not None:
                self.pub_terms.publish(self.cached[1])
            return
        if order in (ORDER_REPEATED, ORDER_OLD):
            self.counts['old'] += 1
            return
        if order == ORDER_REWOUND:
            # lockstep: the plant is the only clock and delivers in order: the newer stamp came
            # from elsewhere; follow the plant instead of waiting for good (docs/lockstep.md)
            self.counts['rewound'] += 1
        if self.schedule is not None:
            if not self._setpoint_final(stamp, msg):
                return  # its setpoint may still come: it goes when it does (_on_setpoint)
            self.setpoint = self.schedule.at(stamp)
            if self.setpoint is None or self.throttle is None:
                return  # the plant re-sends this step until we have both: reproducible
        if self.setpoint is None:
            setpoint = 0.0
        else:
            setpoint = self.setpoint
        n = math.hypot(*msg.orientation)
        if not (math.isfinite(n) and n > 0.0) or \
                not all(math.isfinite(v) for v in msg.angular_velocity):
            self.counts['bad'] += 1
            return
        x, y, z, w = (v / n for v in msg.orientation)
        measured = quat_to_rpy(w, x, y, z)[self.index]
        status, _, clamped, result = self.channel.step(
            measured, setpoint, msg.angular_velocity[self.index], stamp, self.throttle)
        self.counts['clamped_inputs'] += clamped
        if status != STEP_OK:
            self.counts['bad' if status == STEP_BAD else 'old'] += 1
            return
        self.counts['samples'] += 1
        self.counts['saturated'] += int(result.saturated)
        self.last_result = result

        out = cdr.encode_joint_state(stamp, 'base_link', self._names,
                                     position=(float(result.error),),
                                     effort=(float(result.output),))
        terms = None
        if self.pub_terms.get_subscription_count():  # an observer's topic: only when heard
            terms = cdr.encode_vector3_stamped(stamp, 'base_link', float(result.p),
                                               float(result.i), float(result.d))
        self.cached = (out, terms)
        self.pub.publish(out)
        if terms is not None:
            self.pub_terms.publish(terms)

    def _setpoint_final(self, stamp, msg):
        """Lockstep: whether the sample stamped ``stamp`` may go now. It goes once the setpoint
        stream has reached its stamp (the value at the stamp is then final, whatever the load:
        the run repeats), or after waiting :data:`SETPOINT_WAIT_S` of wall time for a source
        that does not run ahead of the clock (counted; later samples then go on at once until
        setpoints come stamped ahead again)."""
        if self.schedule.covers(stamp) or not self._source_ahead:
            self._pending = None
            return True
        now = time.monotonic()
        if self._pending is None or self._pending[0] != stamp:
            self._pending = (stamp, msg, now)
            return False
        if now - self._pending[2] < SETPOINT_WAIT_S:
            return False
        self.counts['setpoint_waits'] += 1
        self._source_ahead = False
        self._pending = None
        return True

    def _status(self):
        c = self.counts
        level = OK
        message = f'{self.form} {self.axis}'
        if c['samples'] == 0:
            level, message = WARN, 'no imu/data yet'
            if self.schedule is not None and (self.schedule.value is None or
                                              self.throttle is None):
                message = 'lockstep: no setpoint/attitude or setpoint/throttle yet (samples wait)'
        elif c['bad'] or c['clamped_inputs']:
            level, message = WARN, (f'{c["bad"]} bad input messages ignored, '
                                    f'{c["clamped_inputs"]} inputs clamped to their range')
        if c['rewound']:
            level, message = WARN, (f'{c["rewound"]} sample(s) stamped before the previous one '
                                    'followed (a second publisher on imu/data, or a restarted '
                                    'plant): this lockstep run may not repeat')
        if self.setpoint is None and c['samples']:
            level, message = WARN, 'no setpoint/attitude: holding 0'
        if c['setpoint_waits']:
            level, message = WARN, (f'{c["setpoint_waits"]} sample(s) went on after waiting '
                                    f'{SETPOINT_WAIT_S:g} s for a setpoint stamped at or after '
                                    'them (the setpoint source does not run ahead of the '
                                    'clock): this lockstep run may not repeat')
        if c['late_setpoints']:
            level, message = WARN, (f'{c["late_setpoints"]} setpoint(s) came after the sample '
                                    'they were stamped for: this lockstep run may not repeat')
        values = dict(c)
        if self.last_result is not None:
            values.update(error_rad=f'{self.last_result.error:.4f}',
                          output_us=f'{self.last_result.output:.1f}')
        return level, message, values


def main(args=None):
    run_node(PidNode, args)


if __name__ == '__main__':
    main()
