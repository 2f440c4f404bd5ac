"""The ``bicopter`` command: what users need of the ``ros2`` CLI in a plain virtual environment."""
