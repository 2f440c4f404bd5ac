"""MultiWii 2.4 (``#define BI``) firmware loop on a simulated bicopter, ROS-free and I/O-free.

One :meth:`MultiWiiFirmware.step` is one ``LOOP_TIME`` of 2800 µs: the simulated MPU6050 is read
(:class:`bicopter_sim.simulated_bicopter.SimulatedBicopter`) as register counts
(``Mpu6050.to_counts``) and shifted as MultiWii's driver does (acc >> 3 = 512 per g, gyro >> 2 =
4.1 per °/s, MultiWii's axes, the layout of ``bicopter_estimation.multiwii``), gyro calibration
subtracted; every 20 ms the RC is processed (``computeRC`` with the MSP override
``rcSerial``/``rcSerialCount``, stick arming and disarming, ``rcCommand`` with RC rate/expo and
the throttle curve); then MultiWii's estimator (``bicopter_estimation.multiwii.MultiWiiIMU``),
angle-mode PID (``bicopter_control.pid.MultiWiiAnglePid``) and BI mixer
(``bicopter_control.mixer.mix_multiwii_int``) produce the motor and servo pulses applied to the
plant during the next loop. Only the composition is here; the algorithms are those cores.

Simplifications, stated: the gyro is read once per loop (MultiWii reads it twice when an
accelerometer is present and averages); there is no receiver, so when the MSP override lapses the
sticks read centred with throttle at 1000 µs; angle mode is always on (as with the ANGLE box
permanently active); no barometer, magnetometer or GPS.
"""

import json
from pathlib import Path

from bicopter_control.mixer import MULTIWII_DIRECTIONS, mix_multiwii_int
from bicopter_control.pid import MultiWiiAnglePid, MultiWiiGains
from bicopter_estimation.multiwii import MultiWiiIMU

from .msp.messages import PID_AXES, MULTIWII
from .msp.rc import MAXCHECK, MINCHECK

LOOP_TIME_US = 2800
RC_PERIOD_US = 20000
MINCOMMAND = 1000
MIDRC = 1500

#: MultiWii 2.4 ``LoadDefaults`` PID table (P8, I8, D8), rows as :data:`PID_AXES`.
DEFAULT_PID = ((33, 30, 23), (33, 30, 23), (68, 45, 0), (64, 25, 24), (11, 0, 0), (20, 8, 45),
               (14, 20, 80), (90, 10, 100), (40, 0, 0), (0, 0, 0))

BOXARM = 0
BOXANGLE = 1
#: IDENT capability bits: DYNBAL << 2.
CAP_DYNBAL = 1 << 2

_LO, _CE, _HI = 1, 3, 2


def _stick(v):
    """MultiWii's two stick bits of one channel: LO ≤ MINCHECK, HI ≥ MAXCHECK, else centre."""
    return (0x2 if v > MINCHECK else 0) | (0x1 if v < MAXCHECK else 0)


