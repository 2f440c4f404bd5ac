"""The nodes' compiled kernels, compiled once by the launcher before a graph starts.

Every node loads its kernels from the JIT cache as it starts (``bicopter_common.jit``). After an
install or an edit of a kernel source the cache is empty, and each node would compile the same
kernels at the same time on the loop's CPU: about a minute of CPU each, longer than the
launcher waits for a graph to come up. So the launcher compiles them first, in its own process,
one after the other, and leaves a marker for the present sources; later starts only check it.
"""

import time


def load_all():
    """Compile (or load from the cache) every kernel the loop nodes run."""
    from bicopter_control import mixer, pid
    from bicopter_estimation import estimator
    from bicopter_sim import mpu6050, plant
    plant.load_kernels()
    mpu6050.load_kernels()
    estimator.load_kernels()
    pid.load_kernels('multiwii')
    pid.load_kernels('textbook')
    mixer.load_kernels()


def ensure_compiled(say=print):
    """Compile the kernels unless the cache already holds them for the present sources; True if
    it compiled. ``say`` gets one line before and one after."""
    from bicopter_common.jit import compiled_marker
    from bicopter_sim.plant_kernel import step_command
    marker = compiled_marker(step_command)
    if marker is not None and marker.exists():
        return False
    say('compiling the kernels into the cache (once after an install or an edit of their '
        'sources; about a minute)')
    t0 = time.monotonic()
    load_all()
    if marker is not None:
        marker.touch()
    say(f'kernels compiled in {time.monotonic() - t0:.0f} s')
    return True


if __name__ == '__main__':  # before `ros2 launch` on a cold cache
    ensure_compiled()
