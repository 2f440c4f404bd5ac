"""The ``recorder`` node as a process: reliable topics, services, SIGTERM, SIGKILL, missed
messages counted, a full disk, a bag held while it is recorded."""

import signal
import sys
import time

import pytest
import yaml
from std_srvs.srv import Trigger

from bicopter_bags.errors import BagError
from bicopter_bags.info import bag_info
from bicopter_bags.reader import deserializer, iter_messages, open_bag
from bicopter_bags.repair import repair
from bicopter_bags.replay import BagSource
from bicopter_testing.pytest_fixtures import ros_graph  # noqa: F401

# Publishes exactly COUNT reliable messages once a subscriber (the recorder) has matched, then
# keeps a best-effort stream going; prints DONE when the reliable burst is out.
TALKER = '''
import sys
import time
import rclpy
from rclpy.node import Node
from sensor_msgs.msg import Imu
from std_msgs.msg import Int32
from bicopter_common.qos import LOCKSTEP, SENSOR
COUNT = int(sys.argv[1])
rclpy.init()
n = Node("talker")
counter = n.create_publisher(Int32, "counter", LOCKSTEP)
imu = n.create_publisher(Imu, "imu/data_raw", SENSOR)
state = {"i": 0}
def tick():
    imu.publish(Imu())
    if counter.get_subscription_count() and state["i"] < COUNT:
        for _ in range(10):
            if state["i"] < COUNT:
                counter.publish(Int32(data=state["i"]))
                state["i"] += 1
        if state["i"] == COUNT:
            print("DONE", flush=True)
n.create_timer(0.01, tick)
try:
    rclpy.spin(n)
except Exception:
    pass
'''


def start_talker(ros_graph, count):  # noqa: F811
    return ros_graph.start_command([sys.executable, '-c', TALKER, str(count)], label='talker')


def start_recorder(ros_graph, out, *params):  # noqa: F811
    args = ['--ros-args', '-p', f'output_dir:={out}', '-p', 'bag_name:=run',
            '-p', 'flush_interval:=0.2', *[x for p in params for x in ('-p', p)]]
    return ros_graph.start('bicopter_bags', 'recorder', *args)


def call_once(probe, name, timeout=60.0):
    """Call the Trigger service ``name`` once (a start or stop is not safe to repeat, and
    closing a bag with its fsync can take longer than the probe's re-send wait)."""
    from bicopter_common import services

    def spin_until(predicate, seconds):
        end = time.monotonic() + seconds
        while not predicate() and time.monotonic() < end:
            probe.spin()
    client = probe.node.create_client(Trigger, name)
    try:
        probe.wait_until(client.service_is_ready, 30, what=f'service {name}')
        response = services.call(client, Trigger.Request(), spin_until, timeout,
                                 first_wait=timeout)
    finally:
        probe.node.destroy_client(client)
    assert response is not None, f'no answer from {name}'
    return response


def recorded(bag):
    with open_bag(bag) as reader:
        decode = deserializer(reader)
        out = {}
        for conn, _, raw in iter_messages(reader):
            out.setdefault(conn.topic, []).append(decode(raw, conn))
        return out


def flushed_count(bag, topic):
    """Messages of ``topic`` in the bag's metadata.yaml as of the last flush."""
    try:
        meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    except (OSError, TypeError, KeyError):
        return 0
    return sum(t['message_count'] for t in meta['topics_with_message_count']
               if t['topic_metadata']['name'] == topic)


def test_records_every_reliable_message_and_stops_on_service(ros_graph, tmp_path):  # noqa: F811
    start_recorder(ros_graph, tmp_path)
    talker = start_talker(ros_graph, 500)
    probe = ros_graph.probe
    probe.wait_until(lambda: 'DONE' in talker.output(), timeout=60, what='the reliable burst')
    bag = tmp_path / 'run'
    probe.wait_until(lambda: flushed_count(bag, '/counter') >= 500, timeout=30,
                     what='500 messages flushed')
    resp = call_once(probe, 'recorder/stop')
    assert resp.success, resp.message
    assert 'closed' in resp.message
    msgs = recorded(bag)
    assert [m.data for m in msgs['/counter']] == list(range(500)), ros_graph.logs()
    assert len(msgs['/imu/data_raw']) > 0  # best-effort publisher heard too
    with open_bag(bag) as reader:
        qos = {c.topic: c.offered_qos[0]['reliability']
               for c in reader.connections if c.offered_qos}
    assert qos['/counter'] == 'reliable' and qos['/imu/data_raw'] == 'best_effort'
    # a second start makes a new bag next to the first
    resp = call_once(probe, 'recorder/start')
    assert resp.success and 'run_2' in resp.message
    assert not call_once(probe, 'recorder/start').success


