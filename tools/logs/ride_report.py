"""``mrs logs report``: a logged ride scored like a bench ride — the ISO 2631-1 comfort
indices of ``tools.bench.metrics`` (Wk-weighted RMS, VDV, peak, crest factor) from the logged
saddle channel.

The saddle's vertical reading is specific force in g: less 1 g and times 9.80665 it is
the acceleration the bench scores. A log at less than the bench's 1 kHz is first
resampled to 1 kHz (polyphase, band-limited: it adds nothing above the log's Nyquist
frequency) so that the very same digital Wk filter weighs it; the peak is taken on the
logged samples themselves. A record with a sensor fault flagged is reported, not
dropped.
"""
from fractions import Fraction

import numpy as np
from scipy import signal

import hal
from tools.bench import metrics
from tools.errors import UserError

G = 9.80665
BENCH_HZ = 1000
MIN_S = 2.0                     # Wk's 0.4 Hz high-pass needs a few of its periods


def indices(rf):
    fs = 1e9 / (rf.period_ns * (rf.ticks[1] - rf.ticks[0])) if len(rf.ticks) > 1 else 0.0
    if len(rf.ticks) < 2 or rf.duration_s < MIN_S:
        raise UserError(f"ride {rf.ride}: {rf.duration_s:.2f} s logged, too short to score "
                        f"(at least {MIN_S:g} s)")
    a = (rf.g[:, hal.CH_SADDLE_Z] - 1.0) * G
    up = Fraction(BENCH_HZ / fs).limit_denominator(1000)
    fine = signal.resample_poly(a, up.numerator, up.denominator) if up != 1 else a
    out = metrics.saddle(fine, fs * up.numerator / up.denominator)
    out["peak_saddle_ms2"] = float(np.abs(a).max())
    # a sensor at its output's end of range holds the same code: the share of records
    # at the extreme codes each channel reached (a hard hit saturates a ±2 g sensor)
    rails = (rf.codes == rf.codes.max(axis=0)) | (rf.codes == rf.codes.min(axis=0))
    if (stroke := hal.BOARDS[rf.revision].stroke_channel) is not None:
        rails[:, stroke] = False                 # the potentiometer: an end of travel, not a rail
    out.update(ride=rf.ride, duration_s=rf.duration_s, rate_hz=fs, records=len(rf.ticks),
               fault_records=int(np.count_nonzero(rf.faults)),
               mean_coil_ma=float(rf.ma.mean()), board=f"rev{rf.revision}",
               at_rail={name: float(rails[:, ch].mean()) if rails[:, ch].sum() > 2 else 0.0
                        for ch, name in enumerate(hal.CHANNEL_NAMES)})
    return out
