# The paper's test-bed gain table (tab:testbed) = MultiWii 2.4's defaults, in the MultiWii form.
# Values as MultiWii's GUI shows them: kp = P8/10, ki = I8/1000, kd = D8 (u8 integers on the board).
# LEVEL (angle) gains are MultiWii's defaults P8 90, I8 10, D8 100, shown as 9.0, 0.010, 100.
pid_roll:
  ros__parameters: {axis: roll, form: multiwii, kp: 3.3, ki: 0.030, kd: 23.0,
                    level_kp: 9.0, level_ki: 0.010, level_kd: 100.0}
pid_pitch:
  ros__parameters: {axis: pitch, form: multiwii, kp: 3.3, ki: 0.030, kd: 23.0,
                    level_kp: 9.0, level_ki: 0.010, level_kd: 100.0}
pid_yaw:
  ros__parameters: {axis: yaw, form: multiwii, kp: 6.8, ki: 0.045, kd: 0.0}
