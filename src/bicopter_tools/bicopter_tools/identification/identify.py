"""``bicopter identify``'s pipeline: bags → recordings → IMU at rest → replay segments → fit →
a vehicle profile, an IMU parameter file and a report.

What is fitted (``parameters.PARAMETERS``): the moments of inertia, rotor and servo lag, the
servo's rate limit and the rig's viscous and Coulomb friction, all from the gyro's response to
the recorded commands; the IMU's gyro bias and the gyro and accelerometer noise from the samples
at rest before the motors start. Everything else — the thrust and torque coefficients, the
geometry, the mass, the actuator ranges — comes from the base profile unchanged: the fit needs a
scale (the thrust), and the rig cannot weigh the vehicle. A run with the fan on gives the
disturbance's intensity per axis (:mod:`.disturbance`).
"""

from dataclasses import dataclass, field
import math

import numpy as np

from . import fit as fit_mod
from . import parameters as params_mod
from .prepare import rest_of, segment
from .recording import load


@dataclass
class SensorEstimate:
    """An IMU figure from the rest samples: per axis (imu_link) or one value, with its 95 %
    interval (``low``, ``high``), in SI units."""

    name: str
    value: object
    low: object
    high: object
    unit: str
    note: str = ''


@dataclass
class Identification:
    """What :func:`identify` found. ``base``: the start profile's name and
    :class:`~bicopter_sim.vehicle.VehicleParams`; ``vehicle``: the fitted one; ``fit``: the
    :class:`~.fit.FitResult`; ``sensor``: :class:`SensorEstimate` list; ``recordings``,
    ``segmented``, ``rests``: per bag."""

    base_name: str
    base: object
    vehicle: object
    fit: object
    sensor: list
    recordings: list
    segmented: list
    rests: list
    imu_config: object
    options: dict = field(default_factory=dict)
    disturbance: object = None


def identify(paths, base='default', names=params_mod.DEFAULT_FIT, segment_s=1.0,
             tolerance=0.05, max_correlation=0.95, imu_config=None, delay=0.0, start_s=None,
             end_s=None, progress=None):
    """Identify the vehicle of the bags at ``paths`` from the ``base`` profile (name or .yaml
    path); an :class:`Identification`. Raises :class:`~bicopter_bags.errors.BagError` or
    ValueError with one line for unusable input."""
    from bicopter_sim.mpu6050 import Mpu6050Config
    from bicopter_sim.vehicle import load_profile
    say = progress or (lambda text: None)
    unknown = [n for n in names if n not in params_mod.PARAMETERS]
    if unknown:
        raise ValueError(f'unknown parameter(s) {", ".join(unknown)}; one of '
                         f'{", ".join(params_mod.PARAMETERS)}')
    vehicle0 = load_profile(base)
    imu_config = imu_config or Mpu6050Config()
    recordings, rests, segmented = [], [], []
    for path in paths:
        rec = load(path, delay=delay)
        rest = rest_of(rec)
        seg = segment(rec, imu_config, rest, segment_s, start_s, end_s)
        say(f'{path}: {len(rec)} samples at {1 / rec.period:.0f} Hz, {rest.samples} at rest, '
            f'{int(seg.window.sum())} fitted in {int(seg.segment[seg.window].max()) + 1} '
            f'segments of {segment_s:g} s (commands {rec.command_topic}, attitude '
            f'{rec.attitude_topic})')
        recordings.append(rec)
        rests.append(rest)
        segmented.append(seg)
    result = fit_mod.fit(segmented, vehicle0, names, tolerance, max_correlation, progress=say)
    return Identification(str(base), vehicle0, result.vehicle, result,
                          sensor_estimates(rests, recordings, imu_config), recordings,
                          segmented, rests, imu_config,
                          {'segment_s': segment_s, 'tolerance': tolerance,
                           'max_correlation': max_correlation, 'delay': delay,
                           'paths': [str(p) for p in paths]})


