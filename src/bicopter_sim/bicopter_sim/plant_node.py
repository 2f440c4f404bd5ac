"""Node ``plant``: the bicopter's dynamics as a ROS node (thin shell around :mod:`.plant`).

Subscribes ``actuators/command`` (sensor_msgs/JointState, names motor_left, motor_right,
servo_left, servo_right in any order, effort = PWM µs). Publishes ``sim/imu_ideal``
(sensor_msgs/Imu, base_link, one per physics substep), ``sim/state`` (nav_msgs/Odometry, world →
base_link, twist in the body frame), ``sim/actuators`` (sensor_msgs/JointState: servo position =
tilt rad, motor velocity = rotor rad/s, effort = applied PWM µs) and, in lockstep, ``/clock``.

Clock modes (docs/lockstep.md): real time — a wall-clock timer on the grid of IMU periods
publishes, at the end of each period, that period's N substeps (computed when it began, under the
command held then: a zero-order hold) and then computes the next period; lockstep — step k covers
((k−1)·P, k·P], then the plant waits for the command stamped k·P, re-publishing step k every
``lockstep_resend_s`` of wall time until it comes. Step 0 is the initial state: one
``sim/imu_ideal`` stamped 0, ``sim/state``, ``sim/actuators`` and ``/clock`` = 0.

``/diagnostics`` says ERROR (task ``input publishers``) while ``actuators/command`` has more than
one publisher (:mod:`bicopter_common.sole_publisher`: another mixer commands this plant).
"""

import math
import time

import numpy as np
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import Imu, JointState

from bicopter_common import cdr, diagnostics as diag, local_bus
from bicopter_common.node_main import load_kernels_later, run_node
from bicopter_common.params import Param, Parameters
from bicopter_common.qos import RELIABLE, loop_qos
from bicopter_common.rotations import quat_to_matrix, rotate_t
from bicopter_common.sole_publisher import SolePublisherCheck
from bicopter_common.stamps import from_ns

from .actuators import CHANNELS, InputCounts, sanitize
from .plant import MODES, Plant, load_kernels
from .vehicle import load_profile
from .wind import TURBULENCE_MODELS, Wind

_INDEX = {name: i for i, name in enumerate(CHANNELS)}
_ZERO36 = (0.0,) * 36
MAX_CATCH_UP = 5  # real time: at most this many periods per timer tick
RESEND_CHECKS = 4  # lockstep: the re-send check runs every lockstep_resend_s / this


def _direction(value):
    return None if value in (1, -1) else f'must be +1 or -1, got {value}'


#: Why the ranges are what they are (shown in the descriptors and in every refusal).
IMU_PERIOD = ('1 ms, the fastest the MPU6050 samples its accelerometer (1 kHz), to 20 ms: a '
              'zero-order hold of 20 ms alone delays the command by 10 ms, about where the '
              'MultiWii gains were measured to lose stability (≈ 11 ms, docs/control.md)')
SEED = 'any non-negative integer (numpy\'s seeds are non-negative)'
WIND = ('up to 60 kn (31 m/s, a storm no 0.7 kg bicopter flies in); the paper\'s fan gives '
        '8–10 kn')
ANGLE = 'an angle: one turn either way'
SIM_TIME = 'any time of a run, up to 10⁶ s'


def _stall_check(values):
    if values['lockstep_resend_s'] >= values['stall_timeout_s']:
        return (f'lockstep_resend_s {values["lockstep_resend_s"]:g} s must be below '
                f'stall_timeout_s {values["stall_timeout_s"]:g} s: one lost message would '
                'end the run as a stall before it is sent again')
    return None


