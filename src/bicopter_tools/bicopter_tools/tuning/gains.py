"""Gain sets of the three PID nodes, in the nodes' own parameter names and units.

A :class:`GainSet` is what ``pid_roll``, ``pid_pitch`` and ``pid_yaw`` would be started with: a
form ('multiwii': MultiWii 2.4 angle mode, gains as its GUI shows them, kp = P8/10, ki = I8/1000,
kd = D8 and the same for ``level_*``; 'textbook': the paper's ``pid_diskrit`` in µs per rad) and
per axis the parameters of ``bicopter_control``'s PID node. It reads and writes ros2 params files
and builds the same controller cores the node builds.
"""

from dataclasses import dataclass, field
import math

import yaml

from bicopter_common.board_units import GAIN_SCALE, MULTIWII
from bicopter_common.physics import PAPER_GRAVITY

AXES = ('roll', 'pitch', 'yaw')
FORMS = ('multiwii', 'textbook')
#: Parameters of the PID node that are gains (change at run time), per form.
GAIN_NAMES = {
    'multiwii': ('kp', 'ki', 'kd', 'level_kp', 'level_ki', 'level_kd', 'dyn_thr_pid', 'mag_kp'),
    'textbook': ('kp', 'ki', 'kd', 'i_limit', 'out_limit', 'd_source', 'd_lpf_hz'),
}
#: MultiWii's integer steps per gain parameter of the PID node: GUI value × scale is the u8 the
#: board stores (``board_units.GAIN_SCALE``; the LEVEL PID's terms step as the axes' do).
MULTIWII_SCALE = {prefix + term: scale
                  for term, scale in GAIN_SCALE[MULTIWII].items() for prefix in ('', 'level_')}


def node_defaults(axis, form):
    """The PID node's declared default of every gain parameter of ``axis`` in ``form``."""
    from bicopter_control.pid_params import gain_specs
    names = GAIN_NAMES[form] + ('heading_hold',)
    return {p.name: p.default for p in gain_specs(axis, form) if p.name in names}


