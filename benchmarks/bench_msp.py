"""MSP numbers: parser throughput, poll-plan budgets, and — per dialect, against a real
``virtual_board`` process on a pty — planned vs achieved telemetry rates, replies per second, the
largest gap between RC frames (as the bridge sent them and as the board received them), RX-loss
flags, gain-write latency and reconnect time; then the recovery after hostile bytes (a fuzzing
proxy between the bridge and ``virtual_board --tcp``).

    .venv/bin/python benchmarks/bench_msp.py [--seconds 5] [--skip-board] [--dialect D]
        [--busy N] [--rt-priority P] [--board-rt-priority P] [--fuzz-rounds R]

The host side is the bridge's own session (``bicopter_bridge.session``) on its link thread, as
``serial_bridge`` runs it (at ``--rt-priority``, default 20 like the node's ``rt_priority``),
without ROS. ``--busy N`` starts N busy loops (``python3 -c 'while True: pass'``) beside the run
and stops them after. The board process runs at ``--board-rt-priority`` (default: the same; 0 =
normal scheduling): it stands for a board on its own MCU, which no host load slows down. Prints
tables; asserts nothing. Rates depend on the machine's load; the script prints the board's loop
rate, the CPU time this process used and the load average next to them. The issue 24 bar: the
Betaflight personality's default plan with RAW_IMU ≥ 90 % of plan and RC gaps < 100 ms beside 6
busy loops; the issue 25 bar: RAW_IMU back within 1 s of clean traffic.
"""

import argparse
from concurrent.futures import Future
import json
import os
from pathlib import Path
import random
import statistics
import subprocess
import sys
import tempfile
import threading
import time

from bicopter_bridge.link import SerialLink
from bicopter_bridge.session import BridgeSession, Config
from bicopter_msp import gains as gains_mod
from bicopter_msp import payloads as m
from bicopter_msp.codec import FROM_BOARD, encode_v1
from bicopter_msp.parser import StreamParser
from bicopter_msp.plan import PLANS, POLLABLE, budget, plan_refusal

DIALECTS = (m.MULTIWII, m.BETAFLIGHT)
ROOT = Path(__file__).resolve().parents[1]
#: The parameters of the run, set by main(): link and board real-time priorities.
RUN = {'rt_priority': 20, 'board_rt_priority': 20}


