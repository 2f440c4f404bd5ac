"""MultiWii 2.4 (``#define BI``) firmware loop on a simulated bicopter, ROS-free and I/O-free.

Two layers:

- :class:`FlightLoop` is ``loop()`` of MultiWii.cpp for BI (angle, horizon or acro mode) on the
  firmware's integer state: the RC block's timing (``(int16_t)(t − rcTime) > 0``, then
  ``rcTime = t + 20000``: every 8 loops at 2 800 µs), its I-term reset at low throttle and its
  mode switching, ``getEstimatedAttitude`` (``bicopter_estimation.multiwii.MultiWiiIMU``),
  ``annexCode``'s ``rcCommand`` (RC rate/expo and the ``lookupThrottleRC`` curve) and
  ``dynP8``/``dynD8`` (``rollPitchRate``, TPA), ``PID_CONTROLLER 1`` (``bicopter_control.pid.
  MultiWiiAnglePid``) and the BI ``mixTable`` (``bicopter_control.mixer.mix_multiwii_int``). The
  caller hands it ``rcData`` and the sensor values; ``tests/test_multiwii_conformance.py`` drives
  it with the golden firmware outputs' inputs and requires every output, every cycle, to match.
- :class:`MultiWiiFirmware` is the board around it: one :meth:`~MultiWiiFirmware.step` is one
  ``LOOP_TIME`` of 2 800 µs. The simulated MPU6050 is read
  (:class:`bicopter_sim.simulated_bicopter.SimulatedBicopter`) as register counts and shifted as
  MultiWii's driver does (acc >> 3 = 512 per g, gyro >> 2 = 4.1 per °/s, MultiWii's axes, the
  layout of ``bicopter_estimation.multiwii``); ``GYRO_Common`` calibrates the gyro (512 reads,
  ``(Σ + 256) >> 9``, reads zeroed meanwhile) and limits each read to ±800 of the previous one;
  ``computeRC`` takes the MSP override (``rcSerial``/``rcSerialCount``); stick arming and
  disarming; the mode boxes (``conf.activate`` against ``auxState``) switch angle and horizon mode;
  servos are written while armed or once calibration is over (``writeServos``).

``computeIMU`` reads the gyro twice per loop, ≥ 650 µs apart: the estimator uses the previous
loop's second read (``gyroADC``), the PID ``gyroData`` = (r1 + r2 + (r1 + r2)ₖ₋₁ >> 1) / 3
(``bicopter_estimation.multiwii.GyroInterleave``). The board does exactly that, with one
difference it cannot avoid: the simulator gives one MPU6050 reading per 2.8 ms period, so both
reads of a loop return that reading (r1 = r2; on the hardware they are 650 µs apart and differ by
the motion and noise in between). What the PID sees is then (2·rₖ + rₖ₋₁) / 3, the IMU rₖ₋₁.

Simplifications, stated: there is no receiver, so when the MSP override lapses the sticks read
centred with throttle at 1000 µs; arming is stick arming or ``arm_aux`` (MSP_SET_BOX sets only
the mode boxes); the MAG box is listed but has no effect; no barometer, magnetometer or GPS; no
accelerometer calibration (zero offsets).
"""

import json
from pathlib import Path

from bicopter_common.board_units import (MAXCHECK, MAXTHROTTLE, MIDRC, MINCHECK, MINCOMMAND,
                                         MINTHROTTLE, MULTIWII_DEFAULT_PID)
from bicopter_control.mixer import MULTIWII_DIRECTIONS, mix_multiwii_int
from bicopter_control.pid import MultiWiiAnglePid, MultiWiiGains
from bicopter_estimation.multiwii import GyroInterleave, MultiWiiIMU, cdiv, int16
from bicopter_msp.payloads import PID_AXES, MULTIWII

LOOP_TIME_US = 2800
RC_PERIOD_US = 20000
GYRO_CALIBRATION_READS = 512

#: MultiWii 2.4 ``LoadDefaults`` PID table (P8, I8, D8), rows as :data:`PID_AXES`.
DEFAULT_PID = MULTIWII_DEFAULT_PID

