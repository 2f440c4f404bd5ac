"""Attitude estimation benchmark: our filters beside VQF, Fusion, Madgwick and Mahony.

    .venv/bin/python benchmarks/bench_estimation.py [BROAD_DIR] [--no-sim] [--json FILE]

BROAD_DIR holds BROAD trials (``NN_*.hdf5``; default ``../shared/data/broad`` next to the
repository, or ``$BROAD_DIR``); the full public dataset is the authors' repository
``dlaidig/broad`` on GitHub (39 trials, CC BY 4.0). Our filters were tuned on trials 02, 07 and 10
only; 15, 24 and 27 are reported apart as held out.

Printed, per method and on the same samples in the same run: inclination RMSE per trial (deg,
BROAD's definition, movement phases, NaN ground truth skipped), the mean over all trials, over the
tuned and the held-out ones and their ratio, mean roll and pitch RMSE, and updates per second of
the per-sample Python API (CPU time of this process, fastest chunk of 4000 samples, quaternion read
included; see estimation_runners.py). Then the simulated bicopter (estimation_sim.py): test bed in
10-knot wind and free flight, our methods through the node's core (with its start-up calibration),
the anchors directly.
"""

import argparse
import json
import os
from pathlib import Path
import sys
import time

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from estimation_data import HELD_OUT, TUNED, errors, load_broad  # noqa: E402
from estimation_runners import (run_imufusion, run_madgwick, run_mahony, run_node_core,  # noqa
                                run_ours, run_vqf, run_vqf_batch)

from bicopter_estimation.complementary import ComplementaryFilter  # noqa: E402
from bicopter_estimation.multiwii import MultiWiiFilter  # noqa: E402
from bicopter_estimation.quaternion_filter import QuaternionFilter  # noqa: E402

DEFAULT_BROAD = Path(__file__).resolve().parents[2] / 'shared' / 'data' / 'broad'

BROAD_METHODS = [
    ('quaternion (ours)', 'ours', run_ours(QuaternionFilter)),
    ('quaternion + spike reject 5 m/s²', 'ours', run_ours(
        lambda: QuaternionFilter(acc_reject=5.0))),
    ('multiwii 2.4 (SI adapter)', 'ours', run_ours(MultiWiiFilter)),
    ('complementary (paper)', 'ours', run_ours(ComplementaryFilter)),
    ('complementary + Euler rates', 'ours', run_ours(
        lambda: ComplementaryFilter(euler_kinematics=True))),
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
    ap.add_argument('broad_dir', nargs='?',
                    default=os.environ.get('BROAD_DIR', str(DEFAULT_BROAD)),
                    help='directory with BROAD trials NN_*.hdf5')
    ap.add_argument('--no-sim', action='store_true', help='skip the simulated bicopter part')
    ap.add_argument('--json', help='also write the numbers to this JSON file')
    args = ap.parse_args(argv)

    t0 = time.perf_counter()
    recordings = load_broad(args.broad_dir)
    print(f'{len(recordings)} BROAD trials from {args.broad_dir}', file=sys.stderr)
    broad = evaluate(BROAD_METHODS, recordings)
    print_broad(broad, recordings)
    _, batch = run_vqf_batch(recordings[0])
    print(f'(vqf updateBatch, C++ loop over arrays: {batch:.0f} updates/s)')
    report = {'broad': broad}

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
