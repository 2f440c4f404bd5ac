"""`ros2 launch bicopter_bringup testbed.launch.py [wind:=KN] [seed:=N] [clock:=realtime|lockstep]
[duration:=S]`: the `testbed` profile (config/profiles/testbed.yaml), every node its own process."""

from bicopter_bringup.ros2_launch import generate


def generate_launch_description():
    return generate('testbed')
