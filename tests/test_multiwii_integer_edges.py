"""MultiWii 2.4's integer edges where the firmware's C types differ from plain arithmetic: each
behaves here as on the paper's board (AVR: 16-bit ``int``, the firmware's ``int8_t``, ``uint8_t``
and ``uint16_t`` variables), docs/control.md "Integer edges" says which and why.

Expected values are worked out from the firmware's expressions in its types, written next to
each case (MultiWii.cpp ``annexCode`` and ``PID_CONTROLLER 1``, EEPROM.cpp ``readEEPROM``,
Output.cpp ``mixTable``, IMU.cpp ``_atan2``), so each would fail on plain Python integers.
"""

from bicopter_virtual_board.board_firmware import pitch_roll_lookup, rc_commands, throttle_lookup
from bicopter_control.mixer import mix_multiwii_int
from bicopter_control.pid import MultiWiiAnglePid, MultiWiiGains
from bicopter_estimation.multiwii import mw_atan2

INT_MIN = -2**31


def test_mixer_sums_wrap_in_int16_as_the_board_adds():
    # motor[1] = 1500 + 31252 = 32752 is the top; motor[0] = 1500 − 31252 = −29752; the top rule
    # takes 32752 − 1850 = 30902 off both: −29752 − 30902 = −60654 wraps to 4882 → 1850
    assert mix_multiwii_int(1500, -31252, 0, 0)[:2] == (1850, 1850)
    # servo[4] = 1500 + yaw 31500 + pitch 0 = 33000 wraps to −32536 → constrained to 1020
    assert mix_multiwii_int(1500, 0, 0, 31500)[2] == 1020
    # inputs are int16 (axisPID): 40000 is −25536
    assert mix_multiwii_int(1500, 40000, 0, 0)[:2] == mix_multiwii_int(1500, -25536, 0, 0)[:2]


def test_roll_pitch_curve_truncates_toward_zero_and_interpolates_in_uint16():
    # i = 1: (1526 + 110·(1 − 15))·1·100 / 1192 = −1400 / 1192 = −1 in C (floor would be −2)
    curve = pitch_roll_lookup(100, 110)
    assert curve == [0, -1, 53, 217, 548]
    # 64 µs of stick: lookup[0] + (64 · (uint16)(−1 − 0) mod 65536) >> 7 = 65472 >> 7 = 511
    flat = throttle_lookup(50, 0, 1150, 1850)
    assert rc_commands([1564, 1436, 1500, 1000], curve, flat)[:2] == [511, -511]


def test_throttle_curve_points_wrap_in_uint16_above_expo_100():
    # i = 2, thrMid8 10, thrExpo8 255: tmp = 10, y = 90; 255·100 / 8100 = 3;
    # 100·10 + 10·(3 + 100 − 255) = −520 → uint16 65016 → 1150 + 700·65016 / 10000 = 5701
    curve = throttle_lookup(10, 255, 1150, 1850)
    assert curve[2] == 5701
    # int8_t tmp: thrMid8 200 at i = 0 gives −200 → 56 > 0, so y = (uint8)(100 − 200) = 156
    assert throttle_lookup(200, 0, 1150, 1850)[0] == (1150 + 700 * ((20000 + 56 * 100)
                                                                     & 0xFFFF) // 10000) & 0xFFFF


def _gyro_p(gains, throttle, deflection=0):
    """The gyro P term of one loop at 64 driver units with the LEVEL and I gains off."""
    pid = MultiWiiAnglePid('roll', gains)
    out, p, i, d = pid.update(0, 64, 0, throttle, deflection=deflection)
    return pid, p


def test_tpa_above_128_wraps_the_uint8_prop2():
    g = MultiWiiGains(p8=33, i8=0, d8=0, level_p8=0, level_i8=0, level_d8=0, dyn_thr_pid=200)
    # ≥ 2000 µs: prop2 = (uint8)(128 − 200) = 184, dynP8 = 33·184 >> 7 = 47: P = −64·47 >> 6
    pid, p = _gyro_p(g, 2000)
    assert pid.dyn_p8 == 47 and p == -47
    # 1999 µs: (uint16)(200·499) = 99800 mod 65536 = 34264 (AVR), >> 9 = 66: prop2 = 62
    pid, p = _gyro_p(g, 1999)
    assert pid.dyn_p8 == (33 * 62) >> 7 == 15


def test_roll_pitch_rate_above_128_wraps_the_uint8_prop1():
    # deflection 500: (uint16)(200·500) = 100000 mod 65536 = 34464, >> 9 = 67; prop1 = 61
    g = MultiWiiGains(p8=33, i8=0, d8=20, level_p8=0, level_i8=0, level_d8=0,
                      roll_pitch_rate=200)
    pid, _ = _gyro_p(g, 1000, deflection=500)
    assert (pid.dyn_p8, pid.dyn_d8) == ((33 * 61) >> 7, (20 * 61) >> 7)


def test_yaw_rate_scales_the_yaw_stick():
    pid = MultiWiiAnglePid('yaw', MultiWiiGains(p8=64, i8=0, d8=0, yaw_rate=50))
    out, p, i, d = pid.update(0, 0, stick=100)
    assert p == (((100 * (2 * 50 + 30)) >> 5) * 64) >> 6 == 406


def test_atan2_abs_of_int_min_is_negative_as_in_c():
    # abs(INT_MIN) wraps to INT_MIN: abs(1) < abs(INT_MIN) is false, so z = x / y = −2³¹ and
    # the angle is 900 − 0 = 90.0° (a true abs gives y / x ≈ 0, x < 0: 180.0°)
    assert mw_atan2(1, INT_MIN) == 900
    # abs(INT_MIN) < abs(5) is true: z = y / x, x > 0, a ≈ −0 → 0 (no quadrant change)
    assert mw_atan2(INT_MIN, 5) == 0
