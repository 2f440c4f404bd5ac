"""Attitude estimation benchmark: the node's core beside VQF, Fusion, Madgwick and Mahony.

    .venv/bin/python benchmarks/bench_estimation.py BROAD_DIR [--no-sim] [--no-gates]
        [--node] [--node-window W] [--node-reliable] [--node-speed X] [--json FILE]

BROAD_DIR (or ``$BROAD_DIR``) holds BROAD trials (``NN_*.hdf5``); the full public dataset is the
authors' repository ``dlaidig/broad`` on GitHub (39 trials, CC BY 4.0, directory ``data_hdf5``).
Our filters were tuned on trials 02, 07 and 10 only; 15, 24 and 27 are reported apart as held out.

Printed, per method and on the same samples in the same run: inclination RMSE per trial (deg,
BROAD's definition, movement phases, NaN ground truth skipped), the mean over all trials, over the
tuned and the held-out ones and their ratio, mean roll and pitch RMSE, and updates per second of
the per-sample Python API (CPU time of this process, fastest chunk of 4000 samples, quaternion read
included; see estimation_runners.py). Our methods run through the node's core
(``AttitudeEstimator``: stamps, input checks, start-up calibration — what the node runs) with
BROAD's sensor full scale (±16 g, ±2000 °/s); the anchors directly.

Then, unless ``--no-gates``: the input gates compared on the same filter, BROAD as read and
clipped as a smaller sensor would clip it (±2 g, ±1000 °/s): saturated samples used as read (the
core) against the same samples left out, and the old magnitude window. With ``--node``: every
trial through its own ``attitude_estimator`` process at the data rate (× ``--node-speed``), all
side by side, topic contract only (bicopter_estimation.node_feed), printed beside the offline
core. By default a sample also waits until the node has answered the one ``--node-window`` (4)
samples before it, so that a node stalled by a busy machine gets its samples late instead of
losing them from its 5-deep real-time queue; ``--node-window 0`` paces by the clock alone (what
a busy machine does to the real-time graph); ``--node-reliable`` starts the nodes with
``lockstep:=true`` (reliable QoS both ways). Then the simulated bicopter
(estimation_sim.py): test bed in 10-knot wind and free flight, our methods through the node's core
(with its start-up calibration), the anchors directly.
"""

import argparse
import json
import math
import os
from pathlib import Path
import sys
import time

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from estimation_data import HELD_OUT, TUNED, errors, load_broad  # noqa: E402
from estimation_runners import (run_gated, run_imufusion, run_madgwick, run_mahony,  # noqa
                                run_node_core, run_node_processes, run_vqf, run_vqf_batch)

from bicopter_estimation.estimator import GRAVITY  # noqa: E402
from bicopter_estimation.offline import inclination_rmse, run as run_core  # noqa: E402
from bicopter_estimation.estimator import EstimatorConfig  # noqa: E402

#: BROAD's IMU (myon aktos-t): readings reach 15.8 g (trial 24) and 1446 °/s (trial 07)
BROAD_SENSOR = dict(acc_full_scale_g=16.0, gyro_full_scale_dps=2000.0)
NODE_BAR = 1.05  # node RMSE within 5 % of the offline core on every trial

BROAD_METHODS = [
    ('quaternion (node core)', 'ours', run_node_core('quaternion', **BROAD_SENSOR)),
    ('quaternion + spike reject 5 m/s²', 'ours', run_node_core(
        'quaternion', acc_reject=5.0, **BROAD_SENSOR)),
    ('multiwii 2.4 (node core)', 'ours', run_node_core('multiwii', **BROAD_SENSOR)),
    ('complementary (node core)', 'ours', run_node_core('complementary', **BROAD_SENSOR)),
    ('complementary + Euler rates', 'ours', run_node_core(
        'complementary', euler_kinematics=True, **BROAD_SENSOR)),
    ('vqf method (node core)', 'ours', run_node_core('vqf', **BROAD_SENSOR)),
    ('vqf 2.1', 'anchor', run_vqf),
    ('imufusion 1.3 (Fusion)', 'anchor', run_imufusion),
    ('ahrs Madgwick 0.033', 'anchor', run_madgwick),
    ('ahrs Mahony 1/0.3', 'anchor', run_mahony),
]

