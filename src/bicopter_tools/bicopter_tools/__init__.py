"""Offline tools on the cores and on recorded runs: the in-process and compiled loops, tuning at
scale (``bicopter autotune``, ``bicopter sweep``), analysis of bags, identification of the
vehicle from them (``bicopter identify``) and the paper's experiments."""

# bicopter_common.jit: the modules whose source makes up this package's compiled kernels (they
# hold kernels or constants kernels read) and the packages whose kernels they call
KERNEL_MODULES = ('tuning.compiled', 'identification.replay')
KERNEL_DEPENDS = ('bicopter_common', 'bicopter_sim', 'bicopter_estimation', 'bicopter_control')
