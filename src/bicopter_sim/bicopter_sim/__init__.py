"""Newton-Euler bicopter plant (tilt rotors, ESC/motor and servo models, test-bed rig, wind) and
MPU6050 IMU model; nodes plant and imu.
"""

# bicopter_common.jit: the modules whose source makes up this package's compiled kernels (they
# hold kernels or constants kernels read) and the packages whose kernels they call
KERNEL_MODULES = ('rigid_body', 'actuators', 'wind', 'testbed', 'layout', 'plant_kernel',
                  'mpu6050_kernel', 'period_kernel')
KERNEL_DEPENDS = ('bicopter_common',)