SPECS = [
    Param('profile', 'default', 'vehicle profile: config/vehicle_<name>.yaml of bicopter_sim, '
          'or a path ending in .yaml (e.g. what bicopter identify wrote)', read_only=True),
    Param('mode', 'testbed', 'testbed (rig: rotation only) or flight (6-DOF, ground contact)',
          choices=MODES, read_only=True),
    Param('imu_period', 0.0028, 'IMU / control period P; one step = one period', 's',
          min=0.001, max=0.02, read_only=True, why=IMU_PERIOD),
    Param('substeps', 4, 'physics substeps N per IMU period (physics dt = P/N, rate ≥ 1 kHz)',
          min=1, max=200, read_only=True, why='physics at 1 kHz or faster (checked with '
          'imu_period); beyond 200 substeps only CPU is spent'),
    Param('wind_speed_knots', 0.0, 'mean wind speed (the paper tests 8, 9, 10 kn)', 'kn',
          min=0.0, max=60.0, why=WIND),
    Param('wind_direction', 0.0, 'direction the wind comes FROM, counter-clockwise from world +x '
          '(0 = at the nose of a vehicle at yaw 0)', 'rad', min=-2 * math.pi, max=2 * math.pi,
          why=ANGLE),
    Param('wind_start_s', 0.0, 'sim time at which the fan is switched on (still air before)', 's',
          min=0.0, max=1e6, why=SIM_TIME),
    Param('turbulence', 'dryden', 'turbulence model', choices=TURBULENCE_MODELS),
    Param('turbulence_intensity', 0.15, 'turbulence standard deviation / mean speed', '',
          min=0.0, max=1.0, why='a ratio: 1 = gusts as large as the mean wind, beyond what '
          'low-altitude turbulence models give'),
    Param('turbulence_length_scale', 0.5, 'Dryden length scale (eddy size)', 'm',
          min=0.01, max=1000.0, why='from eddies far smaller than the 0.225 m arms to beyond '
          'MIL-F-8785C\'s 533 m (1750 ft) high-altitude scale'),
    Param('jet_offset', 0.0, 'turbulence jet: the vehicle\'s distance from the fan jet\'s axis '
          '(world +y)', 'm', min=-1.0, max=1.0, why='within a metre of the axis: a desk fan\'s '
          'jet is a few tenths of a metre wide at the rig'),
    Param('jet_half_width', 0.3, 'turbulence jet: radius at which the jet\'s speed is half its '
          'axis\'s', 'm', min=0.05, max=5.0, why='from a 10-cm fan close up to a jet 5 m wide'),
    Param('jet_intensity', -1.0, 'turbulence jet: turbulence standard deviation / mean speed '
          'where the rotor hubs are, in the jet\'s shear layer (-1: turbulence_intensity)', '',
          min=-1.0, max=1.0, why='-1 (the centre\'s) or a ratio up to 1, as '
          'turbulence_intensity'),
    Param('seed', 0, 'seed of the turbulence random numbers', min=0, read_only=True, why=SEED),
    Param('servo_dir_left', 1, 'left servo direction: +1 = PWM above centre tilts forward',
          check=_direction, why='+1 or -1: a servo\'s sense'),
    Param('servo_dir_right', -1, 'right servo direction: -1 = PWM above centre tilts backward '
          '(mirror mounting)', check=_direction, why='+1 or -1: a servo\'s sense'),
    Param('lockstep', False, 'lockstep clock mode: publish /clock, wait for each command',
          read_only=True),
    Param('clock_period', 0.01, 'lockstep: sim time between /clock messages (rounded to whole '
          'steps; 0 = every step). Every node with use_sim_time takes each one, so per-step '
          '/clock costs throughput; message stamps, not /clock, carry the loop\'s time', 's',
          min=0.0, max=1.0, read_only=True, why='0 = every step; at most 1 s: timers on sim '
          'time tick no finer than /clock'),
    Param('paused', False, 'lockstep: hold sim time, no step is computed while true (the '
          'launcher starts the plant paused until its monitor and recorder have subscribed, '
          'so both see the run from t = 0)'),
    Param('lockstep_resend_s', 0.5, 'lockstep: re-publish the step if its command has not come '
          'within this wall time', 's', min=0.01, max=60.0, why='from 0.01 s (a re-send, not '
          'a flood) to a minute; below stall_timeout_s'),
    Param('stall_timeout_s', 10.0, 'lockstep: without a step for this long of wall time (not '
          'paused) the run has stalled: ERROR on /diagnostics, which ends a bicopter launch run',
          's', min=0.5, max=3600.0, why='from 0.5 s to an hour of wall time; above '
          'lockstep_resend_s'),
    Param('command_timeout_s', 0.25, 'real time: without a command for this long the ESCs lose '
          'their signal and stop the motors (servos hold)', 's', min=0.15, max=3.0,
          why='real ESCs stop 1–3 s after their signal ends (the Afro 20A disarms after 2 s); '
          'at least 0.15 s, above the 0.1 s at which the mixer sends a held command again'),
]


