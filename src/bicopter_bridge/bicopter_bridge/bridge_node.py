"""Node ``serial_bridge``: a MultiWii 2.4 or Betaflight flight board on the ROS graph over MSP.

The serial link (:mod:`.link`) and the MSP session (:mod:`.msp.client`) run on their own thread;
telemetry is published from that thread as it arrives, so the executor never waits on the port.

Publishes ``imu/data_raw`` (sensor_msgs/Imu, REP-145 raw, ``frame_id`` imu_link, SI, FLU axes of
the board), ``board/attitude`` (Vector3Stamped, rad, FLU signs), ``board/actuators``
(JointState, effort = µs), ``board/battery`` (BatteryState from ANALOG), ``board/raw``
(UInt8MultiArray, the bytes as read) and ``/diagnostics``. Subscribes ``setpoint/attitude``,
``setpoint/throttle`` (→ SET_RAW_RC with keep-alive) and, in bench-test mode only,
``actuators/command`` (→ SET_MOTOR). Services ``serial_bridge/arm`` (std_srvs/SetBool) and
``serial_bridge/save_eeprom`` (std_srvs/Trigger). Board PID gains are the parameters
``<axis>.kp|ki|kd`` in the GUI's units; setting one sends SET_PID and reads PID back before the
set is accepted (the executor waits up to ``gain_timeout`` for that round trip).
"""

import math
import threading
import time

from geometry_msgs.msg import Vector3Stamped
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import BatteryState, Imu, JointState
from std_msgs.msg import Float64, UInt8MultiArray
from std_srvs.srv import SetBool, Trigger

from bicopter_common.diagnostics import ERROR, OK, STALE, WARN, Diagnostics
from bicopter_common.node_main import run_node
from bicopter_common.params import Param, Parameters
from bicopter_common.qos import RELIABLE, SENSOR

from .link import OPEN, SerialLink
from .msp import gains as gains_mod
from .msp import messages as m
from .msp import units
from .msp.client import READY, BoardClient, MspRefused, MspTimeout
from .msp.parser import StreamParser
from .msp.plan import PLANS, POLLABLE, budget, plan_refusal
from .msp.rc import MINCHECK, RcMapper, check_order
from .msp.safety import bench_refusal

ACTUATOR_NAMES = ('motor_left', 'motor_right', 'servo_left', 'servo_right')

# MPU6050 at MultiWii's registers (DLPF off, 256/260 Hz): datasheet noise density × √bandwidth,
# plus the quantisation of MultiWii's reported units (LSB/√12).
_GYRO_STD = math.hypot(0.005 * math.sqrt(256.0), 1.0 / units.MULTIWII_GYRO_PER_DPS / math.sqrt(12)
                       ) * units.DEG
_ACC_STD = math.hypot(400e-6 * math.sqrt(260.0), 1.0 / units.MULTIWII_ACC_PER_G / math.sqrt(12)
                      ) * units.G


