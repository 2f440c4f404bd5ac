"""Vehicle parameters (SI) and the profiles in ``config/vehicle_<name>.yaml``.

Frames and signs (REP-103, docs/design.md): body ``base_link`` is FLU, its origin at the centre of
gravity (CoG). The left rotor hub sits at (0, +L, h), the right one at (0, −L, h); both tilt about
body +y, and a tilt γ > 0 points the thrust toward +x: F = T·(sin γ, 0, cos γ).

Profiles: ``default`` is physically consistent (inertia from a mass distribution, thrust curve of
a Sunnysky X2216 800 KV with a 10-inch propeller on 3S); ``paper`` takes the paper's table
(``tab:parameterBicopter``) verbatim and everything the table does not give from ``default``
(a profile file may name a ``base`` profile it overrides). See ``docs/simulator.md``.
"""

from dataclasses import MISSING, dataclass, fields, replace
import math
from pathlib import Path

import yaml

from bicopter_common.config import config_file, load_yaml
from bicopter_common.params import ConfigError
from bicopter_common.physics import PAPER_GRAVITY

KNOT = 0.514444  # m/s per knot
G = PAPER_GRAVITY  # m/s²: the vehicles fall with the paper's g


@dataclass(frozen=True)
class VehicleParams:
    """Everything the plant needs to know about one bicopter. SI units, radians, FLU body frame.

    Rotor and thrust:
        thrust_coefficient C_T (dimensionless): T = C_T·ρ·n²·D⁴ with n in rev/s, D in m.
        torque_coefficient C_Q (dimensionless): Q = C_Q·ρ·n²·D⁵ (propeller reaction torque).
        Per rotor speed ω (rad/s): T = k_T·ω², Q = k_Q·ω², see :attr:`k_thrust`, :attr:`k_torque`.
    ESC + motor: steady rotor speed ω = max_rotor_speed·(pwm − esc_pwm_min)/(esc_pwm_max −
        esc_pwm_min), reached with a first-order lag ``rotor_time_constant``.
    Spin: ``spin_left``/``spin_right`` = +1 if the rotor turns counter-clockwise seen from above
        (angular momentum along its thrust axis), −1 clockwise. The body feels −spin·Q along the
        thrust axis (reaction torque).
    Tilt servos: commanded tilt γ_c = servo_dir·(pwm − servo_center_us)/servo_us_per_rad, clamped
        to ±servo_range; the servo follows with first-order lag ``servo_time_constant``, at most
        ``servo_rate_max``, and does not move while |γ_c − γ| is inside half the dead band.
        ``servo_dir_left = +1``, ``servo_dir_right = −1`` (mirror mounting): PWM above centre tilts
        the left rotor forward and the right rotor backward.
    Aerodynamics: ``drag_area`` = C_d·A per body axis (m²) at ``centre_of_pressure`` (body, m);
        rotor drag (H-force) F = −rotor_drag_coefficient·ω·v⊥ at each hub, blade-flapping moment
        M = −flapping_coefficient·ω·(a × v⊥), with v⊥ the hub's in-plane velocity relative to the
        air and a the thrust axis. A gust at a hub changes its rotor's thrust by
        ω·(``thrust_gust_edgewise``·Δu + ``thrust_gust_axial``·Δw), N per (rad/s·m/s), Δu the
        change of the in-plane (edgewise) air speed and Δw of the air's speed up through the
        disc: translational lift and the inflow change of blade-element momentum theory, used
        for the fan jet's gusts that differ between the hubs (:mod:`.wind`).
    Test-bed rig: pivot at ``rig_pivot`` (body, m, relative to the CoG); viscous ``rig_viscous``
        (N·m·s/rad) and Coulomb ``rig_coulomb`` (N·m) friction per body axis; end stops at
        ``rig_limits`` (roll, pitch, yaw; rad, ``inf`` = free) with ``rig_stop_stiffness``
        (N·m/rad) and ``rig_stop_damping`` (N·m·s/rad).
    Ground (flight mode): landing ``feet`` and further hard points ``contact_points`` (rotor
        hubs, top of the frame; body, m) touch the ground z = 0, each a spring ``ground_stiffness``
        (N/m), damping ``ground_damping`` (N·s/m), friction coefficient ``ground_friction``.
    """

    name: str
    mass: float
    inertia: tuple  # (Ixx, Iyy, Izz) about the CoG, kg·m²
    arm_length: float  # L, m
    rotor_height: float  # h, m (rotor hub above the CoG)
    thrust_coefficient: float
    torque_coefficient: float
    prop_diameter: float  # m
    air_density: float  # kg/m³
    rotor_inertia: float  # kg·m², rotor + propeller about the spin axis
    rotor_time_constant: float  # s
    max_rotor_speed: float  # rad/s at esc_pwm_max
    esc_pwm_min: float  # µs, rotor stopped
    esc_pwm_max: float  # µs, full throttle
    spin_left: int
    spin_right: int
    servo_range: float  # rad, ± mechanical tilt limit
    servo_rate_max: float  # rad/s
    servo_time_constant: float  # s
    servo_deadband_us: float  # µs
    servo_center_us: float  # µs, zero tilt
    servo_us_per_rad: float  # µs/rad
    servo_pwm_min: float  # µs, accepted pulse range
    servo_pwm_max: float
    servo_dir_left: int
    servo_dir_right: int
    drag_area: tuple  # (x, y, z) C_d·A, m²
    centre_of_pressure: tuple  # body, m
    rotor_drag_coefficient: float  # N per (rad/s · m/s)
    flapping_coefficient: float  # N·m per (rad/s · m/s)
    rig_pivot: tuple  # body, m
    rig_viscous: tuple  # N·m·s/rad per axis
    rig_coulomb: tuple  # N·m per axis
    rig_limits: tuple  # rad (roll, pitch, yaw)
    rig_stop_stiffness: float
    rig_stop_damping: float
    feet: tuple  # tuple of (x, y, z) body, m
    contact_points: tuple  # tuple of (x, y, z) body, m
    ground_stiffness: float
    ground_damping: float
    ground_friction: float
    gravity: float = G
    thrust_gust_edgewise: float = 0.0  # N per (rad/s · m/s)
    thrust_gust_axial: float = 0.0  # N per (rad/s · m/s)

    @property
    def k_thrust(self):
        """k_T in T = k_T·ω², N/(rad/s)²."""
        rho_d4 = self.air_density * self.prop_diameter ** 4
        return self.thrust_coefficient * rho_d4 / (4 * math.pi ** 2)

    @property
    def k_torque(self):
        """k_Q in Q = k_Q·ω², N·m/(rad/s)²."""
        rho_d5 = self.air_density * self.prop_diameter ** 5
        return self.torque_coefficient * rho_d5 / (4 * math.pi ** 2)

    @property
    def max_thrust(self):
        """Thrust of one rotor at full throttle, N."""
        return self.k_thrust * self.max_rotor_speed ** 2

    def hover_rotor_speed(self):
        """Rotor speed (rad/s) at which two untilted rotors carry m·g."""
        return math.sqrt(self.mass * self.gravity / (2 * self.k_thrust))

    def hover_pwm(self):
        """ESC pulse (µs) that holds the hover rotor speed in steady state."""
        frac = self.hover_rotor_speed() / self.max_rotor_speed
        return self.esc_pwm_min + frac * (self.esc_pwm_max - self.esc_pwm_min)

    def with_servo_dirs(self, left, right):
        """A copy with other servo mounting directions (+1 / −1)."""
        return replace(self, servo_dir_left=int(left), servo_dir_right=int(right))


