"""What laws of the true states can do for ride quality on this bike.

    .venv/bin/python benchmarks/ceiling.py [--seconds S] [--instant] [--roads NAME ...]
                                           [--preview MS,MS,...] [--rounds N]    (~3 minutes)

The bench's figures come from firmware that sees the bike through thermal accelerometers.
This script asks the question under them: with no sensors, no estimation lag and no
firmware, how far below the softest passive setting do classical current laws, and a
searched family of them, take the Wk-weighted saddle acceleration, and the bob energy
while pedalling? (``clairvoyant.py`` drops the law.) Plant only (the
RD-1005-3 behind the W-Box, whose current loop stays: it is hardware), on the bench's own
seeded scenarios, N bikes at once, one per setting:

1. where the Wk-weighted power sits at 0 A: the share below 6 Hz (the body's heave and
   pitch modes). It is no ceiling: ``clairvoyant.py`` takes iso-d-5 35.6 % below 0 A,
   past the 29 % that removing all of that share would give, so a current pattern also
   changes what reaches the rider above 6 Hz;
2. oracle laws on the true states, swept over the gain, best gain reported: Karnopp's
   skyhook on-off, i = g·|v4| when v4·(v4 − v3) > 0, its continuous (ratio) form,
   i = g·|v4|/|v4 − v3|, and Rakheja-Sankar balance logic, i = g·|x|/|v| when the damper's
   force opposes the spring's (x·v < 0: it cuts the force the road sends up the strut);
   and a searched law: a clipped linear feedback of six true states (strut extension and
   rate, saddle velocity, pitch rate, both axles' velocities), its weights found by a
   random search per road (800 rides) — the family holds skyhook, groundhook and
   balance as special cases; with ``--preview 0,50,…`` the same family searched again
   with the rear road's rate that far ahead (the front wheel's preview) as more features;
3. the bob energy of pedalling-90 at every constant current up to the 2 A peak rating.
"""
import argparse
import sys
from pathlib import Path

import numpy as np
from scipy import signal

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from emulator.plant import layout as L  # noqa: E402
from emulator.plant.simulation import Plant, simulate  # noqa: E402
from tools.bench import metrics, scenarios  # noqa: E402
from tools.bench.recording import SETTLE_S  # noqa: E402

ROUGH = ("iso-c-3", "iso-c-5", "iso-c-8", "iso-d-3", "iso-d-5", "iso-d-8")
BODY_HZ = 6.0
ON_OFF_GAINS = (0.0, 0.5, 1.0, 2.0, 4.0, 8.0)          # A per m/s of saddle velocity
RATIO_GAINS = (0.0, 0.02, 0.05, 0.1, 0.2, 0.5)         # A per unit velocity ratio
BALANCE_GAINS = (0.0, 0.5, 1.0, 2.0, 3.0, 5.0)        # A per (m / m/s)
CURRENTS = (0.0, 0.25, 0.5, 1.0, 1.5, 2.0)             # A


def features(s, p):
    """(x, v, v4, φ̇, v3, v2) per bike: the strut's extension and its rate at the wheel
    (frame point minus axle), the saddle point's velocity, the pitch rate, the rear and
    front axles' velocities."""
    z4 = s[:, L.ZR] + p[L.P_R_AX] * s[:, L.PHI]
    v4 = s[:, L.VZR] + p[L.P_R_AX] * s[:, L.VPHI]
    return np.stack([z4 - s[:, L.Z3], v4 - s[:, L.VZ3], v4, s[:, L.VPHI], s[:, L.VZ3], s[:, L.VZ2]])


def oracle(law, gains):
    """A closed-loop command on the true states: law(f, g) → current (A), f the
    ``features`` with x taken from the static sag, g the gains (one per bike)."""
    def command(plant):
        p = plant.P[0]
        g = np.asarray(gains, dtype=float)
        sag = features(plant.S, p)[0]

        def cmd(k, obs):
            f = features(plant.S, p)
            f[0] -= sag
            return np.clip(law(f, g), 0.0, p[L.P_DRV_MAX]) / p[L.P_DRV_GAIN]
        return cmd
    return command


