"""Link thread + MSP session against the virtual board over a real pty and TCP (no ROS)."""

import threading
import time

import pytest

from bicopter_bridge.link import OPEN, SerialLink
from bicopter_msp import payloads as m
from bicopter_msp.client import DISCONNECTED, READY, BoardClient, MspRefused
from bicopter_sim.simulated_bicopter import SimulatedBicopter
from bicopter_virtual_board.board_firmware import MultiWiiFirmware
from bicopter_virtual_board.virtual_board import BoardProcess, PtyPort, TcpPort


class Board:
    def __init__(self, port):
        self.port = port
        self.proc = BoardProcess(port, MultiWiiFirmware(SimulatedBicopter(seed=4)))
        self.thread = threading.Thread(target=self.proc.run, daemon=True)
        self.thread.start()

    def stop(self):
        self.proc.running = False
        self.thread.join(5)
        self.port.close()


class Collector:
    def __init__(self):
        self.msgs = []

    def on_message(self, msg, now, stamp):
        self.msgs.append(msg)

    def count(self, cls):
        return sum(isinstance(x, cls) for x in self.msgs)


def wait(pred, timeout=20.0, what='condition'):
    deadline = time.monotonic() + timeout
    while not pred():
        if time.monotonic() > deadline:
            raise TimeoutError(f'timed out waiting for {what}')
        time.sleep(0.01)


@pytest.fixture
def session():
    made = []

    def make(url):
        col = Collector()
        client = BoardClient(None, rates={m.RAW_IMU: 100, m.ATTITUDE: 50}, listener=col)
        link = SerialLink(url, session=client, backoff_max=0.2)
        client._send = link.send
        link.start()
        made.append(link)
        return link, client, col

    yield make
    for link in made:
        link.stop()


def test_pty_identify_poll_refuse_and_set_gains(tmp_path, session):
    path = tmp_path / 'board'
    board = Board(PtyPort(str(path)))
    try:
        link, client, col = session(str(path))
        wait(lambda: client.state == READY, what='identification')
        assert client.info.dialect == m.MULTIWII and client.info.ident.multitype == 4
        wait(lambda: col.count(m.RawImu) >= 50 and col.count(m.Attitude) >= 25,
             what='telemetry')
        imu = [x for x in col.msgs if isinstance(x, m.RawImu)][-1]
        assert 480 < imu.acc[2] < 540  # ~512 per g, z up at rest
        with pytest.raises(MspRefused):
            client.transact(150).result(5)  # a command MultiWii does not know → $M!
        wait(lambda: client.pid is not None, what='PID table')
        table = client.pid.with_axis('roll', (40, 31, 22))
        client.transact(m.SetPid(table.gains), expect=False)
        back = m.Pid.from_payload(client.transact(m.PID).result(5).payload)
        assert back.axis('roll') == (40, 31, 22)
        assert link.parser.counts()['bad_checksum'] == 0
    finally:
        board.stop()


def test_pty_vanishes_and_comes_back(tmp_path, session):
    path = tmp_path / 'board'
    board = Board(PtyPort(str(path)))
    link, client, col = session(str(path))
    wait(lambda: client.state == READY, what='first connection')
    board.stop()
    wait(lambda: client.state == DISCONNECTED, what='the link noticing the board is gone')
    assert link.n['disconnects'] == 1
    with pytest.raises(ConnectionError):
        client.transact(m.STATUS).result(1)
    n_before = col.count(m.RawImu)
    board = Board(PtyPort(str(path)))
    try:
        wait(lambda: client.state == READY and col.count(m.RawImu) > n_before + 10,
             what='reconnection and telemetry')
        assert link.state == OPEN and link.n['opens'] == 2
        assert link.n['open_failures'] >= 1
        assert link.last_reconnect_s is not None
    finally:
        board.stop()


def test_tcp_socket_url(session):
    port = TcpPort(0)
    board = Board(port)
    try:
        link, client, col = session(f'socket://127.0.0.1:{port.port}')
        wait(lambda: client.state == READY and col.count(m.RawImu) >= 20, what='TCP telemetry')
    finally:
        board.stop()


