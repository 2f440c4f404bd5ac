"""How fast the ground station's page is answered while slow and half-open clients crowd it.

    .venv/bin/python benchmarks/bench_ground_station.py [--requests 20] [--half-open 300]

The ground station's HTTP server (``GroundStationServer``, the page and its API against a
stand-in backend, on 127.0.0.1) is measured in three phases; in each, ``--requests`` page loads
(``GET /`` on a fresh connection, as a browser's first request) are timed:

1. ``quiet``: nothing else connected;
2. ``crowded``: first ``--half-open`` silent connections (connected, nothing sent) and
   ``--slow`` slow ones (a request line, then nothing) are opened and held;
3. ``flood``: a thread keeps opening silent connections at ``--flood-rate`` per second for
   ``--flood-seconds`` while the page is loaded every 0.1 s.

Printed per phase: page-load latency of the first load, p50 and max (s), failures (503, reset,
timeout), the server's threads, what its connection pool did (connections with a thread, shed,
closed at the request deadline, turned away) and its lobby (silent connections held without a
thread, closed for room or at the deadline). Bar (issue 25): the page answered in < 1 s on a
quiet machine with 300 half-open connections held. The load average is printed before and
after.
"""

import argparse
import os
import socket
import threading
import time
import urllib.error
import urllib.request

import numpy as np

from bicopter_common.config import share_dir
from bicopter_ground_station.web_server import GroundStationServer

BAR_S = 1.0


class Backend:
    """The least a page load needs (the page itself does not call the backend)."""

    def frame(self, seen, signs):
        return {'series': {}, 'values': {}, 'rates': {}}

    def state(self):
        return 1, {'gains': {}, 'diagnostics': [], 'services': {}}


def page_loads(url, count, seconds=0.0, pause=0.0):
    """``(latencies s, failures)`` of page loads one after the other: ``count`` of them, and
    more until ``seconds`` have passed, ``pause`` s apart."""
    latencies, failures = [], []
    end = time.monotonic() + seconds
    while len(latencies) + len(failures) < count or time.monotonic() < end:
        time.sleep(pause)
        start = time.monotonic()
        try:
            with urllib.request.urlopen(url, timeout=60) as r:
                r.read()
            latencies.append(time.monotonic() - start)
        except (urllib.error.URLError, OSError) as exc:
            failures.append(type(getattr(exc, 'reason', exc)).__name__ if not
                            isinstance(exc, urllib.error.HTTPError) else str(exc.code))
    return latencies, failures


def crowd(address, silent, slow):
    socks = []
    for k in range(silent + slow):
        sock = socket.create_connection(address, timeout=60)
        if k >= silent:
            sock.sendall(b'GET / HTTP/1.1\r\nHost: ')
        socks.append(sock)
    return socks


def flood(address, rate, stop, opened):
    """Open silent connections at ``rate`` per second until ``stop``; keep them open."""
    period = 1.0 / rate
    next_at = time.monotonic()
    while not stop.is_set():
        try:
            opened.append(socket.create_connection(address, timeout=10))
        except OSError:
            pass
        next_at += period
        stop.wait(max(0.0, next_at - time.monotonic()))


def report(name, latencies, failures, srv):
    pool, lobby = getattr(srv.httpd, 'pool', None), getattr(srv.httpd, 'lobby', None)
    counts = (f'{len(pool)} with a thread, shed {pool.shed}, closed at deadline {pool.expired}, '
              f'turned away {pool.turned_away}; lobby: {len(lobby)} silent, {lobby.closed} '
              'closed' if pool is not None else
              f'turned away {getattr(srv.httpd, "turned_away", "?")}')
    lat = np.array(latencies) if latencies else np.array([np.nan])
    verdict = '' if name == 'quiet' else \
        (' (bar < 1 s: met)' if latencies and not failures and lat.max() < BAR_S else
         ' (bar < 1 s: NOT met)')
    print(f'{name:8} page load first {lat[0]:.4f} s, p50 {np.median(lat):.4f} s, max '
          f'{lat.max():.4f} s, {len(latencies)} answered, {len(failures)} failed '
          f'{sorted(set(failures)) or ""}{verdict}; threads {threading.active_count()}; '
          f'pool: {counts}')


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--requests', type=int, default=20, help='page loads per phase')
    p.add_argument('--half-open', type=int, default=300, help='silent connections held')
    p.add_argument('--slow', type=int, default=100, help='connections that send a request '
                   'line and nothing more')
    p.add_argument('--flood-rate', type=float, default=200.0,
                   help='silent connections opened per second in the flood phase')
    p.add_argument('--flood-seconds', type=float, default=5.0,
                   help='length of the flood phase (a page load every 0.1 s)')
    args = p.parse_args(argv)
    print(f'load average {os.getloadavg()[0]:.1f} before')
    srv = GroundStationServer(Backend(), share_dir('bicopter_ground_station') / 'web', port=0)
    srv.start()
    held = []
    try:
        report('quiet', *page_loads(srv.url, args.requests), srv)
        held += crowd(srv.address, args.half_open, args.slow)
        report('crowded', *page_loads(srv.url, args.requests), srv)
        stop, opened = threading.Event(), []
        thread = threading.Thread(target=flood, args=(srv.address, args.flood_rate, stop, opened))
        thread.start()
        try:
            result = page_loads(srv.url, args.requests, args.flood_seconds, pause=0.1)
        finally:
            stop.set()
            thread.join()
            held += opened
        report('flood', *result, srv)
        print(f'flood: {len(opened)} connections opened at {args.flood_rate:g}/s')
    finally:
        for sock in held:
            sock.close()
        srv.stop()
    print(f'load average {os.getloadavg()[0]:.1f} after')


if __name__ == '__main__':
    main()