def _ratio(a, b):
    return np.abs(a) / np.maximum(np.abs(b), 1e-3)


# Karnopp: firm while the damper's force on the frame opposes the saddle's motion
ON_OFF = oracle(lambda f, g: np.where(f[2] * f[1] > 0, g * np.abs(f[2]), 0.0), ON_OFF_GAINS)
RATIO = oracle(lambda f, g: np.where(f[2] * f[1] > 0, g * _ratio(f[2], f[1]), 0.0), RATIO_GAINS)
# Rakheja-Sankar balance: firm while the damper's force cancels part of the spring's
BALANCE = oracle(lambda f, g: np.where(f[0] * f[1] < 0, g * _ratio(f[0], f[1]), 0.0), BALANCE_GAINS)
LAWS = {"oracle on-off": (ON_OFF, ON_OFF_GAINS), "oracle ratio": (RATIO, RATIO_GAINS),
        "oracle balance": (BALANCE, BALANCE_GAINS)}

# the searched law: d = Σ w·scale·f over all six features (the scales bring each term to
# about 1 A on a rough road), firm at |d| while the damper can push that way (d·v > 0)
FEATURE_SCALE = np.array([30.0, 1.0, 1.0, 1.0, 0.3, 0.3])[:, None]
SEARCH_BIKES, SEARCH_ROUNDS = 100, 8


def linear_law(f, w, scale=FEATURE_SCALE):
    d = np.sum(w.T * scale * f, axis=0)
    return np.where(d * f[1] > 0, np.abs(d), 0.0)


def previewed(name, leads_ms, seconds, law):
    """The searched law's command with the rear road's rate ``leads_ms`` ahead appended to
    the features (what the front wheel, a wheelbase ahead, tells of it: causal while a
    lead is below wheelbase/speed, 0.23 s at 5 m/s)."""
    sc = scenarios.SCENARIOS[name]
    leads = np.asarray(leads_ms, dtype=int)

    def with_gains(w):
        def command(plant):
            p = plant.P[0]
            t = np.arange(round((seconds or sc.duration_s) / plant.tick_s) + leads.max() + 1) * plant.tick_s
            rrd = sc.ride().inputs(t, plant.wheelbase_m)[:, L.RRD]
            sag = features(plant.S, p)[0]

            def cmd(k, obs):
                f = features(plant.S, p)
                f[0] -= sag
                f = np.vstack([f, np.repeat(rrd[k + leads][:, None], len(w), axis=1)])
                return np.clip(law(f, w), 0.0, p[L.P_DRV_MAX]) / p[L.P_DRV_GAIN]
            return cmd
        return command
    return with_gains


def search(name, seconds, fs, seed=0, leads_ms=(), rounds=SEARCH_ROUNDS):
    """Random search over the searched law's weights: Gaussian steps about the best so
    far, shrinking each round, 100 bikes a round; with ``leads_ms``, on the features and
    the rear road's preview (a weight per lead, scaled as a velocity). Returns (best Wk
    RMS, its weights)."""
    rng = np.random.default_rng(seed)
    nf = 6 + len(leads_ms)
    scale = np.vstack([FEATURE_SCALE, np.ones((len(leads_ms), 1))])

    def law(f, w):
        return linear_law(f, w, scale)
    command = previewed(name, leads_ms, seconds, law) if leads_ms else (lambda w: oracle(law, w))
    best_w, best = np.zeros(nf), np.inf
    spread = 0.5
    for _ in range(rounds):
        w = best_w + rng.normal(0.0, spread, (SEARCH_BIKES, nf))
        w[0] = best_w
        rms = wk(ride(name, SEARCH_BIKES, command(w), seconds)[0], fs)[1]
        j = int(np.argmin(rms))
        if rms[j] < best:
            best, best_w = rms[j], w[j].copy()
        spread *= 0.75
    return best, best_w


