"""The connection pool's rules on fake sockets and a fake clock: who is shed, who is kept."""

import socket

from bicopter_ground_station.connection_pool import BUSY, READING, WAITING, ConnectionPool, Lobby


class FakeSocket:
    """A connection's server side; the client's end of a real socket pair holds its bytes."""

    def __init__(self, name, pending=b''):
        self.name = name
        self.server_end, self.client_end = socket.socketpair()
        if pending:
            self.client_end.sendall(pending)
        self.shut = False

    def fileno(self):
        return self.server_end.fileno()

    def shutdown(self, how):
        self.shut = True

    def __repr__(self):
        return self.name


class Clock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


def test_a_newcomer_sheds_a_waiting_connection_then_a_reading_one_never_a_busy_one():
    clock = Clock()
    pool = ConnectionPool(3, request_timeout=10.0, clock=clock)
    busy, reading, waiting = FakeSocket('busy'), FakeSocket('reading'), FakeSocket('waiting')
    for sock in (busy, reading, waiting):
        assert pool.admit(sock)
        clock.now += 1.0
    pool.mark(busy, BUSY)
    pool.mark(reading, READING)  # older than `waiting`, but its request is arriving
    first = FakeSocket('first')
    assert pool.admit(first) and waiting.shut and not reading.shut
    assert pool.states() == {WAITING: 1, READING: 1, BUSY: 1}
    pool.mark(first, BUSY)
    second = FakeSocket('second')
    assert pool.admit(second) and reading.shut and pool.shed == 2
    pool.mark(second, BUSY)
    refused = FakeSocket('refused')
    assert not pool.admit(refused) and pool.turned_away == 1 and not refused.shut
    assert not busy.shut and not first.shut and len(pool) == 3
    pool.remove(busy)
    assert pool.admit(refused)  # a slot came free


def test_the_request_deadline_runs_from_waiting_and_spares_busy_connections():
    clock = Clock()
    pool = ConnectionPool(8, request_timeout=10.0, clock=clock)
    slow, quick, idle = FakeSocket('slow'), FakeSocket('quick'), FakeSocket('idle')
    for sock in (slow, quick, idle):
        pool.admit(sock)
    clock.now = 9.0
    pool.mark(slow, READING)   # its first byte after 9 s: the deadline does not restart
    pool.mark(quick, BUSY)
    clock.now = 9.5
    pool.mark(idle, BUSY)
    pool.mark(idle, WAITING)   # a keep-alive back to waiting: a new request, a new deadline
    clock.now = 10.0
    pool.expire()
    assert slow.shut and not quick.shut and not idle.shut and pool.expired == 1
    clock.now = 19.5
    pool.expire()
    assert idle.shut and not quick.shut and len(pool) == 1


def test_a_waiting_connection_whose_request_has_arrived_is_not_taken_for_idle():
    """On a loaded machine the handler thread may not have run since the request came: the
    bytes in the kernel show the connection is not idle."""
    clock = Clock()
    pool = ConnectionPool(2, request_timeout=10.0, clock=clock)
    real = FakeSocket('real', pending=b'GET / HTTP/1.1')
    silent = FakeSocket('silent')
    pool.admit(real)
    clock.now = 1.0
    pool.admit(silent)
    assert pool.admit(FakeSocket('flood')) and silent.shut and not real.shut


def test_the_lobby_holds_silent_connections_and_lets_out_those_that_send():
    clock = Clock()
    lobby = Lobby(2, timeout=10.0, clock=clock)
    pairs = [socket.socketpair() for _ in range(3)]
    try:
        lobby.admit(pairs[0][0], 'first')
        clock.now = 1.0
        lobby.admit(pairs[1][0], 'second')
        lobby.admit(pairs[2][0], 'third')  # full: the longest-waiting one is closed
        assert pairs[0][1].recv(16) == b'' and len(lobby) == 2 and lobby.closed == 1
        assert lobby.ready(0.0) == []
        pairs[2][1].sendall(b'GET')
        assert lobby.ready(5.0) == [(pairs[2][0], 'third')] and len(lobby) == 1
        clock.now = 11.0
        lobby.expire()  # `second` sent nothing for 10 s
        assert pairs[1][1].recv(16) == b'' and len(lobby) == 0
        assert pairs[2][0].recv(16) == b'GET'  # let out, not closed
    finally:
        lobby.close()
        for a, b in pairs:
            a.close()
            b.close()
