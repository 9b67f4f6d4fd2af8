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