def test_sigterm_closes_a_complete_bag(ros_graph, tmp_path):  # noqa: F811
    recorder = start_recorder(ros_graph, tmp_path, 'storage:=sqlite3')
    start_talker(ros_graph, 100)
    bag = tmp_path / 'run'
    ros_graph.probe.wait_until(lambda: flushed_count(bag, '/counter') >= 100, timeout=60,
                               what='100 messages flushed')
    recorder.signal(signal.SIGTERM)
    assert recorder.proc.wait(20) == 0
    out = recorder.output()
    assert 'Exception in' not in out and 'Traceback' not in out, out[-2000:]
    info = bag_info(bag)
    assert info['storage'] == 'sqlite3'
    counts = {t['name']: t['count'] for t in info['topics']}
    assert counts['/counter'] == 100
    assert counts['/imu/data_raw'] == len(recorded(bag)['/imu/data_raw'])


def test_sigkill_loses_at_most_the_last_flush_interval(ros_graph, tmp_path):  # noqa: F811
    recorder = start_recorder(ros_graph, tmp_path)
    start_talker(ros_graph, 300)
    bag = tmp_path / 'run'
    ros_graph.probe.wait_until(lambda: flushed_count(bag, '/counter') >= 300, timeout=60,
                               what='300 messages flushed')
    recorder.signal(signal.SIGKILL)
    recorder.proc.wait(10)
    # the file is complete as of the last flush: readable without repair
    assert [m.data for m in recorded(bag)['/counter']] == list(range(300))
    report = repair(bag)  # and repair keeps all of it
    assert report.messages >= 300
    assert [m.data for m in recorded(bag)['/counter']] == list(range(300))


def test_a_bag_being_recorded_is_not_repaired_or_replayed(ros_graph, tmp_path):  # noqa: F811
    """Issue 25: ``bag repair`` renamed the live file and the recorder went on writing the
    renamed one. Now repair and replay refuse a bag its recorder still holds, naming its PID;
    the recording goes on in the same file; once the recorder is SIGKILLed the bag is no longer
    held and repair takes it."""
    recorder = start_recorder(ros_graph, tmp_path)
    start_talker(ros_graph, 100)
    bag = tmp_path / 'run'
    probe = ros_graph.probe
    probe.wait_until(lambda: flushed_count(bag, '/counter') >= 100, timeout=60,
                     what='100 messages flushed')
    inode = (bag / 'run.mcap').stat().st_ino
    for refused in (lambda: repair(bag), lambda: BagSource(bag)):
        with pytest.raises(BagError) as err:
            refused()
        message = str(err.value)
        assert f'recorder node /recorder (PID {recorder.pid}' in message, message
        assert '\n' not in message
    assert sorted(p.name for p in bag.iterdir()) == ['.bicopter.lock', 'metadata.yaml',
                                                     'run.mcap']
    assert f'PID {recorder.pid}' in bag_info(bag)['writer']
    imu = len(recorded(bag)['/imu/data_raw'])
    probe.wait_until(lambda: len(recorded(bag)['/imu/data_raw']) > imu, timeout=60,
                     what='the recording to go on')
    assert (bag / 'run.mcap').stat().st_ino == inode
    recorder.signal(signal.SIGKILL)
    recorder.proc.wait(10)
    assert bag_info(bag)['writer'] is None
    assert repair(bag).messages >= 100 + imu
    assert [m.data for m in recorded(bag)['/counter']] == list(range(100))


def recorder_status(box):
    """The latest ``recorder: recording`` status in the collected ``/diagnostics`` arrays."""
    for array in reversed(box):
        for status in array.status:
            if status.name == 'recorder: recording':
                return status
    return None


