"""Does the attitude estimator's stated roll/pitch stddev cover its error? BROAD, per trial.

    .venv/bin/python benchmarks/bench_coverage.py BROAD_DIR [--seeds 0 1 2]
        [--methods quaternion vqf] [--node] [--json FILE]

BROAD_DIR (or ``$BROAD_DIR``) holds BROAD trials (``NN_*.hdf5``; the authors' repository
``dlaidig/broad`` on GitHub, directory ``data_hdf5``); without it the script says so and stops.
Every trial runs through the node's core (``AttitudeEstimator``, BROAD's full scale ±16 g), as
recorded and with bursts of lost samples as a busy machine drops them from the node's real-time
queue (``bicopter_estimation.offline.burst_losses``, one run per seed). Printed per trial and
run, over the movement samples: the inclination RMSE; the share within 2σ (|e| ≤ 2σ, σ the
published roll/pitch stddev; the bar: ≥ 90 % on every run); the share within 2σ of the samples
whose error exceeds 2 × ``orientation_stddev`` (what the floor alone cannot cover: has σ risen
with the error?); Spearman's rank correlation of σ with |e|; σ's median and 90th percentile;
and what the 1-s ``/diagnostics`` reports would say (WARN when σ exceeded ``max_tilt_stddev`` in
the second, as the node reports its peak): reports WARN / all, the largest error in a report
that said OK, the WARN reports whose error stayed below 2 × ``orientation_stddev``. Each trial's
first row is the previous model for comparison: a constant ``orientation_stddev`` (1°; nothing
of these trials is gated, so its drift term never grew).

With ``--node``: every trial also through its own ``attitude_estimator`` process, side by side,
paced by the clock alone (what a busy machine does to the real-time graph: the samples it loses
are its own), the published covariance read from ``imu/data``.

Last line: the core's update rate with the covariance (CPU time of this process per sample,
fastest chunk of 4000; estimation_runners.py).
"""

import argparse
import json
import os
from pathlib import Path
import sys
import time

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from estimation_data import load_broad  # noqa: E402
from estimation_runners import run_node_core  # noqa: E402

from bicopter_estimation.estimator import EstimatorConfig  # noqa: E402
from bicopter_estimation.offline import (burst_losses, coverage, inclination_errors,  # noqa
                                         regular_stamps, run_with_stddev,
                                         stddev_rank_correlation)

BROAD_SENSOR = dict(acc_full_scale_g=16.0, gyro_full_scale_dps=2000.0)
BAR = 0.9
REPORT_S = 1.0  # the node's diagnostics period


def figures(errors, sd, moving, dt, floor, max_sd):
    """The row's numbers (module docstring) for errors (deg), σ (rad), the movement mask."""
    ok = moving & np.isfinite(errors) & np.isfinite(sd)
    e = errors[ok]
    large = ok & (errors > 2.0 * np.degrees(floor))
    n = int(round(REPORT_S / dt))
    warn = ok_max = quiet_warn = reports = 0
    for i in range(0, len(errors), n):
        w = ok[i:i + n]
        if not w.any():
            continue
        reports += 1
        worst = float(errors[i:i + n][w].max())
        if np.nanmax(sd[i:i + n]) > max_sd:
            warn += 1
            quiet_warn += worst < 2.0 * np.degrees(floor)
        else:
            ok_max = max(ok_max, worst)
    sdd = np.degrees(sd[ok])
    return dict(rmse=float(np.sqrt(np.mean(e * e))), within=coverage(errors, sd, moving),
                large=int(large.sum()), within_large=coverage(errors, sd, large),
                rho=stddev_rank_correlation(errors, sd, moving),
                sd50=float(np.median(sdd)), sd90=float(np.percentile(sdd, 90)),
                reports=reports, warn=warn, ok_max=ok_max, quiet_warn=int(quiet_warn))


def run_core(rec, config, keep):
    """Errors (deg), σ (rad), movement mask of ``rec`` through the core, samples ``keep``."""
    stamps = np.asarray(regular_stamps(len(rec.gyro), round(rec.dt * 1e9), 1_000_000_000))
    q, sd, _ = run_with_stddev(stamps[keep].tolist(), rec.gyro[keep], rec.acc[keep], config)
    return inclination_errors(rec.truth[keep], q), sd, rec.mask[keep]


def rows_of(rec, method, seeds):
    config = EstimatorConfig(method=method, **BROAD_SENSOR)
    floor, max_sd = config.orientation_stddev, config.max_tilt_stddev
    everything = np.ones(len(rec.gyro), dtype=bool)
    errors, sd, moving = run_core(rec, config, everything)
    rows = [('constant 1° (previous)', 0.0,
             figures(errors, np.full(len(sd), floor), moving, rec.dt, floor, max_sd)),
            ('as recorded', 0.0, figures(errors, sd, moving, rec.dt, floor, max_sd))]
    for seed in seeds:
        keep = burst_losses(len(rec.gyro), rec.dt, seed)
        errors, sd, moving = run_core(rec, config, keep)
        rows.append((f'lost bursts, seed {seed}', 100.0 * (1.0 - keep.mean()),
                     figures(errors, sd, moving, rec.dt, floor, max_sd)))
    return rows


