"""The serial link in its own thread: open by URL, read, write, reconnect with backoff.

pyserial's ``serial_for_url`` takes a device path (``/dev/ttyUSB0``, a pty symlink),
``socket://127.0.0.1:5761`` (flight-controller simulators) or ``rfc2217://host:port``. The
thread owns the port: it opens it (retrying with exponential backoff from ``backoff_min`` to
``backoff_max`` seconds while the device is absent), waits up to ``read_timeout`` for input,
reads everything waiting (up to :data:`MAX_READ` bytes a pass), feeds the parser, calls the
session's ``tick`` every pass (and once per reopen attempt while the port is closed, so the
session still answers its callers), and writes what the session sends. A read or
write error (device unplugged, pty closed, socket dropped) closes the port and goes back to
opening it. Nothing here blocks the caller's thread, and nothing raises into it.

No ROS here: the bridge node and the tests drive it with plain callbacks.
"""

import select
import threading
import time

import serial

from bicopter_msp.parser import StreamParser

from .realtime import make_realtime

CLOSED = 'closed'
OPENING = 'opening'
OPEN = 'open'

#: Most bytes read in one pass. A serial line brings at most baud/10 bytes/s, but a TCP link can
#: bring megabytes at once (a flood held in the kernel's buffers): read in big chunks, so that
#: clean traffic behind a flood arrives within a fraction of a second; small enough that one
#: chunk's parsing does not delay the RC keep-alive.
MAX_READ = 16384


