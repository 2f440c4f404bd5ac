"""Shared ROS plumbing for the bicopter nodes: QoS profiles, parameter descriptors, diagnostics,
node entry point, loopback environment, ROS domain leases."""

# bicopter_common.jit: the modules whose source makes up this package's compiled kernels (they
# hold kernels or constants kernels read) and the packages whose kernels they call
KERNEL_MODULES = ('jit', 'rotations', 'board_units', 'physics')
KERNEL_DEPENDS = ()
