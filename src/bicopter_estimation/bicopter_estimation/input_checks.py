"""Which IMU readings the sensor can have produced: the estimator core's only input gates.

The limits come from the sensor's full scale and nothing else. Physics sets no bound on the
specific force inside the sensor's range: free fall reads 0 g, an impact reads the full scale, and
both are true specific force whose mean in a non-rotating frame is still gravity — the quaternion
filter and VQF are built on that mean, so a magnitude window ([0.3, 3] g in an earlier version)
biases them (on BROAD trial 15 it made 3.2° of 0.5°). What the checks decide, per 3-axis reading
in the sensor's own axes (before the mounting rotation, because the sensor clips its own axes):

- ``OK``: used;
- ``SATURATED``: an axis within 0.1 % of the full scale, i.e. clipped: used as read and flagged.
  The clipped value is the reading nearest to the truth that the sensor allows (the truth is at
  least as large, with the same sign); leaving the axis or the sample out is worse (BROAD
  clipped to a smaller full scale, docs/estimation.md);
- ``IMPLAUSIBLE``: an axis beyond ``PLAUSIBLE`` × full scale, a value the sensor cannot output
  (its counts end at the full scale; 5 % leaves room for a per-axis scale calibration, the
  MPU6050 datasheet's sensitivity tolerance being ±3 %): not used;
- ``NOT_FINITE``: NaN or ±inf on an axis: not used.
"""

import math

from bicopter_common.jit import kernel

OK, SATURATED, IMPLAUSIBLE, NOT_FINITE = 0, 1, 2, 3
SATURATION = 0.999  # a reading at or above this fraction of the full scale is clipped
PLAUSIBLE = 1.05    # readings above this multiple of the full scale cannot come from the sensor


@kernel
def classify(x, y, z, full_scale):
    """State (``OK`` … ``NOT_FINITE``) of one reading against ``full_scale`` (same unit, > 0)."""
    ax = abs(x)
    ay = abs(y)
    az = abs(z)
    limit = PLAUSIBLE * full_scale
    if ax <= limit and ay <= limit and az <= limit:  # False for NaN
        clip = SATURATION * full_scale
        if ax >= clip or ay >= clip or az >= clip:
            return SATURATED
        return OK
    if math.isfinite(x) and math.isfinite(y) and math.isfinite(z):
        return IMPLAUSIBLE
    return NOT_FINITE
