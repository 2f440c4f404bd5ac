"""Node ``serial_bridge``: a MultiWii 2.4 or Betaflight flight board on the ROS graph over MSP.

The shell around :class:`~bicopter_bridge.session.BridgeSession`, which runs on the serial link's
own thread (:mod:`.link`) and owns every piece of board state. Telemetry is published from that
thread as it arrives. Callbacks here never touch board state: they hand commands to the session's
queue and, where an answer is needed (the arm and save services, a gain change), wait for the
session to complete a future, each in its own callback group of a multi-threaded executor, so a
wait never holds up setpoint intake, ``board/raw`` or ``/diagnostics``.

Publishes ``imu/data_raw`` (sensor_msgs/Imu, REP-145 raw, ``frame_id`` imu_link, SI, FLU axes of
the board, stamped with the sample time of the link model), ``board/attitude`` (Vector3Stamped,
rad, FLU signs), ``board/actuators`` (JointState, effort = µs), ``board/battery`` (BatteryState
from ANALOG), ``board/raw`` (UInt8MultiArray, the bytes as read) and ``/diagnostics``. Subscribes
``setpoint/attitude``, ``setpoint/throttle`` (→ SET_RAW_RC with keep-alive) and, in bench-test
mode only, ``actuators/command`` (→ SET_MOTOR). Services ``serial_bridge/arm``
(std_srvs/SetBool) and ``serial_bridge/save_eeprom`` (std_srvs/Trigger). Board PID gains are the
parameters ``<axis>.kp|ki|kd`` in the GUI's units; setting one sends SET_PID and reads PID back
before the set is accepted, and a value beyond the dialect's own limits is refused with the limit
(:data:`.msp.gains.LIMITS`). MultiWii's RC tuning is the parameters ``rates.*`` (hundredths, as
its configurator shows them, within its ranges), written with SET_RC_TUNING and read back.
"""

from collections import deque
from concurrent.futures import Future, TimeoutError as FutureTimeout
import math
import time

from geometry_msgs.msg import Vector3Stamped
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.time import Duration
from sensor_msgs.msg import BatteryState, Imu, JointState
from std_msgs.msg import Float64, UInt8MultiArray
from std_srvs.srv import SetBool, Trigger

from bicopter_common.board_units import MINCHECK
from bicopter_common.diagnostics import ERROR, OK, STALE, WARN, Diagnostics
from bicopter_common.node_main import run_node
from bicopter_common.params import Param, Parameters
from bicopter_common.qos import RELIABLE, SENSOR

from bicopter_msp import gains as gains_mod
from bicopter_msp import payloads as m
from bicopter_msp import units
from bicopter_msp.parser import StreamParser
from bicopter_msp import rates as rates_mod
from bicopter_msp.plan import PLAN_NAMES, PLANS, POLLABLE, plan_items, plan_refusal
from bicopter_msp.rc import check_order

from .link import OPEN, SerialLink
from .realtime import MAX_PRIORITY
from .session import INFO, MAX_WAIT, BridgeSession, Config

ACTUATOR_NAMES = ('motor_left', 'motor_right', 'servo_left', 'servo_right')

# MPU6050 at MultiWii's registers (DLPF off, 256/260 Hz): datasheet noise density × √bandwidth,
# plus the quantisation of MultiWii's reported units (LSB/√12).
_GYRO_STD = math.hypot(0.005 * math.sqrt(256.0),
                       1.0 / units.MULTIWII_GYRO_PER_DPS / math.sqrt(12)) * units.DEG
_ACC_STD = math.hypot(400e-6 * math.sqrt(260.0),
                      1.0 / units.MULTIWII_ACC_PER_G / math.sqrt(12)) * units.G

#: Why the poll and gain ranges are what they are (shown in the descriptors and refusals).
POLL = ('0 = off; up to 1000 Hz: what the link and the board answer is checked against the '
        'dialect\'s budget (docs/bridge.md)')