SIM_METHODS = [
    ('quaternion (node core)', 'ours', run_node_core('quaternion')),
    ('multiwii (node core)', 'ours', run_node_core('multiwii')),
    ('complementary (node core)', 'ours', run_node_core('complementary')),
    ('vqf method (node core)', 'ours', run_node_core('vqf')),
    ('vqf 2.1', 'anchor', run_vqf),
    ('imufusion 1.3 (Fusion)', 'anchor', run_imufusion),
    ('ahrs Madgwick 0.033', 'anchor', run_madgwick),
    ('ahrs Mahony 1/0.3', 'anchor', run_mahony),
]


def _clipped(rec, acc_g, gyro_dps):
    """``rec`` as a sensor with this full scale would have read it."""
    from dataclasses import replace
    a, g = acc_g * GRAVITY, math.radians(gyro_dps)
    return replace(rec, acc=np.clip(rec.acc, -a, a), gyro=np.clip(rec.gyro, -g, g))


def _saturated(v, limit):
    return (np.abs(v) >= 0.999 * limit).any(1)


def gate_rows(recordings):
    """``[(label, per-trial RMSE list)]`` of the gate comparison (module docstring)."""
    clip = [_clipped(r, 2.0, 1000.0) for r in recordings]
    acc_lim, gyro_lim = 2.0 * GRAVITY, math.radians(1000.0)
    small = dict(acc_full_scale_g=2.0, gyro_full_scale_dps=1000.0)

    def in_window(g, a):
        n = np.linalg.norm(a, axis=1) / GRAVITY
        return np.ones(len(g), bool), (n >= 0.3) & (n <= 3.0)
    window = run_gated(in_window)
    variants = [
        ('as read: node core (±16 g, ±2000 °/s)', recordings,
         run_node_core('quaternion', **BROAD_SENSOR)),
        ('old window |a| in [0.3, 3] g left out', recordings, window),
        ('clipped, as read: node core (±2 g, ±1000 °/s)', clip,
         run_node_core('quaternion', **small)),
        ('clipped, saturated acc sample left out', clip, run_gated(
            lambda g, a: (np.ones(len(g), bool), ~_saturated(a, acc_lim)))),
        ('clipped, saturated gyro sample left out', clip, run_gated(
            lambda g, a: (~_saturated(g, gyro_lim), np.ones(len(g), bool)))),
    ]
    rows = []
    for label, recs, runner in variants:
        rows.append((label, [errors(r, runner(r)[0])['incl'] for r in recs]))
        print(f'  … {label}', file=sys.stderr, flush=True)
    counts = [(int(_saturated(c.acc, acc_lim).sum()), int(_saturated(c.gyro, gyro_lim).sum()))
              for c in clip]
    return rows, counts


def print_gates(rows, counts, recordings):
    names = [r.name[:2] for r in recordings]
    head = f'{"gate (quaternion filter)":48s}' + ''.join(f'{n:>7s}' for n in names) + \
        f'{"mean":>7s}'
    print('\nInput gates on the same filter: inclination RMSE per trial (deg)')
    print(head)
    print('-' * len(head))
    for label, per in rows:
        print(f'{label:48s}' + ''.join(f'{v:7.2f}' for v in per) + f'{np.mean(per):7.3f}')
    pairs = ', '.join(f'{n} {a}/{g}' for n, (a, g) in zip(names, counts))
    print(f'clipped samples (acc / gyro): {pairs}')


