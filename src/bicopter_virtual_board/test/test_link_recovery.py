"""The MSP link after hostile bytes (issue 25 item 4): a TCP proxy between the bridge's link and
a virtual board injected random bytes, huge length fields, bad checksums, truncated frames and an
endless run of ``$``; RAW_IMU must come back within a second of clean traffic.

Both sides held it up: the bridge read a ``socket://`` port one byte per pass (pyserial's
``in_waiting`` on a socket is 0 or 1), so a flood queued in the kernel's buffers took minutes to
drain; the board read 4 kB per loop, and a new TCP client inherited the previous one's
half-received frame, which then swallowed the new client's identification requests.
"""

import re
import socket
import subprocess
import sys
import threading
import time

from bicopter_bridge.link import OPEN, SerialLink
from bicopter_bridge.session import BridgeSession, Config
from bicopter_msp import payloads as m
from bicopter_msp.codec import FROM_BOARD, encode_v1
from bicopter_msp.parser import StreamParser
from bicopter_sim.simulated_bicopter import SimulatedBicopter
from bicopter_virtual_board.board_firmware import MultiWiiFirmware
from bicopter_virtual_board.virtual_board import BoardProcess, TcpPort


def wait(pred, timeout=20.0, what='condition'):
    deadline = time.monotonic() + timeout
    while not pred():
        if time.monotonic() > deadline:
            raise TimeoutError(f'timed out waiting for {what}')
        time.sleep(0.01)


class Frames:
    """A link session that only collects what arrives."""

    def __init__(self):
        self.frames = []

    def on_connect(self, now):
        pass

    def on_disconnect(self, now):
        pass

    def on_frames(self, frames, now):
        self.frames += frames

    def tick(self, now):
        pass


def test_a_socket_link_reads_what_is_waiting_not_a_byte_a_pass():
    server = socket.create_server(('127.0.0.1', 0))
    port = server.getsockname()[1]
    frame = encode_v1(m.ATTITUDE, bytes(6), FROM_BOARD)
    flood = b'$' * 65536
    chunks = []
    got = Frames()
    link = SerialLink(f'socket://127.0.0.1:{port}', session=got,
                      on_bytes=lambda data, now: chunks.append(len(data)))
    link.start()
    try:
        conn, _ = server.accept()
        wait(lambda: link.state == OPEN, what='open')  # opening flushes what came before
        conn.sendall(flood + frame)
        wait(lambda: got.frames, what='the frame behind 64 kB of $')
        assert got.frames[0].cmd == m.ATTITUDE
        assert sum(chunks) == len(flood) + len(frame)
        assert len(chunks) <= 64, f'{len(chunks)} reads for {sum(chunks)} bytes'
        assert link.parser.counts()['bad_header'] == len(flood)
        conn.close()
    finally:
        link.stop()
        server.close()


def test_a_new_tcp_client_does_not_inherit_the_last_ones_half_frame():
    """Client 1 leaves a frame that claims 190 bytes of payload (Betaflight accepts up to 192)
    and goes; client 2's API_VERSION request is answered, not taken as that payload."""
    port = TcpPort(0)
    proc = BoardProcess(port, MultiWiiFirmware(SimulatedBicopter(seed=2), arm_aux=1),
                        dialect=m.BETAFLIGHT)
    thread = threading.Thread(target=proc.run, daemon=True)
    thread.start()
    try:
        first = socket.create_connection(('127.0.0.1', port.port))
        first.sendall(b'$M<' + bytes((190, m.API_VERSION)) + bytes(20))
        wait(lambda: proc.msp.parser.pending > 0, what='the half frame at the board')
        first.close()
        second = socket.create_connection(('127.0.0.1', port.port))
        second.settimeout(10.0)  # the board answers within a 10 ms serial task
        second.sendall(m.request(m.API_VERSION))
        try:
            frames = StreamParser().feed(second.recv(4096), 0.0)
        except TimeoutError:
            frames = []
        second.close()
        assert frames and frames[0].cmd == m.API_VERSION and not frames[0].is_error
    finally:
        proc.running = False
        thread.join(5)
        port.close()


class Imu:
    """The session's sink: counts RAW_IMU samples."""

    def __init__(self):
        self.n = 0

    def imu(self, acc, gyro, stamp):
        self.n += 1

    def attitude(self, roll, pitch, yaw, stamp):
        pass

    def actuators(self, motors, servos, stamp):
        pass

    def battery(self, volts, amps, stamp):
        pass

    def log(self, level, text):
        pass


def start_board(dialect):
    """A ``virtual_board --tcp 0`` process and its port."""
    proc = subprocess.Popen([sys.executable, '-m', 'bicopter_virtual_board.virtual_board',
                             '--tcp', '0', '--dialect', dialect, '--arm-aux', '1'],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    line = proc.stdout.readline()
    found = re.search(r'socket://127\.0\.0\.1:(\d+)', line)
    if not found:
        proc.kill()
        raise RuntimeError(f'virtual_board did not start: {line!r}')
    threading.Thread(target=proc.stdout.read, daemon=True).start()  # keep its pipe drained
    return proc, int(found.group(1))


def test_raw_imu_recovers_after_garbage_and_a_flood_of_dollars(fuzz_proxy):
    board, board_port = start_board(m.BETAFLIGHT)
    proxy = fuzz_proxy(board_port, seed=7)
    sink = Imu()
    parser = StreamParser()
    session = BridgeSession(Config(dialect='auto'), sink, parser, clock_start=time.monotonic())
    link = SerialLink(f'socket://127.0.0.1:{proxy.port}', session=session, parser=parser)
    session.send = link.send
    link.start()
    try:
        wait(lambda: sink.n >= 10, 60.0, 'RAW_IMU through the clean proxy')
        proxy.hostile()
        time.sleep(3.0)
        proxy.flood()
        time.sleep(3.0)
        proxy.clean()
        clean, n0 = time.monotonic(), sink.n
        # 10 samples take 0.5 s at the plan's 20 Hz; the bar on the first (bench_msp.py) is 1 s
        wait(lambda: sink.n >= n0 + 10, 5.0, 'RAW_IMU after clean traffic resumed')
        recovered = time.monotonic() - clean
        counts = parser.counts()
        assert counts['bad_header'] > 10000 and proxy.n['flood_bytes'] > 0
        assert link._thread.is_alive(), 'the link thread died'
        print(f'10 RAW_IMU {recovered:.2f} s after clean traffic; parser {counts}; '
              f'proxy {proxy.n}; opens {link.n["opens"]}')
    finally:
        link.stop()
        board.terminate()
        board.wait(10)
