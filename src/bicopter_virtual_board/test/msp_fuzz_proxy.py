"""A TCP proxy that puts hostile bytes on an MSP link: the test utility of the link's recovery.

It stands between a host (``serial_bridge``'s ``socket://127.0.0.1:PORT``) and a board
(``virtual_board --tcp``), both on loopback. Each host connection gets its own connection to the
board, and bytes pass unchanged in both directions while the proxy is clean. While it is hostile
(:meth:`FuzzProxy.hostile`) it also, in both directions and at random moments (seeded):

- injects random bytes (``$`` included), frames whose length field is huge (v1 255, v1 jumbo and
  v2 with 65 535), frames with a wrong checksum and frames cut off after a few bytes;
- corrupts a byte of the real traffic now and then;
- floods an endless run of ``$`` (as fast as the peer reads) for a random share of the time;
- drops the connection pair now and then, so the host reconnects.

While it floods (:meth:`FuzzProxy.flood`) it sends nothing but the real traffic and an endless run
of ``$`` in both directions, as fast as each peer reads. Its sockets ask for send buffers of
:data:`SEND_BUFFER` bytes (the kernel caps them at twice ``net.core.wmem_max``), so a flood leaves
megabytes of ``$`` queued ahead of the real bytes however fast the peer reads.

:meth:`FuzzProxy.clean` stops all of it: from then on bytes read pass unchanged (what was already
in the sockets' buffers still arrives). ``n`` counts what was done, by kind.

Run by hand, between a board and a bridge::

    python src/bicopter_bridge/test/msp_fuzz_proxy.py --board 5762 --listen 5763 --hostile 20
    # then serial_bridge with -p port:=socket://127.0.0.1:5763

Without ``--hostile`` it takes ``hostile``, ``flood``, ``clean`` and ``quit`` on stdin, one a line,
and answers each with its counters (``benchmarks/bench_msp.py`` drives it so, in a process of
its own at ``--rt-priority``: beside busy loops a proxy at normal priority delayed the bytes it
forwarded by 0.2 s).

Only 127.0.0.1 is used.
"""

import argparse
import json
import random
import select
import socket
import struct
import sys
import threading
import time

from bicopter_bridge.realtime import make_realtime

LOOPBACK = '127.0.0.1'
#: Chance per forwarded chunk of an injection, of corrupting a byte of the chunk, and of
#: dropping the connection; the share of each period spent flooding ``$``.
P_INJECT = 0.3
P_CORRUPT = 0.1
P_DROP = 0.004
FLOOD_SHARE = 0.2
FLOOD_CHUNK = 4096
SEND_BUFFER = 4 << 20


def _xor(data):
    c = 0
    for b in data:
        c ^= b
    return c


def hostile_frame(rng):
    """One hostile chunk and its kind: ``random``, ``huge_length``, ``bad_checksum`` or
    ``truncated``."""
    kind = rng.choice(('random', 'huge_length', 'bad_checksum', 'truncated'))
    direction = rng.choice(b'<>!')
    cmd = rng.choice((102, 108, 101, 112, 200, 105, rng.randrange(256)))
    if kind == 'random':
        return kind, bytes(rng.choice((36, rng.randrange(256))) for _ in range(rng.randint(1, 64)))
    if kind == 'huge_length':
        return kind, rng.choice((
            b'$M' + bytes((direction, 254, cmd)),
            b'$M' + bytes((direction, 255, cmd)) + struct.pack('<H', 65535),
            b'$X' + bytes((direction, 0)) + struct.pack('<HH', cmd, 65535)))
    payload = bytes(rng.randrange(256) for _ in range(rng.randint(0, 40)))
    body = bytes((len(payload), cmd)) + payload
    frame = b'$M' + bytes((direction,)) + body + bytes((_xor(body) ^ rng.randint(1, 255),))
    if kind == 'bad_checksum':
        return kind, frame
    return kind, frame[:rng.randint(3, len(frame) - 1)]


