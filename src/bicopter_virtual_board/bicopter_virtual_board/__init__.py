"""A virtual MultiWii 2.4 BI flight board: the firmware loop (MultiWii's estimator, angle-mode PID
and BI mixer on the simulated bicopter) answering MSP as MultiWii or Betaflight on a pty or TCP
port; process virtual_board. It stands where the hardware stands: no ROS.
"""
