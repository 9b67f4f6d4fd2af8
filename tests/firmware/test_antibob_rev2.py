"""Anti-bob on board revision 2: while pedalling, a current that follows the strut's
measured rate (``bob_gain``) burns less bob energy than firm held, at no more coil
current; the coil's budget holds when the strut moves more than the gain was set for;
rough roads are the skyhook's, as before. Rides on the bench's board, pedalling-90 and
standing-70 (the rider's two ways of pedalling)."""
import numpy as np
import pytest

from tools.bench import recording, scenarios

SEED = 1


def pedal(name, **values):
    """(bob energy J, mean-square coil current A² after the settling, the currents)."""
    sc = scenarios.SCENARIOS[name]
    amps = []

    def booted(app):
        limit = app.limiter.limit

        def logged(ma):
            ma = limit(ma)
            amps.append(ma)
            return ma
        app.limiter.limit = logged
    rec = recording.ride(sc, "antibob", SEED, sc.duration_s,
                         recording.user_block(SEED, "antibob", revision=2, **values), booted=booted, revision=2)
    amps = np.array(amps[rec.settle:], dtype=float) / 1000
    return rec.indices()["bob_energy_j"], float(np.mean(amps ** 2)), amps


@pytest.fixture(scope="module")
def held():
    return pedal("pedalling-90", bob_gain=0)


def test_bob_gain_0_holds_firm_while_pedalling(held):
    _, ms, amps = held
    assert np.count_nonzero(amps == 1.0) > 0.8 * len(amps) and ms <= 1.0


def test_following_the_rate_burns_less_bob_energy_than_firm_held_at_no_more_current(held):
    energy, ms, amps = pedal("pedalling-90")
    assert energy < 0.99 * held[0] and ms <= held[1]       # (the bench: 2.1 % less at 2 % less I²)
    assert len(np.unique(amps)) > 100                  # it follows something, it does not hold


def test_the_coil_budget_holds_when_the_strut_moves_more_than_the_gain_was_set_for():
    # standing: at 2000 mA per mm/s the rate alone would ask for the 2 A peak most of the time
    _, ms, amps = pedal("standing-70", bob_gain=2000)
    assert ms <= 1.05                                  # firm_ma² (1 A²), its running mean's ripple
    assert amps.max() == 2.0 and np.mean(amps == 2.0) < 0.2


def test_the_rate_law_fits_int32_at_the_highest_gain_and_the_fastest_strut():
    """Checking mode (WidthError past int32) with bob_gain and firm_ma at their maxima:
    the saddle rocked at 3 Hz on a still road until pedalling is detected, then the
    stroke swung by the estimator's ±8 mm a tick, unfiltered (est_blend 0), so that the
    rate passes the law's cap."""
    from firmware import control, fixed
    from firmware.control import antibob
    from firmware.estimator import V_FRAC
    from firmware.params import BY_NAME, Params
    from firmware.sensing import Signals
    p = Params()
    p.set("bob_gain", BY_NAME["bob_gain"].max)
    p.set("firm_ma", 2000)
    p.set("leverage", BY_NAME["leverage"].max)
    p.set("est_blend", 0)
    law = control.make("antibob", p, 1_000_434)
    s = Signals()
    s.a_rear = s.v_saddle = s.v_rel = 0
    fastest = 0
    was = fixed.checking(True)
    try:
        for k in range(3000):
            s.a_saddle = 3000 if (k // 167) % 2 else -3000
            s.stroke_um = 40_000 + (8000 if k % 2 else -8000) * (k > 1500)
            ma = law.command(s)
            assert 0 <= ma <= 2000
            fastest = max(fastest, abs(law.estimator.v_q >> (V_FRAC - 8)))
    finally:
        fixed.checking(was)
    assert law.pedalling and law.g > 0 and law.duty > 0
    assert fastest >= antibob.RATE_CAP_Q8


def test_with_no_budget_the_coil_stays_off_while_pedalling():
    _, ms, amps = pedal("pedalling-90", firm_ma=0)
    assert ms == 0 and not amps[len(amps) // 2:].any()
