"""SMP's serial transport and header against independent references: the ``smp``
package (the codec smpclient and smpmgr are built on) encodes and decodes what the
board's codec decodes and encodes, byte for byte where the two cut lines alike; the
CRC-16/XMODEM catalogue check value; and the two protocols on one line are never taken
for each other, however the line mangles them."""
import random

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from protocol import commands as C
from protocol import smp
from protocol.frame import Decoder, Frame, encode
from protocol.shared_line import SharedLine

smp_packet = pytest.importorskip("smp.packet", reason="the [smp] extra is not installed")
from smp import header as smp_header  # noqa: E402


def test_the_image_header_the_first_chunk_is_checked_against_is_mcuboots():
    from protocol import mcuboot, smp_image
    assert (smp_image.IMAGE_MAGIC, smp_image.IMAGE_HEADER) == (mcuboot.IMAGE_MAGIC, mcuboot.HEADER.size)


def test_crc16_xmodem_check_value():
    assert smp.crc16_xmodem(b"123456789") == 0x31C3       # CRC-16/XMODEM's catalogue check


@given(st.binary(min_size=0, max_size=2000), st.integers(min_value=8, max_value=512))
def test_the_board_decodes_what_smp_encodes_at_any_line_length(data, line_length):
    lines = list(smp_packet.encode(data, line_length=line_length))
    assert all(len(line) <= line_length for line in lines)
    packets = smp.Packets(limit=4096)
    out = [packets.feed(line) for line in lines]
    assert out[-1] == data and all(o is None for o in out[:-1])
    assert packets.dropped_total == 0


@given(st.binary(min_size=0, max_size=2000), st.integers(min_value=8, max_value=512))
def test_smp_decodes_what_the_board_encodes(data, line):
    lines = smp.lines(data, line)
    assert all(len(x) <= line for x in lines)
    decoder = smp_packet.decode()
    next(decoder)
    for x in lines[:-1]:
        decoder.send(x)
    with pytest.raises(StopIteration) as done:
        decoder.send(lines[-1])
    assert done.value.value == data
    # cut alike (smp fits (n - 4) // 4 * 4 characters a line, the board (n - 3) // 4 * 4)
    if (line - 3) // 4 == (line - 4) // 4:
        assert lines == list(smp_packet.encode(data, line_length=line))


@given(st.sampled_from([0, 1, 2, 3]), st.sampled_from([0, 1]), st.integers(0, 0xFFFF),
       st.sampled_from([0, 1, 64, 300]), st.integers(0, 255), st.integers(0, 5))
def test_header_bytes_are_smps(op, version, length, group, seq, command):
    ours = smp.Header(op, version, 0, length, group, seq, command)
    theirs = smp_header.Header(smp_header.OP(op), smp_header.Version(version), smp_header.Flag(0),
                               length, group, seq, command)
    assert ours.pack() == bytes(theirs)
    assert smp.Header.unpack(bytes(theirs)) == ours


def test_a_request_smpclient_builds_parses_to_its_fields():
    from smpclient.requests.image_management import ImageUploadWrite
    request = ImageUploadWrite(off=0, data=b"\x3d\xb8\xf3\x96" + bytes(60), image=0, len=4096,
                               sha=bytes(range(32)), upgrade=False)
    packet = smp.parse(request.BYTES)
    assert packet.header.group == 1 and packet.header.command == 1 and packet.header.op == smp.WRITE
    assert packet.body["off"] == 0 and packet.body["len"] == 4096 and packet.body["sha"] == bytes(range(32))


def test_bad_lines_are_dropped_and_counted():
    data = smp.packet(smp.READ, 0, 6, {})
    line = smp.lines(data)[0]
    packets = smp.Packets(limit=1024)
    assert packets.feed(line[:-6] + b"A" + line[-5:]) is None           # a character changed
    assert packets.feed(line[:len(line) - 3] + b"\n") is None           # a truncated line
    assert packets.feed(b"\x04\x14" + line[2:]) is None                 # a continuation, no start
    assert packets.dropped["crc"] + packets.dropped["base64"] == 2 and packets.dropped["orphan"] == 1
    assert packets.feed(line) == data
    big = smp.lines(bytes(2000))
    assert [packets.feed(x) for x in big][-1] is None and packets.dropped["oversized"] == 1


