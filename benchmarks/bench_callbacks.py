"""Cost of each loop node's message callback, in process, without DDS delivery.

    .venv/bin/python benchmarks/bench_callbacks.py [--samples 3000]

Builds each node of the test-bed loop (plant, imu, attitude_estimator, pid, mixer) in this
process on a private loopback domain, feeds its callback the messages one IMU period brings
(plant: one real-time period; imu: the plant's N substep messages; estimator: one
``imu/data_raw``; pid: one ``imu/data``; mixer: ``imu/data`` and the three ``control/<axis>``),
(as the CDR bytes a raw subscription delivers) and prints µs per period of callback work
(decoding and publishing included, to no subscriber) beside the period's budget (2.8 ms shared
by all nodes on two cores). ``bench_graph.py`` measures the same
nodes end to end over DDS.
"""

import argparse
import os
import statistics
import sys
import time

import rclpy
from rclpy.serialization import serialize_message
from sensor_msgs.msg import Imu, JointState

from bicopter_common.env import ros_environment
from bicopter_common.physics import PAPER_GRAVITY
from bicopter_common.stamps import from_ns
from bicopter_testing.harness import DomainLease

PERIOD_NS = 2_800_000


def _imu_raw_msg(k):
    m = Imu()
    m.header.stamp = from_ns(k * PERIOD_NS)
    m.header.frame_id = 'imu_link'
    m.orientation_covariance[0] = -1.0
    m.linear_acceleration.z = PAPER_GRAVITY
    m.angular_velocity.x = 0.001
    for i in (0, 4, 8):
        m.linear_acceleration_covariance[i] = 1e-3
        m.angular_velocity_covariance[i] = 1e-5
    return m


def _imu_data_msg(k):
    m = _imu_raw_msg(k)
    m.header.frame_id = 'base_link'
    m.orientation.w = 1.0
    for i in (0, 4, 8):
        m.orientation_covariance[i] = 1e-4
    return m


def _control_msg(k, axis):
    m = JointState()
    m.header.stamp = from_ns(k * PERIOD_NS)
    m.name = [axis]
    m.position = [0.0]
    m.effort = [1.0]
    return m


def _serialized(make, samples):
    """The CDR bytes (what a raw subscription delivers) of ``make(k)`` for every k fed."""
    return [serialize_message(make(k)) for k in range(200 + samples)]


def _callback(node, topic):
    """The callback a subscription of ``node`` to ``topic`` runs on each message: the node's own
    handler behind its decoder (``cdr.taking``), as the executor calls it."""
    name = node.resolve_topic_name(topic)
    return next(s.callback for s in node.subscriptions if s.topic_name == name)


def _time_per_period(feed, samples):
    """Median and p99 (µs) of ``feed(k)`` over ``samples`` periods after a warm-up."""
    for k in range(1, 200):
        feed(k)
    times = []
    for k in range(200, 200 + samples):
        t0 = time.perf_counter_ns()
        feed(k)
        times.append((time.perf_counter_ns() - t0) * 1e-3)
    times.sort()
    return statistics.median(times), times[int(0.99 * len(times))]


def bench(samples):
    from bicopter_control.mixer_node import MixerNode
    from bicopter_control.pid_node import PidNode
    from bicopter_estimation.estimator_node import AttitudeEstimatorNode
    from bicopter_sim.imu_node import ImuNode
    from bicopter_sim.plant_node import PlantNode

    results = {}

    plant = PlantNode()
    plant._timer.cancel()

    def plant_period(k):
        plant._run_period(plant.epoch_ns + plant.k * plant.period_ns)
    results['plant (one period: N substeps + publish)'] = _time_per_period(plant_period, samples)
    n = plant.substeps
    plant.destroy_node()

    imu = ImuNode()
    ideal = Imu()
    ideal.header.frame_id = 'base_link'
    ideal.linear_acceleration.z = PAPER_GRAVITY
    substeps = []
    for k in range(200 + samples):
        row = []
        for j in range(1, n + 1):
            ideal.header.stamp = from_ns((k - 1) * PERIOD_NS + j * PERIOD_NS // n)
            row.append(serialize_message(ideal))
        substeps.append(row)

    on_ideal = _callback(imu, 'sim/imu_ideal')

    def imu_period(k):
        for raw in substeps[k]:
            on_ideal(raw)
    results[f'imu ({n} sim/imu_ideal)'] = _time_per_period(imu_period, samples)
    imu.destroy_node()

    raw, data = _serialized(_imu_raw_msg, samples), _serialized(_imu_data_msg, samples)
    control = {a: _serialized(lambda k: _control_msg(k, a), samples)
               for a in ('roll', 'pitch', 'yaw')}
    est = AttitudeEstimatorNode()
    on_raw = _callback(est, 'imu/data_raw')
    results['attitude_estimator (1 imu/data_raw)'] = _time_per_period(
        lambda k: on_raw(raw[k]), samples)
    est.destroy_node()

    pid = PidNode()
    on_data = _callback(pid, 'imu/data')
    results['pid (1 imu/data)'] = _time_per_period(lambda k: on_data(data[k]), samples)
    pid.destroy_node()

    mixer = MixerNode()
    on_mixer_data = _callback(mixer, 'imu/data')
    on_control = {a: _callback(mixer, f'control/{a}') for a in ('roll', 'pitch', 'yaw')}

    def mixer_period(k):
        on_mixer_data(data[k])
        for axis in ('roll', 'pitch', 'yaw'):
            on_control[axis](control[axis][k])
    results['mixer (imu/data + 3 control)'] = _time_per_period(mixer_period, samples)
    mixer.destroy_node()
    return results


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--samples', type=int, default=3000, help='periods timed per node')
    args = p.parse_args(argv)
    lease = DomainLease()
    os.environ.update(ros_environment(domain_id=lease.domain_id))  # loopback discovery
    rclpy.init()
    try:
        results = bench(args.samples)
    finally:
        rclpy.try_shutdown()
        lease.release()
    print(f'callback work per IMU period (µs), budget {PERIOD_NS / 1e3:.0f} µs per period '
          'for all nodes on two cores:')
    total = 0.0
    for name, (p50, p99) in results.items():
        print(f'  {name:44s} p50 {p50:7.1f}  p99 {p99:7.1f}')
        total += p50 * (3 if name.startswith('pid') else 1)
    print(f'  {"sum (pid ×3)":44s} p50 {total:7.1f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