def inertia_from_items(items):
    """Mass and CoG-centred inertia diagonal of a list of parts.

    Each item: ``{name, mass, pos: [x, y, z]}`` (point mass, m from any reference) and optionally
    ``box: [a, b, c]`` (a uniform box with edges along x, y, z) or ``rod_y: length`` (a thin rod
    along y centred at ``pos``). Returns ``(mass, (x, y, z) CoG, (Ixx, Iyy, Izz))``; off-diagonal
    products are zero for a layout symmetric about the x–z and y–z planes.
    """
    m = sum(float(it['mass']) for it in items)
    cog = [sum(float(it['mass']) * float(it['pos'][i]) for it in items) / m for i in range(3)]
    ixx = iyy = izz = 0.0
    for it in items:
        mi = float(it['mass'])
        x, y, z = (float(it['pos'][i]) - cog[i] for i in range(3))
        ixx += mi * (y * y + z * z)
        iyy += mi * (x * x + z * z)
        izz += mi * (x * x + y * y)
        if 'box' in it:
            a, b, c = (float(v) for v in it['box'])
            ixx += mi * (b * b + c * c) / 12
            iyy += mi * (a * a + c * c) / 12
            izz += mi * (a * a + b * b) / 12
        if 'rod_y' in it:
            ln = float(it['rod_y'])
            ixx += mi * ln * ln / 12
            izz += mi * ln * ln / 12
    return m, tuple(cog), (ixx, iyy, izz)


