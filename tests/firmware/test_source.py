"""The firmware's source obeys DESIGN.md §1: integers only, and only hal, protocol's pure
codec and the standard library underneath it."""
import ast
import sys
from pathlib import Path

import pytest

FIRMWARE = Path(__file__).resolve().parents[2] / "firmware"
FORBIDDEN_MODULES = {"math", "numpy", "scipy", "time", "random", "decimal", "fractions",
                     "statistics", "cmath"}
PROJECT = {"hal", "firmware", "protocol", "emulator", "tools"}
ALLOWED_PROJECT = {"hal", "firmware", "protocol"}
SOURCES = sorted(FIRMWARE.rglob("*.py"))


def test_there_is_firmware_to_check():
    assert len(SOURCES) >= 5


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(FIRMWARE)))
def test_no_floats_no_division_no_forbidden_imports(path):
    tree = ast.parse(path.read_text())
    problems = []
    for node in ast.walk(tree):
        where = f"{path.name}:{getattr(node, 'lineno', '?')}"
        if isinstance(node, ast.Constant) and isinstance(node.value, (float, complex)):
            problems.append(f"{where}: float literal {node.value!r}")
        if isinstance(node, (ast.BinOp, ast.AugAssign)) and isinstance(node.op, ast.Div):
            problems.append(f"{where}: true division")
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "float":
            problems.append(f"{where}: float()")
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
            elif top not in PROJECT and top not in sys.stdlib_module_names:
                problems.append(f"{where}: imports {name} (not the standard library)")
    assert not problems, "\n".join(problems)


def test_the_check_itself_catches_violations(tmp_path):
    bad = "import math\nx = 1.5\ny = 3 / 2\nz = float(2)\nimport numpy\nfrom emulator import board\n"
    tree = ast.parse(bad)
    kinds = {type(n).__name__ for n in ast.walk(tree)}
    assert {"Import", "ImportFrom", "Constant", "BinOp", "Call"} <= kinds
    path = tmp_path / "bad.py"
    path.write_text(bad)
    with pytest.raises(AssertionError) as e:
        test_no_floats_no_division_no_forbidden_imports(path)
    for what in ("imports math", "float literal", "true division", "float()", "imports numpy",
                 "layering"):
        assert what in str(e.value)