def constant(amps):
    """Held currents (A), one per bike, as W-Box commands."""
    return lambda plant: np.asarray(amps, dtype=float) / plant.P[0, L.P_DRV_GAIN]


INSTANT = False     # --instant: no W-Box current loop, eq (15)'s filter at 0.2 ms
INSTANT_ETA = 5000.0            # s⁻¹: as fast as RK4 at the plant's 0.5 ms step stays stable


def ride(name, n, command, seconds):
    """(observables, states) after the bench's settling time, for n bikes."""
    sc = scenarios.SCENARIOS[name]
    plant = Plant(n=n)
    if INSTANT:
        plant.P[:, L.P_DRV_IDEAL] = 1.0
        plant.P[:, L.P_ETA] = INSTANT_ETA
    _, obs, states = simulate(plant, sc.ride(), seconds or sc.duration_s, cmd=command(plant))
    settle = round(SETTLE_S / plant.tick_s)
    return obs[settle:], states[settle:], 1.0 / plant.tick_s


def wk(obs, fs):
    """Wk-weighted saddle acceleration (T, N) and its RMS per bike."""
    aw = signal.sosfilt(metrics.wk_digital(fs), obs[:, :, L.O_ACC_SADDLE], axis=0)
    return aw, np.sqrt(np.mean(aw ** 2, axis=0))


def body_share(aw, fs):
    f, psd = signal.welch(aw, fs, nperseg=2048)
    return psd[f < BODY_HZ].sum() / psd.sum()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=None, help="ride length (default: the scenario's)")
    ap.add_argument("--instant", action="store_true",
                    help="an actuator without lag: how much of the gap is the W-Box and MR response")
    ap.add_argument("--preview", metavar="MS,MS,...",
                    help="also search the law with the rear road's rate this far ahead (the front wheel's preview)")
    ap.add_argument("--rounds", type=int, default=SEARCH_ROUNDS, help=f"search rounds (default {SEARCH_ROUNDS})")
    ap.add_argument("--roads", nargs="+", choices=ROUGH, default=list(ROUGH), metavar="NAME")
    a = ap.parse_args(argv)
    leads = tuple(int(x) for x in a.preview.split(",")) if a.preview else ()
    global INSTANT
    INSTANT = a.instant
    print(f"{'road':<9}{'0 A Wk':>8}{'<6 Hz':>7}"
          + "".join(f"{name:>22}" for name in LAWS) + f"{'searched law':>14}  its weights"
          + (f"   + preview {','.join(map(str, leads))} ms, its weights" if leads else ""))
    for name in a.roads:
        obs, _, fs = ride(name, 1, constant([0.0]), a.seconds)
        aw, (base,) = wk(obs, fs)
        share = body_share(aw[:, 0], fs)
        cells = []
        for law, gains in LAWS.values():
            w = wk(ride(name, len(gains), law, a.seconds)[0], fs)[1]
            j = int(np.argmin(w))
            cells.append(f"{w[j] / base - 1:+6.1%} at g={gains[j]:<5g}")
        found, weights = search(name, a.seconds, fs, rounds=a.rounds)
        line = (f"{name:<9}{base:8.3f}{share:7.0%}" + "".join(f"{c:>22}" for c in cells)
                + f"{found / base - 1:+14.1%}  " + " ".join(f"{x:+.2f}" for x in weights))
        if leads:
            ahead, w = search(name, a.seconds, fs, leads_ms=leads, rounds=a.rounds)
            line += f"   {ahead / base - 1:+.1%}  " + " ".join(f"{x:+.2f}" for x in w)
        print(line, flush=True)
    _, states, _ = ride("pedalling-90", len(CURRENTS), constant(CURRENTS), a.seconds)
    bob = (states[-1] - states[0])[:, L.E_MR]
    print("pedalling-90, bob energy at a constant current (A: J, change from 0 A):")
    print("  " + "  ".join(f"{i:g}: {e:.3f} ({e / bob[0] - 1:+.0%})" for i, e in zip(CURRENTS, bob)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
