"""The report of ``bicopter identify``: markdown and plots of what was fixed and fitted, the
measured gyro against the re-simulated one, the residuals and their spectra.

Gyro rates are shown in °/s in the IMU's frame (imu_link, FLU axes when mounted level); the
re-simulated series is the replay of the fitted vehicle, with its segments reset to the
measurement every ``segment_s`` seconds.
"""

import math
from pathlib import Path

import numpy as np

from . import parameters as params_mod

AXES = ('roll (x)', 'pitch (y)', 'yaw (z)')


def _g(v):
    return f'{v:.4g}' if isinstance(v, float) and math.isfinite(v) else '–'


def parameter_table(ident):
    """Markdown table: every candidate parameter, start, fitted value, 95 % interval, status."""
    rows = ['| parameter | unit | start | fitted | 95 % interval | status |',
            '|---|---|---|---|---|---|']
    for e in ident.fit.estimates:
        p = params_mod.PARAMETERS[e.name]
        if e.identifiable:
            status = f'**identified** (±{100 * e.relative:.2g} %)'
        elif math.isfinite(e.relative):
            status = f'effective: {e.reason}'
        else:
            status = f'fixed at the start value: {e.reason}'
        interval = f'{_g(e.low)} … {_g(e.high)}' if math.isfinite(e.low) else '–'
        rows.append(f'| `{e.name}` ({p.description}) | {p.unit} | {_g(e.start)} | '
                    f'{_g(e.value) if math.isfinite(e.relative) else "–"} | {interval} | '
                    f'{status} |')
    return '\n'.join(rows)


def sensor_table(ident):
    rows = ['| IMU figure | value | 95 % interval | unit | from |', '|---|---|---|---|---|']
    for s in ident.sensor:
        def fmt(v):
            return ', '.join(f'{x:.4g}' for x in np.atleast_1d(v))
        rows.append(f'| `{s.name}` | {fmt(s.value)} | {fmt(s.low)} … {fmt(s.high)} | {s.unit} | '
                    f'{s.note} |')
    return '\n'.join(rows)


