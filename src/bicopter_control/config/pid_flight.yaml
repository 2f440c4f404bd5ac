# The paper's flight gain table (tab:pid terbang) in the MultiWii form (GUI values: P8/10, I8/1000,
# D8): roll P8 13 I8 30 D8 20, pitch 13 108 12, yaw 1 10 16. LEVEL gains: MultiWii's defaults.
pid_roll:
  ros__parameters: {axis: roll, form: multiwii, kp: 1.3, ki: 0.030, kd: 20.0,
                    level_kp: 9.0, level_ki: 0.010, level_kd: 100.0}
pid_pitch:
  ros__parameters: {axis: pitch, form: multiwii, kp: 1.3, ki: 0.108, kd: 12.0,
                    level_kp: 9.0, level_ki: 0.010, level_kd: 100.0}
pid_yaw:
  ros__parameters: {axis: yaw, form: multiwii, kp: 0.1, ki: 0.010, kd: 16.0}
