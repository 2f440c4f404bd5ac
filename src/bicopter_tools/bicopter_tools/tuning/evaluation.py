"""The loop-evaluation interface: (gain set, scenario) pairs in, one :class:`RunMetrics` each out.

Everything above it (``bicopter autotune``, ``bicopter sweep``, the executors) talks only to a
*loop backend*: an object with ``evaluate(pairs) -> [RunMetrics]`` for a list of
``(GainSet, Scenario)`` pairs, importable by name in a worker process (:data:`BACKENDS`). The
backend may run the pairs one by one or as one batch; results depend only on the pairs.

:class:`InProcessLoop` closes the loop in one process with ``bicopter_tools.closed_loop``: the
compiled plant and MPU6050 (``bicopter_sim``), the attitude_estimator node's core, the Python
PID and mixer cores. A compiled whole-loop backend takes its place by name without changing
anything above it.
"""

from dataclasses import asdict, dataclass, field
import importlib
import math
import time

import numpy as np

#: Backends by name: ``module:class`` with a no-argument constructor.
BACKENDS = {'python': 'bicopter_tools.tuning.evaluation:InProcessLoop',
            'compiled': 'bicopter_tools.tuning.compiled:CompiledLoop'}
DEFAULT_BACKEND = 'compiled'
DIVERGED_DEG = 25.0  # |true roll or pitch| beyond this (the rig stops at 30°): diverged
OSCILLATION_WINDOW_S = 0.5


@dataclass
class RunMetrics:
    """What one run gave. Angles in degrees; RMSE against the zero setpoint over the window.

    rmse: {'roll', 'pitch'} of the estimate (the paper's metric); rmse_truth: of the true
    attitude; max_abs: largest |true angle|; saturation: share of samples in the window with a
    motor or servo command clipped by the mixer (0…1); oscillation: RMS of the true roll/pitch
    after removing a 0.5 s moving mean (the fast part of the error, deg); command_activity:
    mean |Δ command| per sample over the four channels (µs); diverged: the vehicle hit the
    rig's stops or a value went non-finite; cpu_s: CPU seconds the run took.
    """

    scenario: object
    gains_label: str
    rmse: dict
    rmse_truth: dict
    max_abs: float
    saturation: float
    oscillation: float
    command_activity: float
    diverged: bool
    samples: int
    cpu_s: float = 0.0
    extra: dict = field(default_factory=dict)

    def row(self):
        """A flat dict for tables (scenario fields and perturbations included)."""
        s = self.scenario
        out = {'gains': self.gains_label, 'tag': s.tag, 'wind_knots': s.wind_knots,
               'seed': s.seed, 'rmse_roll': self.rmse['roll'], 'rmse_pitch': self.rmse['pitch'],
               'rmse_truth_roll': self.rmse_truth['roll'],
               'rmse_truth_pitch': self.rmse_truth['pitch'], 'max_abs': self.max_abs,
               'saturation': self.saturation, 'oscillation': self.oscillation,
               'command_activity': self.command_activity, 'diverged': self.diverged}
        out.update(s.perturbation_columns())
        return out

    def key(self):
        """The numbers that must agree between two evaluations of the same pair."""
        d = asdict(self)
        d.pop('cpu_s')
        d.pop('scenario')
        return d, self.scenario


