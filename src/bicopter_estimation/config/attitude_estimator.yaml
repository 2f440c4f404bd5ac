# Defaults of the attitude_estimator node (bicopter_estimation). Units: s, rad, rad/s, m/s², g, Hz.
# `ros2 param describe attitude_estimator <name>` (or `bicopter param describe`) explains each.
attitude_estimator:
  ros__parameters:
    method: quaternion          # complementary | multiwii | quaternion | vqf
    lockstep: false
    mounting_rpy: [0.0, 0.0, 0.0]   # imu_link in base_link (ZYX); the profile YAML overrides it
    frame_id: base_link
    imu_frame_id: imu_link      # expected on imu/data_raw; others are counted (wrong_frame)
    calibration_time: 2.0
    calibration_gyro_tolerance: 0.0523599   # 3 °/s
    calibration_timeout: 10.0
    # complementary filter (paper eq2w17-19)
    cutoff_hz: 1.0                # alpha = 0.017 at 2.8 ms (the classic 0.98 filter)
    euler_kinematics: false
    # quaternion filter (tuned on BROAD trials 02, 07, 10; docs/estimation.md)
    tau_acc: 4.5
    tau_rest_bias: 1.0
    tau_motion_bias: 20.0
    tau_motion_bias_min: 2.0
    rest_th_gyr: 0.0349066      # 2 °/s
    rest_th_acc: 0.5
    rest_min_t: 1.5
    bias_clip: 0.0349066        # 2 °/s
    acc_reject: 0.0
    reject_max_t: 0.05
    # vqf
    vqf_tau_acc: 3.0
    # input checks: limits from the sensor's full scale (docs/estimation.md)
    max_gap: 0.1
    recovery_time: 1.0
    acc_full_scale_g: 8.0       # MPU6050 at +-8 g
    gyro_full_scale_dps: 2000.0 # MPU6050 at +-2000 deg/s
    # output covariance (docs/estimation.md, "Covariance"); unreliable (WARN) while the roll/pitch
    # stddev exceeds max_tilt_stddev
    orientation_stddev: 0.0174533   # 1 deg, the floor
    tilt_drift_rate: 0.00872665     # 0.5 deg/s
    yaw_drift_rate: 0.000872665     # 0.05 deg/s
    max_tilt_stddev: 0.0523599      # 3 deg