def sensor_estimates(rests, recordings, imu_config, substeps=4):
    """Gyro bias (per bag: a chip's turn-on bias changes every start), gyro and accelerometer
    noise density (over all bags) from the rest samples, with 95 % intervals. The noise density
    is the one that gives the measured σ through the simulator's chain (white noise at each
    physics substep, ``substeps`` per period, the DLPF, the LSB's quantisation) — the figure the
    ``imu`` node takes."""
    from bicopter_sim.mpu6050 import Mpu6050
    from dataclasses import replace
    out = []
    for i, (rest, rec) in enumerate(zip(rests, recordings)):
        half = fit_mod.Z95 * rest.gyro_bias_se
        out.append(SensorEstimate(f'gyro_bias[{i}]', rest.gyro_bias, rest.gyro_bias - half,
                                  rest.gyro_bias + half, 'rad/s',
                                  f'{rec.path}, {rest.samples} samples over {rest.seconds:.1f} s'))
    n = sum(r.samples for r in rests)
    var_g = sum(r.gyro_sigma ** 2 * (r.samples - 1) for r in rests) / max(n - len(rests), 1)
    var_a = sum(r.accel_sigma ** 2 * (r.samples - 1) for r in rests) / max(n - len(rests), 1)
    dt = float(np.median([rec.period for rec in recordings])) / substeps
    unit = Mpu6050(replace(imu_config, gyro_noise_density=1.0, accel_noise_density=1.0),
                   np.random.default_rng(0))
    per_a, per_g = unit.noise_std(dt)
    qa = imu_config.accel_lsb ** 2 / 12 if imu_config.quantize else 0.0
    qg = imu_config.gyro_lsb ** 2 / 12 if imu_config.quantize else 0.0
    # σ² of n samples: relative 95 % interval ±1.96·√(2/n_eff); the DLPF at ≥ 98 Hz leaves the
    # 357-Hz samples nearly independent, n_eff = n per axis, 3 axes pooled into one figure
    rel = fit_mod.Z95 * math.sqrt(2.0 / max(3 * n, 1))
    for name, var, q, per, unit_text in (
            ('gyro_noise_density', var_g, qg, per_g, 'rad/s/√Hz'),
            ('accel_noise_density', var_a, qa, per_a, 'm/s²/√Hz')):
        white = float(np.mean(np.maximum(var - q, 0.0)))
        value = math.sqrt(white) / per
        out.append(SensorEstimate(name, value, value * math.sqrt(max(1 - rel, 0.0)),
                                  value * math.sqrt(1 + rel), unit_text,
                                  f'σ per axis {", ".join(f"{math.sqrt(v):.3g}" for v in var)} '
                                  f'at rest, {n} samples; quantisation removed'))
    return out


def profile_comments(ident):
    """``(header, comments, order)`` for :func:`bicopter_sim.vehicle.write_profile`."""
    by_field = {}
    for e in ident.fit.estimates:
        p = params_mod.PARAMETERS[e.name]
        by_field.setdefault(p.field, []).append((p, e))
    comments = {}
    for fname, items in by_field.items():
        parts = []
        for p, e in items:
            label = '' if p.index is None else f'{"xyz"[p.index]} '
            if e.identifiable:
                parts.append(f'{label}identified ±{100 * e.relative:.2g} %')
            elif math.isfinite(e.relative):
                parts.append(f'{label}effective, not identified')
            else:
                parts.append(f'{label}from {ident.base_name}, not fitted')
        comments[fname] = '; '.join(parts)
    paths = ', '.join(ident.options.get('paths', []))
    header = '\n'.join([
        f'bicopter identify {paths}',
        f'base profile: {ident.base_name}; every field without a comment is the base\'s.',
        'identified: fitted, 95 % interval within '
        f'±{100 * ident.options.get("tolerance", 0.05):g} %; effective: fitted but not told apart '
        'from another parameter or too loosely determined (the report says why); its value',
        'serves the model, it is not a measurement.',
    ])
    return header, comments, list(by_field)


def imu_parameters(ident):
    """The ``imu`` node's noise parameters found at rest, as a ros2 params mapping."""
    values = {e.name: float(e.value) for e in ident.sensor if e.name.endswith('noise_density')}
    return {'imu': {'ros__parameters': values}}


DISTURBANCE_SEGMENT_S = 0.1  # s: short, so the open-loop replay stays near the measured motion


def identify_disturbance(ident, paths, wind_knots, onset, offset=0.0, half_width=0.3,
                         delay=0.0, progress=None):
    """Fit the fan jet's intensities to the fan-on bags at ``paths`` (one fit per bag; the first
    is kept on ``ident.disturbance``, every one returned) for the identified vehicle; the fan ran
    at ``wind_knots`` from ``onset`` s of each bag, the jet's geometry ``offset``,
    ``half_width`` (m) as documented in docs/simulator.md."""
    from bicopter_sim.wind import Wind

    from .disturbance import fit_disturbance
    wind = Wind(speed_knots=wind_knots, turbulence='jet', onset=onset, offset=offset,
                half_width=half_width)
    fits = []
    for path in paths:
        rec = load(path, delay=delay)
        rest = rest_of(rec)
        seg = segment(rec, ident.imu_config, rest, DISTURBANCE_SEGMENT_S,
                      start_s=max(onset + 1.0, 0.0))
        fits.append(fit_disturbance(seg, rest, ident.vehicle, wind, progress))
    ident.disturbance = fits[0] if fits else None
    ident.options['fan'] = {'paths': [str(p) for p in paths], 'wind_knots': wind_knots,
                            'onset': onset, 'offset': offset, 'half_width': half_width}
    return fits


def plant_parameters(ident):
    """The plant node's disturbance parameters found with the fan on, as a ros2 params
    mapping (None without a fan-on fit)."""
    d, fan = ident.disturbance, ident.options.get('fan')
    if d is None:
        return None
    return {'plant': {'ros__parameters': {
        'turbulence': 'jet', 'turbulence_intensity': round(d.intensity, 4),
        'jet_intensity': round(d.jet_intensity, 4), 'jet_offset': fan['offset'],
        'jet_half_width': fan['half_width']}}}
