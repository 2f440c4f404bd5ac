"""Attitude control: textbook and MultiWii PID, the bicopter (BI) mixer with arming and failsafe,
setpoint sources, altitude loop, pole-placement tuning; nodes pid, mixer, setpoint.
"""

# bicopter_common.jit: the modules whose source makes up this package's compiled kernels (they
# hold kernels or constants kernels read) and the packages whose kernels they call
KERNEL_MODULES = ('pid', 'pid_channel', 'mixer', 'altitude')
KERNEL_DEPENDS = ('bicopter_common',)
