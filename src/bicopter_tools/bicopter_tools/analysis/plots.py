"""Paper-style figures: roll, pitch and yaw against time (degrees, aircraft signs, seconds)."""

from pathlib import Path

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from bicopter_common.conventions import flu_to_aircraft_deg  # noqa: E402

from .metrics import hold  # noqa: E402
from .series import AXES  # noqa: E402


def _deg(rpy):
    return np.column_stack(flu_to_aircraft_deg(rpy[:, 0], rpy[:, 1], rpy[:, 2]))


def plot_attitude(run, path, title=None):
    """Write a PNG with one panel per axis: estimate, true attitude and setpoint. Returns path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(3, 1, figsize=(9, 7.5), sharex=True)
    est = _deg(run.estimate.rpy)
    truth = _deg(run.truth.rpy) if run.truth is not None else None
    sp = _deg(hold(run.setpoint, run.estimate.t)) if run.setpoint is not None else \
        np.zeros_like(est)
    for i, (ax, axis) in enumerate(zip(axes, AXES)):
        ax.plot(run.estimate.t, est[:, i], lw=0.8, label='estimate')
        if truth is not None:
            ax.plot(run.truth.t, truth[:, i], lw=0.8, alpha=0.8, label='true')
        ax.plot(run.estimate.t, sp[:, i], 'k--', lw=0.8, label='setpoint')
        ax.set_ylabel(f'{axis} (°)')
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc='upper right', fontsize=8, ncol=3)
    axes[-1].set_xlabel('time (s)')
    fig.suptitle(title or Path(run.path).name + '  (aircraft signs: pitch nose up +, yaw right +)',
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