def write_report(ident, out_dir, profile_path=None):
    """Write ``out_dir/identification.md`` and its plots; returns the markdown's path."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    fit = ident.fit
    fit_traces = _traces(ident, ident.vehicle)
    plots = []
    for i, rec in enumerate(ident.recordings):
        name = f'bag{i}'
        plots.append((rec.path, _plot_series(rec, ident.segmented[i], fit_traces[i],
                                             out / f'{name}_gyro.png'),
                      _plot_spectra(rec, ident.segmented[i], fit_traces[i], ident.rests[i],
                                    out / f'{name}_spectra.png')))
    lines = [
        '# Identification', '',
        f'Bags: {", ".join(ident.options["paths"])}. Base profile `{ident.base_name}`'
        + (f'; the identified profile: `{profile_path}`' if profile_path else '') + '.', '',
        'Fitted: the gyro\'s response to the recorded motor and servo commands, replayed '
        'through the simulator (plant + MPU6050) in segments of '
        f'{ident.options["segment_s"]:g} s, each started from the measured attitude and rates. '
        'Intervals: 95 %, from the fit (segment-clustered sandwich covariance). A parameter is '
        f'**identified** when its interval is within ±{100 * ident.options["tolerance"]:g} % '
        f'and no other fitted parameter is correlated with it beyond '
        f'{ident.options["max_correlation"]:g}; an *effective* one was fitted (the model needs '
        'a value) but is not a measurement; a *fixed* one kept the base profile\'s value. Every '
        'other field of the profile (thrust and torque coefficients, geometry, mass, actuator '
        'ranges) is the base profile\'s.', '',
        parameter_table(ident), '',
        f'Residual RMS (°/s, roll / pitch / yaw): start '
        f'{" / ".join(f"{math.degrees(v):.3f}" for v in fit.rms_start)}, fitted '
        f'{" / ".join(f"{math.degrees(v):.3f}" for v in fit.rms_end)}; gyro noise at rest '
        f'{" / ".join(f"{math.degrees(v):.3f}" for v in ident.rests[0].gyro_sigma)}. '
        f'{fit.evaluations} replays of the recordings, {fit.cpu_s:.1f} s of CPU.', '',
        '## What the data can tell apart', '',
        'Correlations of the fitted parameters (|ρ| near 1: the data cannot tell them apart); '
        'singular values of the column-normalised Jacobian: '
        + ', '.join(f'{v:.3g}' for v in fit.singular_values) + '.', '',
        _correlation_table(fit), '',
        '## The IMU at rest', '', sensor_table(ident), '',
    ] + _disturbance_lines(ident)
    for path, series, spectra in plots:
        lines += [f'## {path}', '', f'![measured and re-simulated gyro]({series.name})', '',
                  f'![residual spectra]({spectra.name})', '']
    md = out / 'identification.md'
    md.write_text('\n'.join(lines))
    return md


def _disturbance_lines(ident):
    d = ident.disturbance
    if d is None:
        return []
    fan = ident.options['fan']
    rows = [f'| {a} | {1e6 * m:.4g} | {1e6 * f:.4g} | {1e6 * n:.3g} |'
            for a, m, f, n in zip(AXES, d.measured, d.modelled, d.noise)]
    return ['## The disturbance (fan on)', '',
            f'Bags {", ".join(fan["paths"])}, fan {d.wind_knots:g} kn from {fan["onset"]:g} s, '
            f'the vehicle {fan["offset"]:g} m off the jet\'s axis. Fitted: the jet\'s turbulence '
            f'intensity at the hubs **{d.jet_intensity:.3f}** (95 % '
            f'{d.interval["jet_intensity"][0]:.3f}…{d.interval["jet_intensity"][1]:.3f}) and at '
            f'its centre **{d.intensity:.3f}** ({d.interval["intensity"][0]:.3f}…'
            f'{d.interval["intensity"][1]:.3f}), from the mean square of what the still-air '
            'replay leaves, per axis ((mrad/s)²):', '',
            '| axis | measured | model | of it, gyro noise |', '|---|---|---|---|', *rows, '']


def _correlation_table(fit):
    names = fit.names
    if not names:
        return '(nothing was fitted)'
    head = '| | ' + ' | '.join(f'`{n}`' for n in names) + ' |'
    rows = [head, '|---' * (len(names) + 1) + '|']
    for i, n in enumerate(names):
        rows.append(f'| `{n}` | ' + ' | '.join(f'{fit.correlation[i, j]:+.2f}'
                                               for j in range(len(names))) + ' |')
    return '\n'.join(rows)


def _traces(ident, vehicle):
    """The replayed gyro (N, 3) of ``vehicle`` per recording."""
    return [s.replay.run([vehicle])[0] for s in ident.segmented]


def _plot_series(rec, seg, traces, path, seconds=6.0):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    idx = np.flatnonzero(seg.window)
    mid = idx[len(idx) // 2]
    span = int(seconds / rec.period)
    sel = np.arange(max(idx[0], mid - span // 2), min(idx[-1], mid + span // 2))
    fig, axes = plt.subplots(4, 1, figsize=(9, 9), sharex=True)
    for k, ax in enumerate(axes[:3]):
        ax.plot(rec.t[sel], np.degrees(seg.target[sel, k]), lw=0.8, label='measured − bias')
        ax.plot(rec.t[sel], np.degrees(traces[sel, k]), lw=0.8, label='re-simulated')
        ax.set_ylabel(f'{AXES[k]} °/s')
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc='upper right', fontsize=8)
    for k in range(3):
        axes[3].plot(rec.t[sel], np.degrees(seg.target[sel, k] - traces[sel, k]), lw=0.7,
                     label=AXES[k])
    axes[3].set_ylabel('residual °/s')
    axes[3].legend(loc='upper right', fontsize=8, ncol=3)
    axes[3].grid(True, alpha=0.3)
    starts = rec.t[np.flatnonzero(seg.replay.starts)]
    for ax in axes:
        for s in starts[(starts >= rec.t[sel[0]]) & (starts <= rec.t[sel[-1]])]:
            ax.axvline(s, color='k', lw=0.4, alpha=0.3)
    axes[-1].set_xlabel('time (s); thin lines: segment starts')
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _plot_spectra(rec, seg, traces, rest, path):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from scipy.signal import welch
    fs = 1.0 / rec.period
    w = seg.window
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.6), sharey=True)
    idx = rec.rest()
    for k, ax in enumerate(axes):
        f, p = welch(np.degrees(seg.target[w, k] - traces[w, k]), fs, nperseg=1024)
        ax.semilogy(f, p, lw=0.8, label='residual')
        f, p = welch(np.degrees(seg.target[w, k]), fs, nperseg=1024)
        ax.semilogy(f, p, lw=0.8, alpha=0.7, label='measured')
        if len(idx) > 256:
            f, p = welch(np.degrees(rec.gyro[idx, k] - rest.gyro_bias[k]), fs,
                         nperseg=min(1024, len(idx)))
            ax.semilogy(f, p, lw=0.8, alpha=0.7, label='at rest (noise)')
        ax.set_title(AXES[k], fontsize=9)
        ax.set_xlabel('Hz')
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel('PSD (°/s)²/Hz')
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
