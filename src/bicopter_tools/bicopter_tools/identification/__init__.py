"""System identification of the bicopter on its test bed: ``bicopter identify BAG… -o
VEHICLE.yaml`` fits the vehicle from recorded runs (docs/identification.md).

ROS-free: :mod:`.recording` reads bags into series on the IMU grid, :mod:`.replay` replays the
commands through the compiled simulator for many candidate vehicles at once, :mod:`.fit` fits
them by least squares with intervals and identifiability, :mod:`.identify` is the pipeline,
:mod:`.report` writes the report, :mod:`.synthetic` makes recordings in process.
"""
