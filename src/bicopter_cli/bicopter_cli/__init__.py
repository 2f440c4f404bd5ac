"""The ``bicopter`` command: what users need of the ``ros2`` CLI in a plain virtual environment,
and the project's own verbs (launch, tune, autotune, sweep, analyze, experiment, gui, msp)."""
