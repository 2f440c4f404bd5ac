"""Node ``mixer``: the three PID outputs of one IMU sample → ``actuators/command``.

Subscribes ``control/roll|pitch|yaw`` (combined by stamp), ``imu/data`` (level check),
``setpoint/throttle`` and, with ``throttle_source: altitude``, ``sim/state`` (the paper's altitude
loop on ground truth). Publishes ``actuators/command`` (JointState, names motor_left, motor_right,
servo_left, servo_right, effort in µs) stamped with the sample's stamp, one per complete set, armed
or not. Service ``mixer/arm`` (std_srvs/SetBool). Failsafe on the node's clock (sim time in
lockstep, where a dead node stops time as well), and at once when a loop topic has a second
publisher (:mod:`bicopter_common.sole_publisher`). ``/diagnostics``: ``arming`` (arming,
failsafe, counts), ``loop health`` (:mod:`.loop_health`: command rate, latency, missed samples and
saturation against the plan), ``input publishers``.
"""

import math

from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64
from std_srvs.srv import SetBool

from bicopter_common import cdr, local_bus
from bicopter_common.board_units import MAXTHROTTLE, MINCHECK, MINCOMMAND, MINTHROTTLE
from bicopter_common.diagnostics import ERROR, OK, WARN, Diagnostics
from bicopter_common.node_main import load_kernels_later, run_node
from bicopter_common.params import Param, Parameters
from bicopter_common.qos import RELIABLE, loop_qos
from bicopter_common.rotations import quat_rotate
from bicopter_common.sole_publisher import LOOP_TOPICS, SolePublisherCheck
from bicopter_common.stamps import to_ns

from .altitude import AltitudeGains, AltitudeHold
from .loop_health import ERROR as HEALTH_ERROR, LEVEL_NAMES, WARN as HEALTH_WARN, LoopHealth, \
    health_plan
from .mixer import FLU_DIRECTIONS, MOTOR_NAMES, MixerConfig, load_kernels, mix
from .supervisor import AXES, ArmingConfig, StampCombiner, Supervisor


#: Why the limits stop where they do (shown in the descriptors and in every refusal).
ESC_RANGE = 'standard PWM ESCs accept pulses of 1000 µs (stop) to 2000 µs (full)'
STOP_RANGE = ('a stop pulse: at most 1000 µs, where an ESC calibrated to 1000–2000 µs stops '
              '(MultiWii\'s MINCOMMAND; its idle pulses, MINTHROTTLE, start at 1050 µs), at '
              'least 900 µs, to which MultiWii\'s config.h lowers it for ESCs that do not '
              'initialise at 1000')
IDLE_RANGE = ('MINTHROTTLE, the idle of an armed motor: MultiWii 2.4\'s config.h lists 1050 '
              '(brushed ESCs) to 1300 µs (Turnigy Plush); higher, a vehicle idling at a low stick '
              'is close to hover (1653 µs on the default vehicle); 1000 µs stops armed motors')
MIN_CHECK_RANGE = ('the low end of the stick: MultiWii\'s MINCHECK is 1100 µs, Betaflight\'s '
                   'min_check 1050; at most 1300 µs, the highest idle, since below min_check the '
                   'motors drop to idle: above it a throttle that flies would cut them')
SERVO_RANGE = 'the MG90S servo works over pulses of about 1000–2000 µs'
THROTTLE_RANGE_WHY = 'a throttle is an RC pulse of 1000–2000 µs'
FAILSAFE_TIME = ('holding a dead loop\'s last command for 1 s tips the flying vehicle 59° and '
                 'longer turns it over (bench_failsafe.py --study), and MultiWii acts on a lost '
                 'receiver after 1 s (FAILSAFE_DELAY); at least 0.1 s, the period at which a '
                 'held command is sent again')
FRESH_INPUTS = ('at most 1 s, the longest failsafe_timeout: inputs staler than the failsafe '
                'tolerates would trip it right after arming; at least 0.01 s, a few 2.8 ms IMU '
                'periods')
TILT_RANGE = ('arming needs the vehicle near level: at most 50°, the largest angle MultiWii\'s '
              'angle mode commands (its level loop recovers from no more); Betaflight arms below '
              'its small_angle, 25° by default')
STDDEV_RANGE = ('at most 15°: a less certain estimate cannot show that the tilt check holds (2σ '
                '= 30° against max_tilt\'s 25°); the estimator reports more while it calibrates')
