"""Offline analysis of recorded runs (ROS-free: reads bags with rosbags).

:func:`~.series.load_run` turns a bag into numpy time series, :func:`~.metrics.analyze` computes
RMSE, step metrics, PID term breakdown and actuator saturation, :mod:`.report` formats tables
(Markdown, CSV, JSON) and :mod:`.plots` draws the paper-style figures.
"""