_TUPLES = {'inertia', 'drag_area', 'centre_of_pressure', 'rig_pivot', 'rig_viscous',
           'rig_coulomb', 'rig_limits'}


def is_profile_path(spec):
    """Whether a profile ``spec`` names a file (ends in ``.yaml``/``.yml``) rather than an
    installed profile ``config/vehicle_<name>.yaml``."""
    return isinstance(spec, str) and spec.endswith(('.yaml', '.yml'))


def _profile_path(spec, relative_to=None):
    if is_profile_path(spec):
        path = Path(spec).expanduser()
        if not path.is_absolute() and relative_to is not None and not path.exists():
            path = Path(relative_to) / path
        if not path.exists():
            raise ConfigError(f'no vehicle profile file {spec} ({path} does not exist)')
        return path
    if not isinstance(spec, str) or not spec.replace('_', '').isalnum():
        raise ConfigError(f'vehicle profile name {spec!r} must be letters, digits and _ (or a '
                          'path ending in .yaml)')
    path = config_file('bicopter_sim', f'vehicle_{spec}.yaml')
    if not Path(path).exists():
        raise ConfigError(f'no vehicle profile {spec!r} ({path} does not exist)')
    return path


def _profile_data(spec, seen=(), relative_to=None):
    path = _profile_path(spec, relative_to)
    try:
        data = load_yaml(path)
    except Exception as exc:  # malformed YAML is a user's mistake
        raise ConfigError(f'{path}: {str(exc).splitlines()[0]}') from None
    if not isinstance(data, dict):
        raise ConfigError(f'{path}: expected a mapping')
    base = data.pop('base', None)
    if base is not None:
        if base in seen or base == spec:
            raise ConfigError(f'{path}: profile base cycle through {base!r}')
        merged = _profile_data(base, seen + (spec,), Path(path).parent)
        merged.update(data)
        data = merged
    return data


def profile_name(spec):
    """The name a profile ``spec`` gives its vehicle: the name, or a file's stem."""
    return Path(spec).stem if is_profile_path(spec) else spec


def load_profile(name='default'):
    """The :class:`VehicleParams` of ``config/vehicle_<name>.yaml``, or of the file ``name``
    when it ends in ``.yaml`` (e.g. what ``bicopter identify`` wrote; its ``base`` may be an
    installed profile or a path, relative to the file's directory).

    A ``mass_items`` list (see :func:`inertia_from_items`) gives mass and inertia unless the file
    sets ``mass``/``inertia`` itself. Raises :class:`ConfigError` with one line on a missing file,
    an unknown or missing field, or a non-physical value.
    """
    data = _profile_data(name)
    items = data.pop('mass_items', None)
    if items is not None:
        mass, _, inertia = inertia_from_items(items)
        data.setdefault('mass', mass)
        data.setdefault('inertia', inertia)
    data['name'] = profile_name(name)
    known = {f.name for f in fields(VehicleParams)}
    unknown = set(data) - known
    if unknown:
        raise ConfigError(
            f'vehicle profile {name!r}: unknown field(s) {", ".join(sorted(unknown))}')
    missing = {f.name for f in fields(VehicleParams) if f.default is MISSING} - set(data)
    if missing:
        raise ConfigError(
            f'vehicle profile {name!r}: missing field(s) {", ".join(sorted(missing))}')
    try:
        for key in _TUPLES:
            data[key] = tuple(float(v) for v in data[key])
        for key in ('feet', 'contact_points'):
            data[key] = tuple(tuple(float(v) for v in f) for f in data[key])
        params = VehicleParams(**data)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f'vehicle profile {name!r}: {exc}') from None
    reason = check_params(params)
    if reason:
        raise ConfigError(f'vehicle profile {name!r}: {reason}')
    return params


