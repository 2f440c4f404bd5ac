# virtual_board: the simulated MultiWii 2.4 BI board (options as its --long-options).
virtual_board:
  ros__parameters:
    pty: /tmp/bicopter_board
    baud: 115200
    mode: testbed
    profile: default
    wind_knots: 0.0
    seed: 0
    rc_rate: 100
    rc_expo: 0
    arm_aux: 0
    dialect: multiwii             # multiwii | betaflight (its 4.5 personality; use arm_aux 1)
    acc_1g: 2048                  # betaflight: accelerometer counts per g (256 = its simulator)
