"""Launch profiles: which nodes a run starts, with which parameter files, and what options set.

A profile is a YAML file in ``config/profiles/<name>.yaml`` of this package (or any path)::

    description: one line
    defaults: {clock: realtime, duration: 30.0, wind: 0.0, seed: 1}
    rmse_skip: 3.0                 # s at the start left out of the RMSE (default RMSE_SKIP_S)
    nodes:
      - name: plant                # node name (remapped with __node)
        package: bicopter_sim
        executable: plant
        loop: true                 # a loop node: gets lockstep:=true in lockstep, composed
                                   # with the others by --composed (lockstep: true = only the
                                   # parameter, for a source such as the setpoint node)
        param_files: [bicopter_sim/plant.yaml]   # PKG/FILE under PKG's config/, or a path
        parameters: {rig: testbed}
    options:                       # launcher option → node parameters (value × scale)
      wind: [{node: plant, parameter: wind_speed, scale: 0.514444}]
      seed: [{node: plant, parameter: seed}]
    record: {name: recorder, package: bicopter_bags, executable: recorder,
             parameter: output_dir}

The same file is read by the launcher (``bicopter launch``) and by the ``ros2 launch`` files
under ``launch/``.
"""

from dataclasses import dataclass, field
from pathlib import Path

from bicopter_common.config import config_file, load_yaml, share_dir
from bicopter_common.params import ConfigError

CLOCKS = ('realtime', 'lockstep')
OPTIONS = ('wind', 'seed', 'duration')


#: s after the first attitude sample that an RMSE leaves out unless the profile (``rmse_skip``)
#: or ``bicopter analyze --start`` says otherwise: gyro calibration (2 s), arming, spin-up. The
#: launcher and ``bicopter analyze`` both take it, so one run gives one RMSE.
RMSE_SKIP_S = 3.0


@dataclass
class NodeSpec:
    name: str
    package: str
    executable: str
    loop: bool = False
    param_files: list = field(default_factory=list)
    parameters: dict = field(default_factory=dict)
    lockstep: bool = False  # gets lockstep:=true in lockstep without being a loop node


@dataclass
class Profile:
    name: str
    path: Path
    description: str
    nodes: list
    defaults: dict
    options: dict
    record: dict
    rmse_skip: float


def profile_dir():
    return share_dir('bicopter_bringup') / 'config' / 'profiles'


def available_profiles():
    """Names of the installed profiles."""
    return sorted(p.stem for p in profile_dir().glob('*.yaml'))


def resolve_param_file(ref):
    """``PKG/FILE`` → that package's ``config/FILE``; anything else is a path."""
    p = Path(ref)
    if p.is_absolute() or p.exists():
        return p
    pkg, _, rest = str(ref).partition('/')
    if not rest:
        raise ConfigError(f'parameter file {ref!r}: write PACKAGE/FILE or a path')
    try:
        path = config_file(pkg, rest)
    except (FileNotFoundError, ImportError):
        raise ConfigError(f'parameter file {ref!r}: no package {pkg}') from None
    if not path.exists():
        raise ConfigError(f'parameter file {ref!r}: {path} does not exist')
    return path


def load_profile(name):
    """A :class:`Profile` by name (installed) or path; :class:`ConfigError` on a bad file."""
    path = Path(name)
    if not (path.suffix in ('.yaml', '.yml') and path.exists()):
        path = profile_dir() / f'{name}.yaml'
        if not path.exists():
            raise ConfigError(f'no profile {name!r}; available: {", ".join(available_profiles())}')
    try:
        data = load_yaml(path)
    except Exception as exc:  # yaml's errors: one line for the user
        raise ConfigError(f'profile {path}: {exc}'.splitlines()[0]) from None
    if not isinstance(data, dict) or not isinstance(data.get('nodes'), list):
        raise ConfigError(f'profile {path}: needs a list "nodes"')
    nodes = []
    for i, n in enumerate(data['nodes']):
        if not isinstance(n, dict) or not all(k in n for k in ('name', 'package', 'executable')):
            raise ConfigError(f'profile {path}: node {i} needs name, package and executable')
        nodes.append(NodeSpec(str(n['name']), str(n['package']), str(n['executable']),
                              bool(n.get('loop', False)), list(n.get('param_files') or []),
                              dict(n.get('parameters') or {}), bool(n.get('lockstep', False))))
    names = [n.name for n in nodes]
    if len(set(names)) != len(names):
        raise ConfigError(f'profile {path}: node names must be unique')
    options = data.get('options') or {}
    for opt, targets in options.items():
        for t in targets:
            if t.get('node') not in names:
                raise ConfigError(f'profile {path}: option {opt} targets unknown node '
                                  f'{t.get("node")!r}')
    defaults = {'clock': 'realtime', 'duration': 30.0, 'wind': 0.0, 'seed': 1}
    defaults.update(data.get('defaults') or {})
    if defaults['clock'] not in CLOCKS:
        raise ConfigError(f'profile {path}: clock must be one of {", ".join(CLOCKS)}')
    return Profile(path.stem, path, str(data.get('description', '')), nodes, defaults, options,
                   dict(data.get('record') or {}), float(data.get('rmse_skip', RMSE_SKIP_S)))


def _yaml_value(v):
    if isinstance(v, bool):
        return 'true' if v else 'false'
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (list, tuple)):
        return '[' + ', '.join(_yaml_value(x) for x in v) + ']'
    return str(v)


def node_parameters(profile, spec, clock, values, overrides=None):
    """Parameters given on the command line for ``spec``, in order, as ``{name: value}``.

    ``values`` holds the option values (``wind`` in knots, ``seed``, …); ``overrides`` is
    ``{'node.param': value}`` (or ``{'param': value}`` for every node that lists it).
    """
    params = dict(spec.parameters)
    if clock == 'lockstep':
        params['use_sim_time'] = True
        if spec.loop or spec.lockstep:
            params['lockstep'] = True
    for opt, targets in profile.options.items():
        if opt not in values or values[opt] is None:
            continue
        for t in targets:
            if t['node'] == spec.name:
                v = values[opt]
                if 'scale' in t:
                    v = float(v) * float(t['scale'])
                params[t['parameter']] = v
    for key, v in (overrides or {}).items():
        node, _, pname = key.rpartition('.')
        if node == spec.name:
            params[pname] = v
    return params


def node_arguments(profile, spec, clock, values, overrides=None):
    """``--ros-args`` of ``spec``: node name, parameter files, then ``-p`` values."""
    args = ['--ros-args', '-r', f'__node:={spec.name}']
    for ref in spec.param_files:
        args += ['--params-file', str(resolve_param_file(ref))]
    for k, v in node_parameters(profile, spec, clock, values, overrides).items():
        args += ['-p', f'{k}:={_yaml_value(v)}']
    return args
