"""`ros2 launch bicopter_bringup flight.launch.py [wind:=KN] [seed:=N] [clock:=realtime|lockstep]
[duration:=S]`: the `flight` profile (config/profiles/flight.yaml), every node its own process."""

from bicopter_bringup.ros2_launch import generate


def generate_launch_description():
    return generate('flight')
