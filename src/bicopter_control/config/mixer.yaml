# MultiWii 2.4 BI mixer defaults (µs). Directions: FLU torque demands on mirror-mounted servos
# (PWM above centre tilts the left rotor forward, the right one backward): pitch +1/-1 as
# MultiWii's default, yaw -1/-1 (MultiWii's yaw gyro is clockwise-positive, ours FLU).
mixer:
  ros__parameters:
    min_throttle: 1150.0
    max_throttle: 1850.0
    min_command: 1000.0
    idle_below_min_check: true   # MINCHECK: armed, throttle below min_check → motors idle
    min_check: 1100.0
    servo_min: 1020.0
    servo_max: 2000.0
    servo_middle_left: 1500.0
    servo_middle_right: 1500.0
    dir_pitch_left: 1
    dir_pitch_right: -1
    dir_yaw_left: -1
    dir_yaw_right: -1
    failsafe_timeout: 0.75   # s: docs/control.md, "Arming and failsafe", says why
    failsafe_throttle: 1000.0
