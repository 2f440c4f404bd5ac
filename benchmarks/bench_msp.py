"""MSP numbers: parser throughput, poll-plan budgets, and — per dialect, against a real
``virtual_board`` process on a pty — planned vs achieved telemetry rates, replies per second, the
largest gap between RC frames (as the bridge sent them and as the board received them), RX-loss
flags, gain-write latency and reconnect time.

    .venv/bin/python benchmarks/bench_msp.py [--seconds 5] [--skip-board] [--dialect D]

The board side is the bridge's own session (``bicopter_bridge.session``) on its link thread, as
``serial_bridge`` runs it, without ROS. Prints tables; asserts nothing. Rates depend on the
machine's load (the board process must get its 357 loops/s); the script prints the board's loop
rate, the CPU time this process used and the load average next to them.
"""

import argparse
from concurrent.futures import Future
import os
from pathlib import Path
import random
import statistics
import subprocess
import sys
import tempfile
import time

from bicopter_bridge.link import SerialLink
from bicopter_bridge.msp import gains as gains_mod
from bicopter_bridge.msp import messages as m
from bicopter_bridge.msp.codec import FROM_BOARD, encode_v1
from bicopter_bridge.msp.parser import StreamParser
from bicopter_bridge.msp.plan import PLANS, POLLABLE, budget, plan_refusal
from bicopter_bridge.session import BridgeSession, Config

DIALECTS = (m.MULTIWII, m.BETAFLIGHT)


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
    print('(115200 baud = 0.0115 MB/s)\n')


def bench_budget():
    print('## Poll-plan budgets at 115200 baud (11 520 B/s each way), SET_RAW_RC at 25 Hz')
    print('| dialect | plan | board→host B/s | host→board B/s | link load | frames/s | '
          'share of the pace | fits |')
    print('|---|---|---|---|---|---|---|---|')
    for dialect in DIALECTS:
        for plan, rates in PLANS[dialect].items():
            b = budget(rates, dialect, 115200, rc_hz=25)
            why = plan_refusal(rates, dialect, 115200, rc_hz=25)
            print(f'| {dialect} | {plan} | {b["down"]:.0f} | {b["up"]:.0f} | '
                  f'{100 * b["load"]:.0f}% | {b["frames"]:.0f} | '
                  f'{100 * b["frame_load"]:.0f}% of {b["pace"]:.0f} | {why or "yes"} |')
    print()


class Sink:
    """The shell's side of the session, doing nothing; :meth:`count` wraps the session's
    message callback to count every decoded reply by its poll item (link thread only)."""

    ITEMS = {m.RawImu: 'raw_imu', m.Attitude: 'attitude', m.Motor: 'motor', m.Servo: 'servo',
             m.Analog: 'analog', m.Status: 'status', m.Rc: 'rc', m.Altitude: 'altitude'}

    def __init__(self):
        self.n = dict.fromkeys(self.ITEMS.values(), 0)
        self.logs = []

    def count(self, session):
        inner = session.on_message

        def on_message(msg, now, stamp):
            item = self.ITEMS.get(type(msg))
            if item is not None:
                self.n[item] += 1
            inner(msg, now, stamp)
        session.on_message = on_message

    def imu(self, acc, gyro, stamp):
        pass

    def attitude(self, roll, pitch, yaw, stamp):
        pass

    def actuators(self, motors, servos, stamp):
        pass

    def battery(self, volts, amps, stamp):
        pass

    def log(self, level, text):
        self.logs.append(text)


class RcClock:
    """Wraps the link's send: the time of every SET_RAW_RC as written, on the link thread."""

    def __init__(self, send):
        self._send = send
        self.times = []

    def __call__(self, data):
        if len(data) > 4 and data[4] == m.SET_RAW_RC:
            self.times.append(time.monotonic())
        self._send(data)

    def max_gap(self, since):
        t = [x for x in self.times if x >= since]
        return max((b - a for a, b in zip(t, t[1:])), default=float('nan'))


