"""The H1 estimate and the rational fit against a known linear system: a second-order
plant simulated by scipy (exact ZOH discretisation) on a PRBS with output noise."""
import numpy as np
from scipy import signal

from tools.identify import frf

FS = 1000.0
W = 2 * np.pi * 3.0
TRUE = frf.Rational(np.array([-2.0 * W * W, 0.0]) / W, np.array([1.0, 2 * 0.3 * W, W * W]))


def response(f):
    return TRUE(f) * np.exp(-1j * np.pi * f / FS)     # the ZOH's half sample


def ride(seconds=120, noise=0.2, seed=1):
    rng = np.random.default_rng(seed)
    u = np.repeat(rng.choice([-0.4, 0.4], size=int(seconds * FS / 10)), 10)
    sysd = signal.cont2discrete(signal.tf2ss(TRUE.num, TRUE.den), 1 / FS, method="zoh")
    y = signal.dlsim((*sysd[:4], 1 / FS), u)[1].ravel()
    return u, y + noise * rng.standard_normal(len(y))


def test_h1_within_1_db_and_5_degrees_where_coherent():
    u, y = ride()
    r = frf.estimate(u, y, FS, 0.25)
    good = (r.coherence > 0.9) & (r.f > 0.3) & (r.f < 40)
    assert good.sum() > 50
    want = response(r.f[good])
    db = 20 * np.log10(np.abs(r.h[good]) / np.abs(want))
    deg = np.degrees(np.angle(r.h[good] / want))
    assert np.abs(db).max() < 1.0 and np.abs(deg).max() < 5.0


def test_the_rational_fit_recovers_the_plant():
    u, y = ride()
    r = frf.estimate(u, y, FS, 0.25)
    k = frf.fit(r, (0.3, 40.0), 2, 2)
    f = np.linspace(0.5, 30, 60)
    db = 20 * np.log10(np.abs(k(f)) / np.abs(TRUE(f)))
    deg = np.degrees(np.angle(k(f) / response(f)))
    assert np.abs(db).max() < 1.0 and np.abs(deg).max() < 5.0
    assert np.all(np.roots(k.den).real < 0)


def test_noise_lowers_the_coherence():
    u, y = ride(noise=20.0)
    r = frf.estimate(u, y, FS, 0.25)
    assert np.median(r.coherence[(r.f > 1) & (r.f < 30)]) < 0.5
