"""How to compile the loop: one rigid-body kernel timed on the routes that need no compiler on
the user's machine — scalar Python, numba, numpy vectorised over vehicles, JAX (if installed).

Run: ``.venv/bin/python benchmarks/route_choice.py`` (JAX is not a dependency: install it into
a scratch environment to include it). Prints numbers, asserts nothing; CPU time of this process.

The kernel is the test-bed rigid body of ``bicopter_sim.plant_kernel`` cut to its core (RK4 of
quaternion kinematics and Euler's equations with rotor momentum, body drag in a wind, the rig's
viscous and Coulomb friction), written once as a template over a math module and instantiated
for ``math`` (Python, numba), ``numpy`` and ``jax.numpy``. docs/tuning.md records the choice.
"""

import math
import sys
import time

import numpy as np

TEMPLATE = '''
def deriv(qw, qx, qy, qz, wx, wy, wz):
    # rotation matrix rows used below (body→world)
    r20 = 2 * (qx * qz - qw * qy)
    r21 = 2 * (qy * qz + qw * qx)
    r22 = 1 - 2 * (qx * qx + qy * qy)
    r00 = 1 - 2 * (qy * qy + qz * qz)
    r10 = 2 * (qx * qy + qw * qz)
    # air velocity in the body frame (world wind along −x), drag at the centre of pressure
    ux = -(-4.1 * r00) + wy * 0.01
    uy = -(-4.1 * r10) - wx * 0.01
    uz = -(-4.1 * r20)
    speed = m.sqrt(ux * ux + uy * uy + uz * uz + 1e-12)
    k = -0.5 * 1.2 * speed
    fx, fy = k * 0.010 * ux, k * 0.012 * uy
    mx = 0.002 - 0.01 * fy - 0.002 * wx - 0.001 * m.tanh(wx / 0.05)
    my = 0.01 * fx + 0.02 - 0.002 * wy - 0.001 * m.tanh(wy / 0.05)
    mz = -0.001 - 0.002 * wz - 0.001 * m.tanh(wz / 0.05)
    lx, ly, lz = 0.014 * wx + 0.0001, 0.00089 * wy, 0.0139 * wz + 0.0005
    mx -= wy * lz - wz * ly
    my -= wz * lx - wx * lz
    mz -= wx * ly - wy * lx
    return (0.5 * (-qx * wx - qy * wy - qz * wz), 0.5 * (qw * wx + qy * wz - qz * wy),
            0.5 * (qw * wy - qx * wz + qz * wx), 0.5 * (qw * wz + qx * wy - qy * wx),
            mx / 0.014, my / 0.00089, mz / 0.0139 + 0.0 * (r21 + r22))


def step(qw, qx, qy, qz, wx, wy, wz, h):
    a = deriv(qw, qx, qy, qz, wx, wy, wz)
    b = deriv(qw + 0.5 * h * a[0], qx + 0.5 * h * a[1], qy + 0.5 * h * a[2], qz + 0.5 * h * a[3],
              wx + 0.5 * h * a[4], wy + 0.5 * h * a[5], wz + 0.5 * h * a[6])
    c = deriv(qw + 0.5 * h * b[0], qx + 0.5 * h * b[1], qy + 0.5 * h * b[2], qz + 0.5 * h * b[3],
              wx + 0.5 * h * b[4], wy + 0.5 * h * b[5], wz + 0.5 * h * b[6])
    d = deriv(qw + h * c[0], qx + h * c[1], qy + h * c[2], qz + h * c[3],
              wx + h * c[4], wy + h * c[5], wz + h * c[6])
    h6 = h / 6.0
    qw = qw + h6 * (a[0] + 2.0 * (b[0] + c[0]) + d[0])
    qx = qx + h6 * (a[1] + 2.0 * (b[1] + c[1]) + d[1])
    qy = qy + h6 * (a[2] + 2.0 * (b[2] + c[2]) + d[2])
    qz = qz + h6 * (a[3] + 2.0 * (b[3] + c[3]) + d[3])
    n = m.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    return (qw / n, qx / n, qy / n, qz / n, wx + h6 * (a[4] + 2.0 * (b[4] + c[4]) + d[4]),
            wy + h6 * (a[5] + 2.0 * (b[5] + c[5]) + d[5]),
            wz + h6 * (a[6] + 2.0 * (b[6] + c[6]) + d[6]))
'''
START = (1.0, 0.0, 0.0, 0.0, 0.01, -0.02, 0.03)
H = 0.0007


