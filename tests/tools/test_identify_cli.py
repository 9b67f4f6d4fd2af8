"""``mrs identify grey`` on rides logged through the firmware on the emulated board, the
whole way a user goes: ``mrs run --bike --board-dir``, ``mrs param set``, ``mrs logs
download``, ``mrs identify grey``; and its refusals, each one line and exit 2."""

import numpy as np
import pytest

from emulator.plant.params import bike_damper, load_bike
from emulator.plant.ride import Ride
from tools import cli
from tools.bench import recording
from tools.field import param_files

RNG = np.random.default_rng(16)
SCALE = {"mass.sprung_kg": RNG.uniform(0.8, 0.9), "rear.wheel_rate_n_per_m": RNG.uniform(1.1, 1.25),
         "tyre.rate_n_per_m": RNG.uniform(0.75, 0.9), "model.alpha_a": RNG.uniform(0.8, 0.9),
         "model.c0a": RNG.uniform(1.1, 1.25)}


@pytest.fixture(scope="module")
def rides(tmp_path_factory):
    """A bike whose spring, mass, tyre and damper differ from g-zero's by 10-25 %: one
    ride of 30 s on iso-b-3 with the coil excited, logged at 1 kHz, and one at rest."""
    here = tmp_path_factory.mktemp("identify")
    bike, damper = load_bike("g-zero"), bike_damper(load_bike("g-zero"))
    values = {k: (v * (bike if k in bike.values else damper)[k], "the test's true bike") for k, v in SCALE.items()}
    param_files.write(damper.path, here / "true-damper.toml", {k: v for k, v in values.items() if k.startswith("model")})
    param_files.write(bike.path, here / "true.toml", {k: v for k, v in values.items() if not k.startswith("model")},
                      {"rear.damper": "true-damper.toml"})
    board = here / "board"
    argv = ["run", "--bike", here / "true.toml", "--scenario", "iso-b-3", "--board-dir", board, "--json"]
    assert cli.main([str(a) for a in argv + ["--strategy", "passive-soft", "--duration", "1"]]) == 0
    assert cli.main(["param", "set", "--board-dir", str(board), "log_hz", "1000"]) == 0
    assert cli.main([str(a) for a in argv + ["--strategy", "identify", "--duration", "30"]]) == 0
    still = here / "still"
    still.mkdir()
    block = recording.user_block(1, "passive-soft", log_hz=1000)
    recording.ride(Still(), "passive-soft", 1, 25.0, block, folder=still)
    for folder, out in ((board, here / "rides"), (still, here / "still-rides")):
        assert cli.main(["logs", "download", "--board-dir", str(folder), "--all", "--out", str(out)]) == 0
    return here


class Still:
    name, pedalling, duration_s = "still", False, 25.0

    def ride(self):
        return Ride(speed_ms=0.0)


def identified(rides, mrs_here, folder, free):
    out = rides / folder / "bike.toml"
    out.parent.mkdir()
    code, text, err = mrs_here("identify", "grey", rides / "rides" / "ride-0002.bin", "--free", free,
                               "--out", out)
    assert code == 0, err
    return out, text


def test_the_sprung_mass_comes_back_within_5_percent(rides, mrs_here):
    out, text = identified(rides, mrs_here, "id", "mass.sprung_kg")
    truth = SCALE["mass.sprung_kg"] * 85.0
    got = load_bike(out)["mass.sprung_kg"]
    assert abs(got / truth - 1) < 0.05 and abs(85.0 / truth - 1) > 0.1
    assert "identified from ride-0002.bin" in out.read_text()
    assert out.with_suffix(".png").stat().st_size > 10_000 and "| mass.sprung_kg |" in out.with_suffix(".md").read_text()
    assert "VAF" in text


def test_a_damper_parameter_writes_the_damper_file_beside_the_bike(rides, mrs_here):
    out, _ = identified(rides, mrs_here, "id2", "mass.sprung_kg,model.alpha_a")
    bike = load_bike(out)
    damper = bike_damper(bike)
    assert damper.path == out.with_name("bike-damper.toml")
    truth = SCALE["model.alpha_a"] * 15000.0
    assert abs(damper["model.alpha_a"] / truth - 1) < 0.15, (damper["model.alpha_a"], truth)
    assert "identified from" in damper.path.read_text()


@pytest.mark.parametrize("args, says", [
    (("still-rides/ride-0001.bin", "--free", "mass.sprung_kg,rear.wheel_rate_n_per_m"), "the data cannot identify"),
    (("rides/ride-0002.bin", "--free", "tyre.rate_n_per_m"), "the data cannot identify tyre.rate_n_per_m"),
    (("rides/ride-0001.bin", "--free", "mass.sprung_kg"), "identification needs at least 10 s"),
    (("rides/ride-0002.bin", "--free", "mass.sprung"), "--free mass.sprung: no such parameter"),
    (("rides/ride-0002.bin", "--free", "mass.sprung_kg", "--bound", "mass.sprung_kg=90:120"),
     "excludes its start value 85"),
    (("rides/ride-0002.bin", "--free", "mass.sprung_kg", "--bound", "mass.sprung_kg=90"), "not NAME=LO:HI"),
    (("rides/nope.bin", "--free", "mass.sprung_kg"), "cannot read"),
])
def test_bad_input_is_one_line_and_exit_2(rides, mrs_here, args, says):
    argv = [rides / a if a.endswith(".bin") else a for a in args]
    code, _, err = mrs_here("identify", "grey", *argv, "--out", rides / "bad.toml")
    assert code == 2 and says in err and len(err.strip().splitlines()) == 1, err
    assert not (rides / "bad.toml").exists()


