"""One sign chain, end to end (docs/design.md): a tilt away from the setpoint makes the plant feel a
restoring torque through estimator → PID → mixer → servo/motor → plant, on the real cores.

Per axis and form: the vehicle starts on the test bed with the rotors at hover speed, tilted (or,
for MultiWii's rate-only yaw, turning); the loop runs 0.1 s with the PID outputs and once with the
PID outputs forced to zero. The PID must make the body rate move against the error.
"""

import pytest

from bicopter_control.mixer import FLU_DIRECTIONS, MixerConfig
from bicopter_control.pid import PidResult
from bicopter_sim.simulated_bicopter import SimulatedBicopter
from bicopter_tools.closed_loop import EstimatorAttitude, make_pids, run

AXES = ('roll', 'pitch', 'yaw')


class _Zero:
    """A PID whose output is always zero (the baseline run)."""

    def update(self, *args, **kwargs):
        return PidResult(0.0, 0.0, 0.0, 0.0, 0.0)

    def reset(self):
        pass


def _rate_change(form, axis, directions=FLU_DIRECTIONS, use_pid=True):
    i = AXES.index(axis)
    rpy = [0.0, 0.0, 0.0]
    omega = [0.0, 0.0, 0.0]
    setpoint = [0.0, 0.0, 0.0]
    if form == 'multiwii' and axis == 'yaw':
        omega[2] = 0.5  # MultiWii's yaw holds zero rate: turning is its error
    elif axis == 'yaw':
        setpoint[2] = -0.15  # the estimator starts its yaw at 0: move the setpoint instead
    else:
        rpy[i] = 0.15
    probe = SimulatedBicopter('default', 'testbed', seed=3, turbulence='none')
    hover = probe.hover_pwm()
    w = probe.params.hover_rotor_speed()
    sim = SimulatedBicopter('default', 'testbed', seed=3, turbulence='none', initial={
        'rpy': tuple(rpy), 'omega': tuple(omega), 'rotor_speed': (w, w),
        'pwm': (hover, hover, 1500.0, 1500.0)})
    pids = make_pids(form)
    if form == 'textbook':
        from bicopter_control.pid import TextbookGains
        pids = make_pids('textbook', {a: TextbookGains(400, 0, 30, d_source='gyro',
                                                       wrap=a == 'yaw') for a in AXES})
    if not use_pid:
        pids = {a: _Zero() for a in AXES}
    est = EstimatorAttitude(sim.imu_period, 'multiwii')
    r = run(sim, pids, hover, 0.1, attitude=est, mixer=MixerConfig(directions=directions),
            setpoint=tuple(setpoint))
    return setpoint, sim.state.omega[i] - omega[i], r


@pytest.mark.parametrize('form', ['textbook', 'multiwii'])
@pytest.mark.parametrize('axis', AXES)
def test_tilt_meets_restoring_torque(form, axis):
    setpoint, with_pid, run_pid = _rate_change(form, axis)
    _, without, _ = _rate_change(form, axis, use_pid=False)
    i = AXES.index(axis)
    # the estimator sees the tilt away from the setpoint, the PID asks for the opposite torque
    if not (form == 'multiwii' and axis == 'yaw'):
        assert run_pid.estimate[0][i] - setpoint[i] > 0.1
    assert run_pid.pid[0][i] < 0.0
    # and the plant turns against it: its rate moves negative relative to the uncontrolled run
    assert with_pid - without < -0.05, (with_pid, without)


def test_a_reversed_servo_breaks_the_chain():
    """The check can fail: reversing the pitch servos makes the PID push the tilt further."""
    pl, pr, yl, yr = FLU_DIRECTIONS
    _, with_pid, _ = _rate_change('multiwii', 'pitch', directions=(-pl, -pr, yl, yr))
    _, without, _ = _rate_change('multiwii', 'pitch', use_pid=False)
    assert with_pid - without > 0.05
