"""``ros2 launch`` support: a LaunchDescription built from the same profile YAML as the launcher.

Used by ``launch/<profile>.launch.py``::

    ros2 launch bicopter_bringup testbed.launch.py wind:=8 clock:=lockstep seed:=3 duration:=30

Needs the ROS 2 ``launch`` and ``launch_ros`` packages (a ROS install; the PyPI virtual
environment has neither — use ``bicopter launch`` there). Every node is its own process with the
profile's parameter files and the options mapped to parameters as ``bicopter launch`` does;
``duration`` > 0 shuts the launch down after that many seconds of wall time; ``cpus`` and
``priority`` place the loop nodes as ``bicopter launch --cpus`` and ``--priority`` do.
"""


def generate(profile_name):
    """The LaunchDescription of profile ``profile_name``."""
    from launch import LaunchDescription
    from launch.actions import DeclareLaunchArgument, OpaqueFunction, Shutdown, TimerAction
    from launch.substitutions import LaunchConfiguration
    from launch_ros.actions import Node

    from bicopter_common import affinity

    from .profiles import load_profile, node_parameters, resolve_param_file

    profile = load_profile(profile_name)
    d = profile.defaults

    def nodes(context):
        def arg(name):
            return LaunchConfiguration(name).perform(context)
        clock = arg('clock')
        values = {'wind': float(arg('wind')), 'seed': int(arg('seed'))}
        cpus = affinity.loop_cpus(arg('cpus'), clock)
        priority = affinity.LOOP_PRIORITY if arg('priority') == 'auto' else arg('priority')
        if affinity.parse_priority(priority, what='priority') is None:
            priority = None
        actions = []
        for spec in profile.nodes:
            params = [str(resolve_param_file(ref)) for ref in spec.param_files]
            params.append(node_parameters(profile, spec, clock, values))
            env = {}
            if spec.loop and cpus:
                env[affinity.ENV] = cpus
            if spec.loop and priority:
                env[affinity.PRIORITY_ENV] = priority
            actions.append(Node(package=spec.package, executable=spec.executable,
                                name=spec.name, parameters=params, output='screen',
                                additional_env=env or None))
        duration = float(arg('duration'))
        if duration > 0:
            actions.append(TimerAction(period=duration, actions=[Shutdown(reason='duration')]))
        return actions

    return LaunchDescription([
        DeclareLaunchArgument('wind', default_value=str(d['wind']),
                              description='mean wind speed (knots)'),
        DeclareLaunchArgument('seed', default_value=str(d['seed']),
                              description='seed of wind and sensor noise'),
        DeclareLaunchArgument('clock', default_value=d['clock'],
                              description='realtime or lockstep'),
        DeclareLaunchArgument('cpus', default_value='auto',
                              description='CPUs of the loop nodes: auto (one CPU in lockstep), '
                                          'all, or a list like 1 (bicopter_common.affinity)'),
        DeclareLaunchArgument('priority', default_value='auto',
                              description='priority of the loop nodes: auto (nice:-10 where '
                                          'permitted), normal, or nice:N '
                                          '(bicopter_common.affinity)'),
        DeclareLaunchArgument('duration', default_value='0',
                              description='shut down after this many seconds (0 = run on)'),
        OpaqueFunction(function=nodes),
    ])