BOARD_GAIN = ('a board holds u8 gains (0–255: MultiWii\'s GUI units 25.5, 0.255 and 255, each '
              'checked to be an exact step); a write is held to the dialect\'s own limits, named '
              'in the refusal: MultiWii\'s configurator P 20, I 0.250, D 100; Betaflight\'s '
              'settings 250, level 200 / 100 / 10–200')
#: SCHED_FIFO priority of the link thread by default: above every normally scheduled thread of
#: the host, below the interrupt threads.
DEFAULT_RT_PRIORITY = 20

#: Executor threads: the default group (parameter services, gain mirror), the services group,
#: the intake group (setpoints, timers, diagnostics) and one spare.
THREADS = 4


def _specs():
    specs = [
        Param('port', 'socket://127.0.0.1:5762', 'pyserial URL of the board: a device path '
              '(/dev/ttyUSB0, a pty), socket://127.0.0.1:PORT or rfc2217://HOST:PORT',
              read_only=True),
        Param('baud', 115200, 'serial baud rate', 'bit/s', min=1200, max=4000000,
              read_only=True, why='UART rates, 1200 baud to 4 Mbaud (USB serial adapters)'),
        Param('dialect', 'auto', 'firmware dialect; auto asks IDENT and API_VERSION',
              choices=('auto',) + m.DIALECTS, read_only=True),
        Param('plan', 'default', 'telemetry poll plan of the board\'s dialect (docs/bridge.md); '
              'custom uses poll.*', choices=PLAN_NAMES + ('custom',)),
        Param('reply_timeout', 0.0, 'a poll without reply after this long is counted lost; 0 = '
              'by dialect (MultiWii 0.1 s, Betaflight 0.25 s)', 's', min=0.0, max=5.0,
              why='0 = by dialect; up to 5 s'),
        Param('max_in_flight', 0, 'requests awaiting replies at once; 0 = by dialect (MultiWii '
              '4: it buffers 64 input bytes; Betaflight 2: one per 10 ms task)', min=0, max=16,
              why='0 = by dialect; 16 is 4 times what MultiWii\'s 64-byte input buffer holds'),
        Param('parser_timeout', 0.05, 'inter-byte timeout dropping a half-received frame', 's',
              min=0.001, max=5.0, why='from 1 ms (11 bytes at 115200 baud) to 5 s'),
        Param('read_timeout', 0.005, 'serial read timeout of the I/O thread', 's', min=0.001,
              max=0.5, read_only=True, why='from 1 ms to 0.5 s: a send waits behind it'),
        Param('backoff_min', 0.05, 'first reconnect delay', 's', min=0.001, max=10.0,
              read_only=True, why='a reconnect delay: 1 ms to 10 s'),
        Param('backoff_max', 0.5, 'longest reconnect delay', 's', min=0.01, max=60.0,
              read_only=True, why='a reconnect delay: 10 ms to a minute'),
        Param('rt_priority', DEFAULT_RT_PRIORITY, 'SCHED_FIFO priority of the serial link '
              'thread (0 = normal scheduling); needs CAP_SYS_NICE or an rtprio limit, else a '
              'one-line notice and normal scheduling', min=0, max=MAX_PRIORITY, read_only=True,
              why=f'1..{MAX_PRIORITY}, below the kernel\'s interrupt threads (50), so the link '
              'never delays the interrupts that bring its bytes'),
        Param('silence_reopen', 0.0, 'reopen the port after this long without a byte (0 = '
              'never; reopening resets an Arduino board through DTR)', 's', min=0.0, max=600.0,
              read_only=True, why='0 = never; up to 10 minutes of silence'),
        Param('max_payload', 0, 'cap on the payload length the parser accepts; 0 = the '
              'largest reply awaited (the dialect\'s largest while identifying)', 'bytes',
              min=0, max=65535, read_only=True, why='0 = by dialect; MSP v2\'s size field is '
              'a u16'),
        Param('frame_id', 'imu_link', 'frame of imu/data_raw', read_only=True),
        Param('acc_per_g', 0.0, 'RAW_IMU accelerometer counts per g (0 = by dialect, version '
              'and board; Betaflight 4.5 boards other than the simulator: 2048 assumed)',
              min=0.0, max=32768.0, why='0 = by dialect; 1 g must fit RAW_IMU\'s int16 (the '
              'MPU6050 at ±2 g gives 16384)'),
        Param('gyro_per_dps', 0.0, 'RAW_IMU gyro counts per °/s (0 = by dialect: MultiWii 4.1, '
              'Betaflight 16.384)', min=0.0, max=1000.0, why='0 = by dialect; 131 at the '
              'MPU6050\'s ±250 °/s; at 1000 counts per °/s an int16 clips at 33 °/s'),
        Param('gyro_stddev', _GYRO_STD, 'gyro noise for the covariance', 'rad/s', min=0.0,
              max=10.0, why='a noise of at most 10 rad/s (573 °/s): beyond it a gyro reads '
              'nothing'),
        Param('accel_stddev', _ACC_STD, 'accelerometer noise for the covariance', 'm/s²',
              min=0.0, max=100.0, why='a noise of at most 100 m/s² (10 g): beyond it an '
              'accelerometer reads nothing'),
        Param('servo_index_left', 4, 'SERVO slot of the left tilt servo (MultiWii BI: 4)',
              min=0, max=7, why='MSP SERVO carries 8 slots'),
        Param('servo_index_right', 5, 'SERVO slot of the right tilt servo (MultiWii BI: 5)',
              min=0, max=7, why='MSP SERVO carries 8 slots'),
        Param('rc_override', True, 'send SET_RAW_RC (setpoints, arming) to the board'),
        Param('rc_rate', 25.0, 'SET_RAW_RC keep-alive rate (MultiWii drops the override after '
              '~0.14 s, Betaflight flags RX loss after 0.1 s)', 'Hz', min=20.0, max=200.0,
              why='MultiWii lets the serial RC override lapse about 0.14 s after the last frame '
              'and Betaflight flags RX loss after 0.1 s: at least 20 Hz, two frames in that '
              'time; at most 200 Hz, four frames per 50 Hz RC update of MultiWii'),
        Param('deg_per_us', 0.2, 'board angle target per µs of stick (MultiWii angle mode with '
              'RC rate 1.0, expo 0: 0.2)', '°/µs', min=0.01, max=0.5,
              why='5° to 250° per full stick (500 µs); MultiWii\'s angle mode gives 0.2 at RC '
              'rate 1.0 and clamps the angle at 50°'),
        Param('channel_order', '', "SET_RAW_RC channel order (rcmap), '' = dialect default "
              '(MultiWii AERT1234, Betaflight AETR1234)',
              check=lambda v: None if v == '' else check_order(v),
              why="'' or a permutation of AERT1234 (rcmap)"),
        Param('setpoint_timeout', 1.0, 'setpoints older than this are replaced by level and '
              'failsafe_throttle, and an armed board is disarmed', 's', min=0.25, max=2.0,
              why='until then the board flies the last setpoint: at most 2 s (a board\'s own '
              'failsafe on a lost receiver waits 1 s in MultiWii, 1.5 s in Betaflight); at least '
              '0.25 s, above the gaps between setpoints of the ground station (10 Hz) and the '
              'setpoint node (50 Hz), which would disarm a flying board'),
        Param('failsafe_throttle', 1000.0, 'throttle sent when setpoints are stale', 'µs',
              min=1000.0, max=float(MINCHECK), why='a failsafe throttle stays at the stick\'s low '
              'end (MINCHECK): the board idles its motors there, and a disarm follows'),
        Param('arm_method', 'auto', 'arming: sticks (MultiWii: throttle low + yaw right), aux '
              '(an AUX channel high), auto = sticks on MultiWii, aux on Betaflight',
              choices=('auto', 'sticks', 'aux')),
        Param('arm_aux_channel', 1, 'AUX channel (1-4) that arms with arm_method aux', min=1,
              max=4, why='AUX1 to AUX4, the channels SET_RAW_RC sends after the sticks'),
        Param('auto_arm', False, 'ask once to arm after the first connection, retrying for 30 s '
              'while the board refuses (for the simulated board; skips the throttle-setpoint '
              'check; never again after a disarm or a reconnect)'),
        Param('arm_timeout', 2.0, 'how long the board has to confirm an arm or a disarm', 's',
              min=0.2, max=10.0, why='from 0.2 s (a few MSP round trips) to 10 s'),
        Param('bench_test', False, 'drive motors from actuators/command via SET_MOTOR while '
              'disarmed (propellers off!)'),
        Param('multiwii_dynbalance', False, 'the MultiWii board runs a DYNBALANCE build '
              '(the only MultiWii build with SET_MOTOR)'),
        Param('push_gains_on_connect', False, 'write the <axis>.k* parameters to the board on '
              'connect instead of reading the board gains into them'),
        Param('gain_timeout', 0.5, 'shortest wait for SET_PID\'s acknowledgement and the PID '
              'read-back; longer when the measured replies are slower (3 × their 90th '
              'percentile, at most 5 s)', 's', min=0.05, max=5.0,
              why='from 50 ms (a few round trips) to 5 s, the longest wait it grows to'),
    ]
    for item in POLLABLE:
        hz = PLANS[m.MULTIWII]['default'].get(item, 0.0)
        specs.append(Param(f'poll.{item}', float(hz), f'{item} poll rate with plan custom', 'Hz',
                           min=0.0, max=1000.0, why=POLL))
    defaults = {'roll': (3.3, 0.03, 23.0), 'pitch': (3.3, 0.03, 23.0), 'yaw': (6.8, 0.045, 0.0),
                'level': (9.0, 0.01, 100.0)}
    for axis in gains_mod.AXES:
        for term, value in zip(gains_mod.TERMS, defaults[axis]):
            specs.append(Param(f'{axis}.{term}', value, f'board {axis} {term} in the GUI\'s units '
                               '(MultiWii: P8/10, I8/1000, D8; Betaflight: integers)', min=0.0,
                               max=255.0, why=BOARD_GAIN))
    for name, (field, lo, hi, why) in rates_mod.RANGES.items():
        specs.append(Param(rates_mod.PREFIX + name, rates_mod.DEFAULTS[name],
                           f'MultiWii board {field} as its configurator shows it (/100); '
                           'SET_RC_TUNING + read-back', min=lo, max=hi, why=why))
    return specs


