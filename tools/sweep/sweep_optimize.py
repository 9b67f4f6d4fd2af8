"""``mrs sweep --optimize``: the swept parameters tuned on an index by scipy's differential
evolution, each generation's population ridden as one batch on the sweep's backend.

A candidate's score is the mean, over its rides (every scenario × board seed), of the
index's change against ``--against`` (default passive-soft) on the same road and board,
in %, plus BOTTOM_OUT_PENALTY per bottom-out — the figure the bench reports, made one
number. Candidates are rounded to the parameters' steps (the firmware stores integers),
so neighbours that round alike are ridden once. ``differential_evolution`` calls its
``workers`` with the whole population when ``updating="deferred"``: that map is where
the batch goes to the backend, and every ride goes through the sweep's journal, so an
optimisation stopped and started again (its seed is fixed) rides only what it had not.
"""
import numpy as np
from scipy import optimize

from tools.sweep.sweep_plan import Ride

BOTTOM_OUT_PENALTY = 50.0


class Optimisation:
    def __init__(self, axes, bounds, names, seeds, strategy, against, index, road_shift, ride_all):
        """``ride_all(rides)`` rides a batch (skipping what the journal has) and returns
        {key: row}; ``bounds`` per axis (lo, hi) raw."""
        self.axes, self.bounds, self.index = axes, bounds, index
        self.names, self.seeds, self.strategy = names, seeds, strategy
        self.road_shift, self.ride_all = road_shift, ride_all
        self.base = [Ride(against, sc, seed, (), road_shift) for sc in names for seed in seeds]
        self.history = []            # (raws, score) per candidate scored

    def rides(self, raws):
        values = tuple((a.name, r) for a, r in zip(self.axes, raws))
        return [Ride(self.strategy, sc, seed, values, self.road_shift)
                for sc in self.names for seed in self.seeds]

    def raws(self, x):
        return tuple(int(round(v)) for v in x)

    def score(self, rows, raws):
        pairs = zip(self.rides(raws), self.base)
        return float(np.mean([100.0 * (rows[r.key][self.index] / rows[b.key][self.index] - 1.0)
                              + BOTTOM_OUT_PENALTY * rows[r.key]["bottom_outs"] for r, b in pairs]))

    def batch(self, _func, population):
        """The map differential_evolution calls: the population's scores, ridden at once."""
        candidates = [self.raws(x) for x in population]
        wanted = list(self.base) + [r for c in dict.fromkeys(candidates) for r in self.rides(c)]
        rows = self.ride_all(wanted)
        scores = [self.score(rows, c) for c in candidates]
        self.history += list(zip(candidates, scores))
        return scores

    def run(self, generations, population, seed=0):
        result = optimize.differential_evolution(
            lambda x: 0.0, self.bounds, maxiter=generations, popsize=population, seed=seed,
            workers=self.batch, updating="deferred", polish=False, tol=0)
        best = self.raws(result.x)
        return best, min(s for c, s in self.history if c == best)