def node_rows(recordings, reliable, speed, window):
    """Per trial: offline core, node process, and the node's own counts."""
    t0 = time.perf_counter()
    params = [f'{k}:={v}' for k, v in BROAD_SENSOR.items()]
    got = run_node_processes(recordings, params, reliable=reliable, speed=speed, window=window)
    wall = time.perf_counter() - t0
    config = EstimatorConfig(**BROAD_SENSOR)
    rows = []
    for rec in recordings:
        r = got[rec.name]
        stamps = [1_000_000_000 + (k + 1) * round(rec.dt * 1e9) for k in range(len(rec.gyro))]
        q_all, _ = run_core(stamps, rec.gyro, rec.acc, config)
        ok = r['received']
        q_same, _ = run_core([s for s, k in zip(stamps, ok) if k], rec.gyro[ok], rec.acc[ok],
                             config)
        offline = inclination_rmse(rec.truth, q_all, rec.mask)
        same = inclination_rmse(rec.truth[ok], q_same, rec.mask[ok])
        node = inclination_rmse(rec.truth, r['quat'], rec.mask & ok)
        rows.append(dict(trial=rec.name, offline=offline, node=node, same=same,
                         sent=len(ok), back=int(ok.sum()), cpu_us=r['cpu_us'],
                         **{k: r['diagnostics'][k] for k in
                            ('published', 'lost', 'gated', 'gyro_only', 'acc_saturated',
                             'stamp_jumps')}))
    return rows, wall


def print_node(rows, wall, reliable, speed, window):
    qos = 'reliable (lockstep:=true)' if reliable else 'real-time (sensor data)'
    ahead = f'at most {window} samples ahead of its answers' if window else 'clock pacing only'
    print(f'\nThe node process on BROAD: {qos} QoS, samples at {speed:g} × the data rate, '
          f'{ahead}, all trials side by side ({wall:.0f} s wall)')
    head = (f'{"trial":34s}{"offline":>9s}{"node":>9s}{"ratio":>7s}{"same":>9s}'
            f'{"estimated/sent":>16s}{"back":>7s}{"lost":>6s}{"gated":>7s}{"gyro-only":>10s}'
            f'{"µs/sample":>10s}')
    print(head)
    print('-' * len(head))
    for r in rows:
        print(f'{r["trial"]:34s}{r["offline"]:9.3f}{r["node"]:9.3f}'
              f'{r["node"] / r["offline"]:7.3f}{r["same"]:9.3f}'
              f'{r["published"]:>10s}/{r["sent"]:<5d}{r["back"]:>7d}{r["lost"]:>6s}'
              f'{r["gated"]:>7s}{r["gyro_only"]:>10s}{r["cpu_us"]:10.0f}')
    off = np.mean([r['offline'] for r in rows])
    node = np.mean([r['node'] for r in rows])
    worst = max(r['node'] / r['offline'] for r in rows)
    print(f'{"mean":34s}{off:9.3f}{node:9.3f}{node / off:7.3f}')
    verdict = 'met' if worst <= NODE_BAR else 'NOT met'
    print(f'bar (node within 5 % of offline on every trial): {verdict}, worst ratio {worst:.3f}. '
          '"same": the core offline on the samples whose estimates came back (the node\'s input '
          'when "back" equals "estimated"); "lost": samples the node counted lost on the way in; '
          '"µs/sample": the node process\'s CPU time per sample')


def evaluate(methods, recordings):
    """``{method: {'trials': {name: errors}, 'rate': updates/s, 'kind': ...}}``."""
    out = {}
    for label, kind, runner in methods:
        res = {'kind': kind, 'trials': {}, 'rates': []}
        for rec in recordings:
            q, rate = runner(rec)
            res['trials'][rec.name] = errors(rec, q)
            res['rates'].append(rate)
        res['rate'] = float(np.median(res['rates']))
        out[label] = res
        print(f'  … {label}', file=sys.stderr, flush=True)
    return out


def _mean(res, names, key='incl'):
    vals = [res['trials'][n][key] for n in res['trials'] if n[:2] in names]
    return float(np.mean(vals)) if vals else float('nan')


