"""The explicit state and parameter arrays of the compiled plant: the offsets.

Every compiled kernel (:mod:`.plant_kernel`, :mod:`.mpu6050_kernel`, :mod:`.period_kernel`)
works on float64 arrays laid out here (packed by :func:`bicopter_sim.plant.plant_params` and
:func:`bicopter_sim.mpu6050.sensor_params`); the integer offsets below are compile-time
constants in the kernels. A batch of vehicles is the same layout with a leading vehicle axis:
states (V, NX), parameters (V, NP).

Plant state ``x`` (SI, frames as in :mod:`.plant`):
    t (s) · position (3, world m) · velocity (3, world m/s) · quaternion (4, [w, x, y, z]
    body→world) · omega (3, body rad/s) · rotor speed (2, left/right rad/s) · tilt (2, rad) ·
    pwm (4, last applied command µs, CHANNELS order) · gust (5, turbulence filter) · ḣ_r (3, body
    N·m, rotor momentum rate of the last step) · jet (2, the fan jet's span-differential
    along-wind and vertical gusts at the rotor hubs, m/s; :mod:`.wind`).

Plant parameters ``p``: the vehicle (:class:`~bicopter_sim.vehicle.VehicleParams`), the mode and
what is derived from them once (inertia about the pivot and its inverse, k_T, k_Q, contact
reach), and the wind (:class:`~bicopter_sim.wind.Wind`), which may change during a run.
"""

# ----------------------------------------------------------------------- state
X_T = 0
X_POS = 1
X_VEL = 4
X_QUAT = 7
X_OMEGA = 11
X_ROTOR = 14
X_TILT = 16
X_PWM = 18
X_GUST = 22
X_HDOT = 27
X_JET = 30
NX = 32

# ------------------------------------------------------------------ parameters
MAX_CONTACTS = 16

P_MASS = 0
P_GRAVITY = 1
P_KT = 2
P_KQ = 3
P_ARM = 4
P_HEIGHT = 5
P_ROTOR_J = 6
P_SPIN_L = 7
P_SPIN_R = 8
P_ROTOR_TAU = 9
P_MAX_SPEED = 10
P_ESC_MIN = 11
P_ESC_MAX = 12
P_SERVO_MIN = 13
P_SERVO_MAX = 14
P_SERVO_CENTER = 15
P_SERVO_US_PER_RAD = 16
P_SERVO_RANGE = 17
P_SERVO_RATE = 18
P_SERVO_TAU = 19
P_SERVO_DEADBAND = 20
P_SERVO_DIR_L = 21
P_SERVO_DIR_R = 22
P_RHO = 23
P_DRAG_AREA = 24        # 3
P_COP = 27              # 3
P_ROTOR_DRAG = 30
P_FLAPPING = 31
P_PIVOT = 32            # 3
P_INERTIA = 35          # 9, row-major, about the pivot (test bed) or the CoG (flight)
P_INERTIA_INV = 44      # 9
P_RIG_VISCOUS = 53      # 3
P_RIG_COULOMB = 56      # 3
P_RIG_LIMITS = 59       # 3
P_RIG_STOP_K = 62
P_RIG_STOP_C = 63
P_GROUND_K = 64
P_GROUND_C = 65
P_GROUND_MU = 66
P_FLIGHT = 67           # 1.0 flight, 0.0 test bed
P_REACH = 68            # farthest contact point from the CoG (m)
P_N_CONTACTS = 69
P_CONTACTS = 70         # 3 × MAX_CONTACTS, body m
P_WIND_SPEED = P_CONTACTS + 3 * MAX_CONTACTS   # mean speed V, m/s
P_WIND_COS = P_WIND_SPEED + 1                  # cos / sin of the from-direction
P_WIND_SIN = P_WIND_SPEED + 2
P_WIND_INTENSITY = P_WIND_SPEED + 3
P_WIND_LENGTH = P_WIND_SPEED + 4
P_WIND_ONSET = P_WIND_SPEED + 5
P_WIND_TURBULENT = P_WIND_SPEED + 6            # 1.0 when the Dryden filter runs
P_RIG_NEAR_COS = P_WIND_SPEED + 7              # cos(min(roll, pitch limit, π)): stops near below
P_JET = P_WIND_SPEED + 8                       # 1.0 when the fan jet's hub gusts run
P_JET_SIGMA = P_WIND_SPEED + 9                 # σ of each span-differential gust, m/s
P_JET_MEAN = P_WIND_SPEED + 10                 # steady half-difference of the hubs' speeds, m/s
P_GUST_EDGEWISE = P_WIND_SPEED + 11            # thrust per (rad/s · m/s) of in-plane gust
P_GUST_AXIAL = P_WIND_SPEED + 12               # thrust per (rad/s · m/s) of axial (upward) gust
NP = P_WIND_SPEED + 13

# ------------------------------------------------------------------ MPU6050 state
# DLPF states (12: accel pole 1, pole 2 per axis, then gyro), biases (imu_link, SI), the time
# since the last read (s), whether the first input has come, and the filter coefficients of the
# last input step (recomputed when dt changes).
S_FILTER = 0            # 12
S_GYRO_BIAS = 12        # 3, rad/s
S_ACCEL_BIAS = 15       # 3, m/s²
S_SINCE_READ = 18
S_STARTED = 19
S_COEF_DT = 20          # NaN until the first step
S_ACCEL_POLE = 21
S_GYRO_POLE = 22
S_ACCEL_SIGMA = 23
S_GYRO_SIGMA = 24
NS = 25

# --------------------------------------------------------------- MPU6050 parameters
Q_MOUNT = 0             # 9, row-major R of imu_link in base_link (v_imu = Rᵀ·v_base)
Q_ACCEL_BANDWIDTH = 9   # Hz
Q_GYRO_BANDWIDTH = 10
Q_ACCEL_DENSITY = 11    # m/s²/√Hz
Q_GYRO_DENSITY = 12     # rad/s/√Hz
Q_GYRO_WALK = 13        # rad/s/√s
Q_ACCEL_WALK = 14       # m/s²/√s
Q_ACCEL_LSB = 15        # m/s²
Q_GYRO_LSB = 16         # rad/s
Q_QUANTIZE = 17         # 1.0 = round to the LSB
NQ = 18
