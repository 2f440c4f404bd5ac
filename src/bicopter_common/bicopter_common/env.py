"""ROS environment for the graph: DDS discovery on loopback and a dedicated domain.

Fast DDS multicasts discovery on every interface unless told otherwise; everything this project
starts (launcher, tests, CI, demo) keeps it on the host. A user who has set the variables keeps
theirs.
"""

import os
import sys

DEFAULT_DOMAIN_ID = 57


def ros_environment(base=None, domain_id=None):
    """Return a copy of ``base`` (default ``os.environ``) fit to start ROS processes in.

    ``ROS_AUTOMATIC_DISCOVERY_RANGE`` becomes ``LOCALHOST`` unless already set; ``ROS_DOMAIN_ID``
    becomes ``domain_id`` when given, else keeps the user's value, else :data:`DEFAULT_DOMAIN_ID`.
    The virtual environment's prefix is added to ``AMENT_PREFIX_PATH`` so ``ament_index_python``
    finds the packages the PyPI wheels installed there.
    """
    env = dict(os.environ if base is None else base)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    if domain_id is not None:
        env['ROS_DOMAIN_ID'] = str(int(domain_id))
    else:
        env.setdefault('ROS_DOMAIN_ID', str(DEFAULT_DOMAIN_ID))
    prefixes = [p for p in env.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    if sys.prefix not in prefixes:
        prefixes.append(sys.prefix)
    env['AMENT_PREFIX_PATH'] = os.pathsep.join(prefixes)
    env.setdefault('PYTHONUNBUFFERED', '1')
    return env


def apply_ros_environment(domain_id=None):
    """Apply :func:`ros_environment` to this process (before ``rclpy.init``)."""
    os.environ.update(ros_environment(domain_id=domain_id))
