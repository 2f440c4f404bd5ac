description: the virtual MultiWii 2.4 BI board (its own estimator, angle-mode PID and mixer at 357 Hz on the simulated test bed) on a pty, read over MSP by serial_bridge; its IMU feeds the estimator as real data would (docs/bridge.md)
defaults: {clock: realtime, duration: 30.0, wind: 0.0, seed: 1}
rmse_skip: 4.0          # s: gyro calibration (1.4 s) and stick arming
nodes:
  - name: virtual_board
    package: bicopter_virtual_board
    executable: virtual_board
    param_files: [bicopter_virtual_board/virtual_board.yaml]
  - name: serial_bridge
    package: bicopter_bridge
    executable: serial_bridge
    param_files: [bicopter_bridge/serial_bridge.yaml]
    # the simulated board is armed by the bridge (RC sticks over MSP) once it has calibrated
    parameters: {port: /tmp/bicopter_board, auto_arm: true}
  - name: attitude_estimator
    package: bicopter_estimation
    executable: attitude_estimator
    param_files: [bicopter_estimation/attitude_estimator.yaml, bicopter_bringup/vehicle_mounting.yaml]
  - name: setpoint
    package: bicopter_control
    executable: setpoint
    parameters: {mode: constant, throttle: 1600.0}
options:
  wind: [{node: virtual_board, parameter: wind_knots}]
  seed: [{node: virtual_board, parameter: seed}]
record: {name: recorder, package: bicopter_bags, executable: recorder, parameter: output_dir,
         param_files: [bicopter_bags/recorder.yaml]}
