"""The page in a real headless browser (Debian's chromium, driven by playwright) on a live graph.

One graph for the module: the ground station, the test-bed profile's real nodes (plant with 8 kn
wind, imu, attitude_estimator, pid_roll/pitch/yaw, mixer; not its setpoint node, the page is the
setpoint source here, and the mixer does not arm itself) and the recorder. The tests check what a
user sees and that it reaches the nodes: the page loads, its plots move, a gain typed in the page
becomes the node's parameter (and one set from outside shows in the page), an out-of-range gain
shows the node's own rejection, arm/disarm reaches the mixer, the record buttons start and stop
a bag, a setpoint slider publishes ``setpoint/attitude`` (in either sign convention), and
Foxglove's WebSocket protocol gets the graph's topics as CDR.
"""

import math
import os
import re

import pytest
from geometry_msgs.msg import Vector3Stamped
from std_srvs.srv import SetBool

from bicopter_bringup.profiles import load_profile, node_arguments
from bicopter_common.qos import RELIABLE
from bicopter_testing.harness import Graph

CHROMIUM = '/usr/bin/chromium'
CHROMIUM_ARGS = ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
                 '--disable-background-networking', '--disable-component-update',
                 '--disable-sync']

pytestmark = pytest.mark.skipif(not os.path.exists(CHROMIUM),
                                reason='chromium is not installed (apt-get install chromium)')


@pytest.fixture(scope='module')
def station(tmp_path_factory):
    graph = Graph(tmp_path_factory.mktemp('ground_station'))
    bags = tmp_path_factory.mktemp('bags')
    try:
        gs = graph.start('bicopter_ground_station', 'ground_station', '--ros-args',
                         '-p', 'port:=0', '-p', 'foxglove_port:=0')
        profile = load_profile('testbed')
        mixer = None
        for spec in profile.nodes:
            if spec.name == 'setpoint':
                continue
            proc = graph.start(spec.package, spec.executable, *node_arguments(
                profile, spec, 'realtime', {'wind': 8.0, 'seed': 1},
                {'mixer.auto_arm_after': -1.0}))
            mixer = proc if spec.name == 'mixer' else mixer
        graph.start('bicopter_bags', 'recorder', '--ros-args', '-p', 'autostart:=false',
                    '-p', f'output_dir:={bags}')
        found = graph.probe.wait_until(
            lambda: re.search(r'on (http://127\.0\.0\.1:\d+/) ; Foxglove endpoint (ws://\S+)',
                              gs.output()), 30, 'the ground station to print its address')
        yield {'graph': graph, 'url': found.group(1), 'foxglove': found.group(2), 'mixer': mixer,
               'bags': bags}
    finally:
        graph.close()


@pytest.fixture(scope='module')
def page(station):
    from playwright.sync_api import sync_playwright
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        page = browser.new_page(viewport={'width': 1400, 'height': 900})
        errors = []
        page.on('pageerror', lambda exc: errors.append(str(exc)))
        page.goto(station['url'])
        page.errors = errors
        yield page
        browser.close()


def points(page, chart):
    return int(page.eval_on_selector(f'#chart-{chart}', 'e => Number(e.dataset.points || 0)'))


def test_page_loads_and_goes_live(page):
    assert page.title() == 'Bicopter ground station'
    page.wait_for_function("document.getElementById('stream-status').textContent === 'live'",
                           timeout=20000)
    assert page.errors == []


def test_plots_move_while_the_vehicle_runs(page):
    for chart in ('roll', 'gyro', 'accel', 'motors'):
        page.wait_for_function(f"Number(document.getElementById('chart-{chart}').dataset.points"
                               " || 0) > 0", timeout=30000)
    before = {c: points(page, c) for c in ('roll', 'pitch', 'gyro', 'motors')}
    page.wait_for_function(
        "([c, n]) => Number(document.getElementById('chart-' + c).dataset.points) > n + 20",
        arg=['roll', before['roll']], timeout=20000)
    after = {c: points(page, c) for c in before}
    assert all(after[c] > before[c] for c in before), (before, after)


def gain_input(page, node, name):
    selector = f'input[data-node="{node}"][data-param="{name}"]'
    page.wait_for_selector(selector, timeout=30000)
    return selector


def reason(page, node, name):
    return f'.gain-reason[data-node="{node}"][data-param="{name}"]'


def test_gain_typed_in_the_page_becomes_the_nodes_parameter(page, station):
    probe = station['graph'].probe
    field = gain_input(page, 'pid_roll', 'kp')
    page.fill(field, '2.7')
    page.press(field, 'Enter')
    page.wait_for_function(f"document.querySelector('{reason(page, 'pid_roll', 'kp')}')"
                           ".textContent.includes('accepted')", timeout=20000)
    assert probe.get_parameters('pid_roll', ['kp']) == {'kp': 2.7}

    # and the other way round: a change from outside (ros2 param set) shows in the page
    assert probe.set_parameters('pid_roll', {'kd': 17.0}) == [(True, '')]
    kd = gain_input(page, 'pid_roll', 'kd')
    page.wait_for_function(f"document.querySelector('{kd}').value === '17'", timeout=20000)


