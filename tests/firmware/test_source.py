"""The firmware's source obeys docs/architecture.md: integers only, and only hal, protocol's pure
codec and the standard library underneath it — checked on every file the firmware
reaches through its imports (the image's payload, ``tools.deploy.image.sources``), not only on
``firmware/``. The pure codec's third-party codecs (``cobs``, ``crcmod``: COBS and the
CRC-16 of docs/protocol.md §2; ``cbor2``: SMP's CBOR bodies, §8; pure functions) are what
the firmware may depend on beyond the standard library; a board in C carries its own."""
import ast
import sys
from pathlib import Path

import pytest

from tools.deploy import image

ROOT = Path(__file__).resolve().parents[2]
FIRMWARE = ROOT / "firmware"
FORBIDDEN_MODULES = {"math", "numpy", "scipy", "time", "random", "decimal", "fractions",
                     "statistics", "cmath"}
PROJECT = {"hal", "firmware", "protocol", "emulator", "tools"}
ALLOWED_PROJECT = {"hal", "firmware", "protocol"}
CODECS = {"cobs", "crcmod", "cbor2"}
SOURCES = [ROOT / name for name in image.sources(ROOT)]


def test_there_is_firmware_to_check_and_what_it_imports():
    assert set(FIRMWARE.rglob("*.py")) < set(SOURCES)
    assert ROOT / "protocol" / "frame.py" in SOURCES and ROOT / "hal" / "board.py" in SOURCES


HAL = [p for p in SOURCES if p.parent.name == "hal"]


def hal_float_names():
    """hal's constants bound to floats (volts, seconds: the emulator's), which the firmware
    must never use."""
    names = set()
    for path in HAL:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Assign) and any(
                    isinstance(c, ast.Constant) and isinstance(c.value, float) for c in ast.walk(node.value)):
                names.update(t.id for t in node.targets if isinstance(t, ast.Name))
                names.update(e.id for t in node.targets if isinstance(t, ast.Tuple)
                             for e in t.elts if isinstance(e, ast.Name))
    return names


def test_the_firmware_uses_none_of_hals_float_constants():
    floats = hal_float_names()
    assert {"ADC_VREF_V", "WATCHDOG_TIMEOUTS_S"} <= floats
    used = [f"{p.relative_to(ROOT)}:{n.lineno} hal.{n.attr}"
            for p in SOURCES if p not in HAL
            for n in ast.walk(ast.parse(p.read_text()))
            if isinstance(n, ast.Attribute) and isinstance(n.value, ast.Name)
            and n.value.id == "hal" and n.attr in floats]
    used += [f"{p.relative_to(ROOT)}:{n.lineno} from hal import {a.name}"
             for p in SOURCES if p not in HAL
             for n in ast.walk(ast.parse(p.read_text()))
             if isinstance(n, ast.ImportFrom) and (n.module or "").split(".")[0] == "hal"
             for a in n.names if a.name in floats]
    assert not used, used


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_floats_no_division_no_forbidden_imports(path):
    tree = ast.parse(path.read_text())
    problems = []
    for node in ast.walk(tree):
        where = f"{path.name}:{getattr(node, 'lineno', '?')}"
        if isinstance(node, ast.Constant) and isinstance(node.value, (float, complex)) \
                and path not in HAL:
            problems.append(f"{where}: float literal {node.value!r}")
        if isinstance(node, (ast.BinOp, ast.AugAssign)) and isinstance(node.op, ast.Div):
            problems.append(f"{where}: true division")
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "float":
            problems.append(f"{where}: float()")
        if isinstance(node, (ast.BinOp, ast.AugAssign)) and isinstance(node.op, ast.Pow):
            exponent = node.right if isinstance(node, ast.BinOp) else node.value
            if not (isinstance(exponent, ast.Constant) and isinstance(exponent.value, int)
                    and exponent.value >= 0):
                problems.append(f"{where}: a power that can be a float (x ** -1, x ** y)")
        names = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            names = [node.module or ""] if node.level == 0 else []
        for name in names:
            top = name.split(".")[0]
            if top in FORBIDDEN_MODULES:
                problems.append(f"{where}: imports {name}")
            elif top in PROJECT and top not in ALLOWED_PROJECT:
                problems.append(f"{where}: imports {name} (layering)")
            elif top not in PROJECT and top not in sys.stdlib_module_names and top not in CODECS:
                problems.append(f"{where}: imports {name} (not the standard library)")
    assert not problems, "\n".join(problems)


def test_the_check_itself_catches_violations(tmp_path):
    bad = ("import math\nx = 1.5\ny = 3 / 2\nz = float(2)\nimport numpy\nfrom emulator import board\n"
           "w = y ** -1\nv = w ** y\nu = w ** 2\n")
    tree = ast.parse(bad)
    kinds = {type(n).__name__ for n in ast.walk(tree)}
    assert {"Import", "ImportFrom", "Constant", "BinOp", "Call"} <= kinds
    path = tmp_path / "bad.py"
    path.write_text(bad)
    with pytest.raises(AssertionError) as e:
        test_no_floats_no_division_no_forbidden_imports(path)
    for what in ("imports math", "float literal", "true division", "float()", "imports numpy",
                 "layering", "bad.py:7: a power", "bad.py:8: a power"):
        assert what in str(e.value)
    assert "bad.py:9" not in str(e.value)
