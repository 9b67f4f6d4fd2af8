"""``mrs design estimator``: its leverage is the bike file's wheel travel over shock stroke,
its replay of the estimator is what the board computed on the same ride, its crossover
is the least of a curve that rises both ways, and bad input is one line, exit 2."""
import tomllib

import numpy as np
import pytest

from emulator.plant.params import load_bike
from firmware.params import BY_NAME
from tools import cli
from tools.design import estimator_design
from tools.errors import UserError

GZERO = load_bike("g-zero").path


def bike_with(tmp_path, stroke_m):
    text = GZERO.read_text().replace("shock_stroke_m = { value = 0.053,", f"shock_stroke_m = {{ value = {stroke_m},")
    assert text != GZERO.read_text()
    path = tmp_path / "bike.toml"
    path.write_text(text)
    return path


def test_the_leverage_is_the_wheel_travel_over_the_shock_stroke(tmp_path):
    assert estimator_design.leverage(load_bike("g-zero"))[0] == round(1000 * 0.110 / 0.053)
    assert estimator_design.leverage(load_bike(str(bike_with(tmp_path, 0.044))))[0] == 2500
    with pytest.raises(UserError, match="outside the estimator's 1.000 .. 4.000"):
        estimator_design.leverage(load_bike(str(bike_with(tmp_path, 0.025))))      # 4.4


@pytest.mark.parametrize("revision, stroke_m", [(1, None), (2, None), (2, 0.044)])
def test_the_replay_is_what_the_board_estimated_on_the_ride(tmp_path, revision, stroke_m):
    """On g-zero and on a bike of leverage 2.5 (the board's leverage its own, not the
    default's 2.075)."""
    bike = GZERO if stroke_m is None else bike_with(tmp_path, stroke_m)
    seen = []

    def booted(app):
        law = app.strategy
        command = law.command

        def watched(s):
            ma = command(s)
            seen.append((law.estimator.x, law.estimator.v))
            return ma
        law.command = watched
    lever = estimator_design.leverage(load_bike(str(bike)))
    r = estimator_design.ride(str(bike), estimator_design.design_scenario("iso-d-5"), 5, 1.0, lever[1],
                              revision, booted)
    got = estimator_design.replay(r, lever[0], BY_NAME["est_blend"].default)
    assert len(got) == len(r.signals) == len(r.v_true) + 1 > 900
    assert np.array_equal(got, np.array(seen[:len(got)], dtype=float))
    # and on rev 2 it follows the plant's strut, a tick behind it (5 and 7 % of the rate's
    # spread on the two bikes; a tick off either way on g-zero, 14 and 20 %)
    cx, _, cv, v_rms, v_sd = estimator_design.compare(r, got)
    if revision == 2:
        assert cx > 0.99 and cv > 0.99 and v_rms < 0.1 * v_sd
    else:
        assert np.isnan(cx) and 0.3 < cv < 0.9


def test_the_crossover_is_the_least_error_in_proportion_to_each_roads_spread():
    # road 2 is rougher: its errors are larger, but only in proportion do they count
    table = {b: [(1.0 + (b - 6) ** 2, 10.0, 0.1), (300.0 + 5 * (b - 2) ** 2, 1000.0, 0.1)] for b in range(9)}
    assert min(table, key=lambda b: sum(rms for rms, _, _ in table[b])) == 3
    assert estimator_design.least(table) == 6


def test_a_stroke_longer_than_the_potentiometer_measures_is_refused(tmp_path, mrs_here):
    code, _, err = mrs_here("design", "estimator", bike_with(tmp_path, 0.070), "--out", tmp_path / "e.toml")
    assert code == 2 and "70 mm shock stroke is past what rev 2's potentiometer measures (65 mm" in err
    assert err.count("\n") == 1 and not (tmp_path / "e.toml").exists()


def test_mrs_design_estimator_writes_the_least_error_crossover_and_it_imports(tmp_path, mrs_here):
    from emulator.backends.emulated import UserBlock
    from firmware.params import Params
    from tools.bench import recording
    bike, out = bike_with(tmp_path, 0.044), tmp_path / "est.toml"
    code, printed, err = mrs_here("design", "estimator", bike, "--seconds", "2", "--out", out)
    assert code == 0, err
    values = tomllib.loads(out.read_text())
    assert values["leverage"] == 2.5
    table = {}
    for line in printed.splitlines():
        cells = line.split()
        if cells and cells[0].isdigit():          # b, Hz, then RMS "mm/s" (sd) per road
            table[int(cells[0])] = float(cells[3]) / float(cells[5].strip("()")) + \
                float(cells[6]) / float(cells[8].strip("()"))
    assert sorted(table) == list(range(9))
    b = values["est_blend"]
    assert table[b] == min(table.values())
    # neither end of the range: the potentiometer's noise at 159 Hz, the accelerometers' drift at 0.6 Hz
    assert table[0] > 1.2 * table[b] and table[8] > 1.2 * table[b]
    board = tmp_path / "board"
    board.mkdir()
    (board / "userblock.bin").write_bytes(recording.user_block(1, "observer", bike=str(bike), revision=2))
    code, _, err = mrs_here("param", "import", out, "--board-dir", board, "--yes")
    assert code == 0, err
    saved = Params()
    assert saved.load(UserBlock(board / "userblock.bin"))
    assert saved["leverage"] == 2500 and saved["est_blend"] == b


@pytest.mark.parametrize("args, message", [
    (["nope", "--out", "e.toml"], "unknown bike 'nope'"),
    (["g-zero", "--out", "e.txt"], "a parameter file is a .toml"),
    (["g-zero", "--seconds", "1", "--out", "e.toml"], "--seconds 1: 2 to 60"),
    (["g-zero", "--out", "nowhere/e.toml"], "no folder nowhere"),
])
def test_bad_input_is_one_line(tmp_path, capsys, monkeypatch, args, message):
    monkeypatch.chdir(tmp_path)
    assert cli.main(["design", "estimator", *args]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