def test_bench_rides_the_bike_it_is_given(rides, mrs_here):
    base = ["bench", "--scenario", "bump-50", "--strategy", "passive-soft", "--json"]
    code, ours, _ = mrs_here(*base, "--bike", rides / "true.toml")
    code2, theirs, _ = mrs_here(*base)
    assert code == code2 == 0 and ours != theirs
    code, _, err = mrs_here(*base, "--bike", rides / "nope.toml")
    assert code == 2 and "nope.toml" in err and len(err.strip().splitlines()) == 1


def test_frf_of_a_known_system_logged_in_a_ride_file(tmp_path, mrs_here):
    """A ride file whose saddle follows the logged current through a known second-order
    K(s) (plus sensor-like noise): mrs identify frf gives K back within 1 dB."""
    from scipy import signal
    from tests.protocol.test_ridelog import _page_of
    fs, w = 1e9 / 1_000_434, 2 * np.pi * 4.0
    num, den = [30.0 * w, 0.0], [1.0, 2 * 0.25 * w, w * w]          # m/s² per A
    rng = np.random.default_rng(5)
    ma = np.repeat(rng.choice([200, 1000], size=4000), 10)
    sysd = signal.cont2discrete(signal.tf2ss(num, den), 1 / fs, method="zoh")
    acc = signal.dlsim((*sysd[:4], 1 / fs), ma / 1000.0)[1].ravel() + 0.1 * rng.standard_normal(len(ma))
    saddle = np.round(4089 * (1 + acc / 9.80665)).astype(int)
    records = [(0, 0, 4089, 0, int(z), 0, 4089, 0, int(m), 0, 12, 0) for z, m in zip(saddle, ma)]
    ride = tmp_path / "ride-0001.bin"
    ride.write_bytes(b"".join(_page_of(records)))
    code, text, err = mrs_here("identify", "frf", ride, "--order", "1/2", "--out", tmp_path / "K.json")
    assert code == 0, err
    import json
    k = json.loads((tmp_path / "K.json").read_text())
    f = np.linspace(0.5, 30, 50)
    s = 2j * np.pi * f
    got = np.polyval(k["num"], s) / np.polyval(k["den"], s)
    want = np.polyval(num, s) / np.polyval(den, s)
    assert np.abs(20 * np.log10(np.abs(got / want))).max() < 1.0
    mid = (f > 1) & (f < 25)                        # where |K| stands well above the noise
    assert np.abs(np.degrees(np.angle(got[mid] / want[mid]))).max() < 10.0  # and its sign
    assert (tmp_path / "K.png").stat().st_size > 10_000 and "poles 4.0" in text


def test_frf_of_a_ride_on_the_road_says_the_coil_does_not_move_the_saddle(rides, mrs_here):
    code, _, err = mrs_here("identify", "frf", rides / "rides" / "ride-0002.bin", "--out", rides / "K.json")
    assert code == 2 and "the road, not the coil, moves the saddle" in err and len(err.splitlines()) == 1


def test_the_bounds_come_from_the_bike_file(rides, mrs_here):
    """A bike file saying the sprung mass lies in 80..90 kg (the true one is below): the
    fit stays inside, says it ended on the bound, and the file it writes keeps them; a
    file whose value lies outside its own range is refused in one line."""
    base = load_bike("g-zero").path.read_text()
    ranged = base.replace('sprung_kg = { value = 85.0,', 'sprung_kg = { value = 85.0, min = 80, max = 90,')
    assert ranged != base
    (rides / "ranged.toml").write_text(ranged)
    out = rides / "ranged-id.toml"
    code, _, err = mrs_here("identify", "grey", rides / "rides" / "ride-0002.bin", "--free", "mass.sprung_kg",
                            "--bike", rides / "ranged.toml", "--out", out)
    assert code == 0, err
    assert "mass.sprung_kg ended on a bound" in err
    got = load_bike(out)
    assert got["mass.sprung_kg"] == pytest.approx(80.0) and got.limits["mass.sprung_kg"] == (80.0, 90.0)
    assert "| 80 .. 90 |" in out.with_suffix(".md").read_text()
    (rides / "wrong.toml").write_text(base.replace('sprung_kg = { value = 85.0,',
                                                   'sprung_kg = { value = 85.0, min = 90, max = 120,'))
    code, _, err = mrs_here("identify", "grey", rides / "rides" / "ride-0002.bin", "--free", "mass.sprung_kg",
                            "--bike", rides / "wrong.toml", "--out", out)
    assert code == 2 and "lies outside its min 90 .. max 120" in err and len(err.strip().splitlines()) == 1


def test_the_users_bound_wins_over_the_bike_files(rides, mrs_here):
    """The file says 80..90 kg, the user widens it with --bound: the fit takes the user's
    bounds and finds the true mass below the file's range (within 5 %), on no bound; the
    file written keeps the user's bounds (the file's would not hold its own value)."""
    base = load_bike("g-zero").path.read_text()
    (rides / "ranged-wide.toml").write_text(
        base.replace('sprung_kg = { value = 85.0,', 'sprung_kg = { value = 85.0, min = 80, max = 90,'))
    out = rides / "wide-id.toml"
    code, _, err = mrs_here("identify", "grey", rides / "rides" / "ride-0002.bin", "--free", "mass.sprung_kg",
                            "--bike", rides / "ranged-wide.toml", "--bound", "mass.sprung_kg=50:95", "--out", out)
    assert code == 0, err
    assert "ended on a bound" not in err
    true = SCALE["mass.sprung_kg"] * load_bike("g-zero")["mass.sprung_kg"]
    got = load_bike(out)
    assert got["mass.sprung_kg"] == pytest.approx(true, rel=0.05) and true < 80
    assert got.limits["mass.sprung_kg"] == (50.0, 95.0)
