"""Flight-board units, in one place: sensor scales, stick thresholds and PID gain steps.

The paper's board runs MultiWii 2.4 (docs/paper_decisions/board.md); the serial bridge also
speaks Betaflight. Everything that converts between what a board holds and what ROS topics and
parameters carry is defined here once, and used by the MultiWii ports (estimation, control), the
serial bridge and the virtual board:

- **Sensor scales.** MultiWii's MPU6050 driver reports the accelerometer at ±8 g shifted right
  by 3 (:data:`MULTIWII_ACC_1G` = 512 per g) and the gyro at ±2000 °/s shifted right by 2
  (:data:`MULTIWII_GYRO_PER_DPS` = 16.4 / 4 ≈ 4.1 per °/s); angles are in 0.1°. Betaflight
  reports raw gyro counts (2000/32768 °/s each) and, since 4.5, the accelerometer in the sensor's
  native counts per g (docs/bridge.md has the table and the sources).
- **Stick thresholds.** MultiWii's MINCHECK / MAXCHECK (1100 / 1900 µs): the stick commands for
  arming, the I-term reset and the "motors idle while the throttle stick is low" rule, and the
  throttle a board must see to arm. MINTHROTTLE / MAXTHROTTLE / MINCOMMAND are its motor limits.
- **Gains.** A board holds u8 gains; MultiWii's GUI shows P8/10, I8/1000 and D8 (so the paper's
  roll 3.3 / 0.030 / 23 is 33 / 30 / 23), Betaflight's configurator the integers themselves. A
  value between two steps is refused with the nearest step named, never rounded, so what a user
  sets is what the board runs — by ``pid_roll`` and by ``serial_bridge`` alike.
"""

MULTIWII = 'multiwii'
BETAFLIGHT = 'betaflight'

# --- sensors --------------------------------------------------------------------------------
#: MultiWii MPU6050 driver: accelerometer counts per g (±8 g, raw >> 3).
MULTIWII_ACC_1G = 512
#: MultiWii MPU6050 driver: gyro counts per °/s (±2000 °/s at 16.4 LSB per °/s, raw >> 2).
MULTIWII_GYRO_PER_DPS = 16.4 / 4.0
#: Largest driver values: ±8 g at 512 per g; int16 raw >> 2.
MULTIWII_ACC_LIMIT = 4096
MULTIWII_GYRO_LIMIT = 8191
#: MultiWii's attitude angles (``att.angle``) are in tenths of a degree.
MULTIWII_ANGLE_PER_DEG = 10.0
#: Betaflight: raw gyro counts, ``GYRO_SCALE_2000DPS`` = 2000/32768 °/s per count (4.0 on).
BETAFLIGHT_GYRO_PER_DPS = 32768.0 / 2000.0
#: Betaflight before 4.5 (API < 1.46): ``MSP_RAW_IMU``'s hack scale, ≈ 512 per g.
BETAFLIGHT_OLD_ACC_PER_G = 512.0
#: Betaflight 4.5 on (API ≥ 1.46): the sensor's native units; 2048 per g on the common ±16 g
#: sensors (MPU6000/6500, ICM426xx, BMI270, LSM6DSO), assumed when the board does not say.
BETAFLIGHT_ACC_PER_G = 2048.0
#: Betaflight's simulator (BOARD_INFO identifier ``SITL``): virtual accelerometer, acc_1G 256.
BETAFLIGHT_SITL_ACC_PER_G = 256.0

# --- RC and motor limits (µs) -----------------------------------------------------------------
MINCOMMAND = 1000
MIDRC = 1500
#: MultiWii's stick thresholds: a stick at or below MINCHECK is "low", at or above MAXCHECK
#: "high" (stick arming: throttle low + yaw right); the throttle at or below MINCHECK is what
#: arming asks for.
MINCHECK = 1100
MAXCHECK = 1900
MINTHROTTLE = 1150
MAXTHROTTLE = 1850
#: MultiWii 2.4 ``LoadDefaults`` PID table (P8, I8, D8), one row per PID item in the firmware's
#: order: roll, pitch, yaw, alt, pos, posr, navr, level, mag, vel (``bicopter_msp.payloads.
#: PID_AXES``): the board's, the virtual board's and the ``pid`` node's defaults.
MULTIWII_DEFAULT_PID = ((33, 30, 23), (33, 30, 23), (68, 45, 0), (64, 25, 24), (11, 0, 0),
                        (20, 8, 45), (14, 20, 80), (90, 10, 100), (40, 0, 0), (0, 0, 0))
PID_ROLL, PID_PITCH, PID_YAW, PID_LEVEL, PID_MAG = 0, 1, 2, 7, 8  # rows of that table

# --- gains ----------------------------------------------------------------------------------
TERMS = ('kp', 'ki', 'kd')
#: Board integer per GUI unit, per term.
GAIN_SCALE = {MULTIWII: {'kp': 10, 'ki': 1000, 'kd': 1},
              BETAFLIGHT: {'kp': 1, 'ki': 1, 'kd': 1}}
#: A GUI value is a board step when value × scale is within this of an integer (relative to
#: the integer, at least absolute): 3.3 × 10 = 32.999999999999996 is the step 33.
GAIN_TOLERANCE = 1e-6
GAIN_MAX = 255


def gain_to_board(value, term, dialect=MULTIWII):
    """``(integer, None)`` for a GUI-unit gain, or ``(None, reason)`` if the board cannot hold
    it (between two steps, or outside 0…255 steps)."""
    scale = GAIN_SCALE[dialect][term]
    x = float(value) * scale
    n = round(x)
    if abs(x - n) > GAIN_TOLERANCE * max(1.0, abs(x)):
        return None, (f'{value} is not a step of the board ({term} steps of {1 / scale:g}; '
                      f'nearest {n / scale:g})')
    if not 0 <= n <= GAIN_MAX:
        return None, f'{value} is outside the board range 0..{GAIN_MAX / scale:g}'
    return int(n), None


def gain_from_board(n, term, dialect=MULTIWII):
    """GUI-unit value of a board integer gain."""
    return n / GAIN_SCALE[dialect][term]
