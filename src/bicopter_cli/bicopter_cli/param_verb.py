"""``bicopter param get|set|list|describe|dump|load``: ``ros2 param`` on the parameter services.

Works against any node that offers the standard ``rcl_interfaces`` parameter services. ``set``
reads the parameter's descriptor first and converts what the user typed to the declared type when
that loses nothing (``3`` for a double becomes ``3.0``, ``[1, 2]`` for a double array becomes
``[1.0, 2.0]``, ``5`` for a string becomes ``'5'``); anything else goes to the node as typed, and
a rejection prints the node's reason.
"""

import sys

from bicopter_common import services

from .node_verb import CliNode, absolute

HELP = 'get, set, list, describe, dump or load parameters of a running node (`ros2 param`)'

#: Seconds to wait for the node and its answer.
TIMEOUT = 10.0


def add_arguments(parser):
    sub = parser.add_subparsers(dest='param_verb', metavar='{get,set,list,describe,dump,load}')
    p = sub.add_parser('get', help='print a parameter value')
    p.add_argument('node_name')
    p.add_argument('parameter_names', nargs='+')
    p.add_argument('--hide-type', action='store_true', help='print only the value')
    p = sub.add_parser('set', help='set a parameter value (YAML syntax)')
    p.add_argument('node_name')
    p.add_argument('parameter_name')
    p.add_argument('value')
    p = sub.add_parser('list', help='list parameter names (of every node if none given)')
    p.add_argument('node_name', nargs='?')
    p.add_argument('--param-prefixes', nargs='+', default=[])
    p.add_argument('--param-type', action='store_true', help='print the type of each')
    p.add_argument('--filter', help='regular expression the names must match')
    p = sub.add_parser('describe', help='print descriptors (type, range, constraints)')
    p.add_argument('node_name')
    p.add_argument('parameter_names', nargs='+')
    p = sub.add_parser('dump', help='print the parameters as a ros2 params file')
    p.add_argument('node_name')
    p.add_argument('--output', '-o', help='write to this file instead of stdout')
    p = sub.add_parser('load', help='set parameters from a ros2 params file')
    p.add_argument('node_name')
    p.add_argument('parameter_file')
    p.add_argument('--no-use-wildcard', action='store_true',
                   help="ignore the '/**' section of the file")
    for p in sub.choices.values():
        p.add_argument('--timeout', type=float, default=TIMEOUT,
                       help='seconds to wait for the node (default %(default)s)')


# --- values ---------------------------------------------------------------------------------------

TYPE_NAMES = {1: 'boolean', 2: 'integer', 3: 'double', 4: 'string', 5: 'byte array',
              6: 'boolean array', 7: 'integer array', 8: 'double array', 9: 'string array'}


def python_value(pv):
    """``rcl_interfaces/ParameterValue`` → plain Python (lists, not arrays); None if not set."""
    from rclpy.parameter import parameter_value_to_python
    if pv.type == 0:
        return None
    value = parameter_value_to_python(pv)
    if not isinstance(value, (bool, int, float, str)):
        value = [v if not isinstance(v, bytes) else ord(v) for v in value]
    return value


def describe_value(pv):
    """The line ``ros2 param get`` prints (``Double value is: 3.3``)."""
    value = python_value(pv)
    if value is None:
        return 'Parameter not set.'
    kind = {1: 'Boolean value is', 2: 'Integer value is', 3: 'Double value is',
            4: 'String value is', 5: 'Byte values are', 6: 'Boolean values are',
            7: 'Integer values are', 8: 'Double values are', 9: 'String values are'}[pv.type]
    return f'{kind}: {value}'


def parse_value(text):
    """What the user typed, read as YAML (``3`` int, ``3.0`` float, ``true``, ``[1, 2]``)."""
    import yaml
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        return text
    if value is None:
        return text
    return value


def coerce(value, declared_type, text=None):
    """Convert ``value`` to ``declared_type`` (a ``ParameterType`` int) when nothing is lost."""
    def is_int(v):
        return isinstance(v, int) and not isinstance(v, bool)
    if declared_type == 3 and is_int(value):
        return float(value)
    if declared_type == 2 and isinstance(value, float) and value.is_integer():
        return int(value)
    if declared_type == 4 and not isinstance(value, str):
        return text if text is not None else str(value)
    if declared_type == 8 and isinstance(value, list) and all(is_int(v) or isinstance(v, float)
                                                              for v in value):
        return [float(v) for v in value]
    if declared_type == 7 and isinstance(value, list) and all(
            is_int(v) or (isinstance(v, float) and v.is_integer()) for v in value):
        return [int(v) for v in value]
    if declared_type == 9 and isinstance(value, list):
        return [v if isinstance(v, str) else str(v) for v in value]
    return value


