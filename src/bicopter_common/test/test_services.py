"""``services.call``: a request whose answer is lost is sent again until the deadline."""

import time

import pytest

from bicopter_common import services


class Future:
    def __init__(self):
        self._result = None

    def done(self):
        return self._result is not None

    def result(self):
        return self._result


class LossyClient:
    """Answers request ``k`` with ``('ok', k)``, but loses the first ``lost`` answers."""

    def __init__(self, lost):
        self.lost = lost
        self.sent = []
        self.pending = []

    def call_async(self, request):
        future = Future()
        self.sent.append(request)
        if len(self.sent) > self.lost:
            future._result = ('ok', len(self.sent))
        self.pending.append(future)
        return future

    def remove_pending_request(self, future):
        self.pending.remove(future)


def wait_until(predicate, seconds):
    end = time.monotonic() + seconds
    while not predicate() and time.monotonic() < end:
        time.sleep(0.001)


def test_answered_request_is_sent_once():
    client = LossyClient(lost=0)
    assert services.call(client, 'req', wait_until, timeout=1.0) == ('ok', 1)
    assert client.sent == ['req']


class FakeClock:
    """``time.monotonic`` for ``services``: advances only when the caller waits (no real time,
    so the waits can be checked exactly on a loaded machine)."""

    def __init__(self, monkeypatch):
        self.now = 0.0
        self.waits = []
        monkeypatch.setattr(services.time, 'monotonic', lambda: self.now)

    def wait_until(self, predicate, seconds):
        self.waits.append(seconds)
        if not predicate():
            self.now += seconds


def test_lost_answers_are_resent_with_doubling_waits(monkeypatch):
    clock = FakeClock(monkeypatch)
    client = LossyClient(lost=2)
    assert services.call(client, 'req', clock.wait_until, timeout=5.0, first_wait=0.05) == \
        ('ok', 3)
    assert clock.waits == [0.05, 0.1, 0.2]  # the third is answered at once
    assert client.sent == ['req'] * 3
    assert len(client.pending) == 1  # the unanswered ones are forgotten


def test_gives_up_at_the_deadline(monkeypatch):
    clock = FakeClock(monkeypatch)
    client = LossyClient(lost=10**6)
    assert services.call(client, 'req', clock.wait_until, timeout=0.3, first_wait=0.05) is None
    assert clock.waits == pytest.approx([0.05, 0.1, 0.15])  # the last one up to the deadline
    assert clock.now == pytest.approx(0.3)
    assert client.pending == []
