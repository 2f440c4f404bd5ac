"""Newton-Euler bicopter plant (tilt rotors, ESC/motor and servo models, test-bed rig, wind) and
MPU6050 IMU model; nodes plant and imu.
"""
