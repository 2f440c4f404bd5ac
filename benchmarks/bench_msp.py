"""MSP numbers: parser throughput, poll-plan byte budgets, achieved telemetry rates and
reconnect time against the virtual board (a real ``virtual_board`` process on a pty).

    .venv/bin/python benchmarks/bench_msp.py [--seconds 5] [--skip-board]

Prints tables; asserts nothing. Rates depend on the machine's load (the board process must get
its 357 loops/s); the script prints the board's loop rate next to them.
"""

import argparse
import os
from pathlib import Path
import random
import subprocess
import sys
import tempfile
import time

from bicopter_bridge.link import SerialLink
from bicopter_bridge.msp import messages as m
from bicopter_bridge.msp.client import READY, BoardClient
from bicopter_bridge.msp.codec import FROM_BOARD, encode_v1
from bicopter_bridge.msp.parser import StreamParser
from bicopter_bridge.msp.plan import PLANS, POLLABLE, budget


def bench_parser():
    print('## Parser throughput (one core, CPython)')
    frame = encode_v1(m.RAW_IMU, m.RawImu((1, 2, 512), (3, 4, 5)).to_payload(), FROM_BOARD)
    clean = frame * 20000
    rnd = random.Random(1)
    noisy = bytearray()
    for _ in range(20000):
        noisy += bytes(rnd.getrandbits(8) for _ in range(rnd.randint(0, 8))).replace(b'$', b'#')
        noisy += frame
    print('| stream | chunk (bytes) | MB/s | frames/s |')
    print('|---|---|---|---|')
    for name, data in (('clean RAW_IMU replies', bytes(clean)), ('with noise', bytes(noisy))):
        for chunk in (1, 24, 4096):
            p = StreamParser()
            n = len(data) if chunk > 1 else len(data) // 10
            t = time.perf_counter()
            frames = 0
            for i in range(0, n, chunk):
                frames += len(p.feed(data[i:i + chunk], 0.0))
            dt = time.perf_counter() - t
            print(f'| {name} | {chunk} | {n / dt / 1e6:.2f} | {frames / dt:,.0f} |')
    print(f'(115200 baud = 0.0115 MB/s)\n')


def bench_budget():
    print('## Poll-plan budgets at 115200 baud (11 520 B/s each way), SET_RAW_RC at 25 Hz')
    print('| plan | dialect | board→host B/s | host→board B/s | link load | frames/s | '
          'MultiWii loop share |')
    print('|---|---|---|---|---|---|---|')
    for plan, rates in PLANS.items():
        for dialect in (m.MULTIWII, m.BETAFLIGHT):
            b = budget(rates, dialect, 115200, rc_hz=25)
            print(f'| {plan} | {dialect} | {b["down"]:.0f} | {b["up"]:.0f} | '
                  f'{100 * b["load"]:.0f}% | {b["frames"]:.0f} | {100 * b["frame_load"]:.0f}% |')
    print('\nper item (MultiWii): reply bytes = 6 + payload')
    for item, cmd in POLLABLE.items():
        size = budget({item: 1}, m.MULTIWII)['down']
        print(f'- {item}: {size:.0f} B per reply → at most {11520 / size:.0f} Hz alone')
    print()


class Count:
    def __init__(self):
        self.n = {}

    def on_message(self, msg, now):
        k = type(msg).__name__
        self.n[k] = self.n.get(k, 0) + 1


def start_board(path):
    proc = subprocess.Popen([sys.executable, '-m', 'bicopter_bridge.virtual_board', '--pty',
                             str(path)], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)
    deadline = time.monotonic() + 60
    while not path.exists():
        if time.monotonic() > deadline or proc.poll() is not None:
            raise RuntimeError('virtual_board did not start')
        time.sleep(0.01)
    return proc


def stop_board(proc):
    proc.terminate()
    out, _ = proc.communicate(10)
    return out


def wait(pred, timeout=30.0):
    deadline = time.monotonic() + timeout
    while not pred():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.002)
    return True


def bench_board(seconds):
    print(f'## Achieved telemetry against the virtual board (pty, 115200 baud pacing, '
          f'{seconds:.0f} s per plan)')
    tmp = Path(tempfile.mkdtemp())
    path = tmp / 'board'
    board = start_board(path)
    t_board = time.monotonic()
    col = Count()
    client = BoardClient(None, listener=col)
    link = SerialLink(str(path), session=client)
    client._send = link.send
    link.start()
    try:
        wait(lambda: client.state == READY)
        print('| plan | item | planned Hz | achieved Hz |')
        print('|---|---|---|---|')
        for plan, rates in PLANS.items():
            client.set_rates({POLLABLE[k]: v for k, v in rates.items()})
            client.set_rc((1500, 1500, 1500, 1000, 1000, 1000, 1000, 1000))
            time.sleep(1.0)
            before = dict(col.n)
            b0 = link.n['bytes_in']
            time.sleep(seconds)
            got = {k: (v - before.get(k, 0)) / seconds for k, v in col.n.items()}
            cls = {m.RAW_IMU: 'RawImu', m.ATTITUDE: 'Attitude', m.MOTOR: 'Motor',
                   m.SERVO: 'Servo', m.ANALOG: 'Analog', m.STATUS: 'Status', m.RC: 'Rc',
                   m.ALTITUDE: 'Altitude'}
            for item, hz in rates.items():
                print(f'| {plan} | {item} | {hz} | {got.get(cls[POLLABLE[item]], 0):.1f} |')
            print(f'| {plan} | bytes from board | {budget(rates)["down"]:.0f} B/s | '
                  f'{(link.n["bytes_in"] - b0) / seconds:.0f} B/s |')
        print(f'poll timeouts {sum(client.poller.timeouts.values())}, parser '
              f'{link.parser.counts()}')
        # reconnect: the board process dies and comes back on the same path
        out = stop_board(board)
        elapsed = time.monotonic() - t_board
        last = out.strip().splitlines()[-1] if out.strip() else ''
        try:
            loops = int(last.split('after ')[1].split(' loops')[0])
            frames = int(last.split('loops, ')[1].split(' MSP')[0])
            print(f'\nboard process: {loops / elapsed:.0f} loops/s (357 nominal), '
                  f'{frames / elapsed:.0f} MSP frames/s handled — achieved rates follow it')
        except (IndexError, ValueError):
            pass
        wait(lambda: client.state != READY, 10)
        t_gone = time.monotonic()
        board = start_board(path)
        t_back = time.monotonic()
        n0 = col.n.get('RawImu', 0)
        wait(lambda: client.state == READY)
        t_ready = time.monotonic()
        wait(lambda: col.n.get('RawImu', 0) > n0)
        t_imu = time.monotonic()
        print(f'\n## Reconnect\nboard gone → device back after {t_back - t_gone:.2f} s '
              f'(process start); device back → session ready {t_ready - t_back:.3f} s, '
              f'→ first RAW_IMU {t_imu - t_back:.3f} s (backoff ≤ {link.backoff_max} s)')
    finally:
        link.stop()
        stop_board(board)
        try:
            os.unlink(path)
        except OSError:
            pass


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--seconds', type=float, default=5.0)
    ap.add_argument('--skip-board', action='store_true')
    a = ap.parse_args()
    bench_parser()
    bench_budget()
    if not a.skip_board:
        bench_board(a.seconds)
    print(f'load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores')


if __name__ == '__main__':
    main()
