# serial_bridge: a MultiWii 2.4 / Betaflight board over MSP (docs/bridge.md).
serial_bridge:
  ros__parameters:
    port: /tmp/bicopter_board     # /dev/ttyUSB0, socket://127.0.0.1:5762, rfc2217://host:port
    baud: 115200
    dialect: auto                 # auto | multiwii | betaflight
    plan: default                 # default | imu_fast | telemetry (per dialect) | custom (poll.*)
    reply_timeout: 0.0            # 0: by dialect (MultiWii 0.1 s, Betaflight 0.25 s)
    max_in_flight: 0              # 0: by dialect (MultiWii 4, Betaflight 2)
    parser_timeout: 0.05
    backoff_min: 0.05
    backoff_max: 0.5
    silence_reopen: 0.0           # >0 reopens a silent port; that resets an Arduino (DTR)!
    rt_priority: 20               # SCHED_FIFO of the link thread, 0 = normal (CAP_SYS_NICE/rtprio)
    frame_id: imu_link
    acc_per_g: 0.0                # 0: by dialect, API version and BOARD_INFO (see /diagnostics)
    gyro_per_dps: 0.0
    servo_index_left: 4           # MultiWii BI servos
    servo_index_right: 5
    rc_override: true
    rc_rate: 25.0                 # SET_RAW_RC keep-alive (MultiWii lapses ~0.14 s, Betaflight 0.1 s)
    deg_per_us: 0.2               # MultiWii angle mode, RC rate 1.0, expo 0
    channel_order: ''             # '' = AERT1234 (MultiWii) / AETR1234 (Betaflight)
    setpoint_timeout: 1.0         # stale setpoints: level + failsafe_throttle, and disarm
    failsafe_throttle: 1000.0
    arm_method: auto              # sticks (MultiWii) | aux (Betaflight)
    arm_aux_channel: 1
    arm_timeout: 2.0
    auto_arm: false               # once after the first connection (simulated board only)
    bench_test: false             # SET_MOTOR from actuators/command, disarmed only
    multiwii_dynbalance: false
    push_gains_on_connect: false  # false: the board's gains are read into roll.kp …
    gain_timeout: 0.5             # shortest wait; 3 x the measured round trips when longer
