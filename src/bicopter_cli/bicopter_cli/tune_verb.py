"""``bicopter tune``: PD pole placement of the paper's section "tuning kendali PID"."""

import math
import sys

HELP = 'pole placement: zeta/omega_n or s^2 + a1 s + a0 → Kp, Kd for the model b/s^2'


def add_arguments(parser):
    parser.add_argument('--b', type=float, default=1939.7,
                        help='plant gain b of y\'\' = b·u (default: the paper\'s roll model '
                             'L/Ixx = 1939.7 rad/s² per N)')
    g = parser.add_mutually_exclusive_group()
    g.add_argument('--poly', type=float, nargs='+', metavar='A',
                   help='characteristic polynomial s² + A1·s + A0 as A1 A0, or with its leading '
                        'coefficient as A2 A1 A0 (the paper: 1 331 1950, the default)')
    g.add_argument('--zeta-omega', type=float, nargs=2, metavar=('ZETA', 'OMEGA_N'),
                   help='damping ratio and natural frequency (rad/s)')
    parser.add_argument('--thrust-slope', type=float, default=None, metavar='N_PER_US',
                        help='dF/dPWM of one rotor at hover (N/µs) to express the gains in the '
                             'textbook node\'s µs units (default: from the default vehicle)')
    parser.add_argument('--arm', type=float, default=0.225,
                        help='arm length L (m) of the model, for the conversion (default 0.225)')


def monic(coefficients):
    """``(a1, a0)`` of s² + a1·s + a0 from ``[a1, a0]`` or ``[a2, a1, a0]`` (divided by a2)."""
    if len(coefficients) == 2:
        return tuple(coefficients)
    if len(coefficients) == 3 and coefficients[0] != 0:
        a2, a1, a0 = coefficients
        return a1 / a2, a0 / a2
    raise ValueError(f'--poly takes A1 A0 (s² + A1·s + A0) or A2 A1 A0 with A2 ≠ 0, not '
                     f'{" ".join(f"{c:g}" for c in coefficients)}')


def main(args):
    from bicopter_control.pole_placement import from_polynomial, from_zeta_omega, to_microseconds
    from bicopter_tools.tuning.gains import default_thrust_slope
    try:
        if args.zeta_omega:
            g = from_zeta_omega(args.zeta_omega[0], args.zeta_omega[1], args.b)
        else:
            a1, a0 = monic(args.poly or (331.0, 1950.0))
            g = from_polynomial(a1, a0, args.b)
    except ValueError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    print(f'closed loop s² + {g.a1:g} s + {g.a0:g}: zeta = {g.zeta:.4f}, '
          f'omega_n = {g.omega_n:.3f} rad/s, b = {args.b:g}')
    print(f'Kd = {g.a1:g} / {args.b:g} = {g.kd:.4f}')
    print(f'Kp = {g.a0:g} / {args.b:g} = {g.kp:.4f}')
    print('units: the model input u is the paper\'s u2 = F_R − F_L in N '
          '(roll: phi\'\' = L/Ixx·u2),')
    print('       so Kp is N/rad and Kd N·s/rad; the textbook PID node outputs µs added to the')
    print('       left motor and taken from the right one.')
    if args.thrust_slope is not None:
        k = args.thrust_slope
        print(f'with dF/dPWM = {k:.5f} N/µs per rotor:')
    else:
        try:
            k, mass, f_max, hover = default_thrust_slope()
        except (OSError, KeyError, ImportError, ValueError):
            print('(no default vehicle found: pass --thrust-slope for the µs conversion)')
            return 0
        print(f'default vehicle: m = {mass:.3f} kg, F_max = {f_max:.2f} N per rotor, hover '
              f'≈ {hover:.0f} µs, dF/dPWM = {k:.5f} N/µs per rotor:')
    kp_us, kd_us = to_microseconds(g.kp, k), to_microseconds(g.kd, k)
    print(f'  textbook node (form: textbook): kp = {kp_us:.2f} µs/rad, kd = {kd_us:.3f} µs·s/rad'
          f' (ki = 0)')
    print(f'  i.e. kp = {kp_us * math.pi / 180:.3f} µs per degree of error')
    return 0
