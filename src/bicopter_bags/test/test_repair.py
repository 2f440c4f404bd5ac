"""Repair of cut-short and corrupt bags, and what a full disk does to writing and repairing.

A full disk is made without root with ``RLIMIT_FSIZE`` in a child process (SIGXFSZ ignored, so
a write past the limit fails with ``EFBIG`` as one past the end of a full disk fails with
``ENOSPC``; both take the same path in the code).
"""

import subprocess
import sys

import pytest

from bicopter_bags.errors import BagError
from bicopter_bags.info import bag_info
from bicopter_bags.repair import repair

LIMITED = '''
import resource, signal, sys
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
limit = int(sys.argv[1])
resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
'''


def run_limited(limit, code, *args):
    """Run ``code`` in a child Python whose files cannot grow past ``limit`` bytes."""
    return subprocess.run([sys.executable, '-c', LIMITED + code, str(limit), *map(str, args)],
                          capture_output=True, text=True, timeout=120)


def torn_bag(tmp_path, write_bag, n=100):
    write_bag(tmp_path / 'bag', n=n, flush_every=10)
    mcap = tmp_path / 'bag' / 'bag.mcap'
    data = mcap.read_bytes()
    mcap.write_bytes(data[:len(data) * 2 // 3])  # power loss in the middle of a chunk
    return mcap


def test_repair_recovers_torn_file(tmp_path, write_bag, read_all):
    mcap = torn_bag(tmp_path, write_bag)
    before = read_all(mcap)  # readable as it is: every complete chunk
    assert not bag_info(mcap)['finished']
    report = repair(tmp_path / 'bag')
    assert report.messages == len(before) > 30 and 'stopped at' in str(report)
    msgs = read_all(tmp_path / 'bag')
    chatter = [m[2].data for m in msgs if m[0] == '/chatter']
    assert chatter == [f'm{i}' for i in range(len(chatter))]  # a prefix, in order, intact
    assert (tmp_path / 'bag' / 'bag.mcap.orig').exists()
    info = bag_info(tmp_path / 'bag')
    assert info['message_count'] == report.messages and info['finished']


def test_repair_twice_keeps_the_first_original(tmp_path, write_bag, read_all):
    mcap = torn_bag(tmp_path, write_bag)
    original = mcap.read_bytes()
    repair(tmp_path / 'bag')
    repair(tmp_path / 'bag')
    assert (tmp_path / 'bag' / 'bag.mcap.orig').read_bytes() == original
    assert (tmp_path / 'bag' / 'bag.mcap.orig.2').exists()


def test_repair_rebuilds_missing_metadata(tmp_path, write_bag, read_all):
    write_bag(tmp_path / 'bag', 'sqlite3', n=20)
    (tmp_path / 'bag' / 'metadata.yaml').unlink()
    with pytest.raises(BagError, match='no metadata.yaml.*repair'):
        bag_info(tmp_path / 'bag')
    assert repair(tmp_path / 'bag').messages == 20 + 10
    assert bag_info(tmp_path / 'bag')['message_count'] == 30


def test_corrupt_chunk_is_not_trusted(tmp_path, write_bag, read_all):
    write_bag(tmp_path / 'bag', n=100, flush_every=50)
    mcap = tmp_path / 'bag' / 'bag.mcap'
    data = bytearray(mcap.read_bytes())
    pos = data.rfind(b'm70')  # inside the second chunk
    data[pos:pos + 3] = b'XXX'
    mcap.write_bytes(bytes(data))
    with pytest.raises(BagError, match='bag: corrupt data.*crc'):
        read_all(tmp_path / 'bag')
    report = repair(tmp_path / 'bag')
    assert 'crc' in report.problem
    chatter = [m for m in read_all(tmp_path / 'bag') if m[0] == '/chatter']
    assert len(chatter) == 50


def test_repair_of_a_foreign_file_is_one_line(tmp_path, write_bag, read_all):
    junk = tmp_path / 'notes.mcap'
    junk.write_bytes(b'hello, this is not a bag')
    with pytest.raises(BagError, match='not an MCAP file'):
        repair(junk)
    assert junk.read_bytes() == b'hello, this is not a bag'


REPAIR = '''
from bicopter_bags.errors import BagError
from bicopter_bags.repair import repair
try:
    print(repair(sys.argv[2]))
except BagError as exc:
    print(f'error: {exc}')
    sys.exit(1)
'''


def test_repair_on_a_full_disk_leaves_the_original_untouched(tmp_path, write_bag, read_all):
    """Issue 14: repair on a full disk raised a traceback and left a 0-byte .mcap."""
    mcap = torn_bag(tmp_path, write_bag, n=400)
    original = mcap.read_bytes()
    files = sorted(p.name for p in mcap.parent.iterdir())
    readable = len(read_all(mcap))
    done = run_limited(len(original) // 2, REPAIR, tmp_path / 'bag')
    assert done.returncode == 1, done.stdout + done.stderr
    lines = done.stdout.strip().splitlines()
    assert len(lines) == 1 and 'no room' in lines[0] and 'untouched' in lines[0], lines
    assert 'Traceback' not in done.stderr, done.stderr
    assert mcap.read_bytes() == original
    assert sorted(p.name for p in mcap.parent.iterdir()) == files  # nothing left behind
    assert repair(tmp_path / 'bag').messages == readable  # with room, repair works


RECORD = '''
from rclpy.serialization import serialize_message
from std_msgs.msg import String
from bicopter_bags.recorder import Recording
from bicopter_common.msgtypes import message_definition
rec = Recording(sys.argv[2], fsync=False)
topic = rec.add_topic('/chatter', 'std_msgs/msg/String', *message_definition('std_msgs/msg/String'))
flushed = 0
for i in range(100000):
    rec.write(topic, 1000 + i, serialize_message(String(data='x' * 200 + str(i))), i + 1)
    if i % 100 == 99:
        rec.flush()
        if rec.error:
            break
        flushed = i + 1
rec.write(topic, 0, b'after the error')
rec.close()
print(flushed, rec.message_count, rec.dropped, rec.error, sep='|')
'''


def test_recording_on_a_full_disk_stops_and_keeps_what_was_flushed(tmp_path, write_bag, read_all):
    """Issue 14: the intake died on ENOSPC while the recorder said OK. Now the recording stops
    with the reason, and the bag holds every message of every complete flush."""
    done = run_limited(200_000, RECORD, tmp_path / 'bag')
    assert done.returncode == 0, done.stderr
    flushed, count, dropped, error = done.stdout.strip().split('|')
    assert 'file size limit' in error and 'recording stopped' in error
    assert int(flushed) == int(count) > 0 and int(dropped) >= 1
    msgs = read_all(tmp_path / 'bag')
    assert len(msgs) == int(flushed)
    assert msgs[-1][2].data == 'x' * 200 + str(int(flushed) - 1)
    assert bag_info(tmp_path / 'bag')['message_count'] == int(flushed)
