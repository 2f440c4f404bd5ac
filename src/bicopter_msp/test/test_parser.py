"""The streaming parser: resync, timeouts, counted events; a fuzz test over noise and chunking."""

from hypothesis import given, settings, strategies as st

from bicopter_msp.codec import ERROR, FROM_BOARD, TO_BOARD, encode_v1, encode_v2
from bicopter_msp.parser import StreamParser

ATT = encode_v1(108, bytes.fromhex('0a00fbff5a00'), FROM_BOARD)


def test_byte_by_byte():
    p = StreamParser()
    out = []
    for b in ATT:
        out += p.feed(bytes((b,)), 0.0)
    assert len(out) == 1 and out[0].cmd == 108
    assert p.pending == 0


def test_stray_dollar_does_not_lose_the_next_frame():
    p = StreamParser()
    assert [f.cmd for f in p.feed(b'$' + ATT, 0.0)] == [108]
    assert p.counts()['bad_header'] == 1


def test_truncated_header_then_frame_recovers_when_bytes_are_in():
    # "$M<" + size 10 claims the next frame's bytes; its checksum fails, the search restarts
    p = StreamParser()
    frames = p.feed(b'$M<\x0a' + ATT + ATT, 0.0)
    assert [f.cmd for f in frames] == [108, 108]
    assert p.counts()['bad_checksum'] == 1


def test_bad_checksum_is_counted_not_raised():
    p = StreamParser()
    bad = ATT[:-1] + bytes((ATT[-1] ^ 1,))
    assert p.feed(bad + ATT, 0.0)[0].cmd == 108
    assert p.counts()['bad_checksum'] == 1
    assert p.counts()['frames'] == 1


def test_oversize_length_is_counted():
    p = StreamParser(max_payload=64)
    frames = p.feed(b'$M>\x80\x01' + ATT, 0.0)
    assert [f.cmd for f in frames] == [108]
    assert p.counts()['oversize'] == 1


def test_error_frames_are_surfaced_and_counted():
    p = StreamParser()
    frames = p.feed(encode_v1(1, b'', ERROR) + ATT, 0.0)
    assert frames[0].is_error and frames[0].cmd == 1
    assert p.counts()['error_frames'] == 1


def test_half_frame_times_out_after_silence():
    p = StreamParser(timeout=0.05)
    assert p.feed(ATT[:7], 0.0) == []
    assert p.pending == 7
    assert p.poll(0.01) == []
    assert p.pending == 7
    p.poll(0.2)
    assert p.pending == 0
    assert p.counts()['timeouts'] >= 1
    # the next complete frame is intact
    assert [f.cmd for f in p.feed(ATT, 0.3)] == [108]


def test_truncated_frame_then_silence_then_frame():
    p = StreamParser(timeout=0.05)
    p.feed(b'$M>\x30\x66abc', 0.0)  # claims 48 bytes, stops
    assert [f.cmd for f in p.feed(ATT, 1.0)] == [108]


def test_v2_and_v1_mixed():
    p = StreamParser()
    data = encode_v2(0x3001, b'abc', FROM_BOARD) + ATT + encode_v2(100)
    assert [(f.version, f.cmd) for f in p.feed(data, 0.0)] == [(2, 0x3001), (1, 108), (2, 100)]


def test_v2_can_be_disabled():
    p = StreamParser(accept_v2=False)
    assert [f.cmd for f in p.feed(encode_v2(100) + ATT, 0.0)] == [108]


# --- property: valid frames embedded in noise, any chunking, are all recovered -------------

_noise_byte = st.one_of(st.integers(0, 255), st.sampled_from(b'$MX<>!'))


def _clean(noise):
    """Noise that holds no frame start of its own (no ``$M``/``$X``): a false frame made of
    noise could legitimately swallow a real one; stray ``$``, ``M``, ``<`` are kept."""
    out = bytearray()
    for b in noise:
        if out and out[-1] == ord('$') and b in b'MX':
            continue
        out.append(b)
    return bytes(out)