ALTITUDE_RANGE = ('height above the ground plane (z = 0) of the simulated flight; at most 10 m, '
                  'indoors as the paper\'s flight (1 m), where the loop was tuned')
ALT_GAIN = 'up to 5000 µs per unit: the whole 1000 µs motor range on 0.2 m, m/s or m·s of error'
#: Parameters that cannot change while armed, and why.
FIXED_WHILE_ARMED = ('dir_pitch_left', 'dir_pitch_right', 'dir_yaw_left', 'dir_yaw_right')
CHECK_PERIOD = 0.02  # s between failsafe checks
HOLD_EVERY = 0.1  # s: real time, the last command goes out again this often while none is new


def _direction(name, default):
    return Param(name, default, f'direction of the {name[4:].replace("_", " input on the ")} '
                 'servo (+1 or -1; only while disarmed)', check=lambda v: None if v in (-1, 1)
                 else f'{name} must be +1 or -1, got {v}', why='+1 or -1: a servo\'s sense')


def _pwm(name, default, description, why, low=1000.0, high=2000.0):
    return Param(name, default, description, 'µs', min=low, max=high, why=why)


def _specs():
    pl, pr, yl, yr = FLU_DIRECTIONS
    arming, alt = ArmingConfig(), AltitudeGains()
    return [
        Param('lockstep', False, 'lockstep clock mode (reliable loop QoS, wait for inputs)',
              read_only=True),
        _pwm('min_throttle', float(MINTHROTTLE), 'MINTHROTTLE: lowest motor command while armed',
             IDLE_RANGE, high=1300.0),
        _pwm('max_throttle', float(MAXTHROTTLE), 'MAXTHROTTLE: highest motor command', ESC_RANGE),
        _pwm('min_command', float(MINCOMMAND), 'MINCOMMAND: motor command while disarmed',
             STOP_RANGE, low=900.0, high=1000.0),
        _pwm('servo_min', 1020.0, 'lowest servo command', SERVO_RANGE),
        _pwm('servo_max', 2000.0, 'highest servo command', SERVO_RANGE),
        _pwm('servo_middle_left', 1500.0, 'left servo centre (trim)', SERVO_RANGE),
        _pwm('servo_middle_right', 1500.0, 'right servo centre (trim)', SERVO_RANGE),
        Param('idle_below_min_check', True, 'MultiWii\'s MINCHECK rule: armed with the throttle '
              'setpoint below min_check, both motors idle at min_throttle, no PID authority (a '
              'stick at idle must not rev a propeller)'),
        _pwm('min_check', float(MINCHECK), 'MINCHECK: throttle setpoint below which the motors '
             'idle (with idle_below_min_check)', MIN_CHECK_RANGE, high=1300.0),
        _direction('dir_pitch_left', pl), _direction('dir_pitch_right', pr),
        _direction('dir_yaw_left', yl), _direction('dir_yaw_right', yr),
        Param('failsafe_timeout', arming.failsafe_timeout, 'failsafe when no complete PID set '
              'arrives for this long while armed (docs/control.md: how it was chosen)', 's',
              min=0.1, max=1.0, why=FAILSAFE_TIME),
        _pwm('failsafe_throttle', float(MINCOMMAND), 'motor command after a failsafe; at most '
             'min_command', STOP_RANGE, low=900.0, high=1000.0),
        Param('input_timeout', arming.input_timeout, 'arming needs imu/data and PID outputs '
              'younger than this', 's', min=0.01, max=1.0, why=FRESH_INPUTS),
        Param('max_tilt', arming.max_tilt, 'arming needs a tilt below this', 'rad', min=0.0,
              max=math.radians(50.0), why=TILT_RANGE),
        _pwm('max_arm_throttle', arming.max_arm_throttle, 'arming needs the throttle setpoint at '
             'or below this (MultiWii and the serial bridge: MINCHECK)', THROTTLE_RANGE_WHY),
        Param('max_attitude_stddev', arming.max_attitude_stddev, 'arming needs the roll/pitch '
              'standard deviation of imu/data (orientation_covariance) below this', 'rad',
              min=0.0, max=math.radians(15.0), why=STDDEV_RANGE),
        Param('auto_arm_after', -1.0, 'arm by itself (same checks, retried every sample until '
              'they pass) this long after the first complete PID set, in stamp time; -1 = never '
              '(arm through mixer/arm)', 's', min=-1.0, max=3600.0,
              why='-1 = never; up to an hour of stamp time'),
        Param('throttle_source', 'setpoint', 'setpoint: setpoint/throttle; altitude: the altitude '
              'loop on sim/state (fixed at start: it decides what the mixer subscribes to and '
              'waits for)', choices=('setpoint', 'altitude'), read_only=True),
        Param('altitude_setpoint', 1.0, 'altitude loop: height to hold (world z)', 'm', min=0.0,
              max=10.0, why=ALTITUDE_RANGE),
        Param('alt_kp', alt.kp, 'altitude loop P', 'µs/m', min=0.0, max=5000.0, why=ALT_GAIN),
        Param('alt_ki', alt.ki, 'altitude loop I', 'µs/(m·s)', min=0.0, max=5000.0, why=ALT_GAIN),
        Param('alt_kd', alt.kd, 'altitude loop D on climb rate', 'µs·s/m', min=0.0, max=5000.0,
              why=ALT_GAIN),
        _pwm('hover_throttle', alt.hover, 'altitude loop feed-forward', ESC_RANGE),
        Param('loop_period', 0.0028, 'the loop-health plan: one command per IMU period (the '
              'imu_period of plant and imu)', 's', min=0.001, max=0.02, read_only=True,
              why='the plant\'s and the imu\'s imu_period range: 1 ms (the MPU6050\'s fastest '
              'accelerometer rate) to 20 ms'),
    ]