def _cross_check(values):
    if values['imu_period'] / values['substeps'] > 0.001 + 1e-12:
        return (f'physics rate must be ≥ 1 kHz: imu_period/substeps = '
                f'{values["imu_period"] / values["substeps"] * 1e3:.3f} ms; raise substeps')
    return _stall_check(values)


class PlantNode(Node):
    """The ``plant`` executable."""

    def __init__(self, **node_kwargs):
        super().__init__('plant', **node_kwargs)
        self.params = Parameters(self, SPECS, on_change=self._on_change, cross_check=_cross_check)
        prm = self.params
        vehicle = load_profile(prm['profile'])
        vehicle = vehicle.with_servo_dirs(prm['servo_dir_left'], prm['servo_dir_right'])
        self.vehicle = vehicle
        self.plant = Plant(vehicle, prm['mode'], self._wind(), np.random.default_rng(prm['seed']))
        self.state = self.plant.initial_state()
        load_kernels_later(self, lambda: load_kernels(vehicle, prm['mode'], self._wind()))
        self.lockstep = prm['lockstep']
        self.period_ns = round(prm['imu_period'] * 1e9)
        self.substeps = prm['substeps']
        self.dt = self.period_ns / self.substeps * 1e-9
        self.clock_every = max(1, round(prm['clock_period'] / prm['imu_period']))
        self.k = 0
        self.command = self.state.pwm
        self.counts = InputCounts()
        self.stats = {'steps': 0, 'commands': 0, 'unknown_names': 0, 'malformed': 0,
                      'stale_events': 0, 'old_stamps': 0, 'ahead_stamps': 0, 'resends': 0,
                      'late_periods': 0}
        self._last_cmd_ns = None
        self._last_other_ns = None  # lockstep: stamp of the last command not for the step
        self._stale = False

        qos = loop_qos(self.lockstep)
        self.pub_imu = local_bus.publisher(self, Imu, 'sim/imu_ideal', qos)
        # the ground truth as the loop: a lockstep bag holds every step of it
        self.pub_state = local_bus.publisher(self, Odometry, 'sim/state', qos)
        self.pub_act = self.create_publisher(JointState, 'sim/actuators', qos)
        self.pub_clock = (self.create_publisher(ClockMsg, '/clock', RELIABLE)
                          if self.lockstep else None)
        commands = local_bus.subscription(self, JointState, 'actuators/command', cdr.taking(
            cdr.decode_joint_state, self._on_command, self.stats, 'malformed'), qos)
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self._stepped_ns = self._wall.now().nanoseconds  # lockstep: wall time of progress
        self._stalled = ''  # lockstep: why the run has stalled, '' while it advances
        # on the wall clock: in lockstep the node's clock stands still when the run does
        self.diagnostics = diag.Diagnostics(self, 'sim', 1.0, clock=self._wall)
        self.diagnostics.add('actuator commands', self._diag_commands)
        self.diagnostics.add('stepping', self._diag_stepping)
        self.sole = SolePublisherCheck(self, self.diagnostics, (),
                                       {'actuators/command': commands})
        self._rate_mark = (self._wall.now().nanoseconds, 0)
        self._rate = 0.0
        if self.lockstep:
            self._published = []  # step k's messages, for re-sending
            self._sent_ns = 0  # wall time step k's messages last went out
            self._resend_timer = self.create_timer(prm['lockstep_resend_s'] / RESEND_CHECKS,
                                                   self._resend, clock=self._wall)
            self._pending = None  # a command that came while paused
            if not prm['paused']:
                self._publish_step([(0, self.state)])
        else:
            now = self.get_clock().now().nanoseconds
            self.epoch_ns = -(-now // self.period_ns) * self.period_ns
            self._ready = self._compute_period(self.epoch_ns, self.command)
            self._aligned = False
            self._timer = self.create_timer(prm['imu_period'], self._tick)
        self.get_logger().info(
            f'plant: profile {vehicle.name}, {prm["mode"]}, '
            f'{"lockstep" if self.lockstep else "real time"}, '
            f'P = {prm["imu_period"] * 1e3:.2f} ms '
            f'× {self.substeps} substeps, wind {prm["wind_speed_knots"]} kn')

    # ------------------------------------------------------------ parameters
    def _wind(self):
        prm = self.params
        return Wind(speed_knots=prm['wind_speed_knots'], direction=prm['wind_direction'],
                    turbulence=prm['turbulence'], intensity=prm['turbulence_intensity'],
                    length_scale=prm['turbulence_length_scale'], onset=prm['wind_start_s'],
                    offset=prm['jet_offset'], half_width=prm['jet_half_width'],
                    jet_intensity=None if prm['jet_intensity'] < 0 else prm['jet_intensity'])

    def _on_change(self, changed):
        if any(k.startswith(('wind', 'turbulence', 'jet')) for k in changed):
            self.plant.set_wind(self._wind())
        if 'servo_dir_left' in changed or 'servo_dir_right' in changed:
            self.vehicle = self.vehicle.with_servo_dirs(self.params['servo_dir_left'],
                                                        self.params['servo_dir_right'])
            self.plant.params = self.vehicle
        if 'paused' in changed:
            self._stepped_ns = self._wall.now().nanoseconds  # a pause is no stall
        if 'paused' in changed and self.lockstep and not self.params['paused']:
            if not self._published:  # started paused: step 0 now
                self._publish_step([(0, self.state)])
            elif self._pending is not None:
                msg, self._pending = self._pending, None
                self._step_on(msg)
        if 'lockstep_resend_s' in changed and self.lockstep:
            self._resend_timer.cancel()
            self._resend_timer = self.create_timer(
                self.params['lockstep_resend_s'] / RESEND_CHECKS, self._resend, clock=self._wall)

    # -------------------------------------------------------------- commands
    def _parse(self, msg):
        """The command of a decoded JointState, unknown names and bad values counted."""
        cmd = list(self.command)
        if len(msg.effort) < len(msg.name):
            self.stats['malformed'] += 1
        for name, value in zip(msg.name, msg.effort):
            i = _INDEX.get(name)
            if i is None:
                self.stats['unknown_names'] += 1
                continue
            cmd[i] = value
        return sanitize(cmd, self.command, self.vehicle, self.counts)

    def _on_command(self, msg):
        if not self.lockstep:
            self.command = self._parse(msg)
            self.stats['commands'] += 1
            self._last_cmd_ns = self._wall.now().nanoseconds
            return
        if msg.stamp_ns != self.k * self.period_ns:
            # an answer to an older step (re-sent), or computed from a sample that did not come
            # from this plant (stamped ahead of it)
            self.stats['ahead_stamps' if msg.stamp_ns > self.k * self.period_ns
                       else 'old_stamps'] += 1
            self._last_other_ns = msg.stamp_ns
            return
        if self.params['paused']:
            self._pending = msg
            return
        self._step_on(msg)

    def _step_on(self, msg):
        """Lockstep: apply the command of step k and compute and publish step k+1."""
        self.command = self._parse(msg)
        self.stats['commands'] += 1
        self._last_cmd_ns = self._wall.now().nanoseconds
        self._run_period(self.k * self.period_ns)

    # -------------------------------------------------------------- stepping
    def _compute_period(self, base_ns, cmd):
        """``[(stamp ns, state)]`` of the N substeps of the period after ``base_ns`` (ns) under
        the command ``cmd`` (PWM µs, CHANNELS order); advances the state and the step count."""
        plant, s, dt = self.plant, self.state, self.dt
        out = []
        for j in range(1, self.substeps + 1):
            s = plant.step(s, cmd, dt)
            out.append((base_ns + (j * self.period_ns) // self.substeps, s))
        self.state = s
        self.k += 1
        self.stats['steps'] += 1
        return out

    def _run_period(self, base_ns):
        """Lockstep: compute the period after ``base_ns`` and publish it."""
        self._publish_step(self._compute_period(base_ns, self.command))

    def _tick(self):
        """Real time: publish every period that has ended; a zero-order hold of the command.

        ``self._ready`` is the period ending at epoch + k·P, computed when it began under the
        command held then: a command takes effect at the next period boundary after it arrives,
        as on a real ESC, and never before it arrived. Publishing first and computing the next
        period after keeps the physics off the sample's path (measured: p99 13 ms instead of
        16 ms through the graph).
        """
        if not self._aligned:
            self._align()
        now = self.get_clock().now().nanoseconds
        self._check_stale()
        due = (now - self.epoch_ns) // self.period_ns - self.k + 1
        if due > 4 * MAX_CATCH_UP:
            # too slow for real time: skip ahead in stamps, keep the physics continuous
            skip = due - 1
            self.epoch_ns += skip * self.period_ns
            self._ready = [(stamp + skip * self.period_ns, s) for stamp, s in self._ready]
            self.stats['late_periods'] += skip
            due = 1
        for _ in range(max(0, min(due, MAX_CATCH_UP))):
            self._publish_step(self._ready)
            self._ready = self._compute_period(self.epoch_ns + self.k * self.period_ns,
                                               self.command)

    def _align(self):
        """Once, on the first tick: put the timer's phase on the stamp grid, so each tick comes
        right after the end of the period it publishes, not up to a period later (pure latency;
        executors start a timer whenever they happen to pick it up)."""
        late = (self.get_clock().now().nanoseconds - self.epoch_ns) % self.period_ns
        time.sleep((self.period_ns - late) * 1e-9)
        self._timer.reset()
        self._aligned = True

    def _check_stale(self):
        if self._last_cmd_ns is None:
            return
        age = (self._wall.now().nanoseconds - self._last_cmd_ns) * 1e-9
        if age > self.params['command_timeout_s']:
            if not self._stale:
                self._stale = True
                self.stats['stale_events'] += 1
                self.get_logger().warning(
                    f'no actuator command for {age:.2f} s: ESC signal lost, motors stopped, '
                    'servos holding')
            v = self.vehicle
            self.command = (v.esc_pwm_min, v.esc_pwm_min, self.command[2], self.command[3])
        else:
            self._stale = False

    def _resend(self):
        """Lockstep, on a wall timer: re-publish step k if it went out ``lockstep_resend_s`` ago
        and its command has not come (a check every 1/``RESEND_CHECKS`` of that, instead of
        re-arming a timer on every step); and watch for a stall."""
        now = self._wall.now().nanoseconds
        self._watch_progress(now)
        if self._published and now - self._sent_ns >= self.params['lockstep_resend_s'] * 1e9:
            self._sent_ns = now
            self.stats['resends'] += 1
            for pub, msg in self._published:
                pub.publish(msg)

    def _watch_progress(self, now):
        """Lockstep: a run without a step for ``stall_timeout_s`` (not paused) has stalled; say
        in one line what the plant waits for and what it got instead (logged once, kept up to
        date on /diagnostics)."""
        age = (now - self._stepped_ns) * 1e-9
        if self.params['paused'] or age < self.params['stall_timeout_s']:
            self._stalled = ''
            return
        first_report = not self._stalled
        t = self.k * self.period_ns * 1e-9
        got = ''
        other = self._last_other_ns
        if other is not None:
            got = (f'; the last command was stamped {other * 1e-9:.6f} s '
                   f'({self.stats["ahead_stamps"]} ahead of the step, '
                   f'{self.stats["old_stamps"]} behind)')
        first = '' if self.stats['commands'] else ' (none since start: is every loop node up?)'
        self._stalled = (f'lockstep stalled: no step for {age:.1f} s at sim time {t:.4f} s, '
                         f'waiting for actuators/command stamped {t:.6f} s{first}, '
                         f'{self.stats["resends"]} re-sends{got}')
        if first_report:
            self.get_logger().error(self._stalled)

    # ------------------------------------------------------------ publishing
    def _publish_step(self, out):
        """Publish one period: ``out`` = [(stamp ns, state)] of its substeps, oldest first."""
        plant = self.plant
        sent = []
        for stamp_ns, s in out:
            f, w = plant.ideal_imu(s)
            m = cdr.encode_imu(stamp_ns, 'base_link', cdr.IDENTITY_XYZW,
                               cdr.ORIENTATION_NOT_PROVIDED, w, cdr.UNKNOWN_COVARIANCE,
                               f, cdr.UNKNOWN_COVARIANCE)
            self.pub_imu.publish(m)
            sent.append((self.pub_imu, m))
        stamp_ns, s = out[-1]
        w, x, y, z = s.quaternion
        odo = cdr.encode_odometry(stamp_ns, 'world', 'base_link', s.position, (x, y, z, w),
                                  _ZERO36, rotate_t(quat_to_matrix(w, x, y, z), *s.velocity),
                                  s.omega, _ZERO36)
        self.pub_state.publish(odo)
        sent.append((self.pub_state, odo))
        if self.pub_act.get_subscription_count():  # an observer's topic: only when heard
            nan = math.nan
            act = cdr.encode_joint_state(stamp_ns, '', CHANNELS,
                                         position=(nan, nan, s.tilt[0], s.tilt[1]),
                                         velocity=(s.rotor_speed[0], s.rotor_speed[1], nan, nan),
                                         effort=tuple(float(v) for v in s.pwm))
            self.pub_act.publish(act)
            sent.append((self.pub_act, act))
        if self.pub_clock is not None:
            if self.k % self.clock_every == 0:
                clk = ClockMsg()
                clk.clock = from_ns(stamp_ns)
                self.pub_clock.publish(clk)
                sent.append((self.pub_clock, clk))
            self._published = sent
            self._sent_ns = self._stepped_ns = self._wall.now().nanoseconds

    # ----------------------------------------------------------- diagnostics
    def _diag_commands(self):
        c = {**self.counts.as_dict(), **{k: self.stats[k] for k in (
            'commands', 'unknown_names', 'malformed', 'stale_events', 'old_stamps',
            'ahead_stamps')}}
        c['applied_pwm'] = ' '.join(f'{v:.0f}' for v in self.command)
        bad = self.counts.nonfinite + self.counts.clamped + self.stats['unknown_names'] \
            + self.stats['malformed']
        if self._stale:
            return diag.WARN, 'no actuator command: motors stopped (ESC signal lost)', c
        if bad:
            return diag.WARN, f'{bad} bad command value(s) held or clamped', c
        return diag.OK, 'ok', c

    def _diag_stepping(self):
        now = self._wall.now().nanoseconds
        t0, k0 = self._rate_mark
        if now > t0:
            self._rate = (self.stats['steps'] - k0) / ((now - t0) * 1e-9)
        self._rate_mark = (now, self.stats['steps'])
        values = {'steps': self.stats['steps'],
                  'sim_time_s': f'{self.k * self.period_ns * 1e-9:.4f}',
                  'steps_per_s': f'{self._rate:.1f}', 'resends': self.stats['resends'],
                  'late_periods': self.stats['late_periods']}
        if self.lockstep:
            values['since_last_step_s'] = f'{(now - self._stepped_ns) * 1e-9:.1f}'
            values['paused'] = self.params['paused']
            if self._stalled:
                return diag.ERROR, self._stalled, values
        if self.stats['late_periods']:
            late = self.stats['late_periods']
            return diag.WARN, f'{late} period(s) behind real time skipped', values
        return diag.OK, 'ok', values


def main(args=None):
    run_node(PlantNode, args)

