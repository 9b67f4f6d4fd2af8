"""Where the firmware's law loses to the same law on the true state: one effect at a time.

    .venv/bin/python benchmarks/execution_gap.py [--roads iso-c-5 iso-d-5] [--revision 2]
                                                 [--gains KX,KV,KS,KW] [--seed 1] [--search ROUNDS]
                                                 [--seconds S]

The ``observer`` strategy is a clipped linear feedback of four states (the strut's
extension past the sag and its rate at the wheel, the frame's velocity at the saddle, the
rear wheel's velocity; ``firmware/control/observer.py``). Here its law is ridden on the
bench's emulated board — the same scenario, board seed and plant as ``mrs bench`` — from
the true state down to the firmware, each row adding one effect to the row above:

0. the law in floating point on the plant's true state, read at the tick, 0-2 A, no coil
   limiter, its current exact at the W-Box's input (the DAC's output set from it);
1. the command in whole mA and the DAC's 12-bit code (0.49 mA a code), as the firmware
   writes it (the W-Box and the coil stay in every row: they are the plant's);
2. the coil's I² limiter (``firmware.safety.CoilLimiter``: its mean above (1 A)² holds the
   command to 1 A);
3. the firm current at ``firm_ma`` (the shipped 1000 mA) instead of 2 A;
4. the state a tick old (what a law that reads the ADC, computes and writes the DAC a
   tick later would see; the firmware writes within its tick, so this row is what one
   more tick would cost);
5. the firmware's estimate instead of the true state (its fixed-point estimator,
   ``firmware/estimator.py``, on the ADC's codes: its own arithmetic is in this row), the
   law still in floating point;
6. the firmware itself: the law's integer arithmetic (``Observer.command``: the
   extension in 8 µm, the division by 125, µA sums floored to mA).

The ADC's quantisation cannot be taken away: the firmware's estimator works on its integer
codes. So a row aside rides row 5 with the codes rounded to ADC_COARSER times the ADC's
step: what quantisation four times as coarse costs bounds what the real one does.

Row 4 and that row are left out of the running sum (the firmware has no such tick, nor
such an ADC): row 5 builds on row 3, row 6 on row 5. Each figure is the Wk RMS of the saddle against passive-soft (0 A) on the same
board, and the points each effect costs are the differences. Printed beside: bottom-outs,
the share of ticks whose command asked for more than 1 A, and the share the limiter cut
(a limit that never acts costs nothing, and says nothing).
The gains are the shipped ones, or ``--gains``; ``--search N`` first searches them for
row 1 on each road (the true-state law's best, as ``ceiling.py`` searches its family),
~1 minute a road for 8 rounds on 2 cores. Table and reading: docs/results.md.
"""
import argparse
import dataclasses
import multiprocessing
import sys
from collections import deque
from pathlib import Path
from typing import NamedTuple

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from emulator.plant import bicycle, layout as L  # noqa: E402
from firmware import params as table  # noqa: E402
from firmware.safety import CONTINUOUS_MA, MAX_MA  # noqa: E402
from hal.board import WBOX_AMPS_PER_VOLT_MILLI  # noqa: E402
from tools.bench import recording, scenarios  # noqa: E402

GAIN_NAMES = ("obs_k_x", "obs_k_v", "obs_k_s", "obs_k_w")
ADC_COARSER = 4
SEARCH_RIDES = 24


class NoLimiter:
    """A coil limiter that only clips to the intermittent rating."""

    def limit(self, ma):
        return min(max(ma, 0), MAX_MA)


class Counted:
    """A limiter counted: the ticks asked for more than the continuous rating, and the
    ticks the limiter held the command to it."""

    def __init__(self, limiter):
        self.limiter, self.ticks, self.over, self.held = limiter, 0, 0, 0

    def limit(self, ma):
        out = self.limiter.limit(ma)
        self.ticks += 1
        self.over += ma > CONTINUOUS_MA
        self.held += out < min(ma, MAX_MA)
        return out


def true_state(s, p, sag, sites):
    """The observer's four states from a plant state ``s``: the strut's extension past the
    shock stroke ``sag`` and its rate, at the wheel (firmware: x = L·(sag − stroke)), the
    frame's velocity at the saddle and the rear wheel's; ``sites`` (4) gets the sites'
    velocities (``bicycle.site_velocities``)."""
    bicycle.site_velocities(s, p, sites)
    stroke, rate = bicycle.rear_stroke(s, p)
    return p[L.P_LEVER] * (sag - stroke), -p[L.P_LEVER] * rate, sites[2], s[L.VZ3]


