"""``bicopter bag info``, ``analyze`` and ``replay`` on a broken bag: one line on stderr, exit 1,
no traceback, whatever is wrong with it."""

import subprocess
import sys

import pytest
from geometry_msgs.msg import Vector3Stamped
from rclpy.serialization import serialize_message

from bicopter_bags.writer import BagWriter
from bicopter_cli.main import main as cli_main
from bicopter_common.msgtypes import message_definition

VERBS = {'info': ['bag', 'info'], 'analyze': ['analyze', '--no-plot'], 'replay': ['replay']}
NESTED = '[' * 100_000 + ']' * 100_000
TYPE = 'geometry_msgs/msg/Vector3Stamped'


def write_bag(path):
    writer = BagWriter(path, fsync=False)
    topic = writer.add_topic('/attitude', TYPE, *message_definition(TYPE))
    for i in range(5):
        writer.write(topic, 1_000_000_000 + i, serialize_message(Vector3Stamped()))
    writer.close()
    return path


def broken_bags(tmp_path):
    """``{case: path}``: a deeply nested and a malformed metadata.yaml, random bytes, an empty
    and a truncated storage file, no metadata, an empty directory."""
    bags = {}
    bad_int = 'rosbag2_bagfile_information: {message_count: !!int 0x}'
    for case, text in (('nested metadata', NESTED), ('bad tagged value', bad_int)):
        bag = write_bag(tmp_path / case.replace(' ', '_'))
        (bag / 'metadata.yaml').write_text(text)
        bags[case] = bag
    junk = tmp_path / 'junk.mcap'
    junk.write_bytes(bytes(range(256)) * 4)
    bags['random bytes'] = junk
    empty = tmp_path / 'empty.mcap'
    empty.write_bytes(b'')
    bags['empty file'] = empty
    whole = write_bag(tmp_path / 'whole') / 'whole.mcap'
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(whole.read_bytes()[:40])
    bags['truncated file'] = cut
    no_meta = write_bag(tmp_path / 'no_meta')
    (no_meta / 'metadata.yaml').unlink()
    bags['no metadata'] = no_meta
    (tmp_path / 'empty_dir').mkdir()
    bags['empty directory'] = tmp_path / 'empty_dir'
    return bags


@pytest.mark.parametrize('verb', list(VERBS))
def test_every_broken_bag_is_one_line(tmp_path, capsys, verb):
    for case, bag in broken_bags(tmp_path).items():
        assert cli_main([*VERBS[verb], str(bag)]) == 1, case
        captured = capsys.readouterr()
        err = captured.err.strip()
        assert err.startswith('error: ') and '\n' not in err, (case, err)
        assert bag.name in err, (case, err)


def test_a_nested_metadata_yaml_is_one_line_as_a_user_sees_it(tmp_path):
    """Issue 25: 2 995 lines of RecursionError traceback from each of the three commands."""
    bag = write_bag(tmp_path / 'bag')
    (bag / 'metadata.yaml').write_text(NESTED)
    for verb, argv in VERBS.items():
        done = subprocess.run([sys.executable, '-m', 'bicopter_cli.main', *argv,
                               str(bag)], capture_output=True, text=True, timeout=120)
        lines = done.stderr.strip().splitlines()
        assert done.returncode == 1 and len(lines) == 1, (verb, done.stderr[-2000:])
        assert 'metadata.yaml' in lines[0] and 'nested too deeply' in lines[0], lines
        assert 'bag repair' in lines[0]


# Writes a bag with one flushed message and holds it until killed.
WRITER = '''
import sys, time
from geometry_msgs.msg import Vector3Stamped
from rclpy.serialization import serialize_message
from bicopter_bags.writer import BagWriter
from bicopter_common.msgtypes import message_definition
w = BagWriter(sys.argv[1], fsync=False, holder='recorder node /recorder')
TYPE = 'geometry_msgs/msg/Vector3Stamped'
t = w.add_topic('/attitude', TYPE, *message_definition(TYPE))
w.write(t, 1_000_000_000, serialize_message(Vector3Stamped()))
w.flush()
print('READY', flush=True)
time.sleep(600)
'''


def test_repair_and_replay_of_a_bag_being_written_are_one_line(tmp_path, capsys):
    bag = tmp_path / 'live'
    proc = subprocess.Popen([sys.executable, '-c', WRITER, str(bag)], stdout=subprocess.PIPE,
                            text=True)
    try:
        assert proc.stdout.readline().strip() == 'READY'
        for argv in (['bag', 'repair'], ['replay'], ['bag', 'play']):
            assert cli_main([*argv, str(bag)]) == 1, argv
            err = capsys.readouterr().err.strip()
            assert err.startswith(f'error: {bag}: being written by recorder node /recorder '
                                  f'(PID {proc.pid}') and '\n' not in err, err
        assert cli_main(['bag', 'info', str(bag)]) == 0
        assert f'Being written:     by recorder node /recorder (PID {proc.pid}' in \
            capsys.readouterr().out
    finally:
        proc.kill()
        proc.wait(30)
    assert not (bag / 'live.mcap.orig').exists()