class SerialLink:
    """A reconnecting serial port running ``session`` on its own thread.

    ``session`` provides ``on_connect(now)``, ``on_disconnect(now)``, ``on_frames(frames, now)``
    and ``tick(now)``; it writes with the ``send`` function this link passes to it
    (:meth:`send`). ``on_bytes(data, now)`` (optional) sees every chunk as read.
    ``silence_reopen``: seconds without any byte while open after which the port is reopened
    (0 = never), for USB adapters that hang. ``rt_priority`` > 0 asks for the thread to run at
    that ``SCHED_FIFO`` priority (:mod:`.realtime`); :attr:`scheduling` then says whether it
    does, and ``on_scheduling(applied, text)`` (optional) hears it once, from the thread.
    """

    def __init__(self, url, session=None, baud=115200, read_timeout=0.005, write_timeout=0.5,
                 backoff_min=0.05, backoff_max=0.5, parser=None, on_bytes=None,
                 silence_reopen=0.0, rt_priority=0, on_scheduling=None, clock=time.monotonic):
        self.url = url
        self.session = session
        self.baud = int(baud)
        self.read_timeout = read_timeout
        self.write_timeout = write_timeout
        self.backoff_min = backoff_min
        self.backoff_max = backoff_max
        self.parser = parser or StreamParser()
        self.on_bytes = on_bytes
        self.silence_reopen = silence_reopen
        self.rt_priority = rt_priority
        self.on_scheduling = on_scheduling
        self.scheduling = 'normal (rt_priority 0)'
        self.clock = clock
        self.state = CLOSED
        self.last_error = ''
        self.n = {'opens': 0, 'open_failures': 0, 'disconnects': 0, 'bytes_in': 0,
                  'bytes_out': 0, 'write_errors': 0, 'silence_reopens': 0, 'session_errors': 0}
        self.last_session_error = ''
        self.connected_since = None
        self.last_disconnect = None
        self.last_reconnect_s = None
        self._port = None
        self._fd = None
        self._out = bytearray()
        self._out_lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = None

    def start(self):
        """Start the I/O thread (idempotent)."""
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name=f'msp-link {self.url}',
                                            daemon=True)
            self._thread.start()

    def stop(self, timeout=2.0):
        """Stop the thread and close the port."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout)
            self._thread = None

    def send(self, data):
        """Queue bytes for the port (any thread); written on the I/O thread's next pass."""
        with self._out_lock:
            self._out += data

    # --- the thread ----------------------------------------------------------------------
    def _run(self):
        if self.rt_priority > 0:
            applied, self.scheduling = make_realtime(self.rt_priority)
            if self.on_scheduling is not None:
                self._call(self.on_scheduling, applied, self.scheduling)
        backoff = self.backoff_min
        while not self._stop.is_set():
            if self._port is None:
                if self._open():
                    backoff = self.backoff_min
                else:
                    if self.session is not None:
                        self._call(self.session.tick, self.clock())
                    self._stop.wait(backoff)
                    backoff = min(backoff * 2.0, self.backoff_max)
                    continue
            try:
                self._pass()
            except (serial.SerialException, OSError, ValueError, TypeError) as exc:
                # TypeError/ValueError: pyserial on a fd closed under it
                self._close(f'{type(exc).__name__}: {exc}')
        if self._port is not None:
            self._close('stopped')

    def _open(self):
        self.state = OPENING
        try:
            port = serial.serial_for_url(self.url, baudrate=self.baud, timeout=0,
                                         write_timeout=self.write_timeout)
            self._fd = _fileno(port)
            if self._fd is None:
                port.timeout = self.read_timeout  # pyserial waits for the first byte itself
        except (serial.SerialException, OSError, ValueError) as exc:
            self.n['open_failures'] += 1
            self.last_error = f'open {self.url}: {exc}'
            self.state = CLOSED
            return False
        try:
            port.reset_input_buffer()  # replies to a previous session's requests
        except (serial.SerialException, OSError, AttributeError):
            pass
        now = self.clock()
        self._port = port
        self.state = OPEN
        self.n['opens'] += 1
        if self.last_disconnect is not None:
            self.last_reconnect_s = now - self.last_disconnect
        self.connected_since = now
        self._last_rx = now
        self.parser.reset()
        with self._out_lock:
            self._out.clear()
        if self.session is not None:
            self._call(self.session.on_connect, now)
        return True

    def _close(self, reason):
        now = self.clock()
        port, self._port, self._fd = self._port, None, None
        try:
            port.close()
        except (serial.SerialException, OSError, ValueError, TypeError):
            pass
        self.state = CLOSED
        self.last_error = reason
        if reason != 'stopped':
            self.n['disconnects'] += 1
            self.last_disconnect = now
        self.connected_since = None
        if self.session is not None:
            self._call(self.session.on_disconnect, now)

    def _flush(self):
        with self._out_lock:
            if not self._out:
                return
            data = bytes(self._out)
            self._out.clear()
        try:
            self._port.write(data)
        except serial.SerialTimeoutException:
            self.n['write_errors'] += 1
            return
        self.n['bytes_out'] += len(data)

    def _call(self, fn, *args):
        """Run a session callback; its own bugs are counted, never the port's problem."""
        try:
            fn(*args)
        except (serial.SerialException, OSError):
            raise
        except Exception as exc:  # noqa: BLE001 - the I/O thread must outlive a callback bug
            self.n['session_errors'] += 1
            self.last_session_error = f'{type(exc).__name__}: {exc}'

    def _pass(self):
        now = self.clock()
        if self.session is not None:
            self._call(self.session.tick, now)
        self._flush()
        data = self._read(self._port)
        now = self.clock()
        if data:
            self._last_rx = now
            self.n['bytes_in'] += len(data)
            if self.on_bytes is not None:
                self._call(self.on_bytes, data, now)
            frames = self.parser.feed(data, now)
        else:
            frames = self.parser.poll(now)
            if self.silence_reopen and now - self._last_rx > self.silence_reopen:
                self.n['silence_reopens'] += 1
                self._close(f'no byte for {self.silence_reopen:.1f} s')
                return
        if frames and self.session is not None:
            self._call(self.session.on_frames, frames, now)

    def _read(self, port):
        """The bytes waiting on ``port``, up to :data:`MAX_READ`, after waiting up to
        ``read_timeout`` for the first.

        A port with a file descriptor (a device, a pty, ``socket://``) is read without blocking
        once ``select`` says it has input: pyserial's ``in_waiting`` on a socket is only 0 or 1,
        so reading that many took one byte a pass (≈ 80 kB/s). Other ports (``rfc2217://``)
        block in pyserial for the first byte and give what their ``in_waiting`` counts.
        """
        if self._fd is None:
            waiting = port.in_waiting
            return port.read(min(waiting, MAX_READ) if waiting else 1)
        if not select.select([self._fd], [], [], self.read_timeout)[0]:
            return b''
        return port.read(MAX_READ)


def _fileno(port):
    """The port's file descriptor for ``select``, or None where it has none."""
    try:
        return port.fileno()
    except (AttributeError, OSError, ValueError):  # io.UnsupportedOperation is both
        return None