class FloatLaw:
    """The observer's law in floating point (SI: A per m, A per m/s) on the true state
    (``truth``) or on the firmware's estimate, ``delay`` ticks old. ``exact``: its current
    reaches the W-Box exactly, the DAC's output set from it after every write the
    firmware makes (no whole mA, no 12-bit code)."""

    def __init__(self, app, board, gains_si, soft_a, firm_a, truth, delay, exact=False):
        self.estimator = app.strategy.estimator
        self.board, self.k = board, np.asarray(gains_si)
        self.soft, self.firm = soft_a, firm_a
        self.truth = truth
        self.past = deque(maxlen=delay + 1)
        self.sag = None
        self.sites = np.zeros(4)
        self.exact, self.volts = exact, 0.0
        if exact:
            chip = board.dac_chip
            write = chip.transaction

            def transaction(tx):
                out = write(tx)
                chip.vout = self.volts
                return out
            chip.transaction = transaction

    def _true(self):
        # from the state, which the plant holds from the start (its observables are
        # written by its first step, after the first tick's command)
        s, p = self.board.plant.S[0], self.board.plant.P[0]
        if self.sag is None:
            self.sag = bicycle.rear_stroke(s, p)[0]
        return np.array(true_state(s, p, self.sag, self.sites))

    def command(self, signals):
        e = self.estimator.step(signals)
        if self.truth:
            f = self._true()
        else:
            f = np.array([e.x * 1e-6, e.v * 1e-3, signals.v_saddle * 1e-3, e.v_wheel * 1e-3])
        self.past.append(f)
        f = self.past[0]
        d = float(self.k @ f)
        amps = min(max(self.soft + abs(d), self.soft), self.firm) if d * f[1] > 0 else self.soft
        if self.exact:
            self.volts = self.board.dac_chip.vout = amps / (WBOX_AMPS_PER_VOLT_MILLI / 1000)
        return int(round(1000 * amps))


def ride(sc, seed, revision, values, law=None, limiter=True):
    """(Wk RMS, bottom-outs, share of ticks asking past 1 A, share the limiter cut) of the
    observer strategy with ``values`` on ``sc``; ``law`` (app, board) → a strategy
    standing in for the firmware's law."""
    block = recording.user_block(seed, "observer", revision=revision, **values)
    board = []

    def instrument(b):
        board.append(b)

    def booted(app):
        if law is not None:
            app.strategy = law(app, board[0])
        app.limiter = counted[0] = Counted(app.limiter if limiter else NoLimiter())
    counted = [None]
    rec = recording.ride(sc, "observer", seed, sc.duration_s, block, instrument=instrument, booted=booted,
                         revision=revision)
    m, c = rec.indices(), counted[0]
    return m["wk_rms_saddle_ms2"], m["bottom_outs"], c.over / c.ticks, c.held / c.ticks


def passive(sc, seed, revision):
    block = recording.user_block(seed, "passive-soft", revision=revision)
    m = recording.ride(sc, "passive-soft", seed, sc.duration_s, block, revision=revision).indices()
    return m["wk_rms_saddle_ms2"], m["bottom_outs"]


def _true_ride(job):
    sc, seed, revision, gains, soft_a = job
    gains_si = np.array(gains, dtype=float) * 1e-3

    def law(app, board):
        return FloatLaw(app, board, gains_si, soft_a, MAX_MA / 1000, True, 0)
    return ride(sc, seed, revision, dict(zip(GAIN_NAMES, gains), firm_ma=MAX_MA), law, limiter=False)


def search(sc, seed, revision, start, soft_a, rounds, rng_seed=0):
    """Row 1's gains by random search (``benchmarks/ceiling.py``'s: Gaussian steps about
    the best so far, each gain in units of its start, shrinking each round), no more
    bottom-outs than passive-soft; rides on two processes."""
    rng = np.random.default_rng(rng_seed)
    unit = np.maximum(np.abs(np.array(start, dtype=float)), 100.0)
    limit = np.array([table.BY_NAME[n].max for n in GAIN_NAMES], dtype=float)
    best, best_g = np.inf, list(start)
    bottoms = passive(sc, seed, revision)[1]
    spread = 0.5
    with multiprocessing.get_context("spawn").Pool(2) as pool:
        for _ in range(rounds):
            trial = np.array(best_g) + rng.normal(0.0, spread, (SEARCH_RIDES, 4)) * unit
            trial[0] = best_g
            trial = np.clip(np.round(trial), -limit, limit).astype(int)
            out = pool.map(_true_ride, [(sc, seed, revision, list(map(int, g)), soft_a) for g in trial])
            for g, (wk, b, _, _) in zip(trial, out):
                if b <= bottoms and wk < best:
                    best, best_g = wk, list(map(int, g))
            spread *= 0.75
    return best_g


