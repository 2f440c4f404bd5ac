"""Executable ``container``: several nodes, of any of our packages, in one process and executor.

    ros2 run bicopter_common container '<json>'
    python -m bicopter_common.container '<json>'

``<json>`` is a list of ``{"package": P, "executable": E, "args": [...]}``; each ``args`` is that
node's own ``--ros-args …`` (name remap, parameter files, ``-p``), exactly what ``ros2 run P E``
would get. The node class comes from the ``bicopter_nodes`` entry point named E of distribution
P (each package's ``setup.py`` lists its node classes there next to its ``console_scripts``),
so the same classes run as in separate processes; only the transport changes: a loop message
from one node of the process to another goes on the process's bus (:mod:`.local_bus`: no DDS
write nor take, no process wake-up; DDS only for subscribers outside the process) and one
executor thread runs every callback. The rclpy counterpart of a C++ component container with
intra-process communication, for ``bicopter launch PROFILE --composed``.
"""

from importlib import metadata
import json
import sys

from . import local_bus
from .node_main import run_node
from .params import ConfigError

GROUP = 'bicopter_nodes'


def node_class(package, executable):
    """The Node class registered as ``executable`` by ``package``; ConfigError with what exists."""
    try:
        dist = metadata.distribution(package)
    except metadata.PackageNotFoundError:
        raise ConfigError(f'container: package {package!r} not found') from None
    entries = {ep.name: ep for ep in dist.entry_points if ep.group == GROUP}
    if executable not in entries:
        have = ', '.join(sorted(entries)) or 'none'
        raise ConfigError(f'container: {package} has no composable node {executable!r} '
                          f'(has: {have})')
    return entries[executable].load()


def parse(text):
    """``[(package, executable, args)]`` of the JSON argument; ConfigError with one line."""
    try:
        items = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ConfigError(f'container: argument is not JSON: {exc}') from None
    if not isinstance(items, list) or not items:
        raise ConfigError('container: expected a non-empty JSON list of '
                          '{"package", "executable", "args"}')
    out = []
    for item in items:
        if not isinstance(item, dict) or not all(
                isinstance(item.get(k), str) for k in ('package', 'executable')):
            raise ConfigError('container: every entry needs "package" and "executable" strings')
        args = item.get('args', [])
        if not isinstance(args, list) or not all(isinstance(a, str) for a in args):
            raise ConfigError('container: "args" must be a list of strings')
        out.append((item['package'], item['executable'], args))
    return out


def main(args=None):
    argv = sys.argv[1:] if args is None else list(args)

    def nodes():
        cli = [a for a in argv if not a.startswith('--ros-args')][:1]
        if not cli:
            raise ConfigError('container: give the node list as one JSON argument')
        entries = parse(cli[0])
        classes = [node_class(package, exe) for package, exe, _ in entries]
        local_bus.enable()
        return [cls(cli_args=node_args, use_global_arguments=False)
                for cls, (_, _, node_args) in zip(classes, entries)]
    run_node(nodes, args=['--ros-args'])


if __name__ == '__main__':
    main()