_frame = st.builds(
    lambda v, d, cmd, payload: (encode_v1(cmd % 256, payload, d) if v == 1
                                else encode_v2(cmd, payload, d)),
    st.sampled_from((1, 2)), st.sampled_from((TO_BOARD, FROM_BOARD, ERROR)),
    st.integers(0, 0xFFFF), st.binary(max_size=300))


@settings(max_examples=150, deadline=None)
@given(st.lists(st.tuples(st.lists(_noise_byte, max_size=40), _frame), min_size=1, max_size=12),
       st.lists(_noise_byte, max_size=40), st.randoms(use_true_random=False))
def test_fuzz_frames_in_noise_with_random_chunking(parts, tail, rnd):
    stream = bytearray()
    expected = []
    for noise, frame in parts:
        noise = _clean(bytes(noise))
        stream += noise
        stream += frame
        expected.append(frame)
    stream += _clean(bytes(tail))
    p = StreamParser(max_payload=0xFFFF, timeout=0.05)
    got = []
    i = 0
    t = 0.0
    while i < len(stream):
        n = rnd.randint(1, 64)
        got += p.feed(bytes(stream[i:i + n]), t)
        i += n
        t += 0.001
    got += p.poll(t + 1.0)  # silence flushes a dangling partial frame
    encoded = [f.encode() for f in got]
    # every embedded frame comes out, in order (noise may add frames of its own only if it
    # contains one, which _clean prevents, so the match is exact)
    assert encoded == expected
    c = p.counts()
    assert c['frames'] == len(expected)
    assert c['bytes'] == len(stream)


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(_frame, st.integers(1, 300), _frame), min_size=1, max_size=6))
def test_fuzz_truncated_frames_followed_by_silence(parts):
    """A frame that stops halfway, then silence longer than the timeout, never costs the next."""
    p = StreamParser(max_payload=0xFFFF, timeout=0.05)
    got = []
    expected = []
    t = 0.0
    for broken, cut, frame in parts:
        got += p.feed(broken[:min(cut, len(broken) - 1)], t)
        t += 0.2
        got += p.feed(frame, t)
        expected.append(frame)
        t += 0.001
    got += p.poll(t + 1.0)
    assert [f.encode() for f in got] == expected


def test_a_corrupt_length_does_not_hold_the_frames_behind_it_when_bounded():
    """With the bound at the largest reply awaited (30 bytes here), a length byte corrupted to
    200 is dropped at once; with a loose bound the next frames wait for 200 bytes or the
    inter-byte timeout."""
    from bicopter_msp import payloads as m
    good = m.reply(m.Attitude(1, 2, 3)) * 3
    corrupt = b'$M>\xc8\x6c\x01\x02'  # ATTITUDE with its length byte hit
    tight = StreamParser(max_payload=30, timeout=0.05)
    assert len(tight.feed(corrupt + good, 0.0)) == 3 and tight.counts()['oversize'] == 1
    loose = StreamParser(max_payload=1024, timeout=0.05)
    assert loose.feed(corrupt + good, 0.0) == []
    assert len(loose.poll(0.1)) == 3  # only after the timeout


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 3000), st.integers(1, 700), st.sampled_from((b'', b'$', b'$M', b'$X<')))
def test_a_run_of_dollars_is_one_bad_header_each_and_costs_no_frame(run, chunk, cut):
    """However it is cut, a run of ``$`` counts a bad header per ``$`` (its last may start the
    frame behind it) and the frames before and after it come out."""
    stream = ATT + b'$' * run + cut + ATT
    p = StreamParser()
    got = []
    for i in range(0, len(stream), chunk):
        got += p.feed(stream[i:i + chunk], 0.0)
    assert [f.cmd for f in got] == [108, 108]
    assert p.counts()['bad_header'] + p.counts()['bad_checksum'] + p.counts()['oversize'] >= run
    assert p.counts()['garbage_bytes'] == run + len(cut)
