"""The nodes' compiled kernels, compiled once before a graph starts.

Every node that runs compiled kernels loads them from the JIT cache in the background as it
starts (``bicopter_common.jit``). After an install or an edit of a kernel source the cache is
empty, and each of those nodes would compile the same kernels at the same time on the loop's
CPUs: about a minute of CPU each. So the launcher first compiles them in a process of its own
(``python -m bicopter_bringup.kernels``), one after the other, and leaves a marker for the present
sources; later starts only check the marker, which needs neither numba nor the kernels.
"""

import subprocess
import sys
import time

#: The packages whose kernels the loop nodes run.
LOOP_PACKAGES = ('bicopter_common', 'bicopter_sim', 'bicopter_estimation', 'bicopter_control')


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


def marker():
    """The file that says the loop's kernels are compiled for the present sources."""
    from bicopter_common.jit import compiled_marker
    return compiled_marker(LOOP_PACKAGES)


def ensure_compiled(say=print, compile_=None):
    """Compile the kernels unless the cache already holds them for the present sources; True if
    it compiled. ``say`` gets one line before and one after; ``compile_()`` compiles (default: a
    ``python -m bicopter_bringup.kernels`` process)."""
    done = marker()
    if done.exists():
        return False
    say('compiling the kernels into the cache (once after an install or an edit of their '
        'sources; 1–3 min of CPU)')
    t0 = time.monotonic()
    (compile_ or _compile_in_a_process)()
    done.parent.mkdir(parents=True, exist_ok=True)
    done.touch()
    say(f'kernels compiled in {time.monotonic() - t0:.0f} s')
    return True


def _compile_in_a_process():
    subprocess.run([sys.executable, '-m', 'bicopter_bringup.kernels', '--compile-only'],
                   check=True)


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if argv == ['--compile-only']:
        load_all()
    else:
        ensure_compiled(compile_=load_all)


if __name__ == '__main__':  # before `ros2 launch` on a cold cache
    main()
