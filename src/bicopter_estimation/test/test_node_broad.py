"""The attitude_estimator process on real data is as good as its core measured offline.

Two BROAD segments (test/data, README there: trial 15 fast translation, trial 02 slow rotation;
35 s each) go sample by sample through two node processes at the data rate (286 Hz), topic
contract only (sensor_msgs/Imu on imu/data_raw → imu/data, stamps preserved), side by side, never
more than 4 samples ahead of the node's answers (so that a busy machine delays samples instead of
losing them from the node's 5-deep queue). The node's inclination RMSE must equal the core's
offline RMSE on the same samples within 0.02°, and the core must be as good as the bare filter
fed every sample with no gate (what the benchmark measured before the node's gates were fixed).
An accuracy check, not a timed one: pacing only decides whether samples are lost on the way, and
the comparison uses the samples the node got.
"""

from bicopter_estimation.estimator import EstimatorConfig
from bicopter_estimation.node_feed import DiagnosticsWatch, Stream, finish, play
from bicopter_estimation.offline import inclination_rmse, run, run_filter
from bicopter_estimation.quaternion_filter import QuaternionFilter

TRIALS = ('02', '15')
FULL_SCALE_G = 16.0  # BROAD's IMU reads up to 16 g (trial 24 reaches 15.8 g)


def test_node_equals_its_core_on_broad_segments(ros_graph, broad_segment):
    segs = {t: broad_segment(t) for t in TRIALS}
    for t in TRIALS:
        ros_graph.start('bicopter_estimation', 'attitude_estimator', '--ros-args',
                        '-r', f'__ns:=/t{t}', '-r', f'__node:=est{t}',
                        '-p', f'acc_full_scale_g:={FULL_SCALE_G}')
    probe = ros_graph.probe
    diags = DiagnosticsWatch(probe.node)
    streams = {t: Stream(probe.node, f'/t{t}', s['stamps'], s['gyro'], s['acc'])
               for t, s in segs.items()}
    names = [f'est{t}: attitude' for t in TRIALS]
    play(probe, list(streams.values()), segs['15']['period_ns'] * 1e-9,
         ready=lambda: all(n in diags.latest for n in names), window=4)
    finish(probe, list(streams.values()))

    config = EstimatorConfig(acc_full_scale_g=FULL_SCALE_G)
    lines = []
    for t, s in segs.items():
        st = streams[t]
        got = st.received()
        assert got.mean() > 0.9, f'trial {t}: only {got.sum()} of {len(got)} estimates came back'
        level, message, values = diags.wait(
            probe, f'est{t}: attitude', lambda lv, m, v: int(v['published']) >= got.sum())
        # offline: the same samples the node got, in the same order, through the same core
        q_same, _ = run([x for x, g in zip(s['stamps'], got) if g], s['gyro'][got],
                        s['acc'][got], config)
        node = inclination_rmse(s['quat'], st.quaternions(), s['movement'] & got)
        same = inclination_rmse(s['quat'][got], q_same, s['movement'][got])
        q_all, _ = run(s['stamps'], s['gyro'], s['acc'], config)
        core = inclination_rmse(s['quat'], q_all, s['movement'])
        bare = inclination_rmse(s['quat'], run_filter(QuaternionFilter(), s['gyro'], s['acc'],
                                                      s['period_ns'] * 1e-9), s['movement'])
        lines.append(f'trial {t}: node {node:.4f}°, core on the same samples {same:.4f}°, core '
                     f'on all {core:.4f}°, bare filter {bare:.4f}°; {got.sum()}/{len(got)} '
                     f'back, node counts: lost {values["lost"]}, gated {values["gated"]}')
        assert abs(node - same) <= 0.02, '\n'.join(lines)
        assert core <= bare + 0.02, '\n'.join(lines)
    print('\n'.join(lines))
