"""``mrs identify`` on revision-2 logs (the stroke sensor, ±16 g axles), the intervals'
method against a Monte Carlo reference, and the logs it refuses, each in one line."""
import numpy as np
import pytest

import hal
from emulator.plant.params import bike_damper, load_bike
from tools import cli
from tools.bench import recording, scenarios
from tools.errors import UserError
from tools.identify import grey_box, trial


@pytest.fixture(scope="module")
def rev2(tmp_path_factory):
    """A seeded trial bike ridden on a rev-2 board: 40 s fitted, 20 s held out."""
    here = tmp_path_factory.mktemp("rev2")
    bike, truth = trial.make_bike(7, here)
    fitted, held = trial.ride(bike, 2, here, (40.0, 20.0), seed=7)
    return here, fitted, held, truth


def test_a_rev2_log_is_read_as_rev2_and_the_bike_comes_back(rev2, mrs_here):
    here, fitted, held, truth = rev2
    out = here / "id" / "bike.toml"
    out.parent.mkdir()
    code, text, err = mrs_here("identify", "grey", fitted, held, "--free", ",".join(trial.IDENTIFIED),
                               "--out", out)
    assert code == 0, err
    got = load_bike(out)
    damper = bike_damper(got)
    lines = {line.split()[0]: line for line in text.splitlines() if line.split() and line.split()[0] in truth}
    pinned = [n for n, line in lines.items() if "(95 %)" in line]
    assert {"mass.sprung_kg", "fork.rate_n_per_m"} <= set(pinned)
    for name in pinned:                                     # each truth inside its interval
        value, half = float(lines[name].split()[1]), float(lines[name].split()[3])
        assert abs(value - truth[name]) <= half, lines[name]
        assert (damper if name.startswith("model.") else got)[name] == pytest.approx(value, rel=1e-5)
    # the tarmac ride's strut velocities are a few mm/s: c0b (N·s/m per A) is not pinned,
    # said so, and the damper file keeps the shipped value
    assert "kept: the rides cannot pin it" in lines["model.c0b"]
    assert damper["model.c0b"] == bike_damper(load_bike("g-zero"))["model.c0b"]
    held_vaf = float(text.split("VAF")[-1].split("%")[0])
    assert held_vaf > 95.0
    assert "not pinned: kept" in out.with_suffix(".md").read_text()


def test_the_stroke_is_one_of_the_measurements_on_rev2(rev2):
    _, fitted, _, _ = rev2
    from tools.logs import ridefile
    data = grey_box.data_of([ridefile.load(fitted)])
    assert data.revision == 2 and data.outputs == 3
    assert all(seg.stroke is not None and np.std(seg.stroke) > 1e-5 for seg in data.segments)


def test_a_log_of_another_revision_than_claimed(rev2, mrs_here):
    _, fitted, _, _ = rev2
    for method, extra in (("grey", ("--free", "mass.sprung_kg", "--out", fitted.with_name("x.toml"))),
                          ("frf", ("--out", fitted.with_name("x.json")))):
        code, _, err = mrs_here("identify", method, fitted, "--board", "rev1", *extra)
        assert code == 2 and "logged on a rev2 board, not the rev1 --board says" in err, err
        assert len(err.strip().splitlines()) == 1


def test_rides_of_two_revisions_are_not_fitted_together(rev2, tmp_path):
    from tools.logs import ridefile
    _, fitted, _, _ = rev2
    one = ridefile.load(fitted)
    other = ridefile.load(fitted)
    other.revision = 1
    with pytest.raises(UserError, match="revisions 1 and 2"):
        grey_box.data_of([one, other])


@pytest.fixture(scope="module")
def faulted(tmp_path_factory):
    """A rev-2 ride whose saddle sensor was disconnected from the start: the firmware
    latches the fault and holds the coil at its fail-safe current."""
    here = tmp_path_factory.mktemp("faulted")
    block = recording.user_block(3, "identify", revision=2, log_hz=1000)
    (here / "board").mkdir()
    recording.ride(scenarios.load()["tarmac-4"], "identify", 3, 25.0, block, folder=here / "board",
                   instrument=lambda board: board.inject_fault(hal.CH_SADDLE_Z, "disconnected"), revision=2)
    assert cli.main(["logs", "download", "--board-dir", str(here / "board"), "--all", "--out", str(here)]) == 0
    return sorted(here.glob("ride-*.bin"))[-1]


def test_a_ride_in_fail_safe_says_which_sensor(faulted, mrs_here):
    for method, extra in (("grey", ("--free", "mass.sprung_kg", "--out", faulted.with_name("x.toml"))),
                          ("frf", ("--out", faulted.with_name("x.json")))):
        code, _, err = mrs_here("identify", method, faulted, *extra)
        assert code == 2 and "the coil was in fail-safe" in err and "saddle_z railed" in err, err
        assert len(err.strip().splitlines()) == 1
    assert not faulted.with_name("x.toml").exists() and not faulted.with_name("x.json").exists()


def test_the_block_covariance_holds_where_the_plain_one_does_not():
    """Least squares of y = a + b·t on AR(1) noise (correlation 0.98 a sample, 50 samples'
    correlation time): over 300 replications the slope's spread is the reference. The
    plain s²(JᵀJ)⁻¹ understates it a hundredfold; the block sandwich over 40 blocks ten
    correlation times long is within 25 %, and its 95 % intervals hold 90-98 % of the time."""
    from scipy import signal
    rng = np.random.default_rng(4)
    n, rho = 20000, 0.98
    t = np.linspace(-1, 1, n)
    J = np.column_stack((np.ones(n), t))
    slopes, plain, block = [], [], []
    for _ in range(300):
        e = signal.lfilter([np.sqrt(1 - rho ** 2)], [1, -rho], rng.standard_normal(n))
        coef, *_ = np.linalg.lstsq(J, e, rcond=None)
        r = e - J @ coef
        slopes.append(coef[1])
        plain.append(r @ r / (n - 2) * np.linalg.inv(J.T @ J)[1, 1])
        block.append(grey_box.block_covariance(J, r, 500)[1, 1])
    truth = np.var(slopes)
    assert np.median(plain) < truth / 10
    assert 0.75 < np.median(block) / truth < 1.25
    assert 0.90 <= np.mean(np.abs(slopes) <= 1.96 * np.sqrt(block)) <= 0.98


@pytest.mark.parametrize("code, says", [(1234, "saddle_z reads one code (1234) the whole ride"),
                                        (-32768, "saddle_z reads at the ADC's rail for 100% of the ride")])
def test_a_dead_channel_without_a_fault_word_is_refused(rev2, code, says):
    """A log whose saddle channel is dead though the fault word stayed clear (an older
    firmware, a monitor that missed it): refused in one line, never fitted."""
    import dataclasses
    from tools.logs import ridefile
    _, fitted, _, _ = rev2
    rf = ridefile.load(fitted)
    codes = rf.codes.copy()
    codes[:, hal.CH_SADDLE_Z] = code
    dead = dataclasses.replace(rf, codes=codes)
    assert not dead.faults.any()
    with pytest.raises(UserError, match="its sensor is disconnected") as e:
        grey_box.check([dead], ["ride-0002.bin"])
    assert says in str(e.value) and "\n" not in str(e.value)