def _specs():
    specs = [
        Param('port', 'socket://127.0.0.1:5762', 'pyserial URL of the board: a device path '
              '(/dev/ttyUSB0, a pty), socket://127.0.0.1:PORT or rfc2217://HOST:PORT',
              read_only=True),
        Param('baud', 115200, 'serial baud rate', 'bit/s', min=1200, max=4000000,
              read_only=True),
        Param('dialect', 'auto', 'firmware dialect; auto asks IDENT and API_VERSION',
              choices=('auto',) + m.DIALECTS, read_only=True),
        Param('plan', 'default', 'telemetry poll plan (docs/bridge.md); custom uses poll.*',
              choices=tuple(PLANS) + ('custom',)),
        Param('reply_timeout', 0.1, 'a poll without reply after this long is counted lost', 's',
              min=0.005, max=5.0),
        Param('max_in_flight', 4, 'requests awaiting replies at once (MultiWii buffers 64 '
              'bytes of input)', min=1, max=16),
        Param('parser_timeout', 0.05, 'inter-byte timeout dropping a half-received frame', 's',
              min=0.001, max=5.0),
        Param('read_timeout', 0.005, 'serial read timeout of the I/O thread', 's', min=0.001,
              max=0.5, read_only=True),
        Param('backoff_min', 0.05, 'first reconnect delay', 's', min=0.001, max=10.0,
              read_only=True),
        Param('backoff_max', 0.5, 'longest reconnect delay', 's', min=0.01, max=60.0,
              read_only=True),
        Param('silence_reopen', 0.0, 'reopen the port after this long without a byte (0 = '
              'never; reopening resets an Arduino board through DTR)', 's', min=0.0, max=600.0,
              read_only=True),
        Param('max_payload', 1024, 'longest payload the parser accepts', 'bytes', min=64,
              max=65535, read_only=True),
        Param('frame_id', 'imu_link', 'frame of imu/data_raw', read_only=True),
        Param('acc_per_g', 0.0, 'RAW_IMU accelerometer units per g (0 = by dialect/version)',
              min=0.0, max=100000.0),
        Param('gyro_per_dps', 0.0, 'RAW_IMU gyro units per °/s (0 = by dialect)', min=0.0,
              max=1000.0),
        Param('gyro_stddev', _GYRO_STD, 'gyro noise for the covariance', 'rad/s', min=0.0,
              max=10.0),
        Param('accel_stddev', _ACC_STD, 'accelerometer noise for the covariance', 'm/s²',
              min=0.0, max=100.0),
        Param('servo_index_left', 4, 'SERVO slot of the left tilt servo (MultiWii BI: 4)',
              min=0, max=7),
        Param('servo_index_right', 5, 'SERVO slot of the right tilt servo (MultiWii BI: 5)',
              min=0, max=7),
        Param('rc_override', True, 'send SET_RAW_RC (setpoints, arming) to the board'),
        Param('rc_rate', 25.0, 'SET_RAW_RC keep-alive rate (MultiWii drops the override after '
              '~0.1 s)', 'Hz', min=1.0, max=200.0),
        Param('deg_per_us', 0.2, 'board angle target per µs of stick (MultiWii angle mode with '
              'RC rate 1.0, expo 0: 0.2)', '°/µs', min=0.001, max=10.0),
        Param('channel_order', '', "SET_RAW_RC channel order (rcmap), '' = dialect default "
              '(MultiWii AERT1234, Betaflight AETR1234)',
              check=lambda v: None if v == '' else check_order(v)),
        Param('setpoint_timeout', 1.0, 'setpoints older than this are replaced by level and '
              'failsafe_throttle', 's', min=0.05, max=60.0),
        Param('failsafe_throttle', 1000.0, 'throttle sent when setpoints are stale', 'µs',
              min=1000.0, max=2000.0),
        Param('arm_method', 'auto', 'arming: sticks (MultiWii: throttle low + yaw right), aux '
              '(an AUX channel high), auto = sticks on MultiWii, aux on Betaflight',
              choices=('auto', 'sticks', 'aux')),
        Param('arm_aux_channel', 1, 'AUX channel (1-4) that arms with arm_method aux', min=1,
              max=4),
        Param('auto_arm', False, 'arm once the board is identified and the gyro calibrated '
              '(for the simulated board; skips the throttle-setpoint check)'),
        Param('arm_timeout', 2.0, 'how long to wait for the board to report armed', 's',
              min=0.2, max=10.0),
        Param('bench_test', False, 'drive motors from actuators/command via SET_MOTOR while '
              'disarmed (propellers off!)'),
        Param('multiwii_dynbalance', False, 'the MultiWii board runs a DYNBALANCE build '
              '(the only MultiWii build with SET_MOTOR)'),
        Param('push_gains_on_connect', False, 'write the <axis>.k* parameters to the board on '
              'connect instead of reading the board gains into them'),
        Param('gain_timeout', 0.5, 'wait for SET_PID + PID read-back', 's', min=0.05, max=5.0),
    ]
    for item, hz in PLANS['default'].items():
        specs.append(Param(f'poll.{item}', float(hz), f'{item} poll rate with plan custom', 'Hz',
                           min=0.0, max=1000.0))
    for item in POLLABLE:
        if item not in PLANS['default']:
            specs.append(Param(f'poll.{item}', 0.0, f'{item} poll rate with plan custom', 'Hz',
                               min=0.0, max=1000.0))
    defaults = {'roll': (3.3, 0.03, 23.0), 'pitch': (3.3, 0.03, 23.0), 'yaw': (6.8, 0.045, 0.0),
                'level': (9.0, 0.01, 100.0)}
    for axis in gains_mod.AXES:
        for term, value in zip(gains_mod.TERMS, defaults[axis]):
            specs.append(Param(f'{axis}.{term}', value, f'board {axis} {term} in the GUI\'s units '
                               '(MultiWii: P8/10, I8/1000, D8; Betaflight: integers)', min=0.0,
                               max=255.0))
    return specs


