"""The one place where REP-103 angles become the angles humans and the paper read.

Topics carry FLU body angles in radians (REP-103): positive roll lowers the right side, positive
pitch lowers the nose, positive yaw turns the nose left. The paper's figures and tables use aircraft
signs: roll right side down positive (the same as FLU), pitch nose up positive, yaw nose right
positive. So, in degrees::

    roll_aircraft  =  roll_flu
    pitch_aircraft = -pitch_flu
    yaw_aircraft   = -yaw_flu

Only the signs of pitch and yaw change; an RMSE is the same in either convention.
"""

import numpy as np

AIRCRAFT_SIGNS = (1.0, -1.0, -1.0)  # roll, pitch, yaw


def flu_to_aircraft_deg(roll, pitch, yaw):
    """FLU roll, pitch, yaw (rad; floats or numpy arrays) → aircraft-sign degrees, same shapes."""
    return (np.degrees(roll) * AIRCRAFT_SIGNS[0], np.degrees(pitch) * AIRCRAFT_SIGNS[1],
            np.degrees(yaw) * AIRCRAFT_SIGNS[2])


def aircraft_deg_to_flu(roll, pitch, yaw):
    """Inverse of :func:`flu_to_aircraft_deg`: aircraft-sign degrees → FLU radians."""
    return (np.radians(roll) * AIRCRAFT_SIGNS[0], np.radians(pitch) * AIRCRAFT_SIGNS[1],
            np.radians(yaw) * AIRCRAFT_SIGNS[2])
