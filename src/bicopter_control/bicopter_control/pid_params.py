"""The ``pid`` node's gains and options as parameter specs: names, defaults, units, ranges and the
reason for each range. The node declares them; the tuning tools read the defaults here, without
the node's module (a :class:`~bicopter_common.params.Param` is a spec; the node makes it a
descriptor).
"""

from bicopter_common.params import Param

from .pid import PRESETS, TextbookPid
from .pid_channel import I_RESET_THROTTLE

#: Textbook-form defaults (µs/rad, µs/(rad·s), µs·s/rad), tuned in the simulator (docs/control.md).
TEXTBOOK_DEFAULTS = {
    'roll': (400.0, 200.0, 30.0),
    'pitch': (400.0, 200.0, 30.0),
    'yaw': (300.0, 50.0, 40.0),
}

#: Why the ranges are what they are (shown in the descriptors and in every refusal).
U8 = ('MultiWii 2.4 keeps every gain as a u8 (0–255), shown by its GUI as P8/10, I8/1000 and D8; '
      'a value that is not an exact u8 after scaling is refused too')
TEXTBOOK_GAINS = {
    'kp': 'up to 3000 µs/rad, the top of bicopter autotune\'s search: a 10° error then asks 524 '
          'µs, the whole default out_limit; MultiWii\'s largest LEVEL P (P8 255) gives 1141 '
          'µs/rad, its default (P8 90) 403 (the tuned defaults: 300–400)',
    'ki': 'twice what MultiWii\'s default LEVEL I (I8 10) integrates at 357 Hz, 499 µs/(rad·s) '
          '(the tuned defaults: 50–200)',
    'kd': 'about what MultiWii\'s largest rate P (P8 255) gives on the gyro, 936 µs·s/rad (its '
          'default P8 33: 121; the tuned defaults: 30–40)',
}
TEXTBOOK_MAX = {'kp': 3000.0, 'ki': 1000.0, 'kd': 1000.0}
AUTHORITY = 'at most the ±1000 µs of PID output the mixer takes (it clamps each there)'
PERIOD = ('the IMU period\'s range (plant, imu): 1 ms, the MPU6050\'s accelerometer rate, to 20 '
          'ms')


def gain_specs(axis, form):
    """The ``pid`` node's gain and option parameters (:class:`~bicopter_common.params.Param`) of
    ``axis`` in ``form``; those of the other form do nothing there and are read-only."""
    mw, tb = form != 'multiwii', form != 'textbook'  # read-only in the other form
    g = PRESETS['testbed'][axis]  # MultiWii's defaults
    if form == 'multiwii':
        kp, ki, kd = g.p8 / 10.0, g.i8 / 1000.0, float(g.d8)
        units = ('P8/10', 'I8/1000', 'D8')
        gains = [Param('kp', kp, 'proportional gain', units[0], min=0.0, max=25.5, why=U8),
                 Param('ki', ki, 'integral gain', units[1], min=0.0, max=0.255, why=U8),
                 Param('kd', kd, 'derivative gain', units[2], min=0.0, max=255.0, why=U8)]
    else:
        kp, ki, kd = TEXTBOOK_DEFAULTS[axis]
        units = ('µs/rad', 'µs/(rad·s)', 'µs·s/rad')
        gains = [Param(name, value, f'{what} gain', unit, min=0.0, max=TEXTBOOK_MAX[name],
                       why=TEXTBOOK_GAINS[name])
                 for name, value, what, unit in zip(('kp', 'ki', 'kd'), (kp, ki, kd),
                                                    ('proportional', 'integral', 'derivative'),
                                                    units)]
    return gains + [
        Param('level_kp', g.level_p8 / 10.0, 'multiwii LEVEL P (angle error gain) as the GUI '
              'shows it', 'P8/10', min=0.0, max=25.5, read_only=mw, why=U8),
        Param('level_ki', g.level_i8 / 1000.0, 'multiwii LEVEL I as the GUI shows it', 'I8/1000',
              min=0.0, max=0.255, read_only=mw, why=U8),
        Param('level_kd', float(g.level_d8), 'multiwii LEVEL D (limits the angle P term to ±5·D '
              'µs)', 'D8', min=0.0, max=255.0, read_only=mw, why=U8),
        Param('heading_hold', False, 'multiwii yaw: hold the setpoint heading (MAG mode) instead '
              'of zero rate (fixed at start: switching it on would jump to the setpoint '
              'heading)', read_only=True),
        Param('mag_kp', g.mag_p8, 'multiwii heading-hold gain PIDMAG P8', min=0, max=255,
              read_only=mw, why=U8),
        Param('dyn_thr_pid', 0, 'multiwii throttle PID attenuation (TPA) above 1500 µs', min=0,
              max=100, read_only=mw, why='a percentage of the PID terms taken off at full '
              'throttle (MultiWii\'s GUI offers 0–100)'),
        Param('i_limit', 200.0, 'textbook: integral term clamp', 'µs', min=0.0, max=1000.0,
              read_only=tb, why=AUTHORITY),
        Param('out_limit', 500.0, 'output clamp', 'µs', min=0.0, max=1000.0, why=AUTHORITY),
        Param('d_source', 'gyro', 'textbook: derivative of error (paper), of measurement, '
              'or the gyro rate', choices=TextbookPid.D_SOURCES, read_only=tb),
        Param('d_lpf_hz', 0.0, 'textbook: derivative low-pass cut-off, 0 = off', 'Hz', min=0.0,
              max=1000.0, read_only=tb, why='0 = off; a cut-off at or above the Nyquist '
              'frequency of the loop (178 Hz at 2.8 ms) filters nothing'),
        Param('i_reset_throttle', I_RESET_THROTTLE, 'integrators held at zero while the throttle '
              'setpoint is below this (MultiWii MINCHECK; the disarmed state)', 'µs', min=0.0,
              max=2000.0, why='an RC throttle pulse of at most 2000 µs; below 1000 (e.g. 0) '
              'the integrators are never held'),
        Param('period', 0.0028, 'textbook: nominal sample period, used when stamps give no '
              'usable dt', 's', min=0.001, max=0.02, read_only=tb, why=PERIOD),
    ]
