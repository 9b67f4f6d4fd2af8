"""The whole-bike strategy (firmware/control/whole_bike.py) against its float law on a
rev-2 trace, its dead zone, its integer widths with every gain at its maximum or its
minimum, in the menu, and on the bench against the observer.

Quantization bound: the estimator's (tests/firmware/test_estimator.py: x within
lever·2 µm + 0.2 % of its peak, v within 1 % + 4 mm/s), and for the two leaky-integrated
rates, which integrate the same integer accelerations as their float reference, 0.1 % of
the peak + 1 mm/s (dt in 2^−19 s is 0.06 % off; the state's rounding); every sign
combination of the four, ± 1 mA.
"""
import itertools

import numpy as np
from hypothesis import given, settings, strategies as st

import float_reference as ref
import hal
from emulator.board import EmulatedBoard
from firmware import control, fixed
from firmware.app import main as firmware
from firmware.control.whole_bike import WholeBike
from firmware.params import BY_NAME, STRATEGIES, TABLE, Params
from firmware.sensing import Signals
from test_estimator import LEVER, estimate_bounds, law_ride, traces  # noqa: F401  (the module's traces fixture)
from tools.bench import recording, scenarios

UP, DOWN, OK, BACK = hal.BTN_UP, hal.BTN_DOWN, hal.BTN_OK, hal.BTN_BACK
SIGNALS = ("a_saddle", "a_rear", "a_bars", "a_front_raw", "v_saddle", "v_rel", "stroke_um")


def ride(rev, offs, codes, p):
    return law_ride(rev, offs, codes, "whole-bike", p, SIGNALS)


def test_on_rev2_whole_bike_is_its_float_law_within_the_bound(traces):
    rev, offs, codes, _, _ = traces[2]
    p = Params()
    sig, got = ride(rev, offs, codes, p)
    e = ref.estimator(sig, leverage=LEVER, blend=p["est_blend"])
    pitch, fork = ref.leaky(sig["a_bars"] - sig["a_saddle"]), ref.leaky(sig["a_front_raw"] - sig["a_bars"])
    bx, vs = estimate_bounds(e)
    bp, bf = (0.001 * np.abs(r).max() + 1 for r in (pitch, fork))
    outs = [ref.whole_bike_law(dict(e, x=e["x"] + sx * bx, v=v, v_wheel=sig["v_saddle"] - v), sig["v_saddle"],
                               pitch + sp * bp, fork + sf * bf, p.values)
            for sx, v, sp, sf in itertools.product((-1, 0, 1), vs, (-1, 0, 1), (-1, 0, 1))]
    lo, hi = np.min(outs, axis=0), np.max(outs, axis=0)
    assert not ((got < lo - 1) | (got > hi + 1)).any()
    assert np.count_nonzero(got > p["soft_ma"]) > 200            # the law works on this ride


def test_the_dead_zone_takes_the_small_commands_away(traces):
    """With the dead zone at 0 the law is clipped linear; the default's dead zone leaves
    soft every tick whose linear command was within it, and lowers the rest by it (the
    same ride: both laws see the same signals)."""
    rev, offs, codes, _, _ = traces[2]
    p = Params()
    _, with_dead = ride(rev, offs, codes, p)
    p.set("wb_dead_ma", 0)
    _, linear = ride(rev, offs, codes, p)
    soft, firm, dead = p["soft_ma"], p["firm_ma"], BY_NAME["wb_dead_ma"].default
    assert np.array_equal(with_dead == soft, linear - soft <= dead)
    on = (linear - soft > dead) & (linear < firm)
    assert on.sum() > 100 and np.array_equal(with_dead[on], linear[on] - dead)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(st.integers(-10_000, 66_000), st.integers(-170_000, 170_000),
                          st.integers(-200_000, 200_000), st.integers(-4096, 4096),
                          st.integers(-8192, 8192), st.integers(-200_000, 200_000),
                          st.integers(-200_000, 200_000)), min_size=2, max_size=40),
       st.sampled_from((100, 1000, 2000)), st.booleans(), st.booleans())