class Row(NamedTuple):
    label: str
    firm_a: float
    limiter: bool
    truth: bool            # the true state, or the firmware's estimate
    delay: int             # ticks
    float_law: bool        # or the firmware's own Observer.command
    exact: bool = False    # the current set at the W-Box exactly
    adc_step: int = 1      # the ADC's codes rounded to this many
    in_sum: bool = True    # a row aside is measured against the row above it and left out


def rows(firm_ma):
    firm = firm_ma / 1000
    return (Row("true state, float, exact current", 2.0, False, True, 0, True, exact=True),
            Row("+ whole mA and the DAC's 12 bits", 2.0, False, True, 0, True),
            Row("+ I² limiter", 2.0, True, True, 0, True),
            Row(f"+ firm at {firm_ma} mA", firm, True, True, 0, True),
            Row("(+ a tick old)", firm, True, True, 1, True, in_sum=False),
            Row("+ firmware's estimate", firm, True, False, 0, True),
            Row(f"(+ the ADC's codes {ADC_COARSER}x coarser)", firm, True, False, 0, True, adc_step=ADC_COARSER,
                in_sum=False),
            Row("+ integer law (the firmware)", firm, True, False, 0, False))


def coarser(board, step):
    """The board's ADC scans rounded to ``step`` codes (to the nearest: no bias)."""
    scan, half = board.adc.scan, step // 2
    board.adc.scan = lambda: [(c + half) // step * step for c in scan()]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--roads", nargs="+", default=["iso-c-5", "iso-d-5"])
    ap.add_argument("--revision", type=int, default=2, choices=(1, 2))
    ap.add_argument("--seconds", type=float, help="ride length (default: the scenario's, as the bench rides it)")
    ap.add_argument("--seed", type=int, default=1, help="the board's seed (the bench's: 1)")
    ap.add_argument("--gains", help="obs_k_x,obs_k_v,obs_k_s,obs_k_w in the firmware's units "
                                    "(default: the shipped ones)")
    ap.add_argument("--firm-ma", type=int, default=table.BY_NAME["firm_ma"].default)
    ap.add_argument("--search", type=int, default=0, metavar="ROUNDS",
                    help="first search the gains for row 1 (the true state) on each road: ROUNDS rounds "
                         f"of {SEARCH_RIDES} rides")
    a = ap.parse_args(argv)
    shipped = [int(g) for g in a.gains.split(",")] if a.gains else [table.BY_NAME[n].default for n in GAIN_NAMES]
    soft_a = table.BY_NAME["soft_ma"].default / 1000
    print(f"rev {a.revision}, board seed {a.seed}, soft {soft_a * 1000:.0f} mA")
    for name in a.roads:
        sc = scenarios.SCENARIOS[name]
        if a.seconds:
            sc = dataclasses.replace(sc, duration_s=a.seconds)
        base, base_bottoms = passive(sc, a.seed, a.revision)
        print(f"\n{name}: passive-soft Wk RMS {base:.4f} m/s², {base_bottoms} bottom-outs")
        gains = search(sc, a.seed, a.revision, shipped, soft_a, a.search) if a.search else shipped
        print(f"  gains {gains} (obs_k_x µA/mm, obs_k_v, obs_k_s, obs_k_w µA/mm/s)"
              + (" searched on row 1" if a.search else ""))
        # µA per mm and µA per mm/s are mA per m and mA per m/s: × 1e-3 gives A per m and A per m/s
        gains_si = np.array(gains, dtype=float) * 1e-3
        values = dict(zip(GAIN_NAMES, gains))
        last = None
        for r in rows(a.firm_ma):
            v = dict(values, firm_ma=min(MAX_MA, round(r.firm_a * 1000)))
            law = None
            if r.float_law:
                def law(app, board, r=r):
                    if r.adc_step > 1:
                        coarser(board, r.adc_step)
                    return FloatLaw(app, board, gains_si, soft_a, r.firm_a, r.truth, r.delay, r.exact)
            wk, bottoms, over, held = ride(sc, a.seed, a.revision, v, law, r.limiter)
            change = wk / base - 1
            # a row aside against the row it adds to, the others against the row above
            lost = "" if last is None else f"{(change - last) * 100:+6.2f} points"
            print(f"  {r.label:<40} {change:+7.2%}  {lost:<14} {bottoms} bottom-outs; past 1 A {over:6.2%} "
                  f"of ticks, cut by the limiter {held:6.2%}", flush=True)
            if r.in_sum:
                last = change
    return 0


if __name__ == "__main__":
    sys.exit(main())
