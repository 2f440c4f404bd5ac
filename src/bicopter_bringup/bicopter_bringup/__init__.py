"""Launch profiles, shared configuration and the bicopter command-line tool."""

# bicopter_common.jit: the modules whose source makes up this package's compiled kernels (they
# hold kernels or constants kernels read) and the packages whose kernels they call
KERNEL_MODULES = ('tuning.compiled', 'identification.replay')
KERNEL_DEPENDS = ('bicopter_common', 'bicopter_sim', 'bicopter_estimation', 'bicopter_control')