class ProxyProcess:
    """The test utility ``msp_fuzz_proxy`` (src/bicopter_bridge/test) in a process of its own at
    the link's real-time priority, driven through its stdin."""

    PATH = ROOT / 'src' / 'bicopter_bridge' / 'test' / 'msp_fuzz_proxy.py'

    def __init__(self, board_port, seed=1):
        self.proc = subprocess.Popen(
            [sys.executable, str(self.PATH), '--board', str(board_port), '--seed', str(seed),
             '--rt-priority', str(RUN['rt_priority'])],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        self.scheduling = ''
        for line in self.proc.stdout:
            if line.startswith('fuzz proxy on '):
                self.port = int(line.split(':')[1].split()[0])
                break
            self.scheduling = line.split(': ', 1)[-1].strip()
        self.n = {}

    def command(self, what):
        """``hostile``, ``flood`` or ``clean``; returns once the proxy has done it."""
        self.proc.stdin.write(what + '\n')
        self.proc.stdin.flush()
        self.n = json.loads(self.proc.stdout.readline().split(': ', 1)[1])

    def stop(self):
        self.proc.stdin.write('quit\n')
        self.proc.stdin.flush()
        self.proc.wait(10)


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
    p = StreamParser()
    flood = b'$' * 4_000_000
    t = time.perf_counter()
    for i in range(0, len(flood), 16384):  # the link's MAX_READ
        p.feed(flood[i:i + 16384], 0.0)
    dt = time.perf_counter() - t
    print(f'| a run of $ (a flood) | 16384 | {len(flood) / dt / 1e6:.1f} | 0 |')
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


def board_command(where, dialect):
    return [sys.executable, '-m', 'bicopter_virtual_board.virtual_board', *where,
            '--dialect', dialect, '--arm-aux', '1', '--rt-priority', str(RUN['board_rt_priority'])]


def start_board(path, dialect):
    proc = subprocess.Popen(board_command(['--pty', str(path)], dialect),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    deadline = time.monotonic() + 180  # its imports take seconds of CPU, more under load
    while not path.exists():
        if time.monotonic() > deadline or proc.poll() is not None:
            proc.kill()
            raise RuntimeError(f'virtual_board did not start: {proc.communicate()[0]!r}')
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
    link = SerialLink(str(path), session=session, parser=parser,
                      rt_priority=RUN['rt_priority'])
    rc = RcClock(link.send)
    session.send = rc
    link.start()
    try:
        if not wait(lambda: session.snapshot['ready'] and session.board_gains is not None):
            print('the board did not answer')
            return
        print(f'link thread: {link.scheduling}\n')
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
            imu_share = got['raw_imu'] / rates['raw_imu'] if rates.get('raw_imu') else 0.0
            summary.append((plan, replies, timeouts, rc.max_gap(t0), rxloss, status, imu_share))
        print('\n| plan | replies/s | poll timeouts | largest RC gap as sent | STATUS with '
              'RXLOSS | RAW_IMU of plan |')
        print('|---|---|---|---|---|---|')
        for plan, replies, timeouts, gap, rxloss, status, imu_share in summary:
            print(f'| {plan} | {replies:.1f} | {timeouts} | {1e3 * gap:.0f} ms | '
                  f'{rxloss} of {status} | {100 * imu_share:.0f} % |')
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
        board = None
        elapsed = time.monotonic() - t_board
        print(f'\nboard process: {board_stats(out, elapsed)}; this process used '
              f'{cpu / elapsed:.2f} CPU-s per s')
        _, _, _, gap, rxloss, status, imu_share = summary[0]
        print(f'bar (issue 24, default plan): RAW_IMU {100 * imu_share:.0f} % of plan (≥ 90 %), '
              f'largest RC gap as sent {1e3 * gap:.0f} ms (< 100 ms; as the board received '
              f'them: its line above, the whole run), STATUS with RXLOSS {rxloss} of {status}; '
              f'load average {os.getloadavg()[0]:.1f}')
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
        if board is not None:
            stop_board(board)
        try:
            os.unlink(path)
        except OSError:
            pass


def bench_recovery(dialect, rounds):
    """Hostile bytes, then clean traffic: how long until RAW_IMU flows again."""
    print(f'## {dialect}: recovery after hostile bytes (virtual_board --tcp, the fuzzing proxy '
          f'between it and the bridge\'s session; per round 3 s hostile — random bytes, huge '
          f'length fields, bad checksums, truncated frames, corrupted bytes, dropped connections, '
          f'floods of $ — then 2 s of nothing but a flood of $, then clean)')
    board = subprocess.Popen(board_command(['--tcp', '0'], dialect), stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, text=True)
    line = board.stdout.readline()
    port = int(line.split('socket://127.0.0.1:')[1].split()[0])
    out = []
    reader = threading.Thread(target=lambda: out.append(board.stdout.read()), daemon=True)
    reader.start()
    proxy = ProxyProcess(port)
    print(f'proxy: {proxy.scheduling or "normal scheduling"}')
    sink = Sink()
    parser = StreamParser()
    session = BridgeSession(Config(dialect='auto'), sink, parser, clock_start=time.monotonic())
    sink.count(session)
    link = SerialLink(f'socket://127.0.0.1:{proxy.port}', session=session, parser=parser,
                      rt_priority=RUN['rt_priority'])
    session.send = link.send
    link.start()
    try:
        if not wait(lambda: sink.n['raw_imu'] >= 10, 60.0):
            print('no RAW_IMU through the clean proxy')
            return
        print('| round | bytes to the bridge while hostile | reconnects | first RAW_IMU after '
              'clean | 10th | RAW_IMU Hz in the next 2 s (plan) |')
        print('|---|---|---|---|---|---|')
        plan = PLANS[dialect]['default']['raw_imu']
        firsts = []
        for r in range(rounds):
            b0, o0 = link.n['bytes_in'], link.n['opens']
            proxy.command('hostile')
            time.sleep(3.0)
            proxy.command('flood')
            time.sleep(2.0)
            n0 = sink.n['raw_imu']
            proxy.command('clean')
            t = time.monotonic()
            first = tenth = float('nan')
            if wait(lambda: sink.n['raw_imu'] > n0, 30.0):
                first = time.monotonic() - t
            if wait(lambda: sink.n['raw_imu'] >= n0 + 10, 30.0):
                tenth = time.monotonic() - t
            firsts.append(first)
            if first != first:  # nan: say where it stands
                c = session.client
                print(f'round {r + 1} not recovered: link {link.state} ({link.last_error}), '
                      f'session {c.state}, in flight {c.poller.in_flight}, parser holds '
                      f'{parser.pending} bytes, bytes in {link.n["bytes_in"]}, proxy {proxy.n}')
            n1 = sink.n['raw_imu']
            time.sleep(2.0)
            hz = (sink.n['raw_imu'] - n1) / 2.0
            print(f'| {r + 1} | {(link.n["bytes_in"] - b0) / 1e6:.1f} MB | '
                  f'{link.n["opens"] - o0} | {first:.2f} s | {tenth:.2f} s | {hz:.1f} ({plan}) |')
        worst = max(firsts, key=lambda x: float('inf') if x != x else x)
        print(f'\nbar (issue 25): first RAW_IMU after clean traffic, worst of {rounds}: '
              f'{worst:.2f} s (≤ 1 s; nan = not within 30 s); parser counted {parser.counts()}; '
              f'load average {os.getloadavg()[0]:.1f}\n')
    finally:
        link.stop()
        proxy.stop()
        board.terminate()
        board.wait(10)
        reader.join(5)


def start_busy(n):
    """``n`` busy loops beside the run (their Popen objects, to stop them)."""
    return [subprocess.Popen([sys.executable, '-c', 'while True: pass']) for _ in range(n)]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--seconds', type=float, default=5.0)
    ap.add_argument('--skip-board', action='store_true')
    ap.add_argument('--dialect', choices=DIALECTS, default=None, help='one dialect (default both)')
    ap.add_argument('--busy', type=int, default=0, help='busy loops beside the run')
    ap.add_argument('--rt-priority', type=int, default=20,
                    help='SCHED_FIFO priority of the link thread (0 = normal)')
    ap.add_argument('--board-rt-priority', type=int, default=None,
                    help='of the board process (default: --rt-priority; 0 = normal)')
    ap.add_argument('--fuzz-rounds', type=int, default=3, help='recovery rounds (0 = none)')
    a = ap.parse_args()
    RUN['rt_priority'] = a.rt_priority
    RUN['board_rt_priority'] = a.rt_priority if a.board_rt_priority is None else \
        a.board_rt_priority
    busy = start_busy(a.busy)
    try:
        print(f'{a.busy} busy loops beside the run; load average {os.getloadavg()[0]:.1f} at the '
              f'start; link rt_priority {RUN["rt_priority"]}, board rt_priority '
              f'{RUN["board_rt_priority"]}\n')
        bench_parser()
        bench_budget()
        if not a.skip_board:
            for dialect in ([a.dialect] if a.dialect else DIALECTS):
                bench_dialect(dialect, a.seconds)
                if a.fuzz_rounds:
                    bench_recovery(dialect, a.fuzz_rounds)
    finally:
        for p in busy:
            p.kill()
            p.wait()
    print(f'load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores')


if __name__ == '__main__':
    main()
