"""The tools' compiled record decoder against the codec's own (``protocol.ridelog``, the
reference the firmware encodes with): the same records for any records hypothesis makes,
and for a corrupted payload the same verdict — both refuse, or both give the same."""
import numpy as np
from hypothesis import given, settings, strategies as st

import hal
from protocol import ridelog as R
from tools.logs import record_decoder

code = st.integers(-32768, 32767)
near = st.integers(-40, 40)


@st.composite
def pages(draw):
    """Records as a ride gives them — slow channels, rails, held currents, jumps — encoded
    into one page: (payload, bits, records, offsets, k, revision, the records)."""
    revision = draw(st.sampled_from(hal.REVISIONS))
    offsets = tuple(draw(st.lists(st.integers(-3000, 3000), min_size=8, max_size=8)))
    k = tuple(draw(st.lists(st.integers(0, R.K_MAX), min_size=R.CHANNELS, max_size=R.CHANNELS)))
    n = draw(st.integers(1, 60))
    first = [draw(code) for _ in range(8)] + [draw(st.integers(0, 2000))]
    recs, rec = [], first
    for _ in range(n):
        step = [draw(st.one_of(near, st.just(0), code.map(lambda v: v // 4))) for _ in range(9)]
        vals = [max(-32768, min(32767, a + b)) for a, b in zip(rec[:8], step[:8])]
        ma = max(0, min(2000, rec[8] + step[8]))
        dac = hal.dac_code(ma) if draw(st.booleans()) else draw(st.integers(0, 4095))
        recs.append(vals + [ma, dac, draw(st.sampled_from([4, 4, 4, 7])), draw(st.sampled_from([0, 0, 0x201]))])
        rec = recs[-1]
    enc = R.Encoder(offsets, k, revision)
    enc.start(recs[0])
    kept = 1
    for r in recs[1:]:
        if not enc.add(r):
            break
        kept += 1
    return enc.payload, enc.bits, kept, offsets, k, revision, recs[:kept]


@settings(max_examples=100, deadline=None)
@given(pages())
def test_the_compiled_decoder_gives_the_references_records(page):
    payload, bits, count, offsets, k, revision, recs = page
    reference = R.decode_records(payload, bits, count, offsets, k, revision)
    fast = record_decoder.decode_records(payload, bits, count, offsets, k, revision)
    assert reference == recs
    assert fast.tolist() == reference


def verdict(decode, *args):
    try:
        return np.asarray(decode(*args)).tolist()
    except R.PageError:
        return "refused"


@settings(max_examples=100, deadline=None)
@given(pages(), st.data())
def test_on_a_corrupted_payload_both_decoders_agree(page, data):
    payload, bits, count, offsets, k, revision, _ = page
    flips = data.draw(st.lists(st.integers(0, max(0, bits - 1)), min_size=1, max_size=4))
    bad = bytearray(payload)
    for f in flips:
        bad[f >> 3] ^= 0x80 >> (f & 7)
    extra = data.draw(st.integers(-3, 3))            # a wrong record count, as a torn header gives
    n = max(1, count + extra)
    args = (bytes(bad), bits, n, offsets, k, revision)
    assert verdict(record_decoder.decode_records, *args) == verdict(R.decode_records, *args)
