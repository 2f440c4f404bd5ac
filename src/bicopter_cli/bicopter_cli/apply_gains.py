"""``bicopter autotune --apply``: put a gain set on running PID nodes or on a board, read it back.

- ``nodes``: ``pid_<axis>`` for each tuned axis. The node's ``form`` is read first (it is fixed
  at start; gains of the other form are refused here, with what to do instead); the form's gain
  parameters are set in one atomic call — the node checks them together (MultiWii's u8 steps,
  ranges) and takes all or none — and read back.
- ``board``: the ``serial_bridge`` node's ``<axis>.kp|ki|kd`` and ``level.kp|ki|kd``, in
  MultiWii's GUI units, in one atomic call: the bridge sends one SET_PID, reads the PID table
  back and accepts the change only if the board holds it (docs/bridge.md); the parameters are
  read back after. The board has a single LEVEL PID for roll and pitch, so a set whose roll and
  pitch LEVEL gains differ is refused (tune with ``--shared-level``); textbook gains are refused
  (the board runs MultiWii's PID).

Every refusal is one line naming the node and the reason; nothing is half-applied on a node.
"""

from dataclasses import dataclass

from bicopter_tools.tuning.gains import AXES

BOARD_NODE = 'serial_bridge'
BOARD_TERMS = ('kp', 'ki', 'kd')


@dataclass
class Outcome:
    """What happened on one node: ``ok`` and a one-line ``line`` for the user."""

    node: str
    ok: bool
    line: str


def _fmt(values):
    return ', '.join(f'{k} {v:g}' if isinstance(v, float) else f'{k} {v}'
                     for k, v in values.items())


def _client(cli, node, timeout):
    from rcl_interfaces.srv import SetParametersAtomically

    from .param_verb import ParamClient, python_value, to_parameter_msg

    class Client(ParamClient):
        def get_values(self, names):
            return dict(zip(names, (python_value(v) for v in self.get(names))))

        def set_atomically(self, values):
            """``(ok, reason)`` of setting ``values`` (``{name: value}``) all or none."""
            msgs = [to_parameter_msg(n, v) for n, v in values.items()]
            resp = self._call(SetParametersAtomically, 'set_parameters_atomically',
                              SetParametersAtomically.Request(parameters=msgs))
            return resp.result.successful, resp.result.reason

    return Client(cli, node, timeout)


def _set_and_read_back(client, node, values):
    """Set ``values`` atomically on ``node`` and read them back; an :class:`Outcome`."""
    try:
        ok, reason = client.set_atomically(values)
        if not ok:
            return Outcome(node, False, f'{node}: refused: {reason or "no reason given"}')
        back = client.get_values(list(values))
    except (LookupError, TimeoutError) as exc:
        return Outcome(node, False, f'{node}: {exc}')
    differ = {k: back[k] for k in values if not _same(back[k], values[k])}
    if differ:
        return Outcome(node, False, f'{node}: accepted, but reads back {_fmt(differ)}')
    return Outcome(node, True, f'{node}: set and read back {_fmt(back)}')


def _same(a, b):
    if isinstance(a, float) or isinstance(b, float):
        return a is not None and b is not None and abs(float(a) - float(b)) <= 1e-9 * max(
            1.0, abs(float(b)))
    return a == b


def to_nodes(cli, gains, axes, timeout=10.0):
    """Apply the ``axes`` of ``gains`` to the running ``pid_<axis>`` nodes: [:class:`Outcome`]."""
    out = []
    for axis in axes:
        node = f'pid_{axis}'
        client = _client(cli, node, timeout)
        try:
            form = client.get_values(['form'])['form']
        except (LookupError, TimeoutError) as exc:
            out.append(Outcome(node, False, f'{node}: {exc}'))
            continue
        if form != gains.form:
            out.append(Outcome(node, False, f'{node}: refused: it runs the {form} form and '
                               f'these are {gains.form} gains (the form is fixed at start: '
                               'restart it with the result file as --params-file)'))
            continue
        out.append(_set_and_read_back(client, node, gains.node_values(axis)))
    return out


def board_values(gains, axes):
    """``({'roll.kp': …, 'level.kp': …}, None)`` of the bridge's parameters for ``axes``, or
    ``(None, reason)`` when the board cannot run these gains."""
    if gains.form != 'multiwii':
        return None, (f'{gains.form} gains cannot go on a board: it runs MultiWii\'s PID '
                      '(tune with --form multiwii)')
    values = {}
    for axis in axes:
        for term in BOARD_TERMS:
            values[f'{axis}.{term}'] = float(gains.axes[axis][term])
    levelled = [a for a in axes if a in ('roll', 'pitch')]
    if levelled:
        tables = {a: tuple(float(gains.axes[a][f'level_{t}']) for t in BOARD_TERMS)
                  for a in levelled}
        if len(set(tables.values())) > 1:
            text = ' and '.join(f'{a} {"/".join(f"{v:g}" for v in tables[a])}' for a in tables)
            return None, ('the board has one LEVEL PID for roll and pitch, these gains have '
                          f'two (level kp/ki/kd {text}): tune with --shared-level')
        for term, value in zip(BOARD_TERMS, tables[levelled[0]]):
            values[f'level.{term}'] = value
    return values, None


def to_board(cli, gains, axes, node=BOARD_NODE, timeout=15.0):
    """Apply the ``axes`` of ``gains`` to the board behind ``node`` (serial_bridge): a list with
    one :class:`Outcome`."""
    values, reason = board_values(gains, axes)
    if reason:
        return [Outcome(node, False, f'{node}: refused: {reason}')]
    return [_set_and_read_back(_client(cli, node, timeout), node, values)]


def apply(target, gains, axes, timeout=None, node=BOARD_NODE):
    """``target`` 'nodes' or 'board': [:class:`Outcome`], through a short-lived CLI node."""
    from .node_verb import CliNode
    unknown = [a for a in axes if a not in AXES]
    if unknown:
        raise ValueError(f'unknown axes {unknown}')
    if target not in ('nodes', 'board'):
        raise ValueError(f"--apply takes 'nodes' or 'board', not {target!r}")
    with CliNode() as cli:
        if target == 'nodes':
            return to_nodes(cli, gains, axes, timeout or 10.0)
        return to_board(cli, gains, axes, node, timeout or 15.0)
