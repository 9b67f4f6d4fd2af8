"""Parameter files: shipped sets load, every value has a source, bad files name the key."""
import math
import tomllib

import pytest

from emulator.plant import layout as L
from emulator.plant.params import (DATA, ParamError, load_bike, load_damper, names, vector)


def test_shipped_sets():
    assert names("bike") == ["g-zero"]
    assert names("damper") == ["rd1005", "spencer1997"]
    for path in DATA.glob("*.toml"):
        doc = tomllib.loads(path.read_text())
        for section in doc.values():
            if isinstance(section, dict):
                for key, entry in section.items():
                    if isinstance(entry, dict):
                        assert entry.get("source", "").strip(), f"{path.name}: {key} has no source"


def test_vector_from_the_g_zero():
    b = load_bike("g-zero")
    p = vector(b, load_damper(b.text["rear.damper"]))
    lever = 0.110 / 0.053
    assert p[L.P_LEVER] == pytest.approx(lever)
    assert p[L.P_KS] == pytest.approx(20000 * lever ** 2)
    assert math.hypot(p[L.P_F_AX], p[L.P_F_AZ]) == pytest.approx(0.6871)
    assert p[L.P_F_AX] == pytest.approx(0.64, abs=1e-3)
    assert p[L.P_R_AX] == pytest.approx(-0.43, abs=1e-3)
    assert p[L.P_DRV_GAIN] == 0.4 and p[L.P_DRV_MAX] == 2.0


def test_unknown_names_list_the_valid_ones():
    with pytest.raises(ParamError, match="unknown damper 'rd9999'; valid: rd1005, spencer1997"):
        load_damper("rd9999")
    with pytest.raises(ParamError, match="unknown bike 'bmx'; valid: g-zero"):
        load_bike("bmx")


def edited(tmp_path, name, old, new):
    text = (DATA / f"{name}.toml").read_text()
    assert old in text
    path = tmp_path / f"{name}-edited.toml"
    path.write_text(text.replace(old, new, 1))
    return path


@pytest.mark.parametrize("old,new,key,what", [
    ("sprung_kg = { value = 85.0", "sprung_kg = { value = -85.0", "mass.sprung_kg", "positive"),
    ("rate_n_per_m = { value = 13000.0", "rate_n_per_m = { value = 0.0", "fork.rate_n_per_m", "positive"),
    ("preload_n = { value = 100.0", "preload_n = { value = \"lots\"", "fork.preload_n", "finite number"),
    ("pitch_inertia_kgm2 = ", "pitch_inertia = ", "mass.pitch_inertia_kgm2", "missing"),
])
def test_bad_bike_files_name_the_file_and_the_key(tmp_path, old, new, key, what):
    path = edited(tmp_path, "g-zero", old, new)
    with pytest.raises(ParamError) as e:
        load_bike(path)
    assert str(path) in str(e.value) and key in str(e.value) and what in str(e.value)


@pytest.mark.parametrize("old,new,key", [
    ("n = { value = 2,", "n = { value = 3,", "model.n"),
    ("beta = { value = 3.63e6", "beta = { value = 5e6", "model.beta"),
    ("c1a = { value = 28300.0", "c1a = { value = 0.0", "model.c1a"),
    (", source = \"LORD Wonder Box: 0-5 V → 0-2 A\" }", " }", "driver.gain"),
])
def test_bad_damper_files_name_the_file_and_the_key(tmp_path, old, new, key):
    path = edited(tmp_path, "rd1005", old, new)
    with pytest.raises(ParamError) as e:
        load_damper(path)
    assert str(path) in str(e.value) and key in str(e.value)


def test_broken_toml_and_missing_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("kind = \"bike\"\n[mass\n")
    with pytest.raises(ParamError, match="not valid TOML"):
        load_bike(bad)
    with pytest.raises(ParamError, match="cannot read"):
        load_bike(tmp_path / "absent.toml")