def instantiate(module, wrap=None):
    """The template's ``step`` with ``m`` = ``module``; ``wrap`` decorates both functions."""
    ns = {'m': module}
    exec(TEMPLATE, ns)
    if wrap:
        ns['deriv'] = wrap(ns['deriv'])
        ns['step'] = wrap(ns['step'])
    return ns['step']


def cpu(fn):
    t0 = time.process_time()
    out = fn()
    return time.process_time() - t0, out


def main():
    print('load average %.1f on 2 CPUs; ns of CPU time per vehicle-step (one RK4 step)'
          % __import__('os').getloadavg()[0])
    n = 20000
    py = instantiate(math)

    def run_py():
        s = START
        for _ in range(n):
            s = py(*s, H)
        return s

    t, _ = cpu(run_py)
    print(f'scalar Python, one vehicle                 {t / n * 1e9:8.0f}')

    import numba
    t_c, nb = cpu(lambda: instantiate(math, numba.njit))

    @numba.njit
    def loop(s, k, h):
        for _ in range(k):
            s = nb(s[0], s[1], s[2], s[3], s[4], s[5], s[6], h)
        return s

    t_c2, _ = cpu(lambda: loop(START, 1, H))
    t, _ = cpu(lambda: loop(START, 200 * n, H))
    print(f'numba, one vehicle, loop compiled          {t / (200 * n) * 1e9:8.0f}   '
          f'(first compile {t_c + t_c2:.1f} s)')
    t, _ = cpu(lambda: [nb(*START, H) for _ in range(n)])
    print(f'numba, one call per step from Python       {t / n * 1e9:8.0f}   (a node)')

    for v in (64, 1024):
        npk = instantiate(np)
        s = tuple(np.full(v, x) for x in START)
        k = max(20, 200_000 // v)

        def run_np(s=s, k=k):
            for _ in range(k):
                s = npk(*s, H)
            return s

        t, _ = cpu(run_np)
        print(f'numpy vectorised, {v:4d} vehicles           {t / (k * v) * 1e9:8.0f}')

    try:
        import jax
        import jax.numpy as jnp
    except ImportError:
        print('JAX: not installed (pip install jax to include it)')
        return 0
    jax.config.update('jax_enable_x64', True)
    jk = instantiate(jnp)
    single = jax.jit(lambda s: jk(*s, H))
    s0 = tuple(jnp.asarray(x) for x in START)
    t_c, _ = cpu(lambda: jax.block_until_ready(single(s0)))
    t, _ = cpu(lambda: [jax.block_until_ready(single(s0)) for _ in range(2000)])
    print(f'JAX jit, one call per step from Python     {t / 2000 * 1e9:8.0f}   '
          f'(first compile {t_c:.1f} s)')
    for v in (1, 64, 1024):
        k = max(200, 400_000 // v)

        @jax.jit
        def many(s, k=k):
            return jax.lax.fori_loop(0, k, lambda _, s: jax.vmap(lambda *x: jk(*x, H))(*s), s)

        s = tuple(jnp.full(v, x) for x in START)
        t_c, _ = cpu(lambda: jax.block_until_ready(many(s)))
        t, _ = cpu(lambda: jax.block_until_ready(many(s)))
        print(f'JAX jit + vmap + fori_loop, {v:4d} vehicles {t / (k * v) * 1e9:8.0f}   '
              f'(compile + first run {t_c:.1f} s)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