def to_parameter_msg(name, value):
    from rclpy.parameter import Parameter
    if isinstance(value, list) and not value:
        raise ValueError('an empty list has no type; give at least one element')
    if isinstance(value, dict):
        raise ValueError(f'{name}: a mapping is not a parameter value')
    return Parameter(name, value=value).to_parameter_msg()


# --- services ---------------------------------------------------------------------------------

class ParamClient:
    """The parameter services of one remote node."""

    def __init__(self, cli, node_name, timeout):
        self.cli = cli
        self.node_name = absolute(node_name)
        self.timeout = timeout
        self._clients = {}

    def prepare(self):
        """Create the service clients now, so they match the node's servers while the CLI
        looks for the node."""
        from rcl_interfaces.srv import (DescribeParameters, GetParameters, ListParameters,
                                        SetParameters)
        for srv_type, service in ((GetParameters, 'get_parameters'),
                                  (SetParameters, 'set_parameters'),
                                  (ListParameters, 'list_parameters'),
                                  (DescribeParameters, 'describe_parameters')):
            self._client(srv_type, service)

    def _client(self, srv_type, service):
        if service not in self._clients:
            self._clients[service] = self.cli.node.create_client(
                srv_type, f'{self.node_name}/{service}')
        return self._clients[service]

    def _call(self, srv_type, service, request):
        client = self._client(srv_type, service)
        if not self.cli.wait_until(client.service_is_ready, self.timeout):
            raise LookupError(f'{self.node_name} offers no {service} service '
                              f'(waited {self.timeout:g} s)')
        response = services.call(client, request, self.cli.wait_until, self.timeout)
        if response is None:
            raise TimeoutError(f'{self.node_name}/{service} did not answer in '
                               f'{self.timeout:g} s')
        return response

    def get(self, names):
        from rcl_interfaces.srv import GetParameters
        return self._call(GetParameters, 'get_parameters',
                          GetParameters.Request(names=list(names))).values

    def list(self, prefixes=()):
        from rcl_interfaces.srv import ListParameters
        resp = self._call(ListParameters, 'list_parameters',
                          ListParameters.Request(prefixes=list(prefixes)))
        return sorted(resp.result.names)

    def describe(self, names):
        from rcl_interfaces.srv import DescribeParameters
        return self._call(DescribeParameters, 'describe_parameters',
                          DescribeParameters.Request(names=list(names))).descriptors

    def set(self, parameters):
        """Set ``[(name, value)]`` one by one (so one rejection does not stop the others)."""
        from rcl_interfaces.srv import SetParameters
        msgs = [to_parameter_msg(n, v) for n, v in parameters]
        resp = self._call(SetParameters, 'set_parameters', SetParameters.Request(parameters=msgs))
        return [(r.successful, r.reason) for r in resp.results]


def main(args):
    if args.param_verb is None:
        print('usage: bicopter param {get,set,list,describe,dump,load} …', file=sys.stderr)
        return 2
    with CliNode() as cli:
        try:
            if args.param_verb == 'list' and not args.node_name:
                return _list_all(cli, args)
            client = ParamClient(cli, args.node_name, args.timeout)
            client.prepare()
            cli.find_node(client.node_name, args.timeout)
            return globals()[f'_{args.param_verb}'](client, args)
        except (LookupError, TimeoutError, ValueError, OSError) as exc:
            print(exc, file=sys.stderr)
            return 1


def _get(client, args):
    values = client.get(args.parameter_names)
    for name, pv in zip(args.parameter_names, values):
        prefix = f'{name}: ' if len(args.parameter_names) > 1 else ''
        if args.hide_type:
            value = python_value(pv)
            print(prefix + ('Parameter not set.' if value is None else str(value)))
        else:
            print(prefix + describe_value(pv))
    return 0 if all(pv.type for pv in values) else 1


def _set(client, args):
    value = parse_value(args.value)
    descriptor = client.describe([args.parameter_name])
    if descriptor and descriptor[0].type:
        value = coerce(value, descriptor[0].type, args.value)
    (ok, reason), = client.set([(args.parameter_name, value)])
    if ok:
        print('Set parameter successful')
        return 0
    print(f'Set parameter failed: {reason}' if reason else 'Set parameter failed',
          file=sys.stderr)
    return 1


def _filtered(names, args):
    import re
    if args.filter:
        try:
            pattern = re.compile(args.filter)
        except re.error as exc:
            raise ValueError(f"--filter '{args.filter}' is not a regular expression: {exc}")
        names = [n for n in names if pattern.search(n)]
    return names


def _print_names(client, names, args, indent='  '):
    types = {}
    if args.param_type and names:
        types = {n: TYPE_NAMES.get(d.type, 'not set')
                 for n, d in zip(names, client.describe(names))}
    for n in names:
        print(f'{indent}{n}' + (f' (type: {types[n]})' if n in types else ''))