def print_broad(results, recordings):
    names = [r.name for r in recordings]
    short = [n[:2] for n in names]
    head = (f'{"method":34s}' + ''.join(f'{s:>7s}' for s in short)
            + f'{"mean":>7s}{"tuned":>7s}{"held":>7s}{"h/t":>6s}{"roll":>7s}{"pitch":>7s}'
            + f'{"upd/s":>10s}')
    print('\nBROAD: inclination RMSE per trial (deg); mean roll/pitch RMSE (deg); updates/s')
    print(f'tuned on {", ".join(TUNED)}; held out {", ".join(HELD_OUT)}')
    print(head)
    print('-' * len(head))
    for label, res in results.items():
        per = [res['trials'][n]['incl'] for n in names]
        allm = float(np.mean(per))
        tuned = _mean(res, TUNED)
        held = _mean(res, HELD_OUT)
        roll = float(np.mean([res['trials'][n]['roll'] for n in names]))
        pitch = float(np.mean([res['trials'][n]['pitch'] for n in names]))
        print(f'{label:34s}' + ''.join(f'{v:7.2f}' for v in per)
              + f'{allm:7.3f}{tuned:7.3f}{held:7.3f}{held / tuned:6.2f}{roll:7.2f}{pitch:7.2f}'
              + f'{res["rate"]:10.0f}')


def print_sim(results, recordings):
    names = [r.name for r in recordings]
    head = f'{"method":34s}' + ''.join(f'{n + " incl/roll/pitch":>30s}' for n in names) + \
        f'{"upd/s":>10s}'
    print('\nSimulated bicopter (MPU6050 model): RMSE (deg) after arming + 2 s; updates/s')
    print(head)
    print('-' * len(head))
    for label, res in results.items():
        cells = ''.join('{:>30s}'.format('{incl:.2f} / {roll:.2f} / {pitch:.2f}'.format(
            **res['trials'][n])) for n in names)
        print(f'{label:34s}{cells}{res["rate"]:10.0f}')


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('broad_dir', nargs='?', default=os.environ.get('BROAD_DIR'),
                    help='directory with BROAD trials NN_*.hdf5 (default: $BROAD_DIR)')
    ap.add_argument('--no-sim', action='store_true', help='skip the simulated bicopter part')
    ap.add_argument('--no-gates', action='store_true', help='skip the input gate comparison')
    ap.add_argument('--node', action='store_true',
                    help='also run every trial through the attitude_estimator process')
    ap.add_argument('--node-reliable', action='store_true',
                    help='with --node: nodes in lockstep:=true (reliable QoS), no samples lost')
    ap.add_argument('--node-speed', type=float, default=1.0,
                    help='with --node: samples per data period (default 1: the data rate)')
    ap.add_argument('--node-window', type=int, default=4,
                    help='with --node: at most this many samples ahead of the node\'s answers '
                    '(default 4, below its queue depth of 5; 0: clock pacing only)')
    ap.add_argument('--json', help='also write the numbers to this JSON file')
    args = ap.parse_args(argv)
    if not args.broad_dir:
        ap.error('give the BROAD directory (NN_*.hdf5 trials; the dataset is the authors\' '
                 'repository dlaidig/broad on GitHub, directory data_hdf5) or set $BROAD_DIR')
    if not args.node_speed > 0.0:
        ap.error('--node-speed must be > 0')
    if args.node_window < 0:
        ap.error('--node-window must be >= 0')

    t0 = time.perf_counter()
    recordings = load_broad(args.broad_dir)
    print(f'{len(recordings)} BROAD trials from {args.broad_dir}', file=sys.stderr)
    broad = evaluate(BROAD_METHODS, recordings)
    print_broad(broad, recordings)
    _, batch = run_vqf_batch(recordings[0])
    print(f'(vqf updateBatch, C++ loop over arrays: {batch:.0f} updates/s)')
    report = {'broad': broad}

    if not args.no_gates:
        rows, counts = gate_rows(recordings)
        print_gates(rows, counts, recordings)
        report['gates'] = {label: per for label, per in rows}
    if args.node:
        rows, wall = node_rows(recordings, args.node_reliable, args.node_speed, args.node_window)
        print_node(rows, wall, args.node_reliable, args.node_speed, args.node_window)
        report['node'] = rows

    if not args.no_sim:
        try:
            from estimation_sim import SCENARIOS, simulate
            sims = [simulate(name) for name in SCENARIOS]
        except ImportError as exc:
            print(f'\nsimulated part skipped: {exc}')
        else:
            report['sim'] = evaluate(SIM_METHODS, sims)
            print_sim(report['sim'], sims)
    print(f'\n(total {time.perf_counter() - t0:.0f} s wall)')
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=1))
    return 0


if __name__ == '__main__':
    sys.exit(main())
