"""Per-sample runners of every method in bench_estimation.py, timed the same way, and the runs
through the node process.

Each runner feeds a recording one sample at a time through the method's Python API (as a node
would) and returns the (n, 4) body→world quaternions and the update rate. The rate is this
process's CPU time (``time.process_time``) per sample, measured per chunk of samples, fastest
chunk reported, so that other processes sharing the machine disturb the figure as little as
possible; it includes reading the quaternion each sample. Our methods run through the node's core
(:class:`~bicopter_estimation.estimator.AttitudeEstimator`, what the node runs); :func:`run_gated`
runs the bare quaternion filter behind alternative input gates, for the gate comparison;
:func:`run_node_processes` feeds recordings through real ``attitude_estimator`` processes.
"""

import math
from pathlib import Path
import tempfile
import time

import numpy as np

from bicopter_common.physics import PAPER_GRAVITY

CHUNK = 4000


def _timed(n, step):
    """Call ``step(i)`` for i in range(n) in chunks; return the best chunk's samples/s."""
    best = math.inf
    i = 0
    while i < n:
        j = min(n, i + CHUNK)
        t0 = time.process_time()
        for k in range(i, j):
            step(k)
        el = time.process_time() - t0
        if j - i == CHUNK:
            best = min(best, el / CHUNK)
        elif best == math.inf:
            best = el / (j - i)
        i = j
    return 1.0 / best


def run_ours(make):
    """Runner for our filters (``update(wx, wy, wz, fx, fy, fz, dt)`` + ``quaternion``)."""
    def runner(rec):
        f = make()
        g, a, dt = rec.gyro.tolist(), rec.acc.tolist(), rec.dt
        out = [None] * len(g)
        up = f.update

        def step(k):
            w, s = g[k], a[k]
            up(w[0], w[1], w[2], s[0], s[1], s[2], dt)
            out[k] = f.quaternion
        rate = _timed(len(g), step)
        return np.asarray(out, dtype=float), rate
    return runner


def run_node_core(method, **settings):
    """Runner through the node's core (start-up calibration, input checks), stamps from dt.

    ``settings`` are :class:`~bicopter_estimation.estimator.EstimatorConfig` fields (the node's
    parameters), e.g. the sensor's full scale.
    """
    def runner(rec):
        from bicopter_estimation.estimator import AttitudeEstimator, EstimatorConfig
        est = AttitudeEstimator(EstimatorConfig(method=method, **settings))
        g, a = rec.gyro.tolist(), rec.acc.tolist()
        period = round(rec.dt * 1e9)
        out = [None] * len(g)
        proc = est.process

        def step(k):
            out[k] = proc((k + 1) * period, g[k], a[k])[1].quaternion
        rate = _timed(len(g), step)
        return np.asarray(out, dtype=float), rate
    return runner


def run_vqf(rec):
    import vqf
    f = vqf.VQF(rec.dt)
    g, a = rec.gyro, rec.acc
    out = np.empty((len(g), 4))

    def step(k):
        f.update(g[k], a[k])
        out[k] = f.getQuat6D()
    rate = _timed(len(g), step)
    return out, rate


def run_vqf_batch(rec):
    import vqf
    t0 = time.process_time()
    out = vqf.VQF(rec.dt).updateBatch(rec.gyro, rec.acc)['quat6D']
    return out, len(out) / max(time.process_time() - t0, 1e-9)


def run_imufusion(rec):
    import imufusion
    f = imufusion.Ahrs()
    s = imufusion.AhrsSettings()
    s.sample_rate = round(1.0 / rec.dt)
    f.set_settings(s)
    g = np.degrees(rec.gyro)
    a = rec.acc / PAPER_GRAVITY  # g: the simulated vehicle at rest reads 1
    out = np.empty((len(g), 4))

    def step(k):
        f.update_no_magnetometer(g[k], a[k])
        out[k] = f.get_quaternion()
    rate = _timed(len(g), step)
    return out, rate


def _ahrs(make):
    def runner(rec):
        from bicopter_estimation.quaternion import from_gravity
        f = make(1.0 / rec.dt)
        g, a = rec.gyro, rec.acc
        out = np.empty((len(g), 4))
        q = np.array(from_gravity(*a[0]))
        box = [q]

        def step(k):
            box[0] = f.updateIMU(box[0], g[k], a[k])
            out[k] = box[0]
        rate = _timed(len(g), step)
        return out, rate
    return runner