def test_whole_bike_fits_int32_at_every_bound(samples, tick_hz, rev2, high):
    """Checking mode raises WidthError on any intermediate past int32."""
    p = Params()
    for name in ("wb_k_x", "wb_k_v", "wb_k_s", "wb_k_w", "wb_k_p", "wb_k_f"):
        p.set(name, BY_NAME[name].max if high else BY_NAME[name].min)
    p.set("leverage", BY_NAME["leverage"].max)
    p.set("firm_ma", 2000)
    p.set("wb_dead_ma", 0)
    law = control.make("whole-bike", p, 1_000_000_000 // tick_hz)
    was = fixed.checking(True)
    try:
        for stroke, a_s, a_r, v_s, v_rel, a_b, a_f in samples:
            s = Signals()
            s.a_saddle, s.a_rear, s.v_saddle, s.v_rel, s.a_bars, s.a_front_raw = a_s, a_r, v_s, v_rel, a_b, a_f
            s.stroke_um = stroke if rev2 else None
            assert p["soft_ma"] <= law.command(s) <= 2000
    finally:
        fixed.checking(was)


def test_a_rider_picks_whole_bike_and_steps_its_extension_gain_in_the_menu(tmp_path):
    """From the panel: the strategy by name, the tick running it, and wb_k_x shown and
    stepped in its 10 µA/mm (the LCD's integers, with the scale)."""
    b = EmulatedBoard(tmp_path, seed=3, revision=2)
    b.boot(firmware)
    app = b.main_loop.__self__
    menu = app.panel.menu
    menu.key(OK, 0, 0)
    menu.key(OK, 0, 0)                                   # Strategy
    for _ in range(STRATEGIES.index("skyhook") + 1):    # up past the first, round to the last
        menu.key(UP, 0, 0)
    assert menu.render(0) == ("Strategy", " whole-bike")
    menu.key(OK, 0, 0)
    b.run(0.05)
    assert app.strategy_name == "whole-bike" and isinstance(app.strategy, WholeBike)
    menu.key(BACK, 0, 0)
    menu.key(DOWN, 0, 0)                                 # Parameters
    menu.key(OK, 0, 0)
    for _ in range(TABLE.index(BY_NAME["wb_k_x"])):
        menu.key(DOWN, 0, 0)
    assert menu.render(0) == ("wb_k_x", "-41350 uA/mm")
    menu.key(OK, 0, 0)
    menu.key(UP, 0, 0)
    assert menu.render(0) == ("wb_k_x?", "-41340 uA/mm")
    menu.key(OK, 0, 0)
    b.run(0.05)
    assert app.params["wb_k_x"] == -4134 and app.strategy.k[0] == -4134       # the tick's law took it


def ridden(road, strategy):
    sc = scenarios.SCENARIOS[road]
    block = recording.user_block(1, strategy, revision=2)
    return recording.ride(sc, strategy, 1, sc.duration_s, block, revision=2).indices()


def test_on_the_bench_whole_bike_rides_smoother_than_the_observer():
    """Rev 2, the bench's board: on iso-d-5 below the observer's Wk RMS (by 3.0 % of it
    when measured) and passive-soft's; on the root garden, no more bottom-outs than either."""
    wk = {s: ridden("iso-d-5", s)["wk_rms_saddle_ms2"] for s in ("passive-soft", "observer", "whole-bike")}
    assert wk["whole-bike"] < 0.985 * wk["observer"] < wk["passive-soft"]
    bottoms = {s: ridden("root-garden", s)["bottom_outs"] for s in ("passive-soft", "observer", "whole-bike")}
    assert bottoms["whole-bike"] <= min(bottoms["observer"], bottoms["passive-soft"])