def _keep_recent(by_stamp, stamp, value, size=64):
    """Store ``value`` under ``stamp``, forgetting the earliest *arrival* beyond ``size``: not the
    smallest stamp, which after samples stamped ahead (lockstep, docs/lockstep.md) is the one
    the loop waits for."""
    by_stamp.pop(stamp, None)
    by_stamp[stamp] = value
    if len(by_stamp) > size:
        del by_stamp[next(iter(by_stamp))]


def _config(v):
    return MixerConfig(v['min_throttle'], v['max_throttle'], v['min_command'], v['servo_min'],
                       v['servo_max'], v['servo_middle_left'], v['servo_middle_right'],
                       (v['dir_pitch_left'], v['dir_pitch_right'], v['dir_yaw_left'],
                        v['dir_yaw_right']), min_check=v['min_check'],
                       idle_below_min_check=v['idle_below_min_check'])


class MixerNode(Node):
    def __init__(self, **node_kwargs):
        super().__init__('mixer', **node_kwargs)
        self.params = Parameters(self, _specs(), self._on_change, self._cross_check)
        self.lockstep = self.params['lockstep']
        self.config = _config(self.params.values)
        self.supervisor = Supervisor(self._arming_config())
        self.altitude = AltitudeHold(self._altitude_gains())
        load_kernels_later(self, load_kernels)
        self.combiner = StampCombiner(monotonic=not self.lockstep)
        self.throttle = None
        self.states = {}  # stamp ns → (z, vz, tilt), altitude source
        self.imu_by_stamp = {}  # stamp ns → (tilt, stddev) of imu/data
        self.waiting = None  # a complete set waiting for its sim/state (lockstep, altitude)
        self.first_stamp = None
        self.auto_armed = False
        self.last_refusal = None
        self.last_out = None  # (stamp ns, JointState)
        self.last_mix = None
        self.counts = {'commands': 0, 'repeated': 0, 'bad': 0, 'saturated': 0,
                       'clamped_inputs': 0, 'held': 0}
        self._sent_at = None  # the node's clock (s) when a command last went out

        qos = loop_qos(self.lockstep)
        self.pub = local_bus.publisher(self, JointState, 'actuators/command', qos)
        inputs = {}
        for axis in AXES:
            on_pid = cdr.taking(cdr.decode_joint_state, lambda m, a=axis: self._on_pid(a, m),
                                self.counts, 'bad')
            inputs[f'control/{axis}'] = local_bus.subscription(
                self, JointState, f'control/{axis}', on_pid, qos)
        inputs['imu/data'] = local_bus.subscription(
            self, Imu, 'imu/data', cdr.taking(cdr.decode_imu, self._on_imu, self.counts, 'bad'),
            qos)
        self.create_subscription(Float64, 'setpoint/throttle', self._on_throttle, RELIABLE)
        if self.params['throttle_source'] == 'altitude':
            # as the plant publishes it: best effort in real time, reliable in lockstep
            self.create_subscription(Odometry, 'sim/state', self._on_state, qos)
        self.create_service(SetBool, 'mixer/arm', self._on_arm)
        self.create_timer(CHECK_PERIOD, self._check)
        self.health = LoopHealth(self._health_plan())
        self.diagnostics = Diagnostics(self, 'mixer')
        self.diagnostics.add('arming', self._status)
        self.diagnostics.add('loop health', self._health_status)
        self.sole = SolePublisherCheck(self, self.diagnostics, LOOP_TOPICS, inputs,
                                       on_change=self._on_crowded)

    def _cross_check(self, v):
        reason = _config(v).check()
        if reason:
            return reason
        if v['failsafe_throttle'] > v['min_command']:
            return (f'failsafe_throttle {v["failsafe_throttle"]:g} µs must not exceed '
                    f'min_command {v["min_command"]:g} µs: after a failsafe no control loop '
                    'runs, so no thrust above the disarmed command is safe')
        if v['input_timeout'] > v['failsafe_timeout']:
            return (f'input_timeout {v["input_timeout"]:g} s must not exceed failsafe_timeout '
                    f'{v["failsafe_timeout"]:g} s: arming on inputs staler than the failsafe '
                    'tolerates would trip it at once')
        supervisor = getattr(self, 'supervisor', None)  # None while the node starts
        if supervisor is not None and supervisor.armed:
            for name in FIXED_WHILE_ARMED:
                if v[name] != self.params[name]:
                    return (f'{name} cannot change while armed: reversing a servo flips its '
                            'control sign in flight; disarm first')
        return None

    def _arming_config(self):
        p = self.params
        return ArmingConfig(p['max_tilt'], p['input_timeout'], p['failsafe_timeout'],
                            p['max_arm_throttle'], p['max_attitude_stddev'])

    def _altitude_gains(self):
        p = self.params
        return AltitudeGains(p['alt_kp'], p['alt_ki'], p['alt_kd'], p['hover_throttle'],
                             min_throttle=p['min_throttle'], max_throttle=p['max_throttle'])

    def _health_plan(self):
        return health_plan(self.params['loop_period'], self.params['failsafe_timeout'],
                           judge_latency=not self.lockstep)

    def _on_change(self, changed):
        self.config = _config(self.params.values)
        self.supervisor.config = self._arming_config()
        self.altitude.gains = self._altitude_gains()
        self.health.plan = self._health_plan()

    def _now(self):
        return self.get_clock().now().nanoseconds * 1e-9

    def _time_of(self, stamp_ns):
        """The time (s) the supervisor judges an input by: in lockstep the input's own stamp,
        so arming and freshness do not depend on when /clock happens to arrive (reproducible);
        in real time the clock now."""
        return stamp_ns * 1e-9 if self.lockstep else self._now()

    # -- inputs -------------------------------------------------------------------------------
    def _on_throttle(self, msg):
        if math.isfinite(msg.data):
            self.throttle = msg.data
            self.supervisor.note_throttle(msg.data)
        else:
            self.counts['bad'] += 1

    def _on_imu(self, msg):
        n = math.hypot(*msg.orientation)
        if not (math.isfinite(n) and n > 0.0):
            self.counts['bad'] += 1
            return
        x, y, z, w = (v / n for v in msg.orientation)
        c = 1.0 - 2.0 * (x * x + y * y)
        cov = msg.orientation_covariance
        stddev = math.sqrt(max(cov[0], cov[4])) if cov[0] >= 0.0 and math.isfinite(
            cov[0] + cov[4]) else None
        tilt = math.acos(max(-1.0, min(1.0, c)))
        stamp = msg.stamp_ns
        _keep_recent(self.imu_by_stamp, stamp, (tilt, stddev))
        self.supervisor.note_imu(self._time_of(stamp), tilt, stddev)
        self.supervisor.note_input('imu/data', self._time_of(stamp))
        self._release()

    def _on_state(self, msg):
        q = msg.pose.pose.orientation
        v = msg.twist.twist.linear
        if not all(math.isfinite(a) for a in (q.w, q.x, q.y, q.z, v.x, v.y, v.z,
                                              msg.pose.pose.position.z)):
            self.counts['bad'] += 1
            return
        quat = (q.w, q.x, q.y, q.z)
        vz = quat_rotate(quat, (v.x, v.y, v.z))[2]
        c = 1.0 - 2.0 * (q.x * q.x + q.y * q.y)
        stamp = to_ns(msg.header.stamp)
        _keep_recent(self.states, stamp,
                     (msg.pose.pose.position.z, vz, math.acos(max(-1.0, min(1.0, c)))))
        self._release()

    def _inputs_of(self, stamp):
        """In lockstep, whether every input the command of ``stamp`` is judged by has arrived:
        its imu/data (the arming checks look at this very sample) and, with the altitude loop, its
        sim/state. Topics from different publishers arrive in no fixed order, so waiting for them
        is what makes a run reproducible."""
        if stamp not in self.imu_by_stamp:
            return False
        return self.params['throttle_source'] != 'altitude' or stamp in self.states

    def _release(self):
        if self.waiting is not None and self._inputs_of(self.waiting[0]):
            stamp, outputs = self.waiting
            self.waiting = None
            self._emit(stamp, outputs)

    def _on_pid(self, axis, msg):
        if len(msg.effort) < 1 or not math.isfinite(msg.effort[0]):
            self.counts['bad'] += 1
            return
        stamp = msg.stamp_ns
        self.supervisor.note_input(f'control/{axis}', self._time_of(stamp))
        if self.last_out is not None and stamp == self.last_out[0]:
            if axis == 'roll':  # a re-sent step (lockstep): publish the cached command again
                self.counts['repeated'] += 1
                self._publish(self.last_out[1])
            return
        outputs = self.combiner.add(stamp, axis, float(msg.effort[0]))
        if outputs is None:
            return
        self.supervisor.note_pid(self._time_of(stamp))
        if self.lockstep and self.throttle is None and \
                self.params['throttle_source'] == 'setpoint':
            self.combiner.last_stamp = -1  # accept this stamp again once the throttle is here
            return
        if self.lockstep and not self._inputs_of(stamp):
            self.waiting = (stamp, outputs)
            return
        self._emit(stamp, outputs)

    def _emit(self, stamp, outputs):
        now = self._time_of(stamp)
        if self.first_stamp is None:
            self.first_stamp = stamp
        after = self.params['auto_arm_after']
        if after >= 0.0 and not self.auto_armed and (stamp - self.first_stamp) * 1e-9 >= after:
            if stamp in self.imu_by_stamp:  # judge by this very sample (reproducible)
                self.supervisor.note_imu(now, *self.imu_by_stamp[stamp])
            ok, message = self.supervisor.request_arm(True, now)
            if ok or message != self.last_refusal:
                self.get_logger().info(f'auto-arm: {message}')
            self.last_refusal = message
            self.auto_armed = ok
        armed = self.supervisor.armed
        if self.params['throttle_source'] == 'altitude':
            state = self.states.get(stamp)
            if state is None and self.states:
                state = self.states[max(self.states)]
            if state is None:
                throttle = self.config.min_command
            elif armed:
                z, vz, tilt = state
                dt = 0.0028 if self.last_out is None else max(
                    1e-4, min(0.1, (stamp - self.last_out[0]) * 1e-9))
                throttle = self.altitude.update(self.params['altitude_setpoint'], z, vz, tilt, dt)
            else:
                self.altitude.reset()
                throttle = self.config.min_command
        else:
            throttle = self.throttle if self.throttle is not None else self.config.min_command
        result = mix(self.config, throttle, outputs['roll'], outputs['pitch'], outputs['yaw'],
                     armed)
        if self.supervisor.failsafe:
            result.motor_left = result.motor_right = self.params['failsafe_throttle']
        out = cdr.encode_joint_state(stamp, 'base_link', MOTOR_NAMES,
                                     effort=tuple(float(v) for v in result.as_tuple()))
        self.last_out = (stamp, out)
        self.last_mix = result
        self.counts['commands'] += 1
        saturated = result.motor_saturated or result.servo_saturated
        self.counts['saturated'] += int(saturated)
        self.counts['clamped_inputs'] += int(result.input_clamped)
        self._publish(out)
        # real time: judged on the clock, latency = sent − stamp; lockstep: on the stamps
        if self.health.note(now if self.lockstep else self._sent_at, stamp * 1e-9, saturated):
            self.diagnostics.publish()

    def _publish(self, out):
        self.pub.publish(out)
        self._sent_at = self._now()

    # -- arming and failsafe ------------------------------------------------------------------
    def _on_arm(self, request, response):
        ok, message = self.supervisor.request_arm(bool(request.data), self._now())
        if ok and request.data:
            self.altitude.reset()
        response.success = ok
        response.message = message
        self.get_logger().info(f'mixer/arm {request.data}: {message}')
        return response

    def _on_crowded(self, reason):
        """A loop topic got a second publisher (``reason``), or each has one again ('')."""
        if reason:
            self.get_logger().error(reason)
        if self.supervisor.note_crowded(reason):
            self._command_failsafe()

    def _command_failsafe(self):
        """The failsafe outputs right away, with the last command's stamp."""
        if self.last_out is not None:
            stamp = self.last_out[0]
            ft = self.params['failsafe_throttle']
            out = cdr.encode_joint_state(stamp, 'base_link', MOTOR_NAMES, effort=(
                ft, ft, self.config.servo_middle_left, self.config.servo_middle_right))
            self.last_out = (stamp, out)
            self._publish(out)

    def _check(self):
        now = self._now()
        if not self.lockstep and self.health.update(now):
            self.diagnostics.publish()
        if self.supervisor.check(now):
            self.get_logger().error(self.supervisor.reason)
            self._command_failsafe()
        elif not self.lockstep and self.last_out is not None and \
                now - self._sent_at >= HOLD_EVERY:
            # a board's PWM timer repeats the last pulse while its loop computes no new one: the
            # ESCs hold it (and the plant's ESC model, which stops the motors after its
            # command_timeout_s without a pulse, does not cut them before the failsafe decides)
            self.counts['held'] += 1
            self._publish(self.last_out[1])

    def _status(self):
        s = self.supervisor
        values = dict(self.counts, armed=s.armed, failsafe=s.failsafe,
                      failsafe_count=s.failsafe_count, dropped_sets=self.combiner.dropped,
                      stale_outputs=self.combiner.stale, rewound_sets=self.combiner.rewound,
                      worst_set_gap_ms=f'{s.worst_gap * 1e3:.1f}',
                      set_gaps_over_ms=' '.join(f'{m * 1e3:.0f}:{n}'
                                                for m, n in s.gaps_over.items()),
                      deferred_checks=s.deferred, reason=s.reason, last_trip=s.last_trip)
        if self.last_mix is not None:
            values['command_us'] = ' '.join(f'{v:.0f}' for v in self.last_mix.as_tuple())
        if s.failsafe:
            return ERROR, s.reason, values
        if self.counts['commands'] == 0:
            return WARN, 'no complete PID set yet', values
        if self.counts['clamped_inputs'] or self.combiner.rewound:
            return WARN, (f'{self.counts["clamped_inputs"]} command(s) from inputs outside their '
                          f'physical range (clamped), {self.combiner.rewound} set(s) stamped '
                          'before the previous one (lockstep: a second publisher?)'), values
        return OK, 'armed' if s.armed else 'disarmed', values

    def _health_status(self):
        h = self.health
        if not self.lockstep:
            h.update(self._now())
        values = {'plan_hz': f'{1.0 / h.plan.period:.1f}'}
        for prefix, figures in (('', h.figures()), ('run_', h.run_figures())):
            values.update(_health_values(prefix, figures))
        values.update(run_s=f'{h.run_seconds():.1f}', warn_s=f'{h.seconds[HEALTH_WARN]:.2f}',
                      error_s=f'{h.seconds[HEALTH_ERROR]:.2f}', worst=LEVEL_NAMES[h.worst],
                      rewound_stamps=h.totals['rewound'])
        return (OK, WARN, ERROR)[h.level], h.message(), values


def _health_values(prefix, figures):
    """Diagnostic values of loop-health ``figures`` (rate and shares in %, latency in ms)."""
    def pct(key):
        v = figures.get(key)
        return '' if v is None else f'{v * 100:.1f}'
    latency = figures.get('latency')
    return {f'{prefix}rate_pct': pct('rate'), f'{prefix}missed_pct': pct('missed'),
            f'{prefix}saturated_pct': pct('saturated'),
            f'{prefix}latency_p99_ms': 'n/a' if latency is None else f'{latency * 1e3:.1f}'}


def main(args=None):
    run_node(MixerNode, args)


if __name__ == '__main__':
    main()
