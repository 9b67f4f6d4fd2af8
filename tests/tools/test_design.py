"""``mrs design shape`` on a known K(s): the C it writes meets the |T| bound it was asked
for in the band, in float and in Q14 — checked here independently, from the written
parameter file with scipy — and imports into a board; bad input is one line, exit 2."""
import json
import re
import tomllib

import numpy as np
import pytest
from scipy import signal

from tools import cli

W = 2 * np.pi * 4.0
K = {"num": [30.0 * W, 0.0], "den": [1.0, 2 * 0.25 * W, W * W]}
FS = 1e9 / 1_000_434


@pytest.fixture(scope="module")
def designed(tmp_path_factory):
    here = tmp_path_factory.mktemp("design")
    (here / "K.json").write_text(json.dumps(K))
    assert cli.main([str(a) for a in ("design", "shape", here / "K.json", "--band", "2-6", "--target", "-10",
                                      "--sections", "1", "--out", here / "shaped.toml")]) == 0
    return here


def rejection(values, f):
    """|T| of the written C(z) (Q14 and sh_gain) with K discretised by ZOH at the tick rate."""
    sos = np.array([[values[f"sh{k}_{c}"] for c in ("b0", "b1", "b2")] + [2 ** 14] +
                    [values[f"sh{k}_{c}"] for c in ("a1", "a2")] for k in (1, 2, 3)], float) / 2 ** 14
    _, hc = signal.sosfreqz(sos, worN=f, fs=FS)
    kz = signal.cont2discrete((K["num"], K["den"]), 1 / FS, method="zoh")
    _, hk = signal.freqz(np.ravel(kz[0]), kz[1], worN=f, fs=FS)
    return np.abs(1 / (1 + hk * hc * values["sh_gain"] / 1000))


def test_the_written_controller_meets_its_bound_in_q14(designed):
    values = tomllib.loads((designed / "shaped.toml").read_text())
    assert values["strategy"] == "shaped"
    band = np.linspace(2, 6, 80)
    assert 20 * np.log10(rejection(values, band).max()) <= -10
    wide = np.logspace(-1, np.log10(400), 400)
    assert 20 * np.log10(rejection(values, wide).max()) <= 6.5       # --peak 6 and Q14 0.5 dB
    text = (designed / "shaped.md").read_text()
    assert "| 2-6 Hz |" in text and (designed / "shaped.png").stat().st_size > 10_000


def test_the_parameters_import_into_a_board(designed, mrs_here):
    from tools.bench import recording
    board = designed / "board"
    board.mkdir()
    (board / "userblock.bin").write_bytes(recording.user_block(1, "passive-soft"))
    code, _, err = mrs_here("param", "import", designed / "shaped.toml", "--board-dir", board, "--yes")
    assert code == 0, err
    values = tomllib.loads((designed / "shaped.toml").read_text())
    from firmware.params import Params
    from emulator.backends.emulated import UserBlock
    saved = Params()
    assert saved.load(UserBlock(board / "userblock.bin"))
    assert saved["strategy"] == 12 and saved["sh_gain"] == round(values["sh_gain"] * 10)
    assert all(saved[k] == v for k, v in values.items() if k.startswith("sh") and k != "sh_gain")


@pytest.mark.parametrize("model, extra, says", [
    ("missing.json", (), "cannot read"),
    ("bad.json", (), "not a K(s)"),
    ("K.json", ("--band", "6-2"), "0 < F1 < F2"),
    ("K.json", ("--band", "2-6:x"), "weight"),
    ("K.json", ("--band", "2-6", "--target", "-60", "--sections", "1"), "not reached"),
    ("K.json", ("--band", "2-6", "--sections", "4"), "--sections 4"),
])
def test_bad_input_is_one_line_and_exit_2(designed, mrs_here, model, extra, says):
    (designed / "bad.json").write_text("{\"num\": [1]}")
    args = extra if any(a == "--band" for a in extra) else ("--band", "2-6") + tuple(extra)
    code, _, err = mrs_here("design", "shape", designed / model, *args, "--out", designed / "x.toml")
    assert code == 2 and says in err and len(err.strip().splitlines()) == 1, err


def test_the_linear_model_is_the_hand_linearisation():
    """lqr.linearise (the plant's rates, differentiated) against tests/plant/linear_model
    (by hand), the damper without hysteresis or inner spring, on the mechanical states."""
    import sys
    from pathlib import Path
    sys.path.insert(0, str(Path(__file__).parents[1] / "plant"))
    import linear_model as LM
    from emulator.plant import layout as L
    from emulator.plant.equilibrium import equilibrium
    from emulator.plant.params import load_bike
    from tools.design import lqr
    lin = lqr.linearise(load_bike("g-zero"))
    from emulator.plant.params import bike_damper, vector
    bike = load_bike("g-zero")
    p = vector(bike, bike_damper(bike))
    p[L.P_ALA] = p[L.P_ALB] = p[L.P_K0] = 0.0
    hand = LM.matrix(p, equilibrium(p))[:8, :8]
    assert np.allclose(lin.A, hand, rtol=1e-4, atol=1e-3 * np.abs(hand).max())


def test_the_lqr_is_optimal_and_stabilising():
    """Against the Lyapunov equation: the closed loop is stable and its cost
    trace(P_K) grows for any perturbation of K (a Riccati solution's property)."""
    from scipy import linalg
    from emulator.plant.params import load_bike
    from tools.design import lqr
    lin = lqr.linearise(load_bike("g-zero"))
    A, B, C, D = lqr.weighted(lin)
    rho = 1e-4
    K = lqr.gain(lin, rho)
    Acl = A - np.outer(B, K)
    assert np.linalg.eigvals(Acl).real.max() < 0

    def cost(k):
        acl = A - np.outer(B, k)
        if np.linalg.eigvals(acl).real.max() >= 0:
            return np.inf
        ck = C - D * k                                  # a_w = (C − D·K)·x
        Q = np.outer(ck, ck) + rho * np.outer(k, k)
        return np.trace(linalg.solve_continuous_lyapunov(acl.T, -Q))

    base = cost(K)
    rng = np.random.default_rng(2)
    for _ in range(20):
        assert cost(K * (1 + 0.05 * rng.standard_normal(len(K)))) > base


def test_design_lqr_writes_clipped_optimal_gains(tmp_path, mrs_here):
    code, out, err = mrs_here("design", "lqr", "g-zero", "--out", tmp_path / "lqr.toml")
    assert code == 0, err
    demand = float(re.search(r"demand (\d+) mA RMS", out).group(1))
    assert abs(demand - 100) <= 5                                  # --effort's default
    values = tomllib.loads((tmp_path / "lqr.toml").read_text())
    assert values["strategy"] == "clipped-optimal"
    assert values["co_v_saddle"] > 0 and set(values) == {"strategy", "co_v_saddle", "co_v_rel",
                                                         "co_a_saddle", "co_a_rear"}
    code, _, err = mrs_here("design", "lqr", "g-zero", "--effort", "5000", "--out", tmp_path / "x.toml")
    assert code == 2 and "--effort" in err
    code, _, err = mrs_here("design", "lqr", tmp_path / "nope.toml", "--out", tmp_path / "x.toml")
    assert code == 2 and "nope.toml" in err and len(err.strip().splitlines()) == 1