def test_out_of_range_gain_shows_the_nodes_rejection(page, station):
    probe = station['graph'].probe
    [(ok, node_reason)] = probe.set_parameters('pid_roll', {'ki': -1.0})
    assert not ok and node_reason
    field = gain_input(page, 'pid_roll', 'ki')
    page.fill(field, '-1')
    page.press(field, 'Enter')
    shown = page.wait_for_function(
        f"(() => {{ const t = document.querySelector('{reason(page, 'pid_roll', 'ki')}')"
        ".textContent; return t.startsWith('rejected') ? t : false; })()", timeout=20000)
    assert shown.json_value() == f'rejected: {node_reason}'
    assert probe.get_parameters('pid_roll', ['ki'])['ki'] >= 0.0


def test_arm_and_disarm_reach_the_mixer(page, station):
    page.wait_for_function("!document.getElementById('armed').textContent.includes('no arm')",
                           timeout=20000)
    page.click('#arm')
    page.wait_for_function("document.getElementById('arm-msg').textContent !== ''",
                           timeout=20000)
    shown = page.text_content('#arm-msg')
    probe = station['graph'].probe
    probe.wait_until(lambda: 'mixer/arm True' in station['mixer'].output(), 20,
                     'the mixer to log the arm request')
    assert shown in station['mixer'].output()  # the mixer's own answer, shown as it gave it
    assert shown == 'armed' or shown.startswith('refused: '), shown
    if shown == 'armed':  # the arming checks passed on the simulated test bed
        page.wait_for_function("document.getElementById('armed').textContent === 'ARMED'",
                               timeout=20000)
    page.click('#disarm')
    probe.wait_until(lambda: 'mixer/arm False' in station['mixer'].output(), 20,
                     'the mixer to log the disarm request')
    page.wait_for_function("document.getElementById('arm-msg').textContent !== "
                           f"{shown!r}", timeout=20000)
    resp = probe.call(SetBool, 'mixer/arm', SetBool.Request(data=False))
    assert page.text_content('#arm-msg') in (resp.message, 'disarmed')
    page.wait_for_function("document.getElementById('armed').textContent === 'disarmed'",
                           timeout=20000)  # as the mixer reports it on /diagnostics


def test_setpoint_slider_publishes_the_attitude_setpoint(page, station):
    probe = station['graph'].probe
    box = probe.collect(Vector3Stamped, 'setpoint/attitude', RELIABLE)
    probe.wait_until(lambda: probe.node.count_publishers('setpoint/attitude') > 0, 20,
                     'the ground station to publish setpoints')
    page.fill('#sp-roll', '10')  # sets the range input's value and fires 'input'
    probe.wait_until(lambda: any(abs(m.vector.x - math.radians(10.0)) < 1e-9 for m in box), 20,
                     'a 10 degree roll setpoint')
    page.click('#sp-zero')
    probe.wait_until(lambda: box and box[-1].vector.x == 0.0, 20, 'the level setpoint')

    # in the paper's aircraft signs, nose up is positive: 10° on the slider is -10° FLU pitch
    page.select_option('#signs', 'aircraft')
    page.fill('#sp-pitch', '10')
    probe.wait_until(lambda: any(abs(m.vector.y + math.radians(10.0)) < 1e-9 for m in box), 20,
                     'a nose-up pitch setpoint')
    page.click('#sp-zero')
    page.select_option('#signs', 'rep103')


def test_record_buttons_start_and_stop_a_bag(page, station):
    page.click('#rec-start')
    page.wait_for_function("document.getElementById('rec-msg').className.includes('ok')",
                           timeout=20000)
    station['graph'].probe.wait_until(lambda: any(station['bags'].iterdir()), 20, 'a bag')
    page.click('#rec-stop')
    page.wait_for_function("document.getElementById('rec-msg').textContent.startsWith('closed')",
                           timeout=20000)
    assert 'messages' in page.text_content('#rec-msg')


FOXGLOVE_CLIENT = """
async ([url, topic]) => {
  const ws = new WebSocket(url, ['foxglove.sdk.v1', 'foxglove.websocket.v1']);
  ws.binaryType = 'arraybuffer';
  return await new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error('no data from Foxglove endpoint')), 20000);
    let channel = null;
    ws.onmessage = ev => {
      if (typeof ev.data === 'string') {
        const msg = JSON.parse(ev.data);
        if (msg.op === 'advertise' && channel === null) {
          channel = msg.channels.find(c => c.topic === topic);
          if (channel) ws.send(JSON.stringify({op: 'subscribe',
                                               subscriptions: [{id: 7, channelId: channel.id}]}));
        }
      } else {
        const view = new DataView(ev.data);
        if (view.getUint8(0) === 1 && view.getUint32(1, true) === 7) {
          clearTimeout(timer);
          ws.close();
          resolve({protocol: ws.protocol, encoding: channel.encoding,
                   schemaName: channel.schemaName, schemaEncoding: channel.schemaEncoding,
                   bytes: ev.data.byteLength - 13});
        }
      }
    };
    ws.onerror = () => reject(new Error('websocket error'));
  });
}
"""


def test_foxglove_endpoint_streams_the_graph_as_cdr(page, station):
    got = page.evaluate(FOXGLOVE_CLIENT, [station['foxglove'], '/attitude'])
    assert got['encoding'] == 'cdr'
    assert got['schemaName'] == 'geometry_msgs/msg/Vector3Stamped'
    assert got['schemaEncoding'] == 'ros2msg'
    assert got['bytes'] >= 4 + 8 + 24  # CDR header, stamp, three float64
