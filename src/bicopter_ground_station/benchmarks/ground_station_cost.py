"""CPU cost of the ground station on a busy graph: no page, one page at 30 and 60 frames/s.

A stand-in vehicle publishes attitude, imu/data_raw, sim/state, actuators/command and
control/<axis> at 357 Hz (the paper's 2.8 ms loop). The ground station's CPU time (user + system,
from /proc) is measured over a window in each state, and the publisher's topic rate as the
station sees it. Prints one line per state. Run: ``.venv/bin/python
src/bicopter_ground_station/benchmarks/ground_station_cost.py [window_s]``.
"""

import os
from pathlib import Path
import re
import socket
import sys
import tempfile
import threading
import time

from bicopter_testing.harness import Graph

HERE = Path(__file__).resolve().parent
TICK = os.sysconf('SC_CLK_TCK')


def cpu_seconds(pid):
    """User + system CPU seconds of ``pid`` and its threads."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICK


def open_page(address, rate, stop):
    sock = socket.create_connection(address, timeout=10)
    host, port = address
    sock.sendall(f'GET /events?rate={rate} HTTP/1.1\r\nHost: {host}:{port}\r\n\r\n'.encode())
    while not stop.is_set():
        sock.recv(65536)
    sock.close()


def measure(pid, window):
    c0, t0 = cpu_seconds(pid), time.monotonic()
    time.sleep(window)
    return (cpu_seconds(pid) - c0) / (time.monotonic() - t0)


def main(window=10.0):
    graph = Graph(Path(tempfile.mkdtemp(prefix='gs-bench-')))
    try:
        gs = graph.start('bicopter_ground_station', 'ground_station', '--ros-args',
                         '-p', 'port:=0', '-p', 'foxglove:=false')
        graph.start_command([sys.executable, str(HERE.parent / 'test' / 'sine_publisher.py'),
                             '--ros-args', '-p', 'rate:=357.0'], label='vehicle')
        url = graph.probe.wait_until(lambda: re.search(r'http://([\d.]+):(\d+)/', gs.output()),
                                     30, 'the station address')
        address = (url.group(1), int(url.group(2)))
        time.sleep(3.0)  # start-up and discovery out of the window
        print(f'ground station CPU on a 357 Hz graph (7 topics), {window:g} s windows:')
        print(f'  no page open        : {100 * measure(gs.pid, window):5.1f} % of a core')
        for rate in (30, 60):
            stop = threading.Event()
            t = threading.Thread(target=open_page, args=(address, rate, stop), daemon=True)
            t.start()
            time.sleep(2.0)  # subscriptions are made within refresh_period
            load = measure(gs.pid, window)
            stop.set()
            t.join(5)
            print(f'  one page, {rate:2d} frames/s: {100 * load:5.1f} % of a core')
        time.sleep(3.0)
        print(f'  page closed again   : {100 * measure(gs.pid, window):5.1f} % of a core')
    finally:
        graph.close()


if __name__ == '__main__':
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 10.0)
