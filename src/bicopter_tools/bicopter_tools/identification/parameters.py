"""The vehicle parameters ``bicopter identify`` can fit, and how each sits in a profile.

Every one is positive and fitted as θ = ln(value / start value): the fit is scale-free, a step
of 0.01 is 1 % of any of them, and a value never turns negative. Axes are the body's FLU axes:
``_x`` roll, ``_y`` pitch, ``_z`` yaw.
"""

from dataclasses import dataclass, replace

import numpy as np


@dataclass(frozen=True)
class Fitted:
    """One parameter: its ``name``, the profile ``field`` (and ``index`` in a tuple field, or
    None), what it is and its unit."""

    name: str
    field: str
    index: int
    description: str
    unit: str

    def get(self, vehicle):
        v = getattr(vehicle, self.field)
        return float(v if self.index is None else v[self.index])

    def set(self, vehicle, value):
        if self.index is None:
            return replace(vehicle, **{self.field: float(value)})
        v = list(getattr(vehicle, self.field))
        v[self.index] = float(value)
        return replace(vehicle, **{self.field: tuple(v)})


def _axes(field, description, unit):
    return [Fitted(f'{field}_{a}', field, i, f'{description} ({axis})', unit)
            for i, (a, axis) in enumerate(zip('xyz', ('roll', 'pitch', 'yaw')))]


PARAMETERS = {p.name: p for p in (
    _axes('inertia', 'moment of inertia about the rig\'s pivot axis', 'kg·m²')
    + [Fitted('rotor_time_constant', 'rotor_time_constant', None, 'ESC + motor lag', 's'),
       Fitted('servo_time_constant', 'servo_time_constant', None, 'tilt servo lag', 's'),
       Fitted('servo_rate_max', 'servo_rate_max', None, 'tilt servo rate limit', 'rad/s')]
    + _axes('rig_viscous', 'rig viscous friction', 'N·m·s/rad')
    + _axes('rig_coulomb', 'rig Coulomb friction', 'N·m'))}

#: What ``bicopter identify`` fits unless told otherwise.
DEFAULT_FIT = tuple(PARAMETERS)


def values(vehicle, names):
    """The values of ``names`` in ``vehicle`` (an array)."""
    return np.array([PARAMETERS[n].get(vehicle) for n in names])


def with_values(vehicle, names, vals):
    """``vehicle`` with ``names`` set to ``vals``."""
    for n, v in zip(names, vals):
        vehicle = PARAMETERS[n].set(vehicle, v)
    return vehicle
