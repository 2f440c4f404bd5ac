"""The ground station shows the loop's health: the worst ``<node>: loop health`` status on
/diagnostics (the mixer's) is in the page's state (``/api/state``, the ``loop`` pill)."""

import json
import re
import urllib.request

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

from bicopter_common.qos import RELIABLE


def _state(url):
    with urllib.request.urlopen(url + 'api/state', timeout=10) as r:
        return json.loads(r.read())


def test_the_loop_health_is_in_the_page_state(ros_graph):
    proc = ros_graph.start('bicopter_ground_station', 'ground_station', '--ros-args', '-p',
                           'port:=0', '-p', 'foxglove_port:=0')
    probe = ros_graph.probe
    url = probe.wait_until(lambda: re.search(r'(http://[\d.]+:\d+/)', proc.output()), 120,
                           'the ground station to print its address').group(1)
    assert _state(url)['loop'] is None  # nothing reports a loop yet

    pub = probe.node.create_publisher(DiagnosticArray, '/diagnostics', RELIABLE)
    message = 'out of plan for 1 s or more: rate WARN (plan ≥ 90 %, error < 50 %); …'

    def shown():
        pub.publish(DiagnosticArray(status=[
            DiagnosticStatus(name='mixer: loop health', level=DiagnosticStatus.WARN,
                             message=message),
            DiagnosticStatus(name='mixer: arming', level=DiagnosticStatus.OK, message='armed')]))
        return _state(url)['loop']
    loop = probe.wait_until(shown, 30, 'the loop health in the state')
    assert loop == {'name': 'mixer: loop health', 'level': 1, 'message': message}
    assert proc.stop() == 0
