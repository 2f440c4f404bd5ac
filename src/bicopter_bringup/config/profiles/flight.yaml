description: simulated bicopter in free flight (6-DOF, ground contact), MultiWii 2.4 angle mode with the paper's flight gains, altitude hold at 1 m on ground truth
defaults: {clock: lockstep, duration: 30.0, wind: 0.0, seed: 1}   # lockstep: reproducible, load-proof
rmse_skip: 5.0          # s after the first attitude sample: arming, take-off and climb to 1 m
nodes:
  - name: plant
    package: bicopter_sim
    executable: plant
    loop: true
    parameters: {profile: default, mode: flight}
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
    param_files: [bicopter_control/pid_flight.yaml]
  - name: pid_pitch
    package: bicopter_control
    executable: pid
    loop: true
    param_files: [bicopter_control/pid_flight.yaml]
  - name: pid_yaw
    package: bicopter_control
    executable: pid
    loop: true
    param_files: [bicopter_control/pid_flight.yaml]
  - name: mixer
    package: bicopter_control
    executable: mixer
    loop: true
    param_files: [bicopter_control/mixer.yaml]
    # the simulated run arms itself 0.5 s after the first PID set (same checks as mixer/arm),
    # on the ground; the altitude loop (ground truth) then takes off and holds 1 m
    parameters: {auto_arm_after: 0.5, max_arm_throttle: 2000.0, throttle_source: altitude,
                 altitude_setpoint: 1.0, hover_throttle: 1653.0}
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
