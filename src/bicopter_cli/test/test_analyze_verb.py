"""``bicopter analyze``: JSON and a plot of a recorded run, one line for a missing topic or a
truncated bag."""

import json
import math

import pytest
from geometry_msgs.msg import Vector3Stamped
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message

from bicopter_bags.writer import BagWriter
from bicopter_bringup.profiles import RMSE_SKIP_S, load_profile
from bicopter_cli.main import main as cli_main
from bicopter_common.msgtypes import message_definition
from bicopter_common.stamps import from_sec

RATE = 100.0
PITCH_BIAS = math.radians(1.0)  # the estimate's error: level truth, 1° nose-down estimate


@pytest.fixture(scope='module')
def bag(tmp_path_factory):
    """5 s of a level vehicle at rest whose estimate reads 1° of pitch."""
    path = tmp_path_factory.mktemp('analyze') / 'run'
    w = BagWriter(path, fsync=False)

    def topic(name, type_name):
        return w.add_topic(name, type_name, *message_definition(type_name))
    att = topic('/attitude', 'geometry_msgs/msg/Vector3Stamped')
    state = topic('/sim/state', 'nav_msgs/msg/Odometry')
    sp = topic('/setpoint/attitude', 'geometry_msgs/msg/Vector3Stamped')
    for k in range(int(5 * RATE)):
        t = 50.0 + k / RATE
        stamp, ns = from_sec(t), int(round(t * 1e9))
        odo = Odometry()
        odo.header.stamp = stamp
        odo.pose.pose.orientation.w = 1.0
        w.write(state, ns, serialize_message(odo))
        est = Vector3Stamped()
        est.header.stamp = stamp
        est.vector.y = PITCH_BIAS
        w.write(att, ns, serialize_message(est))
        if k == 0:
            setpoint = Vector3Stamped()
            setpoint.header.stamp = stamp
            w.write(sp, ns, serialize_message(setpoint))
    w.close()
    return path


def test_analyze_verb(bag, tmp_path, capsys):
    assert cli_main(['analyze', str(bag), '--json', '--plot', str(tmp_path / 'a.png')]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out['rmse_deg']['estimate_vs_truth']['pitch'] == pytest.approx(1.0, abs=1e-6)
    assert (tmp_path / 'a.png').exists()
    assert cli_main(['analyze', str(bag), '--attitude-topic', 'nope', '--no-plot']) == 1
    err = capsys.readouterr().err
    assert 'no topic /nope' in err and '/attitude' in err and '/sim/state' in err
    truncated = tmp_path / 'cut.mcap'
    data = (bag / 'run.mcap').read_bytes()
    truncated.write_bytes(data[:len(data) // 2])
    assert cli_main(['analyze', str(truncated), '--no-plot']) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith('error: ') and 'cut.mcap' in err and 'truncated' in err
    assert '\n' not in err


def test_analyze_and_launch_leave_out_the_same_start_and_say_so(bag, capsys):
    """One run, one RMSE: analyze's default window starts where the launcher's test-bed window
    does, and both print it."""
    assert load_profile('testbed').rmse_skip == RMSE_SKIP_S
    assert cli_main(['analyze', str(bag), '--json', '--no-plot']) == 0
    out = json.loads(capsys.readouterr().out)
    assert out['window_s'][0] == pytest.approx(RMSE_SKIP_S, abs=0.011)
    assert out['samples'] == pytest.approx((5 - RMSE_SKIP_S) * RATE, abs=1)
    assert cli_main(['analyze', str(bag), '--no-plot']) == 0
    assert f'RMSE window t = {RMSE_SKIP_S:.2f}–4.99 s after the first estimate' in (
        capsys.readouterr().out)
    assert cli_main(['analyze', str(bag), '--json', '--no-plot', '--start', '0']) == 0
    assert json.loads(capsys.readouterr().out)['samples'] == 5 * RATE