def madgwick(freq):
    from ahrs.filters import Madgwick
    return Madgwick(gain=0.033, frequency=freq)


def mahony(freq):
    from ahrs.filters import Mahony
    return Mahony(k_P=1.0, k_I=0.3, frequency=freq)


run_madgwick = _ahrs(madgwick)
run_mahony = _ahrs(mahony)


def run_gated(gate):
    """Runner of the bare quaternion filter behind ``gate(gyro, acc) -> (gyro_ok, acc_ok)`` (bool
    arrays over the samples): a rejected accelerometer means ``acc_ok=False`` (pure gyro
    propagation); a rejected gyro that the sample is not fed and the next one is integrated over
    both steps, as the node's core does with an unusable gyro. Not timed (rate 0)."""
    def runner(rec):
        from bicopter_estimation.quaternion_filter import QuaternionFilter
        g_ok, a_ok = gate(rec.gyro, rec.acc)
        f = QuaternionFilter()
        out = np.empty((len(rec.gyro), 4))
        dt = rec.dt
        pending = 0.0
        for k, (w, a) in enumerate(zip(rec.gyro.tolist(), rec.acc.tolist())):
            pending += dt
            if g_ok[k]:
                f.update(w[0], w[1], w[2], a[0], a[1], a[2], pending, bool(a_ok[k]))
                pending = 0.0
            out[k] = f.quaternion
        return out, 0.0
    return runner


def _cpu_seconds(pid):
    """User + system CPU time (s) of a running process, from /proc (Linux)."""
    import os
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def run_node_processes(recordings, params=(), reliable=False, speed=1.0, window=0):
    """Each recording through its own ``attitude_estimator`` process, all side by side.

    Topic contract only (:mod:`bicopter_estimation.node_feed`): samples at the data rate ×
    ``speed`` on ``/bNN/imu/data_raw``, estimates back from ``/bNN/imu/data``. ``params``: extra
    ``-p`` arguments; ``reliable``: the node in ``lockstep:=true`` (reliable QoS both ways);
    ``window``: at most this many samples per node without their estimate back (0: no limit).
    Returns ``{name: dict(quat=(n, 4) NaN where none came back, stddev=(n,) the published
    roll/pitch stddev (rad), NaN likewise, received=(n,) bool, diagnostics={key: value},
    cpu_us=node CPU µs per sample)}``.
    """
    from bicopter_testing.harness import Graph
    from bicopter_estimation.node_feed import DiagnosticsWatch, Stream, finish, play
    from bicopter_estimation.offline import regular_stamps

    args = [a for p in params for a in ('-p', p)]
    if reliable:
        args += ['-p', 'lockstep:=true']
    out = {}
    with tempfile.TemporaryDirectory() as logs:
        graph = Graph(logs)
        try:
            procs = {}
            for rec in recordings:
                n = rec.name[:2]
                procs[rec.name] = graph.start(
                    'bicopter_estimation', 'attitude_estimator', '--ros-args',
                    '-r', f'__ns:=/b{n}', '-r', f'__node:=est{n}', *args)
            probe = graph.probe
            diags = DiagnosticsWatch(probe.node)
            streams = {rec.name: Stream(probe.node, f'/b{rec.name[:2]}',
                                        regular_stamps(len(rec.gyro), round(rec.dt * 1e9),
                                                       1_000_000_000),
                                        rec.gyro, rec.acc, reliable=reliable)
                       for rec in recordings}
            names = {rec.name: f'est{rec.name[:2]}: attitude' for rec in recordings}
            cpu0 = {k: _cpu_seconds(p.pid) for k, p in procs.items()}
            play(probe, list(streams.values()), recordings[0].dt, speed,
                 ready=lambda: all(v in diags.latest for v in names.values()), window=window)
            finish(probe, list(streams.values()))
            for rec in recordings:
                st = streams[rec.name]
                got = st.received()
                _, _, values = diags.wait(probe, names[rec.name],
                                          lambda lv, m, v: int(v['published']) >= got.sum())
                cpu = _cpu_seconds(procs[rec.name].pid) - cpu0[rec.name]
                out[rec.name] = dict(quat=st.quaternions(), stddev=st.stddevs(), received=got,
                                     diagnostics=values,
                                     cpu_us=1e6 * cpu / max(1, int(values['samples'])))
        finally:
            graph.close()
    return out
