"""A service call that survives a lost first response.

A client that has just matched a server (``service_is_ready()`` true) can still lose the
server's first answer: Fast DDS matches the server's response writer to the new client's reader
on its own schedule, and on a loaded machine the answer can be sent before that match exists.
The request is then served but the caller waits forever. ``call`` re-sends a request that gets
no answer, with doubling waits, until its deadline. Only for requests that are safe to repeat:
the parameter services are (setting the same values twice leaves the same state).
"""

import time

FIRST_WAIT_S = 0.5


def call(client, request, wait_until, timeout, first_wait=FIRST_WAIT_S):
    """Send ``request`` on ``client`` until answered; the response, or None after ``timeout`` s.

    ``wait_until(predicate, seconds)`` spins the caller's executor until ``predicate()`` is true
    or ``seconds`` pass (its return value is not used). The client must be ready.
    """
    deadline = time.monotonic() + timeout
    wait = first_wait
    while True:
        future = client.call_async(request)
        left = deadline - time.monotonic()
        wait_until(future.done, max(0.0, min(wait, left)))
        if future.done():
            return future.result()
        client.remove_pending_request(future)
        if time.monotonic() >= deadline:
            return None
        wait *= 2
