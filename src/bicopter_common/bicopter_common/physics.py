"""Physical constants every package shares, in SI units."""

#: m/s²: standard gravity (ISO 80000-3), the MPU6050 datasheet's g and the estimators' and MSP
#: boards' unit of acceleration.
GRAVITY = 9.80665
#: m/s²: the paper's g (its model, ``vehicle_paper.yaml``), deliberately not :data:`GRAVITY`:
#: the simulated vehicles fall with it, so an accelerometer at rest in the simulator reads it.
PAPER_GRAVITY = 9.81