def _yaml_scalar(value):
    """A field's value as one line of YAML (flow style; floats as YAML 1.1 reads them back, the
    shortest repr with a dot: ``6.0e-05``, not ``6e-05``, which PyYAML takes for a string)."""
    if isinstance(value, (tuple, list)):
        return '[' + ', '.join(_yaml_scalar(v) for v in value) + ']'
    if hasattr(value, 'item'):  # a numpy scalar
        value = value.item()
    return yaml.safe_dump(value, default_flow_style=True).splitlines()[0]


def profile_text(params, header='', comments=None, order=()):
    """The YAML of a complete profile holding every field of ``params`` (no ``base``): what
    :func:`load_profile` reads back as the same :class:`VehicleParams`.

    ``header``: comment lines at the top; ``comments``: ``{field: text}`` written beside a field;
    ``order``: fields to write first (e.g. the fitted ones), the rest in declaration order.
    """
    comments = comments or {}
    names = [f.name for f in fields(VehicleParams) if f.name != 'name']
    names = [n for n in order if n in names] + [n for n in names if n not in order]
    lines = [f'# {line}'.rstrip() for line in header.splitlines()]
    for n in names:
        line = f'{n}: {_yaml_scalar(getattr(params, n))}'
        if n in comments:
            line += f'  # {comments[n]}'
        lines.append(line)
    return '\n'.join(lines) + '\n'


def write_profile(params, path, header='', comments=None, order=()):
    """Write :func:`profile_text` to ``path`` (a ``.yaml`` file ``-p profile:=PATH`` takes)."""
    path = Path(path)
    if path.suffix not in ('.yaml', '.yml'):
        raise ConfigError(f'a vehicle profile file must end in .yaml, got {path}')
    path.write_text(profile_text(params, header, comments, order), encoding='utf-8')
    return path


def check_params(p):
    """Why ``p`` is not physical, or None."""
    positive = ('mass', 'arm_length', 'thrust_coefficient', 'prop_diameter', 'air_density',
                'rotor_time_constant', 'max_rotor_speed', 'servo_range', 'servo_rate_max',
                'servo_time_constant', 'servo_us_per_rad')
    for key in positive:
        v = getattr(p, key)
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            return f'{key} must be a positive finite number, got {v!r}'
    if len(p.inertia) != 3 or not all(math.isfinite(v) and v > 0 for v in p.inertia):
        return f'inertia must be three positive numbers, got {p.inertia!r}'
    ixx, iyy, izz = p.inertia
    if ixx + iyy < izz or iyy + izz < ixx or izz + ixx < iyy:
        return f'inertia {p.inertia} violates the triangle inequality of a rigid body'
    if p.esc_pwm_max <= p.esc_pwm_min or p.servo_pwm_max <= p.servo_pwm_min:
        return 'PWM ranges need min < max'
    for key in ('spin_left', 'spin_right', 'servo_dir_left', 'servo_dir_right'):
        if getattr(p, key) not in (1, -1):
            return f'{key} must be +1 or -1'
    if p.spin_left == p.spin_right:
        return 'spin_left and spin_right must differ (counter-rotating propellers)'
    for key in ('drag_area', 'centre_of_pressure', 'rig_pivot', 'rig_viscous', 'rig_coulomb',
                'rig_limits'):
        if len(getattr(p, key)) != 3:
            return f'{key} must have three entries'
    if not p.feet or any(len(f) != 3 for f in p.feet + p.contact_points):
        return 'feet and contact_points must be lists of [x, y, z] points'
    return None