class MultiWiiFirmware:
    """The board: state in MultiWii's units, stepped once per loop.

    ``sim``: a ``SimulatedBicopter`` (its ``imu_period`` should be 0.0028 s). ``dynbalance``:
    behave as a DYNBALANCE build (SET_MOTOR drives the motors, no flight mixer, no arming).
    ``arm_aux``: AUX channel 1–4 that arms (BOXARM), 0 for stick arming only. ``rc_rate8``,
    ``rc_expo8``: roll/pitch stick curve (100/0 = linear, 1 µs of stick → 1 unit of rcCommand;
    MultiWii's default is 90/65). ``eeprom``: JSON file holding the PID table across restarts.
    ``vbat``: battery in 0.1 V reported by ANALOG.
    """

    def __init__(self, sim, dynbalance=False, arm_aux=0, rc_rate8=100, rc_expo8=0,
                 minthrottle=1150, maxthrottle=1850, eeprom=None, vbat=111,
                 gyro_calibration_loops=512):
        cfg = sim.imu.config
        if cfg.accel_afs_sel != 2 or cfg.gyro_fs_sel != 3:
            raise ValueError('the board\'s MPU6050 must run at MultiWii\'s registers '
                             '(gyro ±2000 °/s, accelerometer ±8 g)')
        self.sim = sim
        self.dynbalance = bool(dynbalance)
        self.arm_aux = int(arm_aux)
        self.minthrottle = int(minthrottle)
        self.maxthrottle = int(maxthrottle)
        self.rc_rate8 = int(rc_rate8)
        self.rc_expo8 = int(rc_expo8)
        self.eeprom_path = Path(eeprom) if eeprom else None
        self.vbat = int(vbat)
        self.amperage = 0
        self.capability = CAP_DYNBAL if self.dynbalance else 0
        self.i2c_errors = 0
        self.sensors = 1  # ACC
        self.setting = 0
        self.cycle_time_us = LOOP_TIME_US
        self.imu = MultiWiiIMU()
        self.pid = [list(r) for r in DEFAULT_PID]
        self.eeprom_writes = 0
        if self.eeprom_path is not None and self.eeprom_path.exists():
            self._load_eeprom()
        self.pids = {axis: MultiWiiAnglePid(axis, self._gains(axis))
                     for axis in ('roll', 'pitch', 'yaw')}
        self.rc_data = [MIDRC, MIDRC, MIDRC, MINCOMMAND, 1000, 1000, 1000, 1000]
        self.rc_serial = [0] * 8
        self.rc_serial_count = 0
        self.rc_command = [0, 0, 0, MINCOMMAND]
        self._rc_sticks = 0
        self._rc_delay = 0
        self._rc_timer_us = 0
        self.armed = False
        self.arm_refusals = 0
        self.arm_guard = None  # () -> bool: a personality's own arming rules (board_msp.py)
        self.motor = [MINCOMMAND] * 8
        self.servo = [1500] * 8
        self.axis_pid = [0, 0, 0]
        self.acc_smooth = [0, 0, 0]
        self.gyro_data = [0, 0, 0]
        self.angle = (0, 0, 0)
        self._calibrating = int(gyro_calibration_loops)
        self._cal_loops = int(gyro_calibration_loops)
        self._cal_sum = [0, 0, 0]
        self.gyro_zero = [0, 0, 0]
        self.loops = 0
        self.sample = None
        self._motor_test = None
        self._motor_test_loops = 0

    # --- what MSP reads and writes -------------------------------------------------------
    @property
    def calibrating(self):
        """True while the gyro calibration of the first loops runs."""
        return self._calibrating > 0

    def mode_flags(self):
        return (1 << BOXARM if self.armed else 0) | (1 << BOXANGLE)

    def attitude(self):
        return self.angle

    def set_raw_rc(self, channels):
        self.rc_serial = [int(c) for c in channels[:8]]
        self.rc_serial_count = 50  # MultiWii: "1s transition", counted down 8 per RC cycle

    def set_pid(self, rows):
        self.pid = [list(int(v) & 0xFF for v in r) for r in rows[:len(DEFAULT_PID)]]
        for axis, core in self.pids.items():
            core.set_gains(self._gains(axis))

    def set_motor(self, values):
        if self.dynbalance:
            self.motor = [int(v) for v in values[:8]]

    def motor_test(self, values, duration_loops=357):
        """Betaflight-style motor test while disarmed: hold ``values`` for about a second."""
        if not self.armed:
            self._motor_test = [int(v) for v in values[:2]]
            self._motor_test_loops = int(duration_loops)

    def eeprom_write(self):
        self.eeprom_writes += 1
        if self.eeprom_path is not None:
            self.eeprom_path.write_text(json.dumps({'pid': self.pid}))

    def _load_eeprom(self):
        try:
            rows = json.loads(self.eeprom_path.read_text())['pid']
            if len(rows) == len(DEFAULT_PID) and all(len(r) == 3 for r in rows):
                self.pid = [[int(v) & 0xFF for v in r] for r in rows]
        except (OSError, ValueError, KeyError, TypeError):
            pass  # a corrupt EEPROM image loads the defaults, as the firmware's checksum does

    def _gains(self, axis):
        names = PID_AXES[MULTIWII]
        p8, i8, d8 = self.pid[names.index(axis)]
        lp, li, ld = self.pid[names.index('level')]
        return MultiWiiGains(p8, i8, d8, lp, li, ld, 0, self.pid[names.index('mag')][0])

    # --- the loop ------------------------------------------------------------------------
    def pwm(self):
        """The plant command (motor_left, motor_right, servo_left, servo_right) µs."""
        return (self.motor[0], self.motor[1], self.servo[4], self.servo[5])

    def step(self):
        """One 2.8 ms loop: sensors, RC (every 20 ms), estimate, PID, mix."""
        s = self.sim.step(self.pwm())
        self.sample = s
        self.loops += 1
        acc, gyro = self._driver_units(s)
        if self._calibrating > 0:
            for i in range(3):
                self._cal_sum[i] += gyro[i]
            self._calibrating -= 1
            if self._calibrating == 0:
                self.gyro_zero = [int(round(v / self._cal_loops)) for v in self._cal_sum]
        gyro = [g - z for g, z in zip(gyro, self.gyro_zero)]
        self._rc_timer_us += LOOP_TIME_US
        if self._rc_timer_us >= RC_PERIOD_US:
            self._rc_timer_us -= RC_PERIOD_US
            self._rc_cycle()
        roll, pitch, heading = self.imu.update(acc, gyro, LOOP_TIME_US)
        self.angle = (roll, pitch, heading)
        self.acc_smooth = list(self.imu.acc_smooth)
        self.gyro_data = gyro
        if self.dynbalance:
            return
        thr = self.rc_data[3]
        out = []
        for i, axis in enumerate(('roll', 'pitch', 'yaw')):
            a = (roll, pitch, 0)[i]
            o, _, _, _ = self.pids[axis].update(a, gyro[i], self.rc_command[i], thr)
            out.append(o)
        self.axis_pid = out
        ml, mr, sl, sr = mix_multiwii_int(self.rc_command[3], out[0], out[1], out[2],
                                          self.armed, MULTIWII_DIRECTIONS, self.minthrottle,
                                          self.maxthrottle, MINCOMMAND)
        if self._motor_test is not None and not self.armed and self._motor_test_loops > 0:
            self._motor_test_loops -= 1
            ml, mr = self._motor_test
        self.motor[0], self.motor[1] = ml, mr
        self.servo[4], self.servo[5] = sl, sr

    def _driver_units(self, s):
        """The MPU6050 driver's view of a sample: register counts ``>> 3`` (acc, ±8 g → 512 per
        g) and ``>> 2`` (gyro, ±2000 °/s → 4.1 per °/s), then the orientation macros for a chip
        whose axes are ``imu_link`` (x forward, y left, z up): ROLL = left, PITCH = back, YAW =
        up for the accelerometer; roll, pitch, −yaw rates for the gyro."""
        ax, ay, az, gx, gy, gz = self.sim.imu.to_counts(s.acc, s.gyro)
        return (ay >> 3, -(ax >> 3), az >> 3), (gx >> 2, gy >> 2, -(gz >> 2))

    def _rc_cycle(self):
        """``computeRC`` + stick commands + ``rcCommand``, every 20 ms."""
        data = [MIDRC, MIDRC, MIDRC, MINCOMMAND, 1000, 1000, 1000, 1000]
        for chan in range(8):
            if self.rc_serial_count > 0:
                self.rc_serial_count -= 1
                if self.rc_serial[chan] > 900:
                    data[chan] = self.rc_serial[chan]
        self.rc_data = data
        sticks = tuple(_stick(data[i]) for i in range(4))
        if sticks == self._rc_sticks:
            self._rc_delay = min(self._rc_delay + 1, 250)
        else:
            self._rc_delay = 0
        self._rc_sticks = sticks
        thr_low = data[3] <= MINCHECK
        if thr_low:
            for core in self.pids.values():  # MultiWii zeroes the I terms at low throttle
                core.error_gyro_i = 0
                core.error_angle_i = 0
                core.error_gyro_i_yaw = 0
        if self.arm_aux:
            aux = data[3 + self.arm_aux]
            if aux > 1700 and thr_low and not self.armed:
                self._go_arming()
            elif aux < 1300 and self.armed:
                self.armed = False
        elif thr_low and self._rc_delay == 20:
            roll_s, pitch_s, yaw_s, _ = sticks
            if self.armed and (roll_s, pitch_s, yaw_s) == (_CE, _CE, _LO):
                self.armed = False
            elif not self.armed and (roll_s, pitch_s, yaw_s) == (_CE, _CE, _HI):
                self._go_arming()
        self.rc_command = [self._stick_curve(data[0]), self._stick_curve(data[1]),
                           data[2] - MIDRC, self._throttle(data[3])]

    def _go_arming(self):
        if self.dynbalance or self._calibrating > 0 or not self.imu.small_angles_25 or (
                self.arm_guard is not None and not self.arm_guard()):
            self.arm_refusals += 1
            return
        self.armed = True

    def _stick_curve(self, v):
        """MultiWii's roll/pitch ``lookupPitchRollRC`` interpolation."""
        tmp = min(abs(v - MIDRC), 500)
        lookup = [(1526 + self.rc_expo8 * (i * i - 15)) * i * self.rc_rate8 // 1192
                  for i in range(5)]
        i = tmp // 128
        out = lookup[i] + (tmp - i * 128) * (lookup[i + 1] - lookup[i]) // 128
        return -out if v < MIDRC else out

    def _throttle(self, v):
        """Throttle curve with thrMid 0.5, expo 0: MINCHECK..2000 → minthrottle..MAXTHROTTLE."""
        v = min(max(v, MINCHECK), 2000)
        return self.minthrottle + (v - MINCHECK) * (self.maxthrottle - self.minthrottle) // (
            2000 - MINCHECK)
