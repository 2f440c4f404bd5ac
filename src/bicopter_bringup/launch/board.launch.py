"""`ros2 launch bicopter_bringup board.launch.py [wind:=KN] [seed:=N] [duration:=S]`: the `board`
profile (config/profiles/board.yaml): the virtual MultiWii 2.4 board on a pty, serial_bridge,
the attitude estimator and a setpoint source, every one its own process (docs/bridge.md)."""

from bicopter_bringup.ros2_launch import generate


def generate_launch_description():
    return generate('board')