#: The boxes of a BI build with an accelerometer and no barometer (MultiWii.cpp ``boxnames``,
#: ``boxids``; types.h ``enum box``): their STATUS bits and ``conf.activate`` slots, in order.
BOX_NAMES = ('ARM', 'ANGLE', 'HORIZON', 'MAG')
BOX_IDS = (0, 1, 2, 5)
BOXARM, BOXANGLE, BOXHORIZON, BOXMAG = range(4)
#: A box active whatever the four AUX channels read: every low/mid/high bit of each.
EVERY_AUX_STATE = 0x0FFF
#: ``--flight-mode`` → the box made active with :data:`EVERY_AUX_STATE` (acro: none).
FLIGHT_MODE_BOX = {'angle': BOXANGLE, 'horizon': BOXHORIZON, 'acro': None}
#: IDENT capability bits: DYNBAL << 2.
CAP_DYNBAL = 1 << 2

_LO, _CE, _HI = 1, 3, 2


def aux_state(rc_data):
    """The RC block's ``auxState``: for AUX1…4, bit 3i below 1300 µs, 3i+1 strictly between 1300
    and 1700, 3i+2 above 1700 (a channel at exactly 1300 or 1700 sets none)."""
    state = 0
    for i in range(4):
        v = rc_data[4 + i]
        state |= (v < 1300) << 3 * i | (1300 < v < 1700) << 3 * i + 1 | (v > 1700) << 3 * i + 2
    return state


def _stick(v):
    """MultiWii's two stick bits of one channel: LO ≤ MINCHECK, HI ≥ MAXCHECK, else centre."""
    return (0x2 if v > MINCHECK else 0) | (0x1 if v < MAXCHECK else 0)


def _u16(v):
    return v & 0xFFFF


def pitch_roll_lookup(rc_rate8, rc_expo8):
    """``lookupPitchRollRC[5]`` (EEPROM.cpp ``readEEPROM``): the roll/pitch stick curve,
    ``(1526 + rcExpo8·(i² − 15))·i·rcRate8 / 1192`` with C's division (toward zero: an
    ``rcExpo8`` above 109 makes the second point negative, and C rounds it up, not down)."""
    return [int16(cdiv((1526 + rc_expo8 * (i * i - 15)) * i * rc_rate8, 1192)) for i in range(5)]