def test_messages_the_recorder_missed_are_counted(ros_graph, tmp_path):  # noqa: F811
    """Issue 13: a recorder that fell behind lost reliable messages and said skipped 0. Here it
    is frozen (SIGSTOP) while 20 000 reliable messages of 1 KiB (more than the transport
    buffers hold) go out from a publisher that keeps 10: most never reach it, and every one is
    accounted for by the publisher's sequence numbers."""
    from diagnostic_msgs.msg import DiagnosticArray
    from std_msgs.msg import String

    from bicopter_common.qos import RELIABLE
    total = 20000
    recorder = start_recorder(ros_graph, tmp_path)
    probe = ros_graph.probe
    pub = probe.node.create_publisher(String, 'counter', RELIABLE)
    pad = 'x' * 1024
    probe.wait_until(lambda: pub.get_subscription_count() >= 1, timeout=60,
                     what='the recorder to subscribe')
    diagnostics = probe.collect(DiagnosticArray, '/diagnostics', RELIABLE)
    bag = tmp_path / 'run'

    def last_recorded():
        try:
            values = recorded(bag).get('/counter', [])
        except Exception:
            return -1
        return int(values[-1].data.split()[0]) if values else -1
    # the first message in the bag before the freeze: a gap after it is "missed", not "before
    # the first that came"
    pub.publish(String(data=f'0 {pad}'))
    probe.wait_until(lambda: last_recorded() == 0, timeout=60, what='the first message in the bag')
    recorder.signal(signal.SIGSTOP)
    try:
        for i in range(1, total):
            pub.publish(String(data=f'{i} {pad}'))
    finally:
        recorder.signal(signal.SIGCONT)
    probe.wait_until(lambda: last_recorded() == total - 1, timeout=60,
                     what='the last message in the bag')
    probe.wait_until(lambda: recorder_status(diagnostics) is not None and
                     recorder_status(diagnostics).level == b'\x01', timeout=30,
                     what='a WARN on /diagnostics')
    status = recorder_status(diagnostics)
    assert 'missed' in status.message and '/counter' in status.message, status.message
    assert call_once(probe, 'recorder/stop').success
    got = [int(m.data.split()[0]) for m in recorded(bag)['/counter']]
    info = bag_info(bag)
    missed = info['missed'].get('/counter', 0)
    before = info['before'].get('/counter', 0)  # lost ahead of the first that came
    assert missed > 0, ros_graph.logs()
    assert len(got) + missed + before == total
    assert got == sorted(got) and got[-1] == total - 1


# Re-executes Python with its files limited to LIMIT bytes (a disk that fills up at LIMIT):
# RLIMIT_FSIZE and an ignored SIGXFSZ survive exec, so a write past it fails with EFBIG.
LIMITED_EXEC = '''
import os, resource, signal, sys
limit = int(sys.argv[1])
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
os.execv(sys.executable, [sys.executable] + sys.argv[2:])
'''


def test_a_full_disk_stops_the_recording_with_an_error(ros_graph, tmp_path):  # noqa: F811
    """Issue 14: on a full disk the intake died, /diagnostics said OK and SIGINT did not stop
    the recorder. Now: ERROR with the reason, the bag readable up to the last flush, and a
    clean exit on SIGINT."""
    from diagnostic_msgs.msg import DiagnosticArray
    from std_msgs.msg import UInt8MultiArray

    from bicopter_common.qos import RELIABLE
    limit = 3 << 20
    recorder = ros_graph.start_command(
        [sys.executable, '-c', LIMITED_EXEC, str(limit), '-m', 'bicopter_common.run',
         'bicopter_bags', 'recorder', '--ros-args', '-p', f'output_dir:={tmp_path}',
         '-p', 'bag_name:=run', '-p', 'flush_interval:=0.1'], label='recorder')
    probe = ros_graph.probe
    diagnostics = probe.collect(DiagnosticArray, '/diagnostics', RELIABLE)
    pub = probe.node.create_publisher(UInt8MultiArray, 'blob', RELIABLE)
    probe.wait_until(lambda: pub.get_subscription_count() >= 1, timeout=60,
                     what='the recorder to subscribe')
    blob = UInt8MultiArray(data=bytes(range(256)) * 128)  # 32 KiB

    def stopped():
        status = recorder_status(diagnostics)
        if status is None or status.level != b'\x02':
            pub.publish(blob)
            return False
        return True
    probe.wait_until(stopped, timeout=120, what='an ERROR on /diagnostics')
    status = recorder_status(diagnostics)
    assert 'file size limit' in status.message and 'recording stopped' in status.message
    recorder.signal(signal.SIGINT)
    assert recorder.proc.wait(30) == 0, recorder.output()[-2000:]
    out = recorder.output()
    assert 'Traceback' not in out, out[-2000:]
    bag = tmp_path / 'run'
    blobs = recorded(bag)['/blob']
    assert 0 < len(blobs) and all(bytes(b.data) == bytes(blob.data) for b in blobs)
    assert (bag / 'run.mcap').stat().st_size <= limit
    assert bag_info(bag)['message_count'] >= len(blobs)