@dataclass(frozen=True)
class GainSet:
    """``form`` and ``axes``: ``{axis: {parameter: value}}`` for roll, pitch and yaw (every gain
    parameter of the node, defaults filled in). ``label`` names it in tables."""

    form: str
    axes: dict = field(default_factory=dict)
    label: str = ''

    def __post_init__(self):
        if self.form not in FORMS:
            raise ValueError(f'form must be one of {FORMS}, got {self.form!r}')
        full = {}
        for axis in AXES:
            values = node_defaults(axis, self.form)
            values.update((self.axes or {}).get(axis, {}))
            full[axis] = values
        object.__setattr__(self, 'axes', full)
        reason = self.reason_to_reject()
        if reason:
            raise ValueError(reason)

    def reason_to_reject(self):
        """Why the node would refuse these gains, or None."""
        for axis, values in self.axes.items():
            for name, value in values.items():
                if name in ('d_source', 'heading_hold'):
                    continue
                if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                    return f'{axis}.{name} must be a finite number ≥ 0, got {value!r}'
                scale = MULTIWII_SCALE.get(name) if self.form == 'multiwii' else None
                if scale and (abs(value * scale - round(value * scale)) > 1e-6
                              or round(value * scale) > 255):
                    return (f'{axis}.{name} = {value} is not a MultiWii u8 gain ({name}×{scale} '
                            f'must be an integer 0…255)')
        return None

    def replace(self, label=None, **changes):
        """A copy with ``changes`` = ``{'pitch.kp': 4.5, …}``."""
        axes = {a: dict(v) for a, v in self.axes.items()}
        for key, value in changes.items():
            axis, name = key.split('.', 1)
            axes[axis][name] = value
        return GainSet(self.form, axes, self.label if label is None else label)

    def controllers(self):
        """``{axis: controller}``: the cores the PID node builds from these parameters."""
        from bicopter_control.pid import (MultiWiiGains, MultiWiiSI, TextbookGains, TextbookPid,
                                          gui_to_u8)
        out = {}
        for axis, p in self.axes.items():
            if self.form == 'multiwii':
                p8, i8, d8 = gui_to_u8(p['kp'], p['ki'], p['kd'])
                lp, li, ld = gui_to_u8(p['level_kp'], p['level_ki'], p['level_kd'])
                gains = MultiWiiGains(p8, i8, d8, lp, li, ld, int(p['dyn_thr_pid']),
                                      int(p['mag_kp']))
                out[axis] = MultiWiiSI(axis, gains, bool(p.get('heading_hold', False)))
            else:
                out[axis] = TextbookPid(TextbookGains(
                    p['kp'], p['ki'], p['kd'], p['i_limit'], p['out_limit'], p['d_source'],
                    p['d_lpf_hz'], wrap=axis == 'yaw'))
        return out

    def to_params(self, axes=AXES):
        """A ros2 params-file mapping ``{pid_<axis>: {ros__parameters: {...}}}`` with the gains
        only (what ``ros2 param load`` / ``bicopter param load`` may set on running nodes)."""
        out = {}
        for axis in axes:
            values = {k: v for k, v in self.axes[axis].items() if k in GAIN_NAMES[self.form]}
            out[f'pid_{axis}'] = {'ros__parameters': values}
        return out

    def node_values(self, axis):
        """The gain parameters of ``axis`` (:meth:`to_params`) typed as the node declares them
        (a double stays a double when a file wrote ``23``)."""
        defaults = node_defaults(axis, self.form)
        values = self.to_params((axis,))[f'pid_{axis}']['ros__parameters']
        return {k: type(defaults.get(k, v))(v) for k, v in values.items()}

    def dump(self, path, header='', axes=AXES):
        """Write :meth:`to_params` to ``path`` with a comment ``header``."""
        lines = ''.join(f'# {line}\n' for line in header.splitlines())
        text = yaml.safe_dump(self.to_params(axes), sort_keys=False, default_flow_style=False)
        with open(path, 'w') as f:
            f.write(f'# form: {self.form}\n' + lines + text)

    def dump_per_node(self, path, header='', axes=AXES):
        """Write :meth:`dump` to ``path`` (every node's section: for ``--params-file``, where rcl
        picks each node's section) and one file per node beside it, ``<stem>.pid_<axis>.yaml``:
        Jazzy's ``ros2 param load NODE FILE`` (rclpy's ``AsyncParameterClient.
        load_parameter_file``) sets the parameters of *every* section of a file on NODE, so a
        running node must be given its own file. Returns the per-node paths."""
        from pathlib import Path
        path = Path(path)
        self.dump(path, header, axes)
        out = {}
        for axis in axes:
            single = path.with_name(f'{path.stem}.pid_{axis}{path.suffix or ".yaml"}')
            self.dump(single, header, (axis,))
            out[axis] = single
        return out

    @classmethod
    def load(cls, path, form=None, label=None):
        """Read a params file with ``pid_roll``/``pid_pitch``/``pid_yaw`` sections (the
        ``config/pid_*.yaml`` files of bicopter_control, a ``bicopter autotune`` result);
        ``form`` from the file's ``form`` parameter, else from the ``# form:`` line that
        :meth:`dump` writes first, unless given."""
        from bicopter_common.params import ConfigError
        try:
            with open(path) as f:
                text = f.read()
            data = yaml.safe_load(text)
        except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
            raise ConfigError(f'{path}: {exc}') from None
        if not isinstance(data, dict):
            raise ConfigError(f'{path}: expected a ros2 params file (a mapping)')
        axes = {}
        for key, section in data.items():
            name = key.lstrip('/').split('/')[-1]
            if not name.startswith('pid_') or not isinstance(section, dict):
                continue
            values = dict(section.get('ros__parameters') or {})
            axis = values.pop('axis', name[len('pid_'):])
            if axis not in AXES:
                continue
            file_form = values.pop('form', None)
            form = form or file_form
            axes[axis] = values
        if not axes:
            raise ConfigError(f'{path}: no pid_roll / pid_pitch / pid_yaw section')
        if form is None:  # a file of dump(): the form is in its first line
            first = text.splitlines()[0] if text else ''
            if first.startswith('# form: ') and first[len('# form: '):].strip() in FORMS:
                form = first[len('# form: '):].strip()
        try:
            return cls(form or 'multiwii', axes, label or str(path))
        except (ValueError, KeyError) as exc:
            raise ConfigError(f'{path}: {exc}') from None

    @classmethod
    def preset(cls, name):
        """A gain file of bicopter_control's config by name: 'testbed' (the paper's test-bed
        table = MultiWii 2.4's defaults), 'flight' (the paper's flight table), 'textbook'."""
        from bicopter_common.config import config_file
        return cls.load(config_file('bicopter_control', f'pid_{name}.yaml'), label=name)


def default_thrust_slope():
    """dF/dPWM (N/µs) of one rotor of the default vehicle at hover (bicopter_sim's model)."""
    from bicopter_common.config import config_file, load_yaml
    v = load_yaml(config_file('bicopter_sim', 'vehicle_default.yaml'))
    mass = sum(item['mass'] for item in v['mass_items'])
    w_max = v['max_rotor_speed']
    n_max = w_max / (2 * math.pi)
    f_max = v['thrust_coefficient'] * v['air_density'] * n_max ** 2 * v['prop_diameter'] ** 4
    frac = math.sqrt(mass * PAPER_GRAVITY / 2 / f_max)
    span = v['esc_pwm_max'] - v['esc_pwm_min']
    return 2 * f_max * frac / span, mass, f_max, v['esc_pwm_min'] + frac * span