class _InGroup:
    """The node, seen by a helper, with every timer it creates put in ``group``."""

    def __init__(self, node, group):
        self._node = node
        self._group = group

    def create_timer(self, period, callback, **kwargs):
        return self._node.create_timer(period, callback, callback_group=self._group, **kwargs)

    def __getattr__(self, name):
        return getattr(self._node, name)


class SerialBridge(Node):
    """The shell: parameters, topics, services, diagnostics around the link and the session."""

    def __init__(self):
        super().__init__('serial_bridge')
        self._ready = False
        self._mirroring = False
        self._mirrored = 0
        self.params = Parameters(self, _specs(), on_change=self._on_change,
                                 cross_check=self._cross_check)
        p = self.params
        intake = MutuallyExclusiveCallbackGroup()
        waits = MutuallyExclusiveCallbackGroup()
        self.pub_imu = self.create_publisher(Imu, 'imu/data_raw', SENSOR)
        self.pub_att = self.create_publisher(Vector3Stamped, 'board/attitude', SENSOR)
        self.pub_act = self.create_publisher(JointState, 'board/actuators', SENSOR)
        self.pub_bat = self.create_publisher(BatteryState, 'board/battery', RELIABLE)
        self.pub_raw = self.create_publisher(UInt8MultiArray, 'board/raw', RELIABLE)
        self.create_subscription(Vector3Stamped, 'setpoint/attitude', self._on_attitude_sp,
                                 RELIABLE, callback_group=intake)
        self.create_subscription(Float64, 'setpoint/throttle', self._on_throttle_sp, RELIABLE,
                                 callback_group=intake)
        self.create_subscription(JointState, 'actuators/command', self._on_actuators, SENSOR,
                                 callback_group=intake)
        self.create_service(SetBool, 'serial_bridge/arm', self._on_arm, callback_group=waits)
        self.create_service(Trigger, 'serial_bridge/save_eeprom', self._on_save,
                            callback_group=waits)
        self.n = {'setpoints_rejected': 0}
        self._raw = deque()
        self._imu_cov = self._imu_covariances()

        self.parser = StreamParser(p['max_payload'] or m.MAX_REPLY[m.BETAFLIGHT],
                                   p['parser_timeout'])
        self.session = BridgeSession(self._config(), self, self.parser,
                                     clock_start=time.monotonic())
        self.link = SerialLink(p['port'], session=self.session, baud=p['baud'],
                               read_timeout=p['read_timeout'], backoff_min=p['backoff_min'],
                               backoff_max=p['backoff_max'], parser=self.parser,
                               on_bytes=self._on_bytes, silence_reopen=p['silence_reopen'],
                               rt_priority=p['rt_priority'], on_scheduling=self._on_scheduling)
        self.session.send = self.link.send
        self.diag = Diagnostics(_InGroup(self, intake), hardware_id=p['port'], period=1.0)
        self.diag.add('link', self._diag_link)
        self.diag.add('protocol', self._diag_protocol)
        self.diag.add('telemetry', self._diag_telemetry)
        self.diag.add('control', self._diag_control)
        self.create_timer(0.05, self._publish_raw, callback_group=intake)
        self.create_timer(0.05, self._mirror_gains)  # default group: serialised with parameters
        self._ready = True
        self.link.start()
        self.get_logger().info(f'serial_bridge on {p["port"]} at {p["baud"]} baud, plan '
                               f'{p["plan"]}')

    def close(self):
        self.link.stop()

    def _config(self):
        p = self.params
        fields = Config.__dataclass_fields__
        cfg = Config(**{k: p[k] for k in fields if k not in ('custom', 'gains', 'rates')})
        cfg.custom = {item: p[f'poll.{item}'] for item in POLLABLE}
        cfg.gains = {n: p[n] for n in gains_mod.names()}
        cfg.rates = {n: p[n] for n in rates_mod.names()}
        return cfg

    # --- the session's sink (link thread) -------------------------------------------------
    def _stamp(self, mono):
        """A monotonic time of the link thread as a ROS time of this node's clock."""
        now = self.get_clock().now()
        return (now - Duration(nanoseconds=int(max(0.0, time.monotonic() - mono) * 1e9))
                ).to_msg()

    def _imu_covariances(self):
        ga = self.params['gyro_stddev'] ** 2
        aa = self.params['accel_stddev'] ** 2
        return ([ga, 0.0, 0.0, 0.0, ga, 0.0, 0.0, 0.0, ga],
                [aa, 0.0, 0.0, 0.0, aa, 0.0, 0.0, 0.0, aa])

    def imu(self, acc, gyro, stamp):
        msg = Imu()
        msg.header.stamp = self._stamp(stamp)
        msg.header.frame_id = self.params['frame_id']
        msg.orientation_covariance[0] = -1.0
        msg.angular_velocity_covariance, msg.linear_acceleration_covariance = self._imu_cov
        msg.linear_acceleration.x, msg.linear_acceleration.y, msg.linear_acceleration.z = acc
        msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = gyro
        self.pub_imu.publish(msg)

    def attitude(self, roll, pitch, yaw, stamp):
        out = Vector3Stamped()
        out.header.stamp = self._stamp(stamp)
        out.header.frame_id = 'base_link'
        out.vector.x, out.vector.y, out.vector.z = roll, pitch, yaw
        self.pub_att.publish(out)

    def actuators(self, motors, servos, stamp):
        ml = mr = sl = sr = math.nan
        if motors is not None and len(motors) >= 2:
            ml, mr = motors[0], motors[1]
        il, ir = self.params['servo_index_left'], self.params['servo_index_right']
        if servos is not None and max(il, ir) < len(servos):
            sl, sr = servos[il], servos[ir]
        msg = JointState()
        msg.header.stamp = self._stamp(stamp)
        msg.name = list(ACTUATOR_NAMES)
        msg.effort = [float(ml), float(mr), float(sl), float(sr)]
        self.pub_act.publish(msg)

    def battery(self, volts, amps, stamp):
        msg = BatteryState()
        msg.header.stamp = self._stamp(stamp)
        msg.voltage = volts
        msg.current = -amps  # discharging is negative (BatteryState)
        msg.charge = math.nan
        msg.capacity = math.nan
        msg.design_capacity = math.nan
        msg.percentage = math.nan
        msg.temperature = math.nan
        msg.power_supply_status = BatteryState.POWER_SUPPLY_STATUS_DISCHARGING
        msg.power_supply_health = BatteryState.POWER_SUPPLY_HEALTH_UNKNOWN
        msg.power_supply_technology = BatteryState.POWER_SUPPLY_TECHNOLOGY_UNKNOWN
        msg.present = msg.voltage > 0.5
        self.pub_bat.publish(msg)

    def log(self, level, text):
        # rclpy wants one severity per call site: two calls, not one with a chosen method
        if level == INFO:
            self.get_logger().info(text)
        else:
            self.get_logger().warning(text)

    def _on_scheduling(self, applied, text):
        if applied:
            self.get_logger().info(f'link thread: {text}')
        else:
            self.get_logger().warning(f'link thread: {text}')

    def _on_bytes(self, data, now):
        self._raw.append(data)

    # --- intake --------------------------------------------------------------------------
    def _on_attitude_sp(self, msg):
        v = (msg.vector.x, msg.vector.y)
        if not all(math.isfinite(x) for x in v):
            self.n['setpoints_rejected'] += 1
            return
        self.session.submit('attitude', v, time.monotonic())

    def _on_throttle_sp(self, msg):
        if not math.isfinite(msg.data):
            self.n['setpoints_rejected'] += 1
            return
        self.session.submit('throttle', msg.data, time.monotonic())

    def _on_actuators(self, msg):
        if not self.params['bench_test']:
            return
        values = dict(zip(msg.name, msg.effort))
        left, right = values.get('motor_left'), values.get('motor_right')
        if left is None or right is None or not (math.isfinite(left) and math.isfinite(right)):
            self.session.submit('motors_refused', 'actuators/command lacks finite '
                                                  'motor_left/motor_right')
            return
        pulses = [int(min(2000, max(1000, round(v)))) for v in (left, right)] + [1000] * 6
        self.session.submit('motors', pulses)

    def _publish_raw(self):
        chunks = []
        while self._raw:
            chunks.append(self._raw.popleft())
        if chunks:
            self.pub_raw.publish(UInt8MultiArray(data=b''.join(chunks)))

    # --- services (their own group: they wait for the link thread's answer) ----------------
    def _wait(self, future, seconds):
        try:
            return future.result(seconds)
        except FutureTimeout:
            return False, f'no answer from the link thread within {seconds:.1f} s'

    def _on_arm(self, req, resp):
        fut = Future()
        self.session.submit('arm', bool(req.data), fut, True)
        resp.success, resp.message = self._wait(fut, self.params['arm_timeout'] + 2.0)
        return resp

    def _on_save(self, req, resp):
        """EEPROM_WRITE: store the board's current settings (PIDs) permanently."""
        fut = Future()
        self.session.submit('save', fut)
        resp.success, resp.message = self._wait(fut, MAX_WAIT + 2.0)
        return resp

    # --- parameters (default group) --------------------------------------------------------
    def _cross_check(self, values):
        """A poll plan must fit the link; gain changes go to the board before they are
        accepted."""
        snap = self.session.snapshot if self._ready else None
        dialect = snap['dialect'] if snap else (m.MULTIWII if values['dialect'] == 'auto'
                                                else values['dialect'])
        reason = self._plan_reason(values, dialect)
        if reason or not self._ready or self._mirroring:
            return reason
        for kind, module in (('gains', gains_mod), ('rates', rates_mod)):
            changed = {n: values[n] for n in module.names()
                       if abs(values[n] - self.params[n]) > 1e-12}
            if not changed:
                continue
            if self.link.state != OPEN:
                # the session answers for an open port (it may be identifying the board); the
                # snapshot is up to SNAPSHOT_PERIOD old, too old to refuse a board just connected
                return f'board not connected: {kind} are read from the board on connect'
            reason = (gains_mod.reasons(changed, dialect) if module is gains_mod
                      else rates_mod.reasons(changed))
            if reason:
                return reason
            fut = Future()
            self.session.submit(kind, {n: values[n] for n in module.names()}, fut)
            ok, message = self._wait(fut, MAX_WAIT + 2.0)
            if not ok:
                return message
        return None

    @staticmethod
    def _plan_reason(values, dialect):
        """Why the poll plan in ``values`` does not fit the link, or None."""
        plan = values['plan']
        custom = {i: values[f'poll.{i}'] for i in POLLABLE}
        items = plan_items(plan, dialect, custom)
        reason = plan_refusal(items, dialect, values['baud'],
                              values['rc_rate'] if values['rc_override'] else 0.0)
        return f'poll plan {plan}: {reason}' if reason else None

    def _mirror_gains(self):
        """Put a PID table or an RC tuning read from the board into the gain or rate parameters
        (one atomic set)."""
        boards = [b for b in (self.session.board_gains, self.session.board_rates)
                  if b is not None and b[0] > self._mirrored]
        if not boards:
            return
        self._mirrored = max(b[0] for b in boards)
        changed = [Parameter(n, value=v) for _, values in boards for n, v in values.items()
                   if abs(self.params[n] - v) > 1e-9]
        if not changed:
            return
        self._mirroring = True
        try:
            result = self.set_parameters_atomically(changed)
        finally:
            self._mirroring = False
        if not result.successful:
            self.get_logger().warning(f'board gains not mirrored: {result.reason}')

    def _on_change(self, changed):
        self.session.submit('config', dict(changed))
        if {'frame_id', 'gyro_stddev', 'accel_stddev'} & set(changed):
            self._imu_cov = self._imu_covariances()

    # --- diagnostics (intake group; read the session's snapshot, never its state) ---------
    def _diag_link(self):
        lk = self.link
        snap = self.session.snapshot
        values = {'url': lk.url, 'state': lk.state, 'scheduling': lk.scheduling, **lk.n,
                  'last_error': lk.last_error,
                  'last_session_error': lk.last_session_error,
                  'last_reconnect_s': (f'{lk.last_reconnect_s:.3f}'
                                       if lk.last_reconnect_s is not None else '')}
        if lk.state != OPEN:
            return ERROR, f'{lk.state}: {lk.last_error or "not open"}', values
        last = snap['last_frame_time']
        if last is None or time.monotonic() - last > 1.0:
            return WARN, 'open, board silent', values
        return OK, 'open', values

    def _diag_protocol(self):
        snap = self.session.snapshot
        pc = snap['parser']
        values = {'state': snap['state'], 'board': snap['board'],
                  **{f'parser.{k}': v for k, v in pc.items()},
                  **{f'client.{k}': v for k, v in snap['client'].items()},
                  'poll_timeouts': snap['poll_timeouts'],
                  'last_decode_error': snap['last_decode_error'],
                  'rtt_min_ms': _ms(snap['rtt_min_s']), 'rtt_p90_ms': _ms(snap['rtt_p90_s'])}
        bad = pc['bad_checksum'] + pc['oversize'] + pc['timeouts']
        if snap['refusal']:
            values['refusal'] = snap['refusal']
            return ERROR, snap['refusal'], values
        if not snap['ready']:
            return ERROR if self.link.state != OPEN else WARN, snap['state'], values
        if bad or snap['client']['decode_errors']:
            return (WARN, f'{bad} corrupt frames, {snap["client"]["decode_errors"]} undecodable',
                    values)
        return OK, 'ready', values

    def _diag_telemetry(self):
        snap = self.session.snapshot
        rates, want = snap['rates'], snap['planned']
        values = {f'{k}_hz': f'{v:.1f}' for k, v in sorted(rates.items())}
        values.update({f'{k}_planned_hz': v for k, v in want.items() if v})
        unsupported = ', '.join(snap['unsupported'])
        values.update(plan=snap['plan'], budget=snap['budget'],
                      imu_scale=snap['imu_scale'], imu_scale_reason=snap['imu_scale_reason'],
                      imu_scale_check=snap['imu_scale_check'], unsupported=unsupported)
        if not snap['ready']:
            return STALE, 'no board', values
        problems = []
        if snap['plan_reason']:
            problems.append(f'plan beyond the board\'s pace: {snap["plan_reason"]}')
        if snap['imu_scale_ok'] is False:
            problems.append(snap['imu_scale_check'])
        low = [k for k, hz in want.items() if hz and rates.get(k, 0.0) < 0.5 * hz]
        if low:
            problems.append('below plan: ' + ', '.join(low))
        if problems:
            return WARN, '; '.join(problems), values
        if unsupported:
            return OK, f'at plan; not answered by this board, left out: {unsupported}', values
        return OK, 'at plan', values

    def _diag_control(self):
        snap = self.session.snapshot
        counts = snap['counts']
        values = {'arming': snap['arming'], 'armed': snap['board_armed'],
                  'arm_method': snap['arm_method'], 'arming_reason': snap['arming_reason'],
                  'arming_disable_flags': ', '.join(snap['flags']),
                  'rc_override': self.params['rc_override'], 'rc': str(snap['rc']),
                  'rc_gap_max_ms': _ms(snap['rc_gap_max_s']),
                  'rc_gap_last_s_ms': _ms(snap['rc_gap_last_s']),
                  'setpoint_age_s': f'{snap["setpoint_age_s"]:.2f}',
                  'bench_test': self.params['bench_test'], 'bench_last': snap['bench_last'],
                  'cycle_time_us': snap['cycle_time_us'] or '',
                  'i2c_errors': snap['i2c_errors'] if snap['i2c_errors'] is not None else '',
                  'last_gain': snap['last_gain'], **counts, **snap['arming_counts'], **self.n}
        if snap['arming_error']:
            return ERROR, f'disarm unconfirmed: {snap["arming_reason"]}', values
        if snap['arming'] == 'armed' and snap['setpoint_age_s'] > self.params['setpoint_timeout']:
            return WARN, 'armed with stale setpoints (disarming)', values
        if snap['flags']:
            return OK, f'{snap["arming"]}; board would refuse to arm: ' + \
                ', '.join(snap['flags']), values
        return OK, snap['arming'], values


def _ms(seconds):
    return '' if seconds is None else f'{1e3 * seconds:.1f}'


def main(args=None):
    """Spin the node on a multi-threaded executor (the arm and save services and gain changes
    wait for the board in their own threads); signals, shutdown and one-line errors as every
    node's (``bicopter_common.node_main.run_node``)."""
    run_node(SerialBridge, args, executor=lambda: MultiThreadedExecutor(num_threads=THREADS))


if __name__ == '__main__':
    main()
