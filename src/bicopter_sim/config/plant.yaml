# Defaults of the bicopter_sim `plant` node (ROS parameter file). Units: s, kn, rad.
plant:
  ros__parameters:
    profile: default          # config/vehicle_<profile>.yaml: default | paper
    mode: testbed             # testbed | flight
    imu_period: 0.0028        # s, one step (the paper's 2.8 ms loop)
    substeps: 4               # physics dt = 0.7 ms (1428 Hz)
    wind_speed_knots: 0.0     # the paper's fan: 8, 9, 10 kn
    wind_direction: 0.0       # rad, wind comes from world +x (at the nose)
    turbulence: dryden        # dryden | none
    turbulence_intensity: 0.15
    turbulence_length_scale: 0.5
    seed: 0
    servo_dir_left: 1
    servo_dir_right: -1
    lockstep: false
    lockstep_resend_s: 0.5
    stall_timeout_s: 10.0     # lockstep: ERROR on /diagnostics after this long without a step
    command_timeout_s: 0.25