def start_board(path, dialect):
    proc = subprocess.Popen([sys.executable, '-m', 'bicopter_bridge.virtual_board', '--pty',
                             str(path), '--dialect', dialect, '--arm-aux', '1'],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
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


def ask(session, kind, *args, timeout=10.0):
    fut = Future()
    session.submit(kind, *args, fut)
    return fut.result(timeout)


def board_stats(out, elapsed):
    """Loops/s and the Betaflight personality's RX figures from the board's last line."""
    last = out.strip().splitlines()[-1] if out.strip() else ''
    try:
        loops = int(last.split('after ')[1].split(' loops')[0])
        frames = int(last.split('loops, ')[1].split(' MSP')[0])
    except (IndexError, ValueError):
        return last
    text = f'{loops / elapsed:.0f} loops/s (357 nominal), {frames / elapsed:.0f} MSP frames/s'
    if 'RX losses' in last:
        text += ', ' + last.split('overruns, ')[1]
    return text


def bench_dialect(dialect, seconds):
    print(f'## {dialect}: the virtual board on a pty, 115200 baud pacing, {seconds:.0f} s per '
          f'plan, SET_RAW_RC at 25 Hz')
    tmp = Path(tempfile.mkdtemp())
    path = tmp / 'board'
    board = start_board(path, dialect)
    t_board = time.monotonic()
    cpu0 = time.process_time()
    sink = Sink()
    parser = StreamParser()
    session = BridgeSession(Config(dialect='auto'), sink, parser, clock_start=time.monotonic())
    sink.count(session)
    link = SerialLink(str(path), session=session, parser=parser)
    rc = RcClock(link.send)
    session.send = rc
    link.start()
    try:
        if not wait(lambda: session.snapshot['ready'] and session.board_gains is not None):
            print('the board did not answer')
            return
        plans = dict(PLANS[dialect])
        other = m.BETAFLIGHT if dialect == m.MULTIWII else m.MULTIWII
        if dialect == m.BETAFLIGHT:
            plans[f'{other} default'] = PLANS[other]['default']
        print('| plan | item | planned Hz | achieved Hz |')
        print('|---|---|---|---|')
        summary = []
        for plan, rates in plans.items():
            custom = plan not in PLANS[dialect]
            session.submit('config', {'plan': 'custom', **{f'poll.{k}': rates.get(k, 0.0)
                                                           for k in POLLABLE}}
                           if custom else {'plan': plan})
            time.sleep(1.0)
            snap0 = session.snapshot
            n0, b0, t0 = dict(sink.n), link.n['bytes_in'], time.monotonic()
            c0 = dict(session.client.n)
            s0 = dict(session.n)
            time.sleep(seconds)
            dt = time.monotonic() - t0
            got = {k: (v - n0[k]) / dt for k, v in dict(sink.n).items()}
            snap = session.snapshot
            for item, hz in rates.items():
                if hz:
                    print(f'| {plan} | {item} | {hz} | {got[item]:.1f} |')
            replies = (session.client.n['replies'] - c0['replies']) / dt
            timeouts = snap['poll_timeouts'] - snap0['poll_timeouts']
            status = session.n['status_replies'] - s0['status_replies']
            rxloss = session.n['status_rxloss'] - s0['status_rxloss']
            planned = budget(rates, dialect, rc_hz=25)['down']
            print(f'| {plan} | bytes from board (RC acks included) | {planned:.0f} B/s | '
                  f'{(link.n["bytes_in"] - b0) / dt:.0f} B/s |')
            summary.append((plan, replies, timeouts, rc.max_gap(t0), rxloss, status))
        print('\n| plan | replies/s | poll timeouts | largest RC gap as sent | STATUS with '
              'RXLOSS |')
        print('|---|---|---|---|---|')
        for plan, replies, timeouts, gap, rxloss, status in summary:
            print(f'| {plan} | {replies:.1f} | {timeouts} | {1e3 * gap:.0f} ms | '
                  f'{rxloss} of {status} |')
        session.submit('config', {'plan': 'default'})
        time.sleep(1.0)
        lat = []
        msgs = []
        base = dict(session.board_gains[1])
        for i in range(6):
            kp = base['roll.kp'] + (gains_mod.from_board(1, 'kp', dialect) * (1 + i % 2))
            t = time.monotonic()
            ok, msg = ask(session, 'gains', dict(base, **{'roll.kp': kp}))
            lat.append(time.monotonic() - t)
            msgs.append((ok, msg))
        good = sum(ok for ok, _ in msgs)
        print(f'\ngain writes on the default plan: {good} of {len(msgs)} confirmed; submit → '
              f'answer median {1e3 * statistics.median(lat):.0f} ms, max {1e3 * max(lat):.0f} '
              f'ms; last: {msgs[-1][1]}')
        ok, msg = ask(session, 'save')
        print(f'EEPROM_WRITE: {msg}')
        cpu = time.process_time() - cpu0
        out = stop_board(board)
        elapsed = time.monotonic() - t_board
        print(f'\nboard process: {board_stats(out, elapsed)}; this process used '
              f'{cpu / elapsed:.2f} CPU-s per s')
        wait(lambda: not session.snapshot['ready'], 10)
        t_gone = time.monotonic()
        board = start_board(path, dialect)
        t_back = time.monotonic()
        n0 = sink.n.get('raw_imu', 0)
        wait(lambda: session.snapshot['ready'])
        t_ready = time.monotonic()
        wait(lambda: sink.n.get('raw_imu', 0) > n0)
        t_imu = time.monotonic()
        print(f'reconnect: board gone → device back after {t_back - t_gone:.2f} s (process '
              f'start); device back → session ready {t_ready - t_back:.3f} s, → first RAW_IMU '
              f'{t_imu - t_back:.3f} s (backoff ≤ {link.backoff_max} s)\n')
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
    ap.add_argument('--dialect', choices=DIALECTS, default=None, help='one dialect (default both)')
    a = ap.parse_args()
    bench_parser()
    bench_budget()
    if not a.skip_board:
        for dialect in ([a.dialect] if a.dialect else DIALECTS):
            bench_dialect(dialect, a.seconds)
    print(f'load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores')


if __name__ == '__main__':
    main()