class _Rates:
    """Counts of telemetry messages, turned into rates at each diagnostics update."""

    def __init__(self):
        self.counts = {}
        self.rates = {}
        self._t = time.monotonic()
        self._last = {}

    def add(self, name):
        self.counts[name] = self.counts.get(name, 0) + 1

    def update(self):
        now = time.monotonic()
        dt = now - self._t
        if dt > 0:
            self.rates = {k: (v - self._last.get(k, 0)) / dt for k, v in self.counts.items()}
        self._last = dict(self.counts)
        self._t = now
        return self.rates


class SerialBridge(Node):
    """The shell: parameters, topics, services, diagnostics around the link and the session."""

    def __init__(self):
        super().__init__('serial_bridge')
        self._ready = False
        self._lock = threading.Lock()
        self.params = Parameters(self, _specs(), on_change=self._on_change,
                                 cross_check=self._cross_check)
        p = self.params
        self.pub_imu = self.create_publisher(Imu, 'imu/data_raw', SENSOR)
        self.pub_att = self.create_publisher(Vector3Stamped, 'board/attitude', SENSOR)
        self.pub_act = self.create_publisher(JointState, 'board/actuators', SENSOR)
        self.pub_bat = self.create_publisher(BatteryState, 'board/battery', RELIABLE)
        self.pub_raw = self.create_publisher(UInt8MultiArray, 'board/raw', RELIABLE)
        self.create_subscription(Vector3Stamped, 'setpoint/attitude', self._on_attitude_sp,
                                 RELIABLE)
        self.create_subscription(Float64, 'setpoint/throttle', self._on_throttle_sp, RELIABLE)
        self.create_subscription(JointState, 'actuators/command', self._on_actuators, SENSOR)
        self.create_service(SetBool, 'serial_bridge/arm', self._on_arm)
        self.create_service(Trigger, 'serial_bridge/save_eeprom', self._on_save)

        self.rates = _Rates()
        self._motor = None
        self._servo = None
        self._status = None
        self._imu_scale = None
        self._sp_att = None
        self._sp_thr = None
        self._sp_time = None
        self._arming = None  # RC channels while an arm/disarm stick command is held
        self._want_armed = False  # aux arming: the AUX channel is held high while True
        self._bench_last = None
        self.n = {'setpoints_rejected': 0, 'bench_commands': 0, 'bench_refused': 0,
                  'gain_sets': 0, 'gain_refusals': 0}
        self._pending_gains = None
        self._raw = bytearray()

        self.client = BoardClient(self._send, dialect=p['dialect'], rates=self._plan_rates(),
                                  rc_hz=p['rc_rate'], reply_timeout=p['reply_timeout'],
                                  max_in_flight=p['max_in_flight'], listener=self)
        self.link = SerialLink(p['port'], session=self, baud=p['baud'],
                               read_timeout=p['read_timeout'], backoff_min=p['backoff_min'],
                               backoff_max=p['backoff_max'],
                               parser=StreamParser(p['max_payload'], p['parser_timeout']),
                               on_bytes=self._on_bytes, silence_reopen=p['silence_reopen'])
        self.diag = Diagnostics(self, hardware_id=p['port'], period=1.0)
        self.diag.add('link', self._diag_link)
        self.diag.add('protocol', self._diag_protocol)
        self.diag.add('telemetry', self._diag_telemetry)
        self.diag.add('control', self._diag_control)
        self.create_timer(0.05, self._housekeeping)
        self._ready = True
        self.link.start()
        self.get_logger().info(f'serial_bridge on {p["port"]} at {p["baud"]} baud, plan '
                               f'{p["plan"]}: {self._budget_line()}')

    def close(self):
        self.link.stop()

    # --- session callbacks on the I/O thread ---------------------------------------------
    def _send(self, data):
        self.link.send(data)

    def on_connect(self, now):
        self.client.on_connect(now)

    def on_disconnect(self, now):
        self.client.on_disconnect(now)
        self._status = None

    def on_frames(self, frames, now):
        self.client.on_frames(frames, now)

    def tick(self, now):
        self._update_rc(now)
        self.client.tick(now)

    def on_state(self, state, info):
        if state == READY:
            self._imu_scale = units.imu_scale(info.dialect,
                                              info.api.version if info.api else None,
                                              self.params['acc_per_g'],
                                              self.params['gyro_per_dps'])
            self.client.rc_hz = self.params['rc_rate']
            self.get_logger().info(f'board: {info.describe()}')
            if self.params['push_gains_on_connect']:
                self._push_gains_async()
            if self.params['auto_arm']:
                threading.Thread(target=self._auto_arm, daemon=True).start()

    def _on_bytes(self, data, now):
        with self._lock:
            self._raw += data

    def on_message(self, msg, now):
        stamp = self.get_clock().now().to_msg()
        if isinstance(msg, m.RawImu):
            self._publish_imu(msg, stamp)
        elif isinstance(msg, m.Attitude):
            r, pch, y = units.attitude_to_flu(msg)
            out = Vector3Stamped()
            out.header.stamp = stamp
            out.header.frame_id = 'base_link'
            out.vector.x, out.vector.y, out.vector.z = r, pch, y
            self.pub_att.publish(out)
            self.rates.add('attitude')
        elif isinstance(msg, m.Motor):
            self._motor = msg.values
            self._publish_actuators(stamp)
            self.rates.add('motor')
        elif isinstance(msg, m.Servo):
            self._servo = msg.values
            self.rates.add('servo')
            if not self._polled('motor'):
                self._publish_actuators(stamp)
        elif isinstance(msg, m.Analog):
            self._publish_battery(msg, stamp)
            self.rates.add('analog')
        elif isinstance(msg, m.Status):
            self._status = msg
            self.rates.add('status')
        elif isinstance(msg, m.Pid):
            self.rates.add('pid')
            if not self.params['push_gains_on_connect']:
                with self._lock:
                    self._pending_gains = msg
        else:
            self.rates.add(type(msg).__name__.lower())

    def _publish_imu(self, raw, stamp):
        if self._imu_scale is None:
            return
        acc, gyro = units.imu_to_flu(raw, self._imu_scale)
        msg = Imu()
        msg.header.stamp = stamp
        msg.header.frame_id = self.params['frame_id']
        msg.orientation_covariance[0] = -1.0
        msg.linear_acceleration.x, msg.linear_acceleration.y, msg.linear_acceleration.z = acc
        msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = gyro
        ga = self.params['gyro_stddev'] ** 2
        aa = self.params['accel_stddev'] ** 2
        for i in (0, 4, 8):
            msg.angular_velocity_covariance[i] = ga
            msg.linear_acceleration_covariance[i] = aa
        self.pub_imu.publish(msg)
        self.rates.add('raw_imu')

    def _publish_actuators(self, stamp):
        motor = self._motor or (float('nan'),) * 2
        servo = self._servo
        sl = sr = float('nan')
        if servo is not None:
            il, ir = self.params['servo_index_left'], self.params['servo_index_right']
            if max(il, ir) < len(servo):
                sl, sr = servo[il], servo[ir]
        msg = JointState()
        msg.header.stamp = stamp
        msg.name = list(ACTUATOR_NAMES)
        msg.effort = [float(motor[0]), float(motor[1]), float(sl), float(sr)]
        self.pub_act.publish(msg)

    def _publish_battery(self, analog, stamp):
        msg = BatteryState()
        msg.header.stamp = stamp
        msg.voltage = units.battery_volts(analog, self.client.dialect)
        msg.current = -units.battery_amps(analog)  # discharging is negative (BatteryState)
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

    # --- RC: setpoints, arming ------------------------------------------------------------
    def _mapper(self):
        return RcMapper(self.client.dialect, self.params['deg_per_us'],
                        self.params['channel_order'])

    def _arm_method(self):
        method = self.params['arm_method']
        if method == 'auto':
            return 'aux' if self.client.dialect == m.BETAFLIGHT else 'sticks'
        return method

    def _armed(self):
        return self._status is not None and self._status.armed()

    def _update_rc(self, now):
        if not self.params['rc_override'] or self.client.state != READY:
            if self.client.rc is not None:
                self.client.set_rc(None)
            return
        mapper = self._mapper()
        if self._arming is not None:
            self.client.set_rc(self._arming)
            return
        aux = [1000, 1000, 1000, 1000]
        if self._arm_method() == 'aux' and self._want_armed:
            aux[self.params['arm_aux_channel'] - 1] = 1900
        with self._lock:
            att, thr, t = self._sp_att, self._sp_thr, self._sp_time
        stale = t is None or time.monotonic() - t > self.params['setpoint_timeout']
        if stale:
            channels = mapper.setpoint(0.0, 0.0, self.params['failsafe_throttle'], aux)
        else:
            roll, pitch = att if att is not None else (0.0, 0.0)
            channels = mapper.setpoint(roll, pitch, thr if thr is not None else 1000.0, aux)
        self.client.set_rc(channels)

    def _on_attitude_sp(self, msg):
        v = (msg.vector.x, msg.vector.y)
        if not all(math.isfinite(x) for x in v):
            self.n['setpoints_rejected'] += 1
            return
        with self._lock:
            self._sp_att = v
            self._sp_time = time.monotonic()

    def _on_throttle_sp(self, msg):
        if not math.isfinite(msg.data):
            self.n['setpoints_rejected'] += 1
            return
        with self._lock:
            self._sp_thr = msg.data
            self._sp_time = time.monotonic()

    def _on_arm(self, req, resp):
        resp.success, resp.message = self._arm(bool(req.data))
        return resp

    def _auto_arm(self):
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline and self.client.state == READY:
            ok, message = self._arm(True, check_throttle=False)
            if ok:
                self.get_logger().info(f'auto_arm: {message}')
                return
            time.sleep(0.5)  # MultiWii refuses while it calibrates the gyro after power-up
        self.get_logger().warning('auto_arm: the board did not arm within 30 s')

    def _arm(self, arm, check_throttle=True):
        if self.client.state != READY:
            return False, 'board not connected'
        if not self.params['rc_override']:
            return False, 'rc_override is off: the board is armed from its own receiver'
        if (check_throttle and arm and self._sp_thr is not None and self._sp_thr > MINCHECK):
            return False, f'throttle setpoint {self._sp_thr:.0f} µs is not low (≤ {MINCHECK})'
        method = self._arm_method()
        self._want_armed = arm
        if method == 'sticks':
            mapper = self._mapper()
            self._arming = mapper.arm_sticks() if arm else mapper.disarm_sticks()
        deadline = time.monotonic() + self.params['arm_timeout']
        ok = False
        while time.monotonic() < deadline:
            try:
                f = self.client.transact(m.STATUS, timeout=0.2).result(0.5)
                self._status = m.Status.from_payload(f.payload)
            except (MspTimeout, MspRefused, ConnectionError, TimeoutError, m.PayloadError):
                pass
            if self._armed() == arm:
                ok = True
                break
            time.sleep(0.05)
        self._arming = None
        word = 'armed' if arm else 'disarmed'
        if ok:
            return True, f'board {word} ({method})'
        self._want_armed = not arm if self._status is not None else False
        return False, (f'board did not report {word} within {self.params["arm_timeout"]:.1f} s '
                       f'({method}; MultiWii refuses to arm while calibrating or tilted)')

    def _on_save(self, req, resp):
        """EEPROM_WRITE: store the board's current settings (PIDs) permanently."""
        if self.client.state != READY:
            resp.success, resp.message = False, 'board not connected'
            return resp
        if self._armed():
            resp.success, resp.message = False, 'board is armed (EEPROM writes stall its loop)'
            return resp
        try:
            self.client.transact(m.EepromWrite(), timeout=0.3).result(1.0)
            resp.success, resp.message = True, 'EEPROM_WRITE acknowledged'
        except (MspTimeout, TimeoutError):
            resp.success = True
            resp.message = ('EEPROM_WRITE sent; the board sent no acknowledgement '
                            '(MultiWii builds without acks)')
        except (MspRefused, ConnectionError) as exc:
            resp.success, resp.message = False, f'EEPROM_WRITE failed: {exc}'
        return resp

    # --- bench test ------------------------------------------------------------------------
    def _bench_allowed(self):
        return bench_refusal(self.params['bench_test'], self.client.state == READY,
                             self._status, self.client.dialect,
                             self.params['multiwii_dynbalance'])

    def _on_actuators(self, msg):
        if not self.params['bench_test']:
            return
        reason = self._bench_allowed()
        if reason:
            self.n['bench_refused'] += 1
            self._bench_last = reason
            return
        values = dict(zip(msg.name, msg.effort))
        try:
            left = values['motor_left']
            right = values['motor_right']
        except KeyError:
            self.n['bench_refused'] += 1
            self._bench_last = 'actuators/command lacks motor_left/motor_right'
            return
        if not (math.isfinite(left) and math.isfinite(right)):
            self.n['bench_refused'] += 1
            self._bench_last = 'non-finite motor command'
            return
        pulses = [int(min(2000, max(1000, round(v)))) for v in (left, right)] + [1000] * 6
        self.client.transact(m.SetMotor(tuple(pulses)), expect=False)
        self.n['bench_commands'] += 1
        self._bench_last = f'motors {pulses[0]} / {pulses[1]} µs'

    # --- gains -------------------------------------------------------------------------
    def _board_table(self, values):
        """The PID table with ``values``' gains, or a reason."""
        pid = self.client.pid
        if pid is None:
            return None, 'board PID table not read yet'
        dialect = self.client.dialect
        for axis in gains_mod.AXES:
            if axis not in m.PID_AXES[dialect]:
                continue
            row = []
            for term in gains_mod.TERMS:
                name = f'{axis}.{term}'
                n, reason = gains_mod.to_board(values[name], term, dialect)
                if reason:
                    return None, f'{name}: {reason}'
                row.append(n)
            pid = pid.with_axis(axis, row, dialect)
        return pid, None

    def _gain_values(self, pid):
        dialect = self.client.dialect
        out = {}
        for axis in gains_mod.AXES:
            if axis in m.PID_AXES[dialect]:
                for term, n in zip(gains_mod.TERMS, pid.axis(axis, dialect)):
                    out[f'{axis}.{term}'] = gains_mod.from_board(n, term, dialect)
        return out

    def _cross_check(self, values):
        """A poll plan must fit the link; gain changes go to the board before they are
        accepted."""
        reason = self._plan_reason(values)
        if reason or not self._ready:
            return reason
        names = [f'{a}.{t}' for a in gains_mod.AXES for t in gains_mod.TERMS]
        if all(abs(values[n] - self.params[n]) < 1e-12 for n in names):
            return None
        board = self._gain_values(self.client.pid) if self.client.pid else None
        if board is not None and all(abs(values[n] - board.get(n, values[n])) < 1e-9
                                     for n in names):
            return None  # mirroring what the board already holds
        if self.client.state != READY:
            return 'board not connected: gains are read from the board on connect'
        return self._write_gains(values)

    @staticmethod
    def _plan_reason(values):
        """Why the poll plan in ``values`` does not fit the link, or None."""
        plan = values['plan']
        items = ({i: values[f'poll.{i}'] for i in POLLABLE} if plan == 'custom'
                 else PLANS[plan])
        reason = plan_refusal(items, values['baud'],
                              values['rc_rate'] if values['rc_override'] else 0.0)
        return f'poll plan {plan}: {reason}' if reason else None

    def _write_gains(self, values):
        """SET_PID then PID read-back; a reason on failure, None when the board holds them."""
        table, reason = self._board_table(values)
        if reason:
            self.n['gain_refusals'] += 1
            return reason
        dialect = self.client.dialect
        timeout = self.params['gain_timeout']
        self.client.transact(m.SetPid(table.gains), expect=False)
        try:
            f = self.client.transact(m.PID, timeout=timeout).result(timeout + 0.5)
            back = m.Pid.from_payload(f.payload, dialect)
        except (MspTimeout, TimeoutError):
            self.n['gain_refusals'] += 1
            return 'no PID read-back from the board'
        except (MspRefused, ConnectionError, m.PayloadError) as exc:
            self.n['gain_refusals'] += 1
            return f'board refused: {exc}'
        if back.gains != table.gains:
            self.n['gain_refusals'] += 1
            return f'board kept different gains: read back {back.gains[:3]}'
        self.n['gain_sets'] += 1
        self.client.pid = back
        return None

    def _push_gains_async(self):
        values = {n: self.params[n] for n in self.params.values if n.split('.')[-1] in
                  gains_mod.TERMS}

        def push():
            deadline = time.monotonic() + 3.0
            while self.client.pid is None and time.monotonic() < deadline:
                time.sleep(0.02)
            reason = self._write_gains(values)
            if reason:
                self.get_logger().warning(f'gains not written on connect: {reason}')
            else:
                self.get_logger().info('gains written to the board (RAM until save_eeprom)')

        threading.Thread(target=push, daemon=True).start()

    def _housekeeping(self):
        """Executor side, every 50 ms: publish the bytes read since last time on board/raw;
        mirror a PID table read from the board into the gain parameters."""
        with self._lock:
            raw, self._raw = self._raw, bytearray()
            pid, self._pending_gains = self._pending_gains, None
        if raw:
            self.pub_raw.publish(UInt8MultiArray(data=bytes(raw)))
        if pid is None:
            return
        values = self._gain_values(pid)
        changed = [Parameter(n, value=v) for n, v in values.items()
                   if abs(self.params[n] - v) > 1e-9]
        if changed:
            result = self.set_parameters_atomically(changed)  # one check of the whole table
            if not result.successful:
                self.get_logger().warning(f'board gains not mirrored: {result.reason}')

    def _on_change(self, changed):
        if 'plan' in changed or any(k.startswith('poll.') for k in changed):
            self.client.set_rates(self._plan_rates())
            self.get_logger().info(f'poll plan {self.params["plan"]}: {self._budget_line()}')
        if 'rc_rate' in changed:
            self.client.rc_hz = changed['rc_rate']
        if 'reply_timeout' in changed:
            self.client.poller.reply_timeout = changed['reply_timeout']
        if 'max_in_flight' in changed:
            self.client.poller.max_in_flight = changed['max_in_flight']
        if 'parser_timeout' in changed:
            self.link.parser.timeout = changed['parser_timeout']
        if self._imu_scale is not None and ({'acc_per_g', 'gyro_per_dps'} & set(changed)):
            info = self.client.info
            self._imu_scale = units.imu_scale(info.dialect, info.api.version if info.api else None,
                                              self.params['acc_per_g'],
                                              self.params['gyro_per_dps'])

    # --- plan ------------------------------------------------------------------------------
    def _plan_items(self):
        plan = self.params['plan']
        if plan == 'custom':
            return {item: self.params[f'poll.{item}'] for item in POLLABLE}
        return dict(PLANS[plan])

    def _plan_rates(self):
        return {POLLABLE[item]: hz for item, hz in self._plan_items().items() if hz > 0}

    def _polled(self, item):
        return self._plan_items().get(item, 0) > 0

    def _budget_line(self):
        b = budget(self._plan_items(), self.client.dialect if hasattr(self, 'client') else
                   m.MULTIWII, self.params['baud'],
                   self.params['rc_rate'] if self.params['rc_override'] else 0)
        return (f'{b["down"]:.0f} B/s from the board, {b["up"]:.0f} B/s to it, '
                f'{100 * b["load"]:.0f}% of {b["capacity"]:.0f} B/s, {b["frames"]:.0f} frames/s')

    # --- diagnostics ---------------------------------------------------------------------
    def _diag_link(self):
        lk = self.link
        values = {'url': lk.url, 'state': lk.state, **lk.n, 'last_error': lk.last_error,
                  'last_session_error': lk.last_session_error,
                  'last_reconnect_s': (f'{lk.last_reconnect_s:.3f}'
                                       if lk.last_reconnect_s is not None else '')}
        if lk.state != OPEN:
            return ERROR, f'{lk.state}: {lk.last_error or "not open"}', values
        last = self.client.last_frame_time
        if last is None or time.monotonic() - last > 1.0:
            return WARN, 'open, board silent', values
        return OK, 'open', values

    def _diag_protocol(self):
        c = self.client
        values = {'state': c.state, 'board': c.info.describe() if c.info else '',
                  **{f'parser.{k}': v for k, v in self.link.parser.counts().items()},
                  **{f'client.{k}': v for k, v in c.n.items()},
                  'poll_timeouts': sum(c.poller.timeouts.values()),
                  'last_decode_error': c.last_decode_error}
        pc = self.link.parser.counts()
        bad = pc['bad_checksum'] + pc['oversize'] + pc['timeouts']
        if c.state != READY:
            return ERROR if self.link.state != OPEN else WARN, c.state, values
        if bad or c.n['decode_errors']:
            return WARN, f'{bad} corrupt frames, {c.n["decode_errors"]} undecodable', values
        return OK, 'ready', values

    def _diag_telemetry(self):
        rates = self.rates.update()
        want = self._plan_items()
        values = {f'{k}_hz': f'{v:.1f}' for k, v in sorted(rates.items())}
        values.update({f'{k}_planned_hz': v for k, v in want.items() if v})
        values['plan'] = self.params['plan']
        values['budget'] = self._budget_line()
        if self.client.state != READY:
            return STALE, 'no board', values
        low = [k for k, hz in want.items() if hz and rates.get(k, 0.0) < 0.5 * hz]
        if low:
            return WARN, 'below plan: ' + ', '.join(low), values
        return OK, 'at plan', values

    def _diag_control(self):
        with self._lock:
            t = self._sp_time
        age = time.monotonic() - t if t is not None else math.inf
        values = {'armed': self._armed(), 'arm_method': self._arm_method(),
                  'rc_override': self.params['rc_override'],
                  'rc': str(self.client.rc), 'setpoint_age_s': f'{age:.2f}',
                  'bench_test': self.params['bench_test'], 'bench_last': self._bench_last or '',
                  'cycle_time_us': self._status.cycle_time if self._status else '',
                  'i2c_errors': self._status.i2c_errors if self._status else '', **self.n}
        if self._armed() and age > self.params['setpoint_timeout']:
            return WARN, 'armed with stale setpoints (failsafe throttle)', values
        return OK, 'armed' if self._armed() else 'disarmed', values



def main(args=None):
    run_node(SerialBridge, args)


if __name__ == '__main__':
    main()
