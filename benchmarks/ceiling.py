"""The ceiling of ride quality on this bike: what a controller with perfect knowledge does.

    .venv/bin/python benchmarks/ceiling.py [--seconds S] [--instant]

The bench's figures come from firmware that sees the bike through thermal accelerometers.
This script asks the question under them: with no sensors, no estimation lag and no
firmware, how far below the softest passive setting can *any* current law take the
Wk-weighted saddle acceleration, and the bob energy while pedalling? Plant only (the
RD-1005-3 behind the W-Box, whose current loop stays: it is hardware), on the bench's own
seeded scenarios, N bikes at once, one per setting:

1. where the Wk-weighted power sits at 0 A: the share below 6 Hz is the body's heave and
   pitch modes, which a semi-active damper can calm; above it the road reaches the rider
   through the strut's force, which no current makes smaller than the 0 A force. The
   "body-mode ceiling" is the Wk RMS left if a controller removed *all* the power below
   6 Hz and added none above;
2. oracle laws on the true states, swept over the gain, best gain reported: Karnopp's
   skyhook on-off, i = g·|v4| when v4·(v4 − v3) > 0, its continuous (ratio) form,
   i = g·|v4|/|v4 − v3|, and Rakheja-Sankar balance logic, i = g·|x|/|v| when the damper's
   force opposes the spring's (x·v < 0: it cuts the force the road sends up the strut);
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
from tools import metrics, scenarios  # noqa: E402
from tools.bench import SETTLE_S  # noqa: E402

ROUGH = ("iso-c-3", "iso-c-5", "iso-c-8", "iso-d-3", "iso-d-5", "iso-d-8")
BODY_HZ = 6.0
ON_OFF_GAINS = (0.0, 0.5, 1.0, 2.0, 4.0, 8.0)          # A per m/s of saddle velocity
RATIO_GAINS = (0.0, 0.02, 0.05, 0.1, 0.2, 0.5)         # A per unit velocity ratio
BALANCE_GAINS = (0.0, 0.5, 1.0, 2.0, 3.0, 5.0)        # A per (m / m/s)
CURRENTS = (0.0, 0.25, 0.5, 1.0, 1.5, 2.0)             # A


def oracle(law, gains):
    """A closed-loop command on the true states: law(x, v, v4, g) → current (A), with x the
    strut's extension from its static sag and v its rate at the wheel (frame point minus
    axle), v4 the saddle point's velocity, g the gains (one per bike)."""
    def command(plant):
        p = plant.P[0]
        g = np.asarray(gains, dtype=float)

        def strut(s):
            z4 = s[:, L.ZR] + p[L.P_R_AX] * s[:, L.PHI]
            v4 = s[:, L.VZR] + p[L.P_R_AX] * s[:, L.VPHI]
            return z4 - s[:, L.Z3], v4 - s[:, L.VZ3], v4

        sag = strut(plant.S)[0]

        def cmd(k, obs):
            x, v, v4 = strut(plant.S)
            return np.clip(law(x - sag, v, v4, g), 0.0, p[L.P_DRV_MAX]) / p[L.P_DRV_GAIN]
        return cmd
    return command


# Karnopp: firm while the damper's force on the frame opposes the saddle's motion
ON_OFF = oracle(lambda x, v, v4, g: np.where(v4 * v > 0, g * np.abs(v4), 0.0), ON_OFF_GAINS)
RATIO = oracle(lambda x, v, v4, g: np.where(v4 * v > 0, g * np.abs(v4) / np.maximum(np.abs(v), 1e-3),
                                            0.0), RATIO_GAINS)
# Rakheja-Sankar balance: firm while the damper's force cancels part of the spring's
BALANCE = oracle(lambda x, v, v4, g: np.where(x * v < 0, g * np.abs(x) / np.maximum(np.abs(v), 1e-3),
                                              0.0), BALANCE_GAINS)
LAWS = {"oracle on-off": (ON_OFF, ON_OFF_GAINS), "oracle ratio": (RATIO, RATIO_GAINS),
        "oracle balance": (BALANCE, BALANCE_GAINS)}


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
    a = ap.parse_args(argv)
    global INSTANT
    INSTANT = a.instant
    print(f"{'road':<9}{'0 A Wk':>8}{'<6 Hz':>7}{'body-mode ceiling':>19}"
          + "".join(f"{name:>22}" for name in LAWS))
    for name in ROUGH:
        obs, _, fs = ride(name, 1, constant([0.0]), a.seconds)
        aw, (base,) = wk(obs, fs)
        share = body_share(aw[:, 0], fs)
        ceiling = base * np.sqrt(1.0 - share)
        cells = []
        for law, gains in LAWS.values():
            w = wk(ride(name, len(gains), law, a.seconds)[0], fs)[1]
            j = int(np.argmin(w))
            cells.append(f"{w[j] / base - 1:+6.1%} at g={gains[j]:<5g}")
        print(f"{name:<9}{base:8.3f}{share:7.0%}{ceiling:9.3f} ({ceiling / base - 1:+6.1%})"
              + "".join(f"{c:>22}" for c in cells))
    _, states, _ = ride("pedalling-90", len(CURRENTS), constant(CURRENTS), a.seconds)
    bob = (states[-1] - states[0])[:, L.E_MR]
    print("pedalling-90, bob energy at a constant current (A: J, change from 0 A):")
    print("  " + "  ".join(f"{i:g}: {e:.3f} ({e / bob[0] - 1:+.0%})" for i, e in zip(CURRENTS, bob)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