def _list(client, args):
    names = _filtered(client.list(args.param_prefixes), args)
    print(f'{client.node_name}:')
    _print_names(client, names, args)
    return 0


def _list_all(cli, args):
    cli.settle(args.timeout)
    services = dict(cli.node.get_service_names_and_types())
    for full in cli.node_names():
        if f'{full}/list_parameters' not in services:
            continue
        client = ParamClient(cli, full, args.timeout)
        try:
            names = _filtered(client.list(args.param_prefixes), args)
        except (LookupError, TimeoutError) as exc:
            print(exc, file=sys.stderr)
            continue
        print(f'{full}:')
        _print_names(client, names, args)
    return 0


def _describe(client, args):
    for name, d in zip(args.parameter_names, client.describe(args.parameter_names)):
        print(f'Parameter name: {name}')
        print(f'  Type: {TYPE_NAMES.get(d.type, "not set")}')
        if d.description:
            print(f'  Description: {d.description}')
        if d.additional_constraints:
            print(f'  Additional constraints: {d.additional_constraints}')
        if d.read_only:
            print('  Read only: true')
        for r in d.floating_point_range:
            print(f'  Min value: {r.from_value}\n  Max value: {r.to_value}'
                  + (f'\n  Step: {r.step}' if r.step else ''))
        for r in d.integer_range:
            print(f'  Min value: {r.from_value}\n  Max value: {r.to_value}'
                  + (f'\n  Step: {r.step}' if r.step else ''))
    return 0


def dump_parameters(client):
    """``{node: {'ros__parameters': {…}}}`` with nested dicts for dotted names, as ros2 dumps."""
    names = client.list()
    values = client.get(names) if names else []
    params = {}
    for name, pv in zip(names, values):
        value = python_value(pv)
        if value is None:
            continue
        section = params
        *parents, leaf = name.split('.')
        for part in parents:
            section = section.setdefault(part, {})
        section[leaf] = value
    return {client.node_name: {'ros__parameters': params}}


def _dump(client, args):
    import yaml
    text = yaml.safe_dump(dump_parameters(client), default_flow_style=False, sort_keys=True)
    if args.output:
        with open(args.output, 'w', encoding='utf-8') as f:
            f.write(text)
        print(f'Saved parameters of {client.node_name} to {args.output}')
    else:
        print(text, end='')
    return 0


def _flatten(section, prefix=''):
    for key, value in section.items():
        name = f'{prefix}{key}'
        if isinstance(value, dict):
            yield from _flatten(value, name + '.')
        else:
            yield name, value


def file_parameters(data, node_name, use_wildcard=True):
    """``[(name, value)]`` for ``node_name`` from a parsed params file (``/**`` first)."""
    if not isinstance(data, dict):
        raise ValueError('not a ros2 parameter file (expected a mapping of node names)')
    keys = (['/**', '**'] if use_wildcard else []) + [node_name, node_name.lstrip('/')]
    found = False
    out = {}
    for key in keys:
        section = data.get(key)
        if not isinstance(section, dict):
            continue
        if 'ros__parameters' not in section or not isinstance(section['ros__parameters'], dict):
            raise ValueError(f"section '{key}' has no 'ros__parameters' mapping")
        found = True
        out.update(dict(_flatten(section['ros__parameters'])))
    if not found:
        raise ValueError(f"no section for {node_name} in the file (has: "
                         f"{', '.join(map(str, data)) or 'nothing'})")
    return list(out.items())


def _load(client, args):
    import yaml
    try:
        with open(args.parameter_file, encoding='utf-8') as f:
            data = yaml.safe_load(f)
    except yaml.YAMLError as exc:
        raise ValueError(f'{args.parameter_file}: not YAML: {str(exc).splitlines()[0]}')
    try:
        params = file_parameters(data, client.node_name, not args.no_use_wildcard)
    except ValueError as exc:
        raise ValueError(f'{args.parameter_file}: {exc}')
    names = [n for n, _ in params]
    descriptors = dict(zip(names, client.describe(names)))
    current = dict(zip(names, (python_value(v) for v in client.get(names))))
    params = [(n, coerce(v, descriptors[n].type) if descriptors[n].type else v)
              for n, v in params]
    status = 0
    for (name, value) in params:
        if descriptors[name].read_only and current[name] == value:
            continue  # a dump holds read-only values too; unchanged ones need no set
        (ok, reason), = client.set([(name, value)])
        if ok:
            print(f'Set parameter {name} successful')
        else:
            status = 1
            print(f'Set parameter {name} failed' + (f': {reason}' if reason else ''),
                  file=sys.stderr)
    return status
