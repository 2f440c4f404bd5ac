# Defaults of the attitude_estimator node (bicopter_estimation). Units: s, rad, rad/s, m/s², g, Hz.
# `ros2 param describe attitude_estimator <name>` (or `bicopter param describe`) explains each.
attitude_estimator:
  ros__parameters:
    method: quaternion          # complementary | multiwii | quaternion | vqf
    lockstep: false
    mounting_rpy: [0.0, 0.0, 0.0]   # imu_link in base_link (ZYX); the profile YAML overrides it
    frame_id: base_link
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
    # input checks
    max_gap: 0.1
    recovery_time: 1.0
    acc_min_g: 0.3
    acc_max_g: 3.0
    acc_range: 78.3747          # 0.999 x 8 g (MPU6050 at +-8 g)
    gyro_range: 34.8717         # 0.999 x 2000 deg/s
    # output covariance and reliability
    orientation_stddev: 0.0174533   # 1 deg
    tilt_drift_rate: 0.00872665     # 0.5 deg/s
    yaw_drift_rate: 0.000872665     # 0.05 deg/s
    unreliable_after: 1.0
