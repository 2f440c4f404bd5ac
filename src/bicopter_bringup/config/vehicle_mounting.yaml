# Shared by the simulated IMU (to apply it) and the attitude estimator (to undo it): the mounting
# rotation of imu_link in base_link, ZYX roll, pitch, yaw in rad (docs/design.md, IMU topics). The paper's
# board sits level at the centre of the frame.
imu:
  ros__parameters:
    mounting_rpy: [0.0, 0.0, 0.0]
attitude_estimator:
  ros__parameters:
    mounting_rpy: [0.0, 0.0, 0.0]
