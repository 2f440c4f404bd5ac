from pathlib import Path

import numpy as np
import pytest

from bicopter_testing.pytest_fixtures import ros_graph  # noqa: F401
from bicopter_estimation.offline import regular_stamps

BROAD_SEGMENTS = Path(__file__).resolve().parent / 'data' / 'broad_segments.npz'
FIRST_NS = 1_000_000_000


@pytest.fixture
def broad_segment():
    """``segment(trial)``: a BROAD segment of test/data as a dict of float arrays (README there):
    gyro, acc (n, 3), quat (n, 4), movement (n,), period_ns, stamps (n ints)."""
    data = np.load(BROAD_SEGMENTS)

    def segment(trial):
        period_ns = round(1e9 / float(data[f'{trial}_rate']))
        gyro = data[f'{trial}_gyro'].astype(float)
        return {'gyro': gyro, 'acc': data[f'{trial}_acc'].astype(float),
                'quat': data[f'{trial}_quat'].astype(float),
                'movement': data[f'{trial}_movement'], 'period_ns': period_ns,
                'stamps': regular_stamps(len(gyro), period_ns, FIRST_NS)}
    return segment
