"""Streaming MSP parser: bytes in any chunking in, whole frames out, every problem counted.

The parser never raises on input. It resynchronises on every byte: when a candidate frame turns
out bad (unknown direction, oversize length, wrong checksum) only its leading ``$`` is dropped and
the search restarts at the next byte, so a stray ``$`` (or a truncated header) before a frame does
not cost that frame once its bytes are in; a run of ``$`` is skipped in one step (a flood of them
costs a search, not a pass of the loop per byte). A frame that stops halfway is dropped when no
byte has arrived for ``timeout`` seconds (time is passed in, never read from a clock), and the
bytes behind its ``$`` are searched again.

Counters (:meth:`StreamParser.counts`): ``frames`` (good frames, error replies included),
``error_frames`` (``$M!``/``$X!``), ``bad_checksum``, ``oversize`` (length above
``max_payload``), ``bad_header`` (``$`` not followed by a valid ``M``/``X`` + direction),
``timeouts`` (partial frames dropped after silence), ``garbage_bytes`` (bytes that belonged to no
frame) and ``bytes`` (all bytes fed).
"""

import re

from .codec import DIRECTIONS, ERROR, JUMBO_SIZE, V1, V2, Frame, crc8_dvb_s2, xor_checksum

_DOLLAR = ord('$')
_M = ord('M')
_X = ord('X')
_NOT_DOLLAR = re.compile(rb'[^$]')

COUNTERS = ('frames', 'error_frames', 'bad_checksum', 'oversize', 'bad_header', 'timeouts',
            'garbage_bytes', 'bytes')


class StreamParser:
    """Incremental MSP v1/jumbo/v2 parser.

    ``max_payload``: largest payload accepted (bytes); longer length fields are treated as
    corruption. ``timeout``: seconds of silence after which a half-received frame is dropped;
    ``None`` disables it. ``accept_v2``: also parse ``$X`` frames.
    """

    def __init__(self, max_payload=1024, timeout=0.05, accept_v2=True):
        self.max_payload = int(max_payload)
        self.timeout = timeout
        self.accept_v2 = accept_v2
        self._buf = bytearray()
        self._last_rx = None
        self._n = dict.fromkeys(COUNTERS, 0)

    @property
    def pending(self):
        """Bytes held that may still become a frame."""
        return len(self._buf)

    def counts(self):
        """A copy of the event counters."""
        return dict(self._n)

    def reset(self):
        """Forget a half-received frame (after a reconnect); counters are kept."""
        self._buf.clear()
        self._last_rx = None

    def feed(self, data, now):
        """Add ``data`` received at time ``now`` (s); return the frames completed, in order."""
        frames = self.poll(now)
        if data:
            self._n['bytes'] += len(data)
            self._buf += data
            self._last_rx = now
            frames += self._scan()
        return frames

    def poll(self, now):
        """Apply the inter-byte timeout at ``now``; return frames found behind a dropped one."""
        frames = []
        if (self.timeout is not None and self._buf and self._last_rx is not None
                and now - self._last_rx > self.timeout):
            while self._buf:
                self._n['timeouts'] += 1
                self._n['garbage_bytes'] += 1
                del self._buf[0]
                frames += self._scan()
        return frames

    def _scan(self):
        buf = self._buf
        n = len(buf)
        cnt = self._n
        frames = []
        i = 0
        while i < n:
            j = buf.find(b'$', i)
            if j < 0:
                cnt['garbage_bytes'] += n - i
                i = n
                break
            cnt['garbage_bytes'] += j - i
            i = j
            if i + 1 < n and buf[i + 1] == _DOLLAR:
                # every '$' of a run but its last is a bad header; the last is the candidate
                other = _NOT_DOLLAR.search(buf, i + 1)
                last = (other.start() if other else n) - 1
                cnt['bad_header'] += last - i
                cnt['garbage_bytes'] += last - i
                i = last
            if n - i < 3:
                if n - i == 2 and buf[i + 1] not in (_M, _X):
                    cnt['bad_header'] += 1
                    cnt['garbage_bytes'] += 1
                    i += 1
                    continue
                break
            proto = buf[i + 1]
            direction = buf[i + 2]
            if direction not in DIRECTIONS or not (
                    proto == _M or (proto == _X and self.accept_v2)):
                cnt['bad_header'] += 1
                cnt['garbage_bytes'] += 1
                i += 1
                continue
            if proto == _M:
                if n - i < 5:
                    break
                size = buf[i + 3]
                cmd = buf[i + 4]
                head = 5
                if size == JUMBO_SIZE:
                    if n - i < 7:
                        break
                    size = buf[i + 5] | (buf[i + 6] << 8)
                    head = 7
            else:
                if n - i < 8:
                    break
                cmd = buf[i + 4] | (buf[i + 5] << 8)
                size = buf[i + 6] | (buf[i + 7] << 8)
                head = 8
            if size > self.max_payload:
                cnt['oversize'] += 1
                cnt['garbage_bytes'] += 1
                i += 1
                continue
            end = i + head + size
            if end >= n:
                break
            if proto == _M:
                ok = xor_checksum(buf[i + 3:end]) == buf[end]
            else:
                ok = crc8_dvb_s2(buf[i + 3:end]) == buf[end]
            if not ok:
                cnt['bad_checksum'] += 1
                cnt['garbage_bytes'] += 1
                i += 1
                continue
            frames.append(Frame(V1 if proto == _M else V2, direction, cmd,
                                bytes(buf[i + head:end]),
                                buf[i + 3] if proto == _X else 0))
            cnt['frames'] += 1
            if direction == ERROR:
                cnt['error_frames'] += 1
            i = end + 1
        if i:
            del buf[:i]
        return frames


def decode_one(data):
    """Decode ``data`` that holds exactly one frame; raise ``ValueError`` otherwise.

    For tests and offline tools; a link is read by a :class:`StreamParser` of its own.
    """
    p = StreamParser(max_payload=0xFFFF)
    frames = p.feed(bytes(data), 0.0)
    if len(frames) != 1 or p.pending:
        raise ValueError(f'not exactly one MSP frame: {len(frames)} decoded, '
                         f'{p.pending} bytes left, events {p.counts()}')
    return frames[0]
