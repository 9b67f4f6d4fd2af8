"""How ride quality moves with damping on this bike: the evidence behind the bench's
ride-quality figures.

    .venv/bin/python benchmarks/damping.py [--seed N]

Rides the bench's rough-road scenarios with the passive current swept from 0 A up, and
with the continuous skyhook's gain swept, and the pedalling scenario with the passive
current swept (bob energy). Prints Wk RMS (or bob energy) per setting, so a reader can see
whether any amount of controllable force lowers the index below the softest setting.
"""
import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tools.bench import recording, scenarios, suite  # noqa: E402


def index(name, strategy, seed, **params):
    sc = scenarios.SCENARIOS[name]
    block = recording.user_block(seed, strategy, **params)
    return suite.run_pair((sc, strategy, seed, sc.duration_s, block, "g-zero", 1)).metrics


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args(argv)
    currents = (0, 50, 100, 200, 400, 700, 1000)
    gains = (0, 250, 500, 1000, 2000, 4000)
    for name in ("iso-c-5", "iso-d-5", "iso-c-3", "iso-d-8"):
        passive = [index(name, "passive-soft", a.seed, soft_ma=c)["wk_rms_saddle_ms2"] for c in currents]
        sky = [index(name, "skyhook-cont", a.seed, sky_gain=g)["wk_rms_saddle_ms2"] for g in gains]
        print(f"{name}: Wk RMS (m/s²) with a fixed current, mA " +
              "  ".join(f"{c}:{w:.3f}" for c, w in zip(currents, passive)))
        print(f"{' ' * len(name)}  skyhook-cont, gain mA per m/s    " +
              "  ".join(f"{g}:{w:.3f}" for g, w in zip(gains, sky)))
    bob = [index("pedalling-90", "passive-soft", a.seed, soft_ma=c)["bob_energy_j"] for c in currents]
    print("pedalling-90: bob energy (J) with a fixed current, mA " +
          "  ".join(f"{c}:{e:.3f}" for c, e in zip(currents, bob)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
