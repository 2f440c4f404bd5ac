description: the test bed with the paper's textbook PID (pid_diskrit, corrected; gains tuned in the simulator) instead of MultiWii's angle mode
defaults: {clock: lockstep, duration: 30.0, wind: 0.0, seed: 1}   # lockstep: reproducible, load-proof
nodes:
  - name: plant
    package: bicopter_sim
    executable: plant
    loop: true
    # the fan is switched on at 8 s, as in the paper's runs (pitch starts to rise at ~8.4 s):
    # the vehicle calibrates, arms and holds level in still air first
    parameters: {profile: default, mode: testbed, wind_start_s: 8.0}
  - name: imu
    package: bicopter_sim
    executable: imu
    loop: true
    param_files: [bicopter_bringup/vehicle_mounting.yaml]
  - name: attitude_estimator
    package: bicopter_estimation
    executable: attitude_estimator
    loop: true
    param_files: [bicopter_estimation/attitude_estimator.yaml, bicopter_bringup/vehicle_mounting.yaml]
  - name: pid_roll
    package: bicopter_control
    executable: pid
    loop: true
    param_files: [bicopter_control/pid_textbook.yaml]
  - name: pid_pitch
    package: bicopter_control
    executable: pid
    loop: true
    param_files: [bicopter_control/pid_textbook.yaml]
  - name: pid_yaw
    package: bicopter_control
    executable: pid
    loop: true
    param_files: [bicopter_control/pid_textbook.yaml]
  - name: mixer
    package: bicopter_control
    executable: mixer
    loop: true
    param_files: [bicopter_control/mixer.yaml]
    # the simulated run arms itself 0.5 s after the first PID set (same checks as mixer/arm),
    # at the hover throttle, so the throttle-low arming check is opened up here
    parameters: {auto_arm_after: 0.5, max_arm_throttle: 2000.0}
  - name: setpoint
    package: bicopter_control
    executable: setpoint
    lockstep: true
    parameters: {mode: constant, throttle: 1650.0}
options:
  wind: [{node: plant, parameter: wind_speed_knots}]
  seed: [{node: plant, parameter: seed}, {node: imu, parameter: seed}]
record: {name: recorder, package: bicopter_bags, executable: recorder, parameter: output_dir,
         param_files: [bicopter_bags/recorder.yaml]}
