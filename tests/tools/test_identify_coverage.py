"""The identification's intervals on a handful of seeded bikes, rev 1 and rev 2: the
truth inside the 95 % intervals of most pinned parameters, the frame's always pinned,
and c0 never pinned by a tarmac ride (the full study, 20 bikes a revision:
``benchmarks/identify.py``, figures in docs/identify.md)."""
import numpy as np
import pytest

from tools.identify import trial

SEEDS = (21, 22, 23)
# what the 20-bike study measured (docs/identify.md): 86 % of pinned pairs on rev 1, 88 % on rev 2,
# short of the 90 % wanted; a handful of bikes must not fall below it by more than chance
COVERAGE = {1: 0.7, 2: 0.65}


@pytest.mark.parametrize("revision", [1, 2])
def test_the_intervals_hold_on_seeded_bikes(revision, tmp_path):
    outcomes = [trial.run(seed, revision, tmp_path / str(seed), (40.0, 20.0)) for seed in SEEDS]
    pinned = np.array([o.pinned for o in outcomes])
    inside = np.array([o.inside for o in outcomes])
    names = outcomes[0].names
    frame = [names.index(n) for n in ("mass.sprung_kg", "mass.pitch_inertia_kgm2", "fork.rate_n_per_m")]
    assert pinned[:, frame].all()
    assert not pinned[:, names.index("model.c0b")].any()
    assert inside[pinned].mean() >= COVERAGE[revision], [(o.seed, list(zip(names, o.error, o.ci95 / o.value)))
                                                         for o in outcomes]
    assert all(o.vaf_held > 95.0 for o in outcomes)
