"""Attitude estimation: the paper's complementary filter, MultiWii's gravity-vector filter,
a bias-estimating quaternion filter and a VQF backend; node attitude_estimator."""

# bicopter_common.jit: the modules whose source makes up this package's compiled kernels (they
# hold kernels or constants kernels read) and the packages whose kernels they call
KERNEL_MODULES = ('quaternion', 'input_checks', 'sample_period', 'stamp_clock',
                  'quaternion_filter', 'complementary', 'multiwii', 'estimator_kernel')
KERNEL_DEPENDS = ('bicopter_common',)
