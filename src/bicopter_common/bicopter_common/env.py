"""ROS environment for the graph: DDS on loopback and shared memory only, a dedicated domain.

Fast DDS binds and multicasts on every interface unless told otherwise, and with
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` rmw_fastrtps 8.4 still adds a UDPv4 transport that
binds every interface (``0.0.0.0`` and each address; measured by
``benchmarks/bench_dds_sockets.py``). So everything this project starts (launcher, CLI, tests,
demo) gets the Fast DDS profile :data:`PROFILE` (shared memory, and UDPv4 on 127.0.0.1 with
unicast discovery) through ``FASTRTPS_DEFAULT_PROFILES_FILE``, with the discovery range
``SYSTEM_DEFAULT`` so that rmw_fastrtps leaves the profile's transports as they are.

A user who has set the variables keeps theirs: their own ``FASTRTPS_DEFAULT_PROFILES_FILE``, a
discovery range other than ``LOCALHOST`` (``SUBNET`` is the switch that opens the network for a
graph spread over several machines), another ``RMW_IMPLEMENTATION``, their ``ROS_DOMAIN_ID``.
``LOCALHOST``, theirs or the default, is carried out by the profile.
"""

import os
from pathlib import Path
import sys

DEFAULT_DOMAIN_ID = 57
PROFILE = Path(__file__).with_name('fastdds_loopback.xml')
PROFILE_VARIABLE = 'FASTRTPS_DEFAULT_PROFILES_FILE'  # Fast DDS 2.x's name for it
RANGE_VARIABLE = 'ROS_AUTOMATIC_DISCOVERY_RANGE'
FASTDDS_RMWS = ('rmw_fastrtps_cpp', 'rmw_fastrtps_dynamic_cpp')


def loopback_profile_applies(env):
    """Whether :func:`ros_environment` gives ``env`` the loopback profile: Fast DDS is the
    middleware, no profile file of the user's (none, or this one), a discovery range unset,
    ``LOCALHOST``, or the ``SYSTEM_DEFAULT`` that goes with this profile, and the profile
    installed."""
    ours = env.get(PROFILE_VARIABLE, '') == str(PROFILE)
    ranges = ('', 'LOCALHOST', 'SYSTEM_DEFAULT') if ours else ('', 'LOCALHOST')
    return (env.get('RMW_IMPLEMENTATION') or FASTDDS_RMWS[0]) in FASTDDS_RMWS \
        and (ours or not env.get(PROFILE_VARIABLE)) and env.get(RANGE_VARIABLE, '') in ranges \
        and PROFILE.is_file()  # missing, SYSTEM_DEFAULT would mean Fast DDS's wide-open default


def ros_environment(base=None, domain_id=None):
    """Return a copy of ``base`` (default ``os.environ``) fit to start ROS processes in.

    When :func:`loopback_profile_applies`, ``FASTRTPS_DEFAULT_PROFILES_FILE`` becomes
    :data:`PROFILE` and ``ROS_AUTOMATIC_DISCOVERY_RANGE`` ``SYSTEM_DEFAULT``; otherwise the range
    becomes ``LOCALHOST`` unless already set. ``ROS_DOMAIN_ID`` becomes ``domain_id`` when given,
    else keeps the user's value, else :data:`DEFAULT_DOMAIN_ID`. The virtual environment's prefix
    is added to ``AMENT_PREFIX_PATH`` so ``ament_index_python`` finds the packages the PyPI
    wheels installed there.
    """
    env = dict(os.environ if base is None else base)
    if loopback_profile_applies(env):
        env[PROFILE_VARIABLE] = str(PROFILE)
        env[RANGE_VARIABLE] = 'SYSTEM_DEFAULT'
    else:
        env.setdefault(RANGE_VARIABLE, 'LOCALHOST')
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
    """Apply :func:`ros_environment` to this process (before its first ROS participant: Fast
    DDS reads its profile file once per process)."""
    os.environ.update(ros_environment(domain_id=domain_id))
