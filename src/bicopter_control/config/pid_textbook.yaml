# The paper's textbook PID (pid_diskrit, corrected) with gains tuned in the simulator on the default
# vehicle: kp µs/rad, ki µs/(rad·s), kd µs·s/rad; derivative from the gyro (derivative on
# measurement), output ±500 µs, integral ±200 µs. docs/control.md explains the units.
pid_roll:
  ros__parameters: {axis: roll, form: textbook, kp: 400.0, ki: 200.0, kd: 30.0, d_source: gyro}
pid_pitch:
  ros__parameters: {axis: pitch, form: textbook, kp: 400.0, ki: 200.0, kd: 30.0, d_source: gyro}
pid_yaw:
  ros__parameters: {axis: yaw, form: textbook, kp: 300.0, ki: 50.0, kd: 40.0, d_source: gyro}