def throttle_lookup(thr_mid8, thr_expo8, minthrottle, maxthrottle):
    """``lookupThrottleRC[11]`` (EEPROM.cpp ``readEEPROM``): the throttle curve, µs, in the
    firmware's types: ``int8_t tmp = 10·i − thrMid8``, ``uint8_t y``, the point stored into a
    ``uint16_t`` (a ``thrExpo8`` above 100 can make it negative: it wraps to near 65536, as on the
    board), then scaled to MINTHROTTLE…MAXTHROTTLE in ``uint32_t``.

    ``thr_mid8`` 0 divides by zero at the first point (``y = thrMid8``): refused (ValueError)."""
    if not 0 < thr_mid8 < 256:
        raise ValueError(f'thr_mid8 must be 1…255, not {thr_mid8} (0 divides by zero in '
                         f'readEEPROM\'s throttle curve)')
    out = []
    for i in range(11):
        tmp = ((10 * i - thr_mid8 + 128) & 0xFF) - 128
        y = (100 - thr_mid8) & 0xFF if tmp > 0 else thr_mid8
        v = _u16(100 * thr_mid8 + tmp * (cdiv(thr_expo8 * tmp * tmp, y * y) + 100 - thr_expo8))
        out.append(_u16(minthrottle + _u16(maxthrottle - minthrottle) * v // 10000))
    return out


def stick_deflection(rc_data, axis):
    """``annexCode``'s ``tmp = min(|rcData[axis] − MIDRC|, 500)`` (µs of stick, 0…500)."""
    return min(abs(int16(rc_data[axis] - MIDRC)), 500)


def rc_commands(rc_data, roll_pitch_curve, throttle_curve):
    """``annexCode``'s ``rcCommand[4]`` from ``rcData``: roll and pitch through the RC rate/expo
    curve (±500 → ±lookup), yaw ``±min(|yaw − 1500|, 500)``, throttle through the throttle curve
    over MINCHECK…2000 on a 0…2559 scale.

    The interpolations are AVR's: ``tmp`` and the curves' differences are 16-bit ``unsigned``,
    so their products wrap above 65535 and a falling segment (``rcExpo8`` above 109,
    ``thrExpo8`` above 100) adds its difference modulo 65536, as the board does (a host build
    with a 32-bit ``int`` would not)."""
    out = [0, 0, 0, 0]
    for axis in (0, 1, 2):
        tmp = stick_deflection(rc_data, axis)
        if axis < 2:
            i = tmp >> 7
            lo = roll_pitch_curve[i]
            tmp = int16(lo + (_u16((tmp - (i << 7)) * _u16(roll_pitch_curve[i + 1] - lo)) >> 7))
        out[axis] = int16(-tmp) if rc_data[axis] < MIDRC else tmp
    tmp = min(max(rc_data[3], MINCHECK), 2000)
    tmp = (tmp - MINCHECK) * 2559 // (2000 - MINCHECK)
    i = tmp // 256
    lo = throttle_curve[i]
    out[3] = int16(_u16(lo + _u16((tmp - i * 256) * _u16(throttle_curve[i + 1] - lo)) // 256))
    return out


#: ``conf.rcRate8`` … ``conf.thrExpo8`` in MSP_RC_TUNING's order.
RC_TUNING_FIELDS = ('rc_rate8', 'rc_expo8', 'roll_pitch_rate', 'yaw_rate', 'dyn_thr_pid',
                    'thr_mid8', 'thr_expo8')


class FlightLoop:
    """``loop()`` of MultiWii 2.4 for BI, from the RC block to ``mixTable``, in angle, horizon or
    acro mode.

    Per loop at ``t_us`` (the firmware's ``micros()``): :meth:`rc_due` says whether the RC block
    runs; if so the caller computes ``rcData`` (receiver, MSP, sticks) and hands it to
    :meth:`rc_block` (and the mode boxes to :meth:`set_boxes`); then :meth:`step` with the
    accelerometer, the estimator's gyro (``gyroADC``) and the PID's gyro (``gyroData``). State,
    all ints in the firmware's units: ``rc_time`` (uint16), ``rc_data``, ``rc_command``,
    ``angle``, ``axis_pid``, ``motor[8]``, ``servo[8]``, the mode flags ``angle_mode`` and
    ``horizon_mode`` (``f.ANGLE_MODE``, ``f.HORIZON_MODE``), the EEPROM's ``rc_tuning`` bytes
    (:data:`RC_TUNING_FIELDS`) and their curves, ``horizon_prop``, and the cores ``imu`` and
    ``pids``.
    """

    def __init__(self, pid_table=DEFAULT_PID, rc_rate8=90, rc_expo8=65, thr_mid8=50, thr_expo8=0,
                 minthrottle=MINTHROTTLE, maxthrottle=MAXTHROTTLE, directions=MULTIWII_DIRECTIONS,
                 roll_pitch_rate=0, yaw_rate=0, dyn_thr_pid=0, angle_mode=True,
                 horizon_mode=False):
        self.minthrottle = int(minthrottle)
        self.maxthrottle = int(maxthrottle)
        self.directions = tuple(directions)
        self.rc_tuning = [int(v) & 0xFF for v in (rc_rate8, rc_expo8, roll_pitch_rate, yaw_rate,
                                                  dyn_thr_pid, thr_mid8, thr_expo8)]
        reason = self.read_eeprom()
        if reason:
            raise ValueError(reason)
        self.imu = MultiWiiIMU()
        self.pid_table = [list(r) for r in pid_table]
        self.angle_mode = bool(angle_mode)
        self.horizon_mode = bool(horizon_mode)
        self.pids = {axis: MultiWiiAnglePid(axis, self._gains(axis), mode=self.mode)
                     for axis in ('roll', 'pitch', 'yaw')}
        self.rc_time = 0
        self.previous_t = 0
        self.rc_data = [MIDRC, MIDRC, MIDRC, MINCOMMAND, 1000, 1000, 1000, 1000]
        self.rc_command = [0, 0, 0, 0]
        self.angle = (0, 0, 0)
        self.axis_pid = [0, 0, 0]
        self.horizon_prop = 0
        self.motor = [MINCOMMAND] * 8
        self.servo = [1500, 1500, 1500, 1500, 1500, 1500, 1500, 1000]

    @property
    def mode(self):
        """The PID's flight mode: 'horizon' while ``f.HORIZON_MODE``, else 'angle' while
        ``f.ANGLE_MODE``, else 'acro' (MultiWii.cpp tests them in that order)."""
        return 'horizon' if self.horizon_mode else 'angle' if self.angle_mode else 'acro'

    def _gains(self, axis):
        names = PID_AXES[MULTIWII]
        p8, i8, d8 = self.pid_table[names.index(axis)]
        lp, li, ld = self.pid_table[names.index('level')]
        t = dict(zip(RC_TUNING_FIELDS, self.rc_tuning))
        return MultiWiiGains(p8, i8, d8, lp, li, ld, t['dyn_thr_pid'],
                             self.pid_table[names.index('mag')][0], t['roll_pitch_rate'],
                             t['yaw_rate'])

    def set_pid(self, rows):
        """A new PID table (rows of P8, I8, D8, as :data:`DEFAULT_PID`), bumpless."""
        self.pid_table = [[int(v) & 0xFF for v in r] for r in rows[:len(DEFAULT_PID)]]
        for axis, core in self.pids.items():
            core.set_gains(self._gains(axis))

    def set_rc_tuning(self, values):
        """MSP_SET_RC_TUNING's seven bytes (:data:`RC_TUNING_FIELDS`) into ``conf``:
        ``rollPitchRate``, ``yawRate`` and ``dynThrPID`` act from the next loop (the PID reads
        them); the rate, expo and throttle curves are the lookups, recomputed only by
        :meth:`read_eeprom` (the firmware's ``readEEPROM``, after an EEPROM write)."""
        self.rc_tuning = [int(v) & 0xFF for v in values[:len(RC_TUNING_FIELDS)]]
        for axis, core in self.pids.items():
            core.gains = self._gains(axis)

    def read_eeprom(self):
        """``readEEPROM``'s lookups from ``rc_tuning``. None, or the reason they were kept as
        they were (``thrMid8`` 0, where the firmware divides by zero)."""
        t = dict(zip(RC_TUNING_FIELDS, self.rc_tuning))
        try:
            throttle = throttle_lookup(t['thr_mid8'], t['thr_expo8'], self.minthrottle,
                                       self.maxthrottle)
        except ValueError as exc:
            return str(exc)
        self.roll_pitch_curve = pitch_roll_lookup(t['rc_rate8'], t['rc_expo8'])
        self.throttle_curve = throttle
        return None

    def set_boxes(self, angle_box, horizon_box):
        """The RC block's mode switching from the ANGLE and HORIZON boxes (``rcOptions``),
        as MultiWii.cpp does it: entering angle or horizon zeroes ``errorAngleI``, leaving either
        zeroes ``errorGyroI`` (roll and pitch), and the HORIZON box clears ``f.ANGLE_MODE`` (with
        both boxes on, angle is entered and left again every RC cycle: ``errorAngleI`` is zeroed
        each time)."""
        cores = (self.pids['roll'], self.pids['pitch'])
        if angle_box:
            if not self.angle_mode:
                for c in cores:
                    c.error_angle_i = 0
                self.angle_mode = True
        else:
            if self.angle_mode:
                for c in cores:
                    c.error_gyro_i = 0
            self.angle_mode = False
        if horizon_box:
            self.angle_mode = False
            if not self.horizon_mode:
                for c in cores:
                    c.error_angle_i = 0
                self.horizon_mode = True
        else:
            if self.horizon_mode:
                for c in cores:
                    c.error_gyro_i = 0
            self.horizon_mode = False
        mode = self.mode
        for c in cores:
            if c.mode != mode:
                c.mode = mode

    def rc_due(self, t_us):
        """Whether the RC block runs in the loop at ``t_us``: ``(int16_t)(t − rcTime) > 0``, then
        ``rcTime = t + 20000`` (``rcTime`` is a uint16)."""
        if int16((int(t_us) - self.rc_time) & 0xFFFF) > 0:
            self.rc_time = (int(t_us) + RC_PERIOD_US) & 0xFFFF
            return True
        return False

    def rc_block(self, rc_data):
        """The RC block with this ``rcData`` (8 channels, µs): the I terms are zeroed while the
        throttle is at or below MINCHECK."""
        self.rc_data = [int(v) for v in rc_data[:8]]
        if self.rc_data[3] <= MINCHECK:
            for core in self.pids.values():
                core.reset_integrators()

    def step(self, t_us, acc, gyro_adc, gyro_data, armed, mix=True):
        """Estimator, ``annexCode``, PID and (with ``mix``; a DYNBALANCE build skips it) the mix
        of one loop. ``acc``: ``accADC``; ``gyro_adc``: the estimator's gyro; ``gyro_data``: the
        PID's (3 ints each, ``(ROLL, PITCH, YAW)``, driver units)."""
        t = int(t_us)
        roll, pitch, heading = self.imu.update(acc, gyro_adc, (t - self.previous_t) & 0xFFFF)
        self.previous_t = t & 0xFFFF
        self.angle = (roll, pitch, heading)
        data = self.rc_data
        cmd = rc_commands(data, self.roll_pitch_curve, self.throttle_curve)
        self.rc_command = cmd
        thr = data[3]
        prop = min(max(abs(cmd[1]), abs(cmd[0])), 512) if self.horizon_mode else 0
        self.horizon_prop = prop
        pids = self.pids
        self.axis_pid = [
            pids['roll'].update(roll, gyro_data[0], cmd[0], thr, 0, 0,
                                stick_deflection(data, 0), prop)[0],
            pids['pitch'].update(pitch, gyro_data[1], cmd[1], thr, 0, 0,
                                 stick_deflection(data, 1), prop)[0],
            pids['yaw'].update(0, gyro_data[2], cmd[2], thr)[0]]
        if mix:
            out = self.axis_pid
            ml, mr, sl, sr = mix_multiwii_int(cmd[3], out[0], out[1], out[2], armed,
                                              self.directions, self.minthrottle,
                                              self.maxthrottle, MINCOMMAND, stick_throttle=thr)
            self.motor[0], self.motor[1] = ml, mr
            self.servo[4], self.servo[5] = sl, sr


class MultiWiiFirmware:
    """The board: :class:`FlightLoop` on the simulated sensors, stepped once per loop.

    ``sim``: a ``SimulatedBicopter`` (its ``imu_period`` should be 0.0028 s). ``dynbalance``:
    behave as a DYNBALANCE build (SET_MOTOR drives the motors, no flight mixer, no arming).
    ``arm_aux``: AUX channel 1–4 that arms (BOXARM), 0 for stick arming only. ``rc_rate8``,
    ``rc_expo8``: roll/pitch stick curve (100/0 = linear, 1 µs of stick → 1 unit of rcCommand;
    MultiWii's default is 90/65); ``thr_mid8``, ``thr_expo8``: the throttle curve (50/0, linear);
    ``roll_pitch_rate``, ``yaw_rate``, ``dyn_thr_pid``: the rest of MSP_RC_TUNING (0 by default).
    ``flight_mode``: 'angle', 'horizon' or 'acro', the mode box made active whatever the AUX
    channels read (:data:`FLIGHT_MODE_BOX`; MSP_SET_BOX changes the boxes). ``eeprom``: JSON file
    holding the PID table, the RC tuning and the mode boxes across restarts (what it holds wins
    over the arguments, as an EEPROM does). ``vbat``: battery in 0.1 V reported by ANALOG. The
    gyro calibrates on its first 512 reads (``calibratingG``; two reads per loop: 0.72 s).
    """

    def __init__(self, sim, dynbalance=False, arm_aux=0, rc_rate8=100, rc_expo8=0,
                 minthrottle=MINTHROTTLE, maxthrottle=MAXTHROTTLE, eeprom=None, vbat=111,
                 thr_mid8=50, thr_expo8=0, roll_pitch_rate=0, yaw_rate=0, dyn_thr_pid=0,
                 flight_mode='angle'):
        cfg = sim.imu.config
        if cfg.accel_afs_sel != 2 or cfg.gyro_fs_sel != 3:
            raise ValueError('the board\'s MPU6050 must run at MultiWii\'s registers '
                             '(gyro ±2000 °/s, accelerometer ±8 g)')
        if flight_mode not in FLIGHT_MODE_BOX:
            raise ValueError(f'flight_mode must be angle, horizon or acro, not {flight_mode!r}')
        self.sim = sim
        self.dynbalance = bool(dynbalance)
        self.arm_aux = int(arm_aux)
        self.eeprom_path = Path(eeprom) if eeprom else None
        self.vbat = int(vbat)
        self.amperage = 0
        self.capability = CAP_DYNBAL if self.dynbalance else 0
        self.i2c_errors = 0
        self.sensors = 1  # ACC
        self.setting = 0
        self.cycle_time_us = LOOP_TIME_US
        box = FLIGHT_MODE_BOX[flight_mode]
        self.activate = [EVERY_AUX_STATE if i == box else 0 for i in range(len(BOX_NAMES))]
        self.eeprom_error = ''  # why the last readEEPROM kept its curves
        pid = [list(r) for r in DEFAULT_PID]
        tuning = [rc_rate8, rc_expo8, roll_pitch_rate, yaw_rate, dyn_thr_pid, thr_mid8,
                  thr_expo8]
        if self.eeprom_path is not None and self.eeprom_path.exists():
            pid, tuning = self._load_eeprom(pid, tuning)
        self.loop = FlightLoop(pid, *tuning[:2], thr_mid8=tuning[5], thr_expo8=tuning[6],
                               minthrottle=minthrottle, maxthrottle=maxthrottle,
                               roll_pitch_rate=tuning[2], yaw_rate=tuning[3],
                               dyn_thr_pid=tuning[4], angle_mode=bool(self.activate[BOXANGLE]),
                               horizon_mode=bool(self.activate[BOXHORIZON]))
        self.gyro = GyroInterleave()
        self.eeprom_writes = 0
        self.rc_serial = [0] * 8
        self.rc_serial_count = 0
        self._rc_sticks = 0
        self._rc_delay = 0
        self.t_us = 0
        self.armed = False
        self.arm_refusals = 0
        self.servo_out = [1500] * 8  # what the servo pins carry (writeServos)
        self.gyro_adc = [0, 0, 0]  # the last gyro read, the estimator's input next loop
        self.arm_guard = None  # () -> bool: a personality's own arming rules (board_msp.py)
        self.gyro_data = [0, 0, 0]
        self._calibrating = GYRO_CALIBRATION_READS
        self._cal_sum = [0, 0, 0]
        self.gyro_zero = [0, 0, 0]
        self._previous_read = [0, 0, 0]
        self.loops = 0
        self.sample = None
        self._motor_test = None
        self._motor_test_loops = 0

    # --- the firmware's state, as MSP reads it -------------------------------------------
    @property
    def pid(self):
        return self.loop.pid_table

    @property
    def pids(self):
        return self.loop.pids

    @property
    def imu(self):
        return self.loop.imu

    @property
    def rc_data(self):
        return self.loop.rc_data

    @property
    def rc_command(self):
        return self.loop.rc_command

    @property
    def axis_pid(self):
        return self.loop.axis_pid

    @property
    def angle(self):
        return self.loop.angle

    @property
    def motor(self):
        return self.loop.motor

    @property
    def servo(self):
        return self.loop.servo

    @property
    def acc_smooth(self):
        return self.loop.imu.acc_smooth

    # --- what MSP reads and writes -------------------------------------------------------
    @property
    def calibrating(self):
        """True while the gyro calibration of the first loops runs."""
        return self._calibrating > 0

    def mode_flags(self):
        """STATUS's box bits: ARM, ANGLE and HORIZON as the firmware's flags are."""
        loop = self.loop
        return ((1 << BOXARM if self.armed else 0) | (1 << BOXANGLE if loop.angle_mode else 0)
                | (1 << BOXHORIZON if loop.horizon_mode else 0))

    @property
    def rc_tuning(self):
        """``conf.rcRate8`` … ``conf.thrExpo8`` (:data:`RC_TUNING_FIELDS`)."""
        return self.loop.rc_tuning

    def set_rc_tuning(self, values):
        self.loop.set_rc_tuning(values)

    def boxes(self):
        """``conf.activate`` as MSP_BOX reports it; the ARM slot follows ``arm_aux`` (the high
        position of that AUX channel)."""
        arm = 1 << 3 * (self.arm_aux - 1) + 2 if self.arm_aux else 0
        return [arm] + self.activate[1:]

    def set_boxes(self, values):
        """MSP_SET_BOX: the mode boxes' ``conf.activate`` (the ARM slot is ignored: arming
        stays ``arm_aux``'s); they act from the next RC cycle."""
        v = [int(x) & 0xFFFF for x in values[:len(BOX_NAMES)]]
        self.activate[1:len(v)] = v[1:]

    def attitude(self):
        return self.loop.angle

    def set_raw_rc(self, channels):
        self.rc_serial = [int(c) for c in channels[:8]]
        self.rc_serial_count = 50  # MultiWii: "1s transition", counted down 8 per RC cycle

    def set_pid(self, rows):
        self.loop.set_pid(rows)

    def set_motor(self, values):
        if self.dynbalance:
            v = [int(x) for x in values[:8]]
            self.loop.motor[:len(v)] = v

    def motor_test(self, values, duration_loops=357):
        """Betaflight-style motor test while disarmed: hold ``values`` for about a second."""
        if not self.armed:
            self._motor_test = [int(v) for v in values[:2]]
            self._motor_test_loops = int(duration_loops)

    def eeprom_write(self):
        """``writeParams``: store the settings, then ``readEEPROM`` (the RC tuning's curves
        change here, not at MSP_SET_RC_TUNING)."""
        self.eeprom_writes += 1
        if self.eeprom_path is not None:
            self.eeprom_path.write_text(json.dumps({'pid': self.pid, 'rc_tuning': self.rc_tuning,
                                                    'activate': self.activate}))
        self.eeprom_error = self.loop.read_eeprom() or ''

    def _load_eeprom(self, pid, tuning):
        """The stored PID table and RC tuning (and mode boxes), each kept as given where the
        image lacks it or is corrupt (the firmware's checksum loads its defaults)."""
        try:
            image = json.loads(self.eeprom_path.read_text())
        except (OSError, ValueError):
            return pid, tuning
        if not isinstance(image, dict):
            return pid, tuning
        rows = image.get('pid')
        if isinstance(rows, list) and len(rows) == len(DEFAULT_PID) and \
                all(isinstance(r, list) and len(r) == 3 for r in rows):
            pid = [[int(v) & 0xFF for v in r] for r in rows]
        stored = image.get('rc_tuning')
        if isinstance(stored, list) and len(stored) == len(RC_TUNING_FIELDS) and stored[5] != 0:
            tuning = [int(v) & 0xFF for v in stored]
        boxes = image.get('activate')
        if isinstance(boxes, list) and len(boxes) == len(BOX_NAMES):
            self.activate = [int(v) & 0xFFFF for v in boxes]
        return pid, tuning

    # --- the loop ------------------------------------------------------------------------
    def pwm(self):
        """The plant command (motor_left, motor_right, servo_left, servo_right) µs."""
        return (self.loop.motor[0], self.loop.motor[1], self.servo_out[4], self.servo_out[5])

    def step(self):
        """One 2.8 ms loop: RC block (every 8th loop), ``computeIMU``, PID, mix, outputs."""
        s = self.sim.step(self.pwm())
        self.sample = s
        self.loops += 1
        self.t_us += LOOP_TIME_US
        loop = self.loop
        if loop.rc_due(self.t_us):
            self._rc_cycle()
        acc, raw = self._driver_units(s)
        read1 = self._gyro_common(raw)
        read2 = self._gyro_common(raw)  # the simulator has one reading per period
        self.gyro_data = self.gyro.update(read1, read2)
        loop.step(self.t_us, acc, self.gyro_adc, self.gyro_data, self.armed,
                  mix=not self.dynbalance)
        self.gyro_adc = read2
        if self.dynbalance:
            return
        if self._motor_test is not None and not self.armed and self._motor_test_loops > 0:
            self._motor_test_loops -= 1
            loop.motor[0], loop.motor[1] = self._motor_test
        if self.armed or self._calibrating == 0:
            self.servo_out[4], self.servo_out[5] = loop.servo[4], loop.servo[5]

    def _driver_units(self, s):
        """The MPU6050 driver's view of a sample: register counts ``>> 3`` (acc, ±8 g → 512 per
        g) and ``>> 2`` (gyro, ±2000 °/s → 4.1 per °/s), then the orientation macros for a chip
        whose axes are ``imu_link`` (x forward, y left, z up): ROLL = left, PITCH = back, YAW =
        up for the accelerometer; roll, pitch, −yaw rates for the gyro."""
        ax, ay, az, gx, gy, gz = self.sim.imu.to_counts(s.acc, s.gyro)
        return (ay >> 3, -(ax >> 3), az >> 3), (gx >> 2, gy >> 2, -(gz >> 2))

    def _gyro_common(self, raw):
        """``GYRO_Common`` (Sensors.cpp) on one gyro read: calibration (``calibratingG`` reads
        summed, the read itself zeroed meanwhile, zero = ``(Σ + 256) >> 9``), the zero
        subtracted, then at most ±800 from the previous read (the anti-glitch limit)."""
        out = list(raw)
        if self._calibrating > 0:
            for axis in range(3):
                self._cal_sum[axis] += raw[axis]
                out[axis] = 0
                self.gyro_zero[axis] = 0
                if self._calibrating == 1:
                    self.gyro_zero[axis] = (self._cal_sum[axis] + 256) >> 9
            self._calibrating -= 1
        prev = self._previous_read
        for axis in range(3):
            v = int16(out[axis] - self.gyro_zero[axis])
            v = min(max(v, prev[axis] - 800), prev[axis] + 800)
            out[axis] = prev[axis] = v
        return out

    def _rc_cycle(self):
        """``computeRC`` + stick commands + the RC block's I reset."""
        data = [MIDRC, MIDRC, MIDRC, MINCOMMAND, 1000, 1000, 1000, 1000]
        for chan in range(8):
            if self.rc_serial_count > 0:
                self.rc_serial_count -= 1
                if self.rc_serial[chan] > 900:
                    data[chan] = self.rc_serial[chan]
        sticks = tuple(_stick(data[i]) for i in range(4))
        if sticks == self._rc_sticks:
            self._rc_delay = min(self._rc_delay + 1, 250)
        else:
            self._rc_delay = 0
        self._rc_sticks = sticks
        loop = self.loop
        loop.rc_block(data)
        thr_low = data[3] <= MINCHECK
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
        state = aux_state(data)
        loop.set_boxes(state & self.activate[BOXANGLE], state & self.activate[BOXHORIZON])

    def _go_arming(self):
        if self.dynbalance or self._calibrating > 0 or not self.loop.imu.small_angles_25 or (
                self.arm_guard is not None and not self.arm_guard()):
            self.arm_refusals += 1
            return
        self.armed = True
