"""Executable ``loop``: several of this package's nodes in one process, one executor.

    bicopter run bicopter_control loop '<json>'

``<json>`` is a list of ``{"executable": "pid" | "mixer" | "setpoint", "args": [...]}``; each
``args`` is that node's own ``--ros-args …`` (name remap, parameter files, ``-p``), exactly what
the node would get as a process of its own. The same node classes run; only the transport changes
(no process hop between the PIDs and the mixer, one executor thread). The launcher uses it for
``bicopter launch PROFILE --composed``.
"""

import json
import sys

from bicopter_common.node_main import run_node
from bicopter_common.params import ConfigError

from .mixer_node import MixerNode
from .pid_node import PidNode
from .setpoint_node import SetpointNode

CLASSES = {'pid': PidNode, 'mixer': MixerNode, 'setpoint': SetpointNode}


def parse(text):
    """The node list of the JSON argument; ConfigError with one line when it is not usable."""
    try:
        items = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ConfigError(f'loop: argument is not JSON: {exc}') from None
    if not isinstance(items, list) or not items:
        raise ConfigError('loop: expected a non-empty JSON list of {"executable", "args"}')
    out = []
    for item in items:
        exe = item.get('executable') if isinstance(item, dict) else None
        if exe not in CLASSES:
            raise ConfigError(f'loop: executable must be one of {", ".join(CLASSES)}; got {exe!r}')
        args = item.get('args', [])
        if not isinstance(args, list) or not all(isinstance(a, str) for a in args):
            raise ConfigError('loop: "args" must be a list of strings')
        out.append((exe, args))
    return out


def main(args=None):
    argv = sys.argv[1:] if args is None else list(args)

    def nodes():
        cli = [a for a in argv if not a.startswith('--ros-args')][:1]
        if not cli:
            raise ConfigError('loop: give the node list as one JSON argument')
        return [CLASSES[exe](cli_args=node_args, use_global_arguments=False)
                for exe, node_args in parse(cli[0])]
    run_node(nodes, args=['--ros-args'])


if __name__ == '__main__':
    main()