class FuzzProxy:
    """Listen on 127.0.0.1:``port`` (0 = a free one, :attr:`port` after construction) and
    forward to the board at 127.0.0.1:``board_port``; ``seed`` fixes the hostile choices."""

    def __init__(self, board_port, port=0, seed=0):
        self.board_port = board_port
        self._server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self._server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self._server.bind((LOOPBACK, port))
        self._server.listen(4)
        self._server.settimeout(0.05)
        self.port = self._server.getsockname()[1]
        self._rng = random.Random(seed)
        self._lock = threading.Lock()
        self._hostile = False
        self._flood = False
        self._stop = threading.Event()
        self._threads = []
        self._pairs = []
        self.n = dict.fromkeys(('connections', 'random', 'huge_length', 'bad_checksum',
                                'truncated', 'corrupted', 'flood_bytes', 'drops', 'bytes'), 0)

    # --- control (any thread) ------------------------------------------------------------
    def start(self):
        t = threading.Thread(target=self._accept_loop, name='fuzz-proxy accept', daemon=True)
        t.start()
        self._threads.append(t)
        return self

    def hostile(self):
        """Start injecting, corrupting, flooding and dropping."""
        self._flood = False
        self._hostile = True

    def flood(self):
        """Only the real traffic and an endless run of ``$`` (no drops, no corruption)."""
        self._flood = True
        self._hostile = False

    def clean(self):
        """Stop all of it: bytes read from now on pass unchanged."""
        self._hostile = False
        self._flood = False

    def stop(self):
        """Close every connection and the listening socket; join the threads."""
        self._stop.set()
        with self._lock:
            pairs = list(self._pairs)
        for pair in pairs:
            _close(*pair)
        for t in self._threads:
            t.join(5)
        self._server.close()

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()

    # --- the threads -----------------------------------------------------------------------
    def _accept_loop(self):
        while not self._stop.is_set():
            try:
                host, _ = self._server.accept()
            except (TimeoutError, OSError):
                continue
            try:
                board = socket.create_connection((LOOPBACK, self.board_port), timeout=2.0)
            except OSError:
                host.close()
                continue
            for s in (host, board):
                s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                s.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, SEND_BUFFER)
                s.settimeout(2.0)
            pair = (host, board)
            with self._lock:
                self._pairs.append(pair)
            self.n['connections'] += 1
            for src, dst in (pair, pair[::-1]):
                t = threading.Thread(target=self._forward, args=(src, dst, pair),
                                     name='fuzz-proxy forward', daemon=True)
                t.start()
                self._threads.append(t)

    def _chance(self, p):
        with self._lock:
            return self._rng.random() < p

    def _forward(self, src, dst, pair):
        flood_until = 0.0
        try:
            while not self._stop.is_set():
                hostile = self._hostile
                now = time.monotonic()
                if self._flood or (hostile and now < flood_until):
                    ready = select.select([src], [], [], 0)[0]
                    if not ready:
                        dst.sendall(b'$' * FLOOD_CHUNK)
                        self.n['flood_bytes'] += FLOOD_CHUNK
                        continue
                elif hostile and self._chance(FLOOD_SHARE * 0.01):
                    flood_until = now + 1.0
                ready = select.select([src], [], [], 0.01)[0]
                if not ready:
                    if hostile and self._chance(P_INJECT * 0.1):
                        self._inject(dst)
                    continue
                data = src.recv(4096)
                if not data:
                    break
                self.n['bytes'] += len(data)
                if self._hostile:
                    data = self._mangle(data, dst)
                    if self._chance(P_DROP):
                        self.n['drops'] += 1
                        break
                dst.sendall(data)
        except (OSError, ValueError):  # ValueError: the other direction closed the pair
            pass
        _close(*pair)
        with self._lock:
            if pair in self._pairs:
                self._pairs.remove(pair)

    def _inject(self, dst):
        with self._lock:
            kind, chunk = hostile_frame(self._rng)
        self.n[kind] += 1
        dst.sendall(chunk)

    def _mangle(self, data, dst):
        if self._chance(P_INJECT):
            self._inject(dst)
        if self._chance(P_CORRUPT):
            with self._lock:
                i = self._rng.randrange(len(data))
                flip = self._rng.randint(1, 255)
            data = data[:i] + bytes((data[i] ^ flip,)) + data[i + 1:]
            self.n['corrupted'] += 1
        return data


def _close(*socks):
    for s in socks:
        try:
            s.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass
        s.close()


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--board', type=int, required=True, help='the board\'s TCP port')
    ap.add_argument('--listen', type=int, default=0, help='port for the host (0 = free)')
    ap.add_argument('--hostile', type=float, default=None,
                    help='seconds hostile, then clean; without it the proxy takes the commands '
                         'hostile, flood, clean and quit from stdin, one a line')
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--rt-priority', type=int, default=0, metavar='N',
                    help='run at SCHED_FIFO priority N where permitted: a loaded host then does '
                         'not delay the bytes it forwards (0 = normal)')
    a = ap.parse_args()
    if a.rt_priority:
        print(f'fuzz proxy: {make_realtime(a.rt_priority)[1]}', flush=True)  # threads inherit it
    with FuzzProxy(a.board, a.listen, a.seed) as proxy:
        print(f'fuzz proxy on {LOOPBACK}:{proxy.port} → {LOOPBACK}:{a.board}', flush=True)
        try:
            if a.hostile is None:
                for line in sys.stdin:
                    command = line.strip()
                    if command == 'quit':
                        break
                    if command in ('hostile', 'flood', 'clean'):
                        getattr(proxy, command)()
                    print(f'{command}: {json.dumps(proxy.n)}', flush=True)
                return
            proxy.hostile()
            time.sleep(a.hostile)
            proxy.clean()
            print(f'clean from now on; so far {proxy.n}', flush=True)
            while True:
                time.sleep(1.0)
        except KeyboardInterrupt:
            pass


if __name__ == '__main__':
    main()