def metrics_of(loop_run, scenario, label, cpu_s=0.0):
    """:class:`RunMetrics` of a ``closed_loop.LoopRun`` over the scenario's window."""
    t = loop_run.time
    m = (t >= scenario.measure_from) & (t <= scenario.duration + 1e-9)
    est = loop_run.estimate[m][:, :2]
    tru = loop_run.truth[m][:, :2]
    finite = bool(np.all(np.isfinite(loop_run.truth)) and np.all(np.isfinite(loop_run.estimate)))

    def rmse(x):
        return {ax: math.degrees(float(np.sqrt(np.mean(x[:, i] ** 2))))
                for i, ax in enumerate(('roll', 'pitch'))}

    max_abs = math.degrees(float(np.max(np.abs(tru)))) if len(tru) else math.nan
    w = max(1, int(round(OSCILLATION_WINDOW_S / max(float(np.median(np.diff(t))), 1e-9))))
    kernel = np.ones(w) / w
    fast = [tru[:, i] - np.convolve(tru[:, i], kernel, mode='same') for i in range(2)]
    core = slice(w // 2, len(tru) - w // 2) if len(tru) > w else slice(0, len(tru))
    osc = math.degrees(float(np.sqrt(np.mean([np.mean(f[core] ** 2) for f in fast]))))
    sat = float(np.mean(np.any(loop_run.saturated[m], axis=1))) if m.any() else 0.0
    cmd = loop_run.command[m]
    activity = float(np.mean(np.abs(np.diff(cmd, axis=0)))) if len(cmd) > 1 else 0.0
    diverged = (not finite) or max_abs > DIVERGED_DEG
    return RunMetrics(scenario, label, rmse(est), rmse(tru), max_abs, sat, osc, activity,
                      diverged, int(m.sum()), cpu_s)


class InProcessLoop:
    """Phase-A backend: ``closed_loop.run`` per pair (compiled plant, Python controllers)."""

    name = 'python'

    def __init__(self):
        self._profiles = {}

    def _vehicle(self, scenario):
        from bicopter_sim.vehicle import load_profile
        if scenario.profile not in self._profiles:
            self._profiles[scenario.profile] = load_profile(scenario.profile)
        return scenario.vehicle_params(self._profiles[scenario.profile])

    def run(self, gains, scenario):
        """The ``closed_loop.LoopRun`` of one pair."""
        from bicopter_sim.simulated_bicopter import SimulatedBicopter
        from bicopter_tools.closed_loop import NodeEstimatorAttitude, run, truth_attitude
        sim = SimulatedBicopter(self._vehicle(scenario), scenario.mode,
                                wind_knots=scenario.wind_knots, seed=scenario.seed,
                                imu_config=scenario.imu_config(),
                                wind_start=scenario.wind_start)
        attitude = NodeEstimatorAttitude() if scenario.estimator == 'node' else truth_attitude
        throttle = scenario.throttle if scenario.mode == 'testbed' else altitude_hold(
            sim, scenario)
        return run(sim, gains.controllers(), throttle, scenario.duration,
                   attitude=attitude, arm_after=scenario.arm_after)

    def evaluate(self, pairs):
        out = []
        for gains, scenario in pairs:
            t0 = time.process_time()
            loop_run = self.run(gains, scenario)
            out.append(metrics_of(loop_run, scenario, gains.label,
                                  time.process_time() - t0))
        return out


def altitude_hold(sim, scenario):
    """Flight: the throttle ``(time, sample) → µs`` of an altitude hold on the true height at
    ``scenario.altitude`` (hover feed-forward of the vehicle), integrating only once armed."""
    from bicopter_control.altitude import AltitudeGains, AltitudeHold
    hold = AltitudeHold(AltitudeGains(hover=sim.hover_pwm()))

    def throttle(t, s):
        if t < scenario.arm_after:
            return hold.gains.hover
        w, x, y, _ = s.quaternion
        tilt = math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (x * x + y * y))))
        return hold.update(scenario.altitude, s.position[2], s.velocity[2], tilt,
                           sim.imu_period)
    return throttle


def backend(name=DEFAULT_BACKEND):
    """A loop backend by name (:data:`BACKENDS`)."""
    try:
        module, cls = BACKENDS[name].split(':')
    except KeyError:
        raise ValueError(f'unknown loop backend {name!r}; one of {", ".join(BACKENDS)}') from None
    return getattr(importlib.import_module(module), cls)()


_cached = {}


def evaluate_chunk(backend_name, pairs):
    """Evaluate ``pairs`` with the named backend (one instance per process): what an executor
    runs in a worker."""
    if backend_name not in _cached:
        _cached[backend_name] = backend(backend_name)
    return _cached[backend_name].evaluate(list(pairs))


@dataclass
class Objective:
    """The robust objective of a gain set over its runs (deg): mean RMSE + ``worst`` × the
    worst run's RMSE + ``saturation`` × % of samples saturated + ``oscillation`` × the fast
    error; a diverged run counts as ``diverged_deg``. ``metric``: 'estimate' (the paper's, what
    the board and the ROS graph report) or 'truth'; ``axes``: whose RMSEs (combined as
    √(Σ rmse²))."""

    worst: float = 0.5
    saturation: float = 0.05
    oscillation: float = 1.0
    diverged_deg: float = 30.0
    metric: str = 'estimate'
    axes: tuple = ('roll', 'pitch')

    def run_error(self, m):
        """One run's attitude error (deg) by this objective's metric and axes."""
        if m.diverged:
            return self.diverged_deg
        r = m.rmse if self.metric == 'estimate' else m.rmse_truth
        return math.sqrt(sum(r[a] ** 2 for a in self.axes))

    def __call__(self, metrics):
        """(value, details) of a gain set's runs."""
        errors = [self.run_error(m) for m in metrics]
        sat = 100.0 * float(np.mean([m.saturation for m in metrics]))
        osc = float(np.mean([m.oscillation for m in metrics]))
        value = (float(np.mean(errors)) + self.worst * max(errors) + self.saturation * sat
                 + self.oscillation * osc)
        return value, {'mean_deg': float(np.mean(errors)), 'worst_deg': max(errors),
                       'saturation_pct': sat, 'oscillation_deg': osc,
                       'diverged': sum(m.diverged for m in metrics)}
