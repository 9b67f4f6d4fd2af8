"""``mrs dyno`` on the command line: JSON shape, the PNG, and one-line errors for bad input."""
import json
import subprocess
import sys

import numpy as np
import pytest

from tools.cli import main


def test_json_is_exactly_the_documented_shape(capsys):
    assert main(["dyno", "--damper", "rd1005", "--freq", "1.59", "--amplitude", "0.005",
                 "--volts", "0", "2.5", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert list(doc) == ["damper", "freq_hz", "amplitude_m", "runs"]
    assert doc["damper"] == "rd1005" and doc["freq_hz"] == 1.59 and doc["amplitude_m"] == 0.005
    assert [list(r) for r in doc["runs"]] == [["volts", "f_max_n", "f_min_n", "f_pp_n"]] * 2
    assert [r["volts"] for r in doc["runs"]] == [0.0, 2.5]
    for r in doc["runs"]:
        assert r["f_pp_n"] == pytest.approx(r["f_max_n"] - r["f_min_n"])


def test_plot_writes_a_png(tmp_path, capsys):
    out = tmp_path / "loops" / "rd1005.png"
    assert main(["dyno", "--damper", "rd1005", "--freq", "2", "--amplitude", "0.01",
                 "--volts", "0", "5", "--plot", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 20_000
    assert "f_pp N" in capsys.readouterr().out


@pytest.mark.parametrize("args,message", [
    (["--damper", "rd2000"], "unknown damper 'rd2000'; valid: rd1005, spencer1997"),
    (["--damper", "rd1005", "--volts", "7"], "--volts 7.0 is out of range for rd1005 (0 to 5.0 V)"),
    (["--damper", "rd1005", "--amplitude", "-0.01"], "--amplitude -0.01 m is out of range"),
    (["--damper", "rd1005", "--freq", "0"], "--freq 0.0 Hz is out of range"),
    (["--damper", "rd1005", "--plot", "loops.jpg"], "name it FILE.png"),
    (["--damper", "/nonexistent/damper.toml"], "/nonexistent/damper.toml: cannot read"),
])
def test_bad_input_is_one_line_and_exit_2(args, message, capsys):
    base = {"--freq": "1", "--amplitude": "0.01", "--volts": "1"}
    argv = ["dyno"] + args
    for k, v in base.items():
        if k not in args:
            argv += [k, v]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err and "Traceback" not in err


def test_console_script_reports_without_traceback():
    r = subprocess.run([sys.executable, "-m", "tools.cli", "dyno", "--damper", "nope", "--freq", "1",
                        "--amplitude", "0.01", "--volts", "1"], capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.startswith("mrs dyno: error: unknown damper")


def test_beside_compares_two_dampers_stroked_alike(tmp_path, capsys):
    """A damper whose α_b is 20 % higher beside the shipped one: at 0 V (u = 0) α_b does
    nothing and the forces agree; at 2.5 V they differ, by what the forces' own RMS
    difference over the last cycle says; the plot draws both."""
    from emulator.plant import dyno
    from emulator.plant.params import load_damper
    from tools.field import param_files
    shipped = load_damper("rd1005")
    stiffer = param_files.write(shipped.path, tmp_path / "stiffer.toml",
                                {"model.alpha_b": (shipped["model.alpha_b"] * 1.2, "test")})
    out = tmp_path / "beside.png"
    argv = ["dyno", "--damper", str(stiffer), "--beside", "rd1005", "--freq", "1.59", "--amplitude", "0.01",
            "--volts", "0", "2.5"]
    assert main(argv + ["--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["beside"]["damper"] == "rd1005"
    a = dyno.run(load_damper(stiffer), 1.59, 0.01, [2.5])
    b = dyno.run(shipped, 1.59, 0.01, [2.5])
    fa, fb = a.force[a.last, 0], b.force[b.last, 0]
    want = np.sqrt(np.mean((fa - fb) ** 2)) / np.sqrt(np.mean(fb ** 2))
    assert doc["runs"][0]["rms_diff"] < 1e-6
    assert doc["runs"][1]["rms_diff"] == pytest.approx(want, rel=1e-9) and want > 0.05
    assert main(argv + ["--plot", str(out)]) == 0
    assert "vs rd1005 (rms)" in capsys.readouterr().out and out.stat().st_size > 20_000
    assert main(["dyno", "--damper", "rd1005", "--beside", "nope", "--freq", "1", "--amplitude", "0.01",
                 "--volts", "1"]) == 2
    assert "unknown damper 'nope'" in capsys.readouterr().err
