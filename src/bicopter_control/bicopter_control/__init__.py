"""Attitude control: textbook and MultiWii PID, the bicopter (BI) mixer with arming and failsafe,
setpoint sources, altitude loop, pole-placement tuning; nodes pid, mixer, setpoint.
"""