def test_garbage_and_silence_are_counted_not_fatal(tmp_path, session):
    """A 'board' that sends noise and bad frames, then nothing: the link stays up, counts it,
    keeps asking, and reopens the port after the silence limit."""
    import os
    import random
    port = PtyPort(str(tmp_path / 'noisy'))
    link, client, col = session(str(tmp_path / 'noisy'))
    link.silence_reopen = 0.5
    wait(lambda: link.state == OPEN, what='open')
    rnd = random.Random(3)
    bad = bytearray(m.reply(m.Ident()))
    bad[-1] ^= 0x55
    for _ in range(20):
        os.write(port.master, bytes(rnd.getrandbits(8) for _ in range(50)) + bytes(bad) +
                 b'$M>\xff')
        time.sleep(0.01)
    try:
        wait(lambda: link.parser.counts()['bad_checksum'] >= 5, what='bad checksums counted')
        wait(lambda: client.n['handshakes'] >= 2, what='identification retried')
        assert client.state != READY
        wait(lambda: link.n['silence_reopens'] >= 1, what='reopen after silence')
        c = link.parser.counts()
        assert c['garbage_bytes'] > 500 and c['frames'] == 0
        assert link._thread.is_alive()
    finally:
        port.close()


def test_a_failing_session_callback_does_not_kill_the_link(tmp_path):
    class Broken:
        calls = 0

        def on_connect(self, now):
            pass

        def on_disconnect(self, now):
            pass

        def on_frames(self, frames, now):
            pass

        def tick(self, now):
            Broken.calls += 1
            raise KeyError('bug')

    port = PtyPort(str(tmp_path / 'p'))
    link = SerialLink(str(tmp_path / 'p'), session=Broken())
    link.start()
    try:
        wait(lambda: Broken.calls > 10, what='ticks')
        assert link.state == OPEN and link.n['session_errors'] > 10
        assert 'KeyError' in link.last_session_error
    finally:
        link.stop()
        port.close()


def test_betaflight_dialect_end_to_end(tmp_path, session):
    """The board in Betaflight's dialect: identified as such (BOARD_INFO too), IMU in body axes
    at the assumed 2048 per g, five PID rows, acknowledged RC, motor test only while
    disarmed."""
    from bicopter_msp import units
    port = PtyPort(str(tmp_path / 'bf'))
    fw = MultiWiiFirmware(SimulatedBicopter(seed=5), arm_aux=1)
    proc = BoardProcess(port, fw, dialect=m.BETAFLIGHT)
    thread = threading.Thread(target=proc.run, daemon=True)
    thread.start()
    try:
        link, client, col = session(str(tmp_path / 'bf'))
        wait(lambda: client.state == READY and col.count(m.RawImu) >= 20, what='BF telemetry')
        assert client.info.dialect == m.BETAFLIGHT and client.info.variant == 'BTFL'
        assert client.info.board.identifier == 'VBRD'
        scale = units.imu_scale(m.BETAFLIGHT, client.info.api.version)
        acc, _ = units.imu_to_flu([x for x in col.msgs if isinstance(x, m.RawImu)][-1], scale)
        assert 9.0 < acc[2] < 10.6
        wait(lambda: client.pid is not None, what='PID')
        assert len(client.pid.gains) == 5 and client.pid.axis('level', m.BETAFLIGHT) == (90, 10,
                                                                                         100)
        client.set_rc((1500, 1500, 1000, 1500, 1000, 1000, 1000, 1000))  # AETR, throttle low
        wait(lambda: client.n['acks'] >= 3, what='SET_RAW_RC acknowledgements')
        client.transact(m.SetMotor((1300, 1300) + (1000,) * 6)).result(5)
        wait(lambda: fw.motor[:2] == [1300, 1300], what='motor test while disarmed')
    finally:
        proc.running = False
        thread.join(5)
        port.close()
