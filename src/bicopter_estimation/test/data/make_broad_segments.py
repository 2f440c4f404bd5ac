"""Write ``broad_segments.npz`` (this directory) from the BROAD trials 02 and 15.

    .venv/bin/python src/bicopter_estimation/test/data/make_broad_segments.py BROAD_DIR

BROAD_DIR holds the dataset's HDF5 trials (``NN_*.hdf5``; the authors' repository
``dlaidig/broad`` on GitHub, directory ``data_hdf5``). Each segment starts ``REST`` s before the
trial's first movement sample (the start-up calibration needs 2 s of rest) and lasts ``MOVING`` s
into the movement phase; the arrays are cast to float32 and stored compressed, keys
``<NN>_gyro`` (rad/s), ``<NN>_acc`` (m/s²), ``<NN>_quat`` (w, x, y, z sensor→ENU, NaN unknown),
``<NN>_movement`` (bool), ``<NN>_first`` (index of the segment's first sample in the trial) and
``<NN>_rate`` (Hz).
"""

import argparse
from pathlib import Path
import sys

import numpy as np

TRIALS = ('02', '15')
REST = 5.0     # s before the first movement sample
MOVING = 30.0  # s after it
OUT = Path(__file__).resolve().parent / 'broad_segments.npz'


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('broad_dir', help='directory with the BROAD trials NN_*.hdf5')
    args = ap.parse_args(argv)
    import h5py
    arrays = {}
    for trial in TRIALS:
        files = sorted(Path(args.broad_dir).glob(f'{trial}_*.hdf5'))
        if not files:
            sys.exit(f'error: no BROAD trial {trial}_*.hdf5 in {args.broad_dir}')
        with h5py.File(files[0], 'r') as h:
            rate = float(h.attrs['sampling_rate'])
            movement = h['movement'][:].astype(bool)
            start = int(np.argmax(movement))
            i0, i1 = start - int(REST * rate), start + int(MOVING * rate)
            arrays[f'{trial}_gyro'] = h['imu_gyr'][i0:i1].astype(np.float32)
            arrays[f'{trial}_acc'] = h['imu_acc'][i0:i1].astype(np.float32)
            arrays[f'{trial}_quat'] = h['opt_quat'][i0:i1].astype(np.float32)
            arrays[f'{trial}_movement'] = movement[i0:i1]
            arrays[f'{trial}_first'] = np.int64(i0)
            arrays[f'{trial}_rate'] = np.float64(rate)
        print(f'{files[0].name}: samples {i0}..{i1 - 1} of {len(movement)}, '
              f'{int(movement[i0:i1].sum())} in the movement phase')
    np.savez_compressed(OUT, **arrays)
    print(f'wrote {OUT} ({OUT.stat().st_size} bytes)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
