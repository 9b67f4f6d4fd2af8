"""The preview strategy's delay line (seed §4.5) on synthetic sensor samples: a front hit
opens the rear's soft window exactly τ = wheelbase / speed ticks later, for every speed
and wheelbase the parameter table allows — the slowest included, where the ring of front
hits must be as long as the delay."""
from hypothesis import given, settings, strategies as st

from firmware.control.preview import HOLD_MS, Preview
from firmware.params import BY_NAME, Params
from firmware.sensing import G_MM, Signals

PERIOD_NS = 1_000_434
SKY_MA = 777            # far from soft_ma, to tell the windows apart


def preview(speed, wheelbase):
    p = Params()
    p.set("strategy", 8)
    p.set("speed", speed)
    p.set("wheelbase", wheelbase)
    p.set("soft_ma", 0)
    law = Preview(p, PERIOD_NS)
    law.sky.command = lambda s: SKY_MA
    return law


speeds = st.integers(BY_NAME["speed"].least, BY_NAME["speed"].max)
wheelbases = st.integers(BY_NAME["wheelbase"].min, BY_NAME["wheelbase"].max)


@settings(max_examples=40, deadline=None)
@given(speeds, wheelbases, st.integers(1, 5))
def test_the_soft_window_opens_tau_ticks_after_a_front_hit(speed, wheelbase, hit_ticks):
    law = preview(speed, wheelbase)
    tau = round(wheelbase * 1e9 / (speed * PERIOD_NS))
    assert abs(law.tau - tau) <= 1
    s, hit = Signals(), 3 * G_MM
    out = []
    for n in range(1, law.tau + hit_ticks + 2 * HOLD_MS):
        s.a_front = hit if n <= hit_ticks else 0
        out.append(law.command(s))
    soft = [n for n, ma in enumerate(out, start=1) if ma == 0]
    hold = HOLD_MS * 1_000_000 // PERIOD_NS            # whole ticks within the 60 ms
    assert soft[0] == 1 + law.tau
    assert soft == list(range(1 + law.tau, hit_ticks + law.tau + hold + 1))


def test_the_slowest_speed_on_the_longest_wheelbase_is_a_second_of_ticks():
    law = preview(BY_NAME["speed"].least, BY_NAME["wheelbase"].max)
    assert law.tau == 999 and len(law.ring) > law.tau


def test_the_votes_forget_an_old_speed_so_a_new_one_wins():
    """300 front-to-rear delays at 4 m/s, then 100 at 7: without the halving of full bins
    the old delay's 300 votes would outweigh the new one's 100 for ever."""
    law = preview(0, 1070)
    old, new = round(1.070 / 4.0 / 1.000434e-3), round(1.070 / 7.0 / 1.000434e-3)
    n = 0
    for delays in ([old] * 300, [new] * 100):
        for delay in delays:
            n += 1000                                   # onsets far apart: one pairing each
            law._estimate(n, 10 ** 6, 0)                # a front onset …
            law._estimate(n + 1, 0, 0)
            law._estimate(n + delay, 0, 10 ** 6)         # … and the rear one, ``delay`` later
            law._estimate(n + delay + 1, 0, 0)
        assert law.estimated and abs(law.tau - delays[0]) <= 1, (delays[0], law.tau)


def test_halving_keeps_each_bins_mean_delay():
    """Bins of odd counts halved: their delays must stay their mean (a sum halved apart
    from its count would make 3 votes at d weigh 1.5 d), and a bin emptied holds none."""
    law = preview(0, 1070)
    lo = law.min_delay
    law.votes[1], law.delays[1] = 3, 3 * lo                 # bin of lo, 3 votes
    law.votes[2], law.delays[2] = 1, lo + 2                 # its neighbour, 1 vote
    law.votes[10], law.delays[10] = 63, 63 * (lo + 18)      # the best, about to fill
    law.onsets[0] = 0
    law._vote(lo + 18)                                      # one more: 64 → all halved
    assert law.votes[1] == 1 and law.delays[1] == lo
    assert law.votes[2] == 0 and law.delays[2] == 0
    assert law.votes[10] == 32 and law.delays[10] == 32 * (lo + 18)
    assert law.tau == lo + 18