# --- the two protocols on one line ------------------------------------------------------

requests = st.builds(lambda seq, cmd, payload: encode(Frame(seq, cmd, 0, 0, payload)),
                     st.integers(0, 255), st.sampled_from([int(c) for c in C.Cmd]),
                     st.binary(max_size=300))
smp_packets = st.builds(lambda body, seq, line: (smp.packet(smp.WRITE, 0, 0, {"d": body}, seq), line),
                        st.text(max_size=300), st.integers(0, 255), st.integers(16, 128))


def split(stream):
    """What the board takes out of ``stream``: (frames' bytes, SMP packets' bytes)."""
    line, decoder, packets = SharedLine(), Decoder(), smp.Packets(limit=1024)
    frames, found = [], []
    for i in range(0, len(stream), 61):                 # in UART-sized reads
        data, lines = line.feed(stream[i:i + 61])
        frames += [encode(f) for f in decoder.feed(data)]
        found += [p for p in (packets.feed(x) for x in lines) if p is not None]
    return frames, found


@settings(max_examples=150, deadline=None)
@given(st.lists(st.one_of(requests, smp_packets), min_size=1, max_size=12))
def test_frames_and_smp_lines_on_one_line_are_each_found_as_what_they_are(units):
    stream = b"".join(u if isinstance(u, bytes) else b"".join(smp.lines(*u)) for u in units)
    frames, found = split(stream)
    assert frames == [u for u in units if isinstance(u, bytes)]
    assert found == [u[0] for u in units if not isinstance(u, bytes)]


@settings(max_examples=150, deadline=None)
@given(st.lists(st.one_of(requests, smp_packets), min_size=1, max_size=12), st.integers(0, 2**32),
       st.sampled_from(["drop", "corrupt", "insert", "all"]))
def test_under_line_impairments_neither_is_taken_for_the_other(units, seed, impairment):
    """Bytes dropped, flipped or inserted (the wire's impairments): what is found is
    always a unit that was sent as that protocol — never a frame made of SMP bytes nor
    an SMP packet made of a frame's."""
    rng = random.Random(seed)
    wire = [u if isinstance(u, bytes) else b"".join(smp.lines(*u)) for u in units]
    stream = bytearray(b"".join(wire))
    first = len(stream)
    for _ in range(rng.randint(1, 6)):
        at = rng.randrange(len(stream))
        first = min(first, at)
        kind = impairment if impairment != "all" else rng.choice(["drop", "corrupt", "insert"])
        if kind == "drop":
            del stream[at]
        elif kind == "corrupt":
            stream[at] ^= 1 << rng.randrange(8)
        else:
            stream.insert(at, rng.randrange(256))
    frames, found = split(bytes(stream))
    sent_frames = {u for u in units if isinstance(u, bytes)}
    sent_smp = {u[0] for u in units if not isinstance(u, bytes)}
    assert set(frames) <= sent_frames and set(found) <= sent_smp
    whole, end = [], 0                      # the units wholly before the first impairment: all found
    for u, w in zip(units, wire):
        end += len(w)
        if end <= first:
            whole.append(u)
    assert frames[:sum(isinstance(u, bytes) for u in whole)] == [u for u in whole if isinstance(u, bytes)]
    assert found[:sum(not isinstance(u, bytes) for u in whole)] == [u[0] for u in whole if not isinstance(u, bytes)]


def test_a_noise_byte_that_opens_a_frame_leaves_smp_deaf_for_one_frame_length_at_most():
    from protocol.frame import MAX_ENCODED
    data = smp.packet(smp.READ, 0, 6, {})
    stream = b"\x02" + b"".join(smp.lines(data)) * (MAX_ENCODED // 20 + 2)
    _, found = split(stream)
    assert found and len(found) >= (MAX_ENCODED // 20 + 2) - MAX_ENCODED // len(smp.lines(data)[0]) - 1
