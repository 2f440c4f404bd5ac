# Defaults of the bicopter_sim `imu` node (MPU6050 model; ROS parameter file). SI units.
imu:
  ros__parameters:
    imu_period: 0.0028            # s (357 Hz)
    frame_id: imu_link
    mounting_rpy: [0.0, 0.0, 0.0] # rad, imu_link in base_link (shared with the estimator)
    gyro_fs_sel: 3                # ±2000 °/s (MultiWii)
    accel_afs_sel: 2              # ±8 g (MultiWii)
    dlpf_cfg: 0                   # 260 Hz accel / 256 Hz gyro (MultiWii default)
    gyro_noise_density: 8.726646259971648e-05   # 0.005 °/s/√Hz
    accel_noise_density: 0.00392266  # 400 µg/√Hz
    gyro_bias_sigma: 0.008726646259971648       # 0.5 °/s
    accel_bias_sigma: 0.0980665                 # 10 mg
    gyro_bias_walk: 0.0001
    accel_bias_walk: 0.001
    seed: 1
    lockstep: false
