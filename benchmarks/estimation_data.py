"""Data sets and error measures of bench_estimation.py: BROAD trials and simulated bicopter runs.

A data set is an :class:`ImuRecording`: IMU samples (gyro rad/s, accelerometer m/s², sensor
frame), the true sensor→ENU quaternion (NaN where unknown), the mask of samples that count, and
the sample period.

Errors, as BROAD's authors define them (Laidig et al., Data 2021): the *inclination error* is the
angle between the true and the estimated gravity direction in the sensor frame — heading-free,
so no heading alignment is needed and none is done (``bicopter_estimation.offline``, which the
node's tests use as well); RMSE over the samples that count with finite ground truth and
estimate. Roll and pitch errors are differences of ZYX Euler angles (heading-free as well),
wrapped to ±180°.
"""

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bicopter_estimation.offline import inclination_errors

TUNED = ('02', '07', '10')
HELD_OUT = ('15', '24', '27')


@dataclass
class ImuRecording:
    name: str
    gyro: np.ndarray      # (n, 3) rad/s
    acc: np.ndarray       # (n, 3) m/s²
    truth: np.ndarray     # (n, 4) w, x, y, z sensor→ENU; NaN rows unknown
    mask: np.ndarray      # (n,) bool: samples that count
    dt: float             # s
    group: str = ''       # 'tuned', 'held-out', 'sim'


def load_broad(directory):
    """The BROAD trials found in ``directory`` (``NN_*.hdf5``), sorted by number.

    Raises ``SystemExit`` with one line for a missing directory, no trials, or an unreadable file.
    """
    import h5py
    d = Path(directory)
    if not d.is_dir():
        raise SystemExit(f'error: BROAD directory {d} does not exist (the dataset: the authors\' '
                         'repository dlaidig/broad on GitHub, directory data_hdf5)')
    files = sorted(d.glob('[0-9][0-9]_*.hdf5'))
    if not files:
        raise SystemExit(f'error: no BROAD trials (NN_*.hdf5) in {d}')
    out = []
    for f in files:
        try:
            with h5py.File(f, 'r') as h:
                rec = ImuRecording(
                    name=f.stem, gyro=np.ascontiguousarray(h['imu_gyr'][:], dtype=float),
                    acc=np.ascontiguousarray(h['imu_acc'][:], dtype=float),
                    truth=np.asarray(h['opt_quat'][:], dtype=float),
                    mask=np.asarray(h['movement'][:], dtype=bool),
                    dt=1.0 / float(h.attrs['sampling_rate']))
        except (OSError, KeyError) as exc:
            raise SystemExit(f'error: {f.name}: not a readable BROAD trial ({exc})') from None
        n = f.stem[:2]
        rec.group = 'tuned' if n in TUNED else ('held-out' if n in HELD_OUT else 'other')
        out.append(rec)
    return out


def roll_pitch(q):
    """(n, 2) ZYX roll and pitch (rad)."""
    w, x, y, z = q.T
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - x * z), -1, 1))
    return np.stack([roll, pitch], 1)


def errors(rec, estimate):
    """``{'incl': RMSE°, 'roll': RMSE°, 'pitch': RMSE°}`` of (n, 4) estimates against the truth."""
    ok = rec.mask & np.isfinite(rec.truth).all(1) & np.isfinite(estimate).all(1)
    t, e = rec.truth[ok], estimate[ok]
    incl = inclination_errors(t, e)
    d = np.degrees(roll_pitch(e) - roll_pitch(t))
    d = (d + 180.0) % 360.0 - 180.0
    rms = lambda v: float(np.sqrt(np.mean(v ** 2)))  # noqa: E731
    return {'incl': rms(incl), 'roll': rms(d[:, 0]), 'pitch': rms(d[:, 1])}
