"""serial_bridge against a board that answers as a real iNav 9.1.0 SITL did (the capture in
data/inav_9.1.0_sitl): refused at connect in one line (issue 29 item 6)."""

from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

from bicopter_testing.pytest_fixtures import ros_graph  # noqa: F401
from bicopter_common.qos import RELIABLE
from bicopter_msp.parser import StreamParser


def status(diags, task):
    for arr in reversed(diags):
        for s in arr.status:
            if s.name == f'serial_bridge: {task}':
                return s
    return None


def level(diags, task):
    s = status(diags, task)
    return None if s is None else s.level


class CaptureBoard:
    """A TCP board on 127.0.0.1 answering each request with the reply a capture holds for its
    command (``$M!`` for the rest): an iNav SITL as the bridge sees it."""

    def __init__(self, directory):
        import json
        import socket
        import threading
        from bicopter_msp.codec import encode_v1, ERROR
        self.replies = {}
        for line in (directory / 'frames.jsonl').read_text().splitlines():
            rec = json.loads(line)
            if rec['dir'] == 'from_board' and rec['phase'] != 'errors':
                self.replies.setdefault(rec['cmd'], bytes.fromhex(rec['hex']))
        self._error = lambda cmd: encode_v1(cmd, b'', ERROR)
        self.server = socket.create_server(('127.0.0.1', 0))
        self.port = self.server.getsockname()[1]
        self.server.settimeout(0.2)
        self.running = True
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _serve(self):
        import socket
        while self.running:
            try:
                conn, _ = self.server.accept()
            except socket.timeout:
                continue
            parser = StreamParser(timeout=None)
            conn.settimeout(0.2)
            with conn:
                while self.running:
                    try:
                        data = conn.recv(4096)
                    except socket.timeout:
                        continue
                    if not data:
                        break
                    for f in parser.feed(data, 0.0):
                        conn.sendall(self.replies.get(f.cmd) or self._error(f.cmd))

    def close(self):
        self.running = False
        self.thread.join(5)
        self.server.close()


def test_an_inav_board_is_refused_at_connect_in_one_line(ros_graph):  # noqa: F811
    """Against a board answering as the iNav 9.1.0 capture does, the bridge names what it found
    and the dialects it speaks, once, and ``protocol`` on /diagnostics is ERROR with that line;
    it polls nothing and sends no RC."""
    board = CaptureBoard(Path(__file__).parent / 'data' / 'inav_9.1.0_sitl')
    try:
        bridge = ros_graph.start('bicopter_bridge', 'serial_bridge', '--ros-args', '-p',
                                 f'port:=socket://127.0.0.1:{board.port}')
        probe = ros_graph.probe
        diags = probe.collect(DiagnosticArray, '/diagnostics', RELIABLE)
        probe.wait_until(lambda: level(diags, 'protocol') == DiagnosticStatus.ERROR and
                         'INAV' in status(diags, 'protocol').message, 120.0,
                         'the refusal on /diagnostics')
        line = status(diags, 'protocol').message
        assert "FC_VARIANT 'INAV'" in line and 'MultiWii 2.4' in line and 'BTFL' in line
        n = len(diags)
        probe.wait_until(lambda: len(diags) >= n + 3, 60.0, 'three more diagnostics')
        logged = [x for x in bridge.output().splitlines() if "FC_VARIANT 'INAV'" in x]
        assert len(logged) == 1 and '[WARN]' in logged[0], bridge.output()
        assert level(diags, 'telemetry') == DiagnosticStatus.STALE
    finally:
        board.close()
