"""A bag being written is held by its writer (``.bicopter.lock``): ``bag repair`` and replay
refuse it naming the writer's PID, ``bag info`` says who writes it, and a writer killed with
SIGKILL leaves a lock file that is recognised as stale (issue 25: ``bag repair`` renamed a live
file and the recorder went on writing the renamed one, 716 MB)."""

import os
import signal
import subprocess
import sys

import pytest

from bicopter_bags.errors import BagError
from bicopter_bags.info import bag_info, format_info
from bicopter_bags.lock import LOCK_NAME, BagLock, lock_holder
from bicopter_bags.replay import BagSource
from bicopter_bags.repair import repair

# Writes a bag with one flushed message and stays alive (holding the bag) until killed.
WRITER = '''
import sys, time
from rclpy.serialization import serialize_message
from std_msgs.msg import String
from bicopter_bags.writer import BagWriter
from bicopter_common.msgtypes import message_definition
w = BagWriter(sys.argv[1], fsync=False, holder='test writer')
t = w.add_topic('/chatter', 'std_msgs/msg/String', *message_definition('std_msgs/msg/String'))
w.write(t, 1_000_000_000, serialize_message(String(data='x')))
w.flush()
print('READY', flush=True)
time.sleep(600)
'''


@pytest.fixture
def live_writer(tmp_path):
    """``(bag, process)``: a bag written by another process that is still running."""
    bag = tmp_path / 'bag'
    proc = subprocess.Popen([sys.executable, '-c', WRITER, str(bag)], stdout=subprocess.PIPE,
                            text=True)
    try:
        assert proc.stdout.readline().strip() == 'READY'
        yield bag, proc
    finally:
        proc.kill()
        proc.wait(30)


def test_a_live_bag_is_refused_naming_its_writer(live_writer):
    bag, proc = live_writer
    files = sorted(p.name for p in bag.iterdir())
    with pytest.raises(BagError) as err:
        repair(bag)
    message = str(err.value)
    assert f'being written by test writer (PID {proc.pid}' in message and '\n' not in message
    assert sorted(p.name for p in bag.iterdir()) == files  # nothing renamed
    with pytest.raises(BagError, match=f'PID {proc.pid}'):
        BagSource(bag)
    with pytest.raises(BagError, match=f'PID {proc.pid}'):
        repair(bag / 'bag.mcap')
    info = bag_info(bag)
    assert info['message_count'] == 1 and info['writer'].startswith(f'test writer (PID {proc.pid}')
    text = format_info(info)
    assert 'Being written:' in text and 'bicopter bag repair' not in text  # no advice to repair


def test_a_killed_writer_leaves_a_stale_lock_that_repair_clears(live_writer):
    bag, proc = live_writer
    proc.send_signal(signal.SIGKILL)
    proc.wait(30)
    holder = lock_holder(bag)
    assert holder is not None and not holder.live and holder.pid == proc.pid
    info = bag_info(bag)
    assert info['writer'] is None and not info['finished']
    assert any('ended without closing' in note for note in info['notes'])
    assert BagSource(bag).topics  # replay takes it
    assert repair(bag).messages == 1
    assert not (bag / LOCK_NAME).exists() and lock_holder(bag) is None


def test_a_closed_writer_leaves_no_lock(tmp_path, write_bag):
    write_bag(tmp_path / 'bag', n=5)
    assert not (tmp_path / 'bag' / LOCK_NAME).exists()
    assert bag_info(tmp_path / 'bag')['writer'] is None


def test_the_lock_is_exclusive_and_survives_a_hostile_lock_file(tmp_path):
    (tmp_path / LOCK_NAME).write_text('[' * 100_000)
    lock = BagLock.acquire(tmp_path, 'first')
    try:
        holder = lock_holder(tmp_path)
        assert holder.live and holder.pid == os.getpid() and holder.holder == 'first'
        with pytest.raises(BagError, match=r'being written by first \(PID'):
            BagLock.acquire(tmp_path, 'second')
    finally:
        lock.release()
    assert lock_holder(tmp_path) is None
    (tmp_path / LOCK_NAME).write_bytes(b'\xff' * 10)  # not ours, nobody holds it
    holder = lock_holder(tmp_path)
    assert not holder.live and holder.pid == 0 and 'PID unknown' in str(holder)
