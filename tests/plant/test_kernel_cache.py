"""The kernel cache keeps one folder per version of the emulator's source and prunes the
others once nothing has touched them for an hour (issue 15: 44 of them on one machine)."""
import os
import re
from pathlib import Path

from emulator.plant import jit, simulation

ROOT = Path(__file__).resolve().parents[2]


def test_old_cache_folders_are_pruned_and_the_current_and_a_busy_one_kept(tmp_path):
    now = 1_000_000_000.0
    current = tmp_path / "numba-current"
    folders = {name: tmp_path / f"numba-{name}" for name in ("old", "busy")}
    for name, folder in folders.items():
        folder.mkdir()
        (folder / "kernel.nbi").write_bytes(b"x")
        age = 10 if name == "busy" else 2 * jit.PRUNE_AFTER_S
        os.utime(folder / "kernel.nbi", (now - age, now - age))
        os.utime(folder, (now - 3 * jit.PRUNE_AFTER_S,) * 2)
    current.mkdir()
    os.utime(current, (now - 9 * jit.PRUNE_AFTER_S,) * 2)     # old, but it is this version's
    (tmp_path / "not-numba").mkdir()
    os.utime(tmp_path / "not-numba", (0, 0))
    removed = jit.prune(current, now)
    assert removed == ["numba-old"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["not-numba", "numba-busy", "numba-current"]


def test_the_plant_page_states_the_plants_step_as_the_code_sets_it():
    text = (ROOT / "docs" / "plant.md").read_text()
    step_ms, per_tick = re.search(r"step \(([\d.]+) ms, (\d+) per 1 ms control tick\)", text).groups()
    assert int(per_tick) == simulation.SUBSTEPS and simulation.TICK_S == 1e-3
    assert float(step_ms) == 1e3 * simulation.TICK_S / simulation.SUBSTEPS