HEAD = (f'{"trial":7s}{"run":24s}{"lost %":>7s}{"RMSE°":>7s}{"≤2σ":>7s}{">2°: n":>8s}'
        f'{"≤2σ":>7s}{"ρ":>6s}{"σ50°":>6s}{"σ90°":>6s}{"WARN/rep":>10s}{"OK max°":>8s}'
        f'{"WARN<2°":>8s}')


def print_row(trial, label, lost, f):
    within_large = f'{f["within_large"]:7.3f}' if f['large'] else f'{"-":>7s}'
    rho = f'{f["rho"]:6.2f}' if np.isfinite(f['rho']) else f'{"-":>6s}'
    print(f'{trial:7s}{label:24s}{lost:7.1f}{f["rmse"]:7.2f}{f["within"]:7.3f}{f["large"]:8d}'
          f'{within_large}{rho}{f["sd50"]:6.2f}{f["sd90"]:6.2f}'
          f'{f["warn"]:>5d}/{f["reports"]:<4d}{f["ok_max"]:8.2f}{f["quiet_warn"]:8d}')


def node_rows(recordings):
    """Per trial: the node processes' published σ against their error (clock pacing only)."""
    from estimation_runners import run_node_processes
    params = [f'{k}:={v}' for k, v in BROAD_SENSOR.items()]
    t0 = time.perf_counter()
    got = run_node_processes(recordings, params, window=0)
    config = EstimatorConfig(**BROAD_SENSOR)
    rows = []
    for rec in recordings:
        r = got[rec.name]
        errors = inclination_errors(rec.truth, r['quat'])
        f = figures(errors, r['stddev'], rec.mask & r['received'], rec.dt,
                    config.orientation_stddev, config.max_tilt_stddev)
        rows.append((rec.name[:2], 100.0 * (1.0 - r['received'].mean()), f))
    return rows, time.perf_counter() - t0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('broad_dir', nargs='?', default=os.environ.get('BROAD_DIR'),
                    help='directory with BROAD trials NN_*.hdf5 (default: $BROAD_DIR)')
    ap.add_argument('--seeds', type=int, nargs='*', default=[0, 1, 2],
                    help='one run with lost bursts per seed (default 0 1 2)')
    ap.add_argument('--methods', nargs='+', default=['quaternion'],
                    choices=['quaternion', 'vqf', 'multiwii', 'complementary'])
    ap.add_argument('--node', action='store_true',
                    help='also through attitude_estimator processes, clock pacing only')
    ap.add_argument('--json', help='also write the numbers to this JSON file')
    args = ap.parse_args(argv)
    if not args.broad_dir:
        ap.error('give the BROAD directory (NN_*.hdf5 trials; the dataset is the authors\' '
                 'repository dlaidig/broad on GitHub, directory data_hdf5) or set $BROAD_DIR')
    recordings = load_broad(args.broad_dir)
    print(f'{len(recordings)} BROAD trials from {args.broad_dir}', file=sys.stderr)
    report = {}
    worst = 1.0
    for method in args.methods:
        print(f'\nCoverage of the stated roll/pitch stddev: method {method}, the node\'s core; '
              f'movement samples; reports of {REPORT_S:g} s')
        print(HEAD)
        print('-' * len(HEAD))
        report[method] = {}
        for rec in recordings:
            rows = rows_of(rec, method, args.seeds)
            report[method][rec.name] = [dict(run=label, lost=lost, **f) for label, lost, f in rows]
            for label, lost, f in rows:
                print_row(rec.name[:2], label, lost, f)
                if label != 'constant 1° (previous)':
                    worst = min(worst, f['within'])
            print(f'  … {rec.name}', file=sys.stderr, flush=True)
    verdict = 'met' if worst >= BAR else 'NOT met'
    print(f'bar (|e| ≤ 2σ on ≥ {100 * BAR:.0f} % of the movement samples of every run): '
          f'{verdict}, lowest {worst:.3f}. "≤2σ" twice: of all movement samples, of those with '
          'an error beyond 2 × orientation_stddev (n); ρ: rank correlation of σ with |e|; '
          'WARN/rep: reports with σ above max_tilt_stddev; OK max°: the largest error in a '
          'report that said OK; WARN<2°: WARN reports whose error stayed below 2°')
    if args.node:
        rows, wall = node_rows(recordings)
        print(f'\nThe node processes, clock pacing only (samples they lost are their own), all '
              f'trials side by side ({wall:.0f} s wall); "lost %": samples whose estimate did not '
              'come back (lost on the way in or out)')
        print(HEAD)
        print('-' * len(HEAD))
        for trial, lost, f in rows:
            print_row(trial, 'node process', lost, f)
        report['node'] = [dict(trial=t, lost=lost, **f) for t, lost, f in rows]
    _, rate = run_node_core('quaternion', **BROAD_SENSOR)(recordings[0])
    print(f'\n(the core with the covariance, quaternion: {rate:.0f} updates/s on '
          f'{recordings[0].name[:2]})')
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=1))
    return 0


if __name__ == '__main__':
    sys.exit(main())
