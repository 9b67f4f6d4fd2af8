"""The modules of ``tools/`` import one another one way: no cycle, counting the imports
made inside functions too (a lazy import hides a cycle from Python, not from a reader);
the rooms (one a workflow) sit on the shared modules, never the other way; no room holds
over a fifth of the code; and each command's module is named after its command."""
import ast
from pathlib import Path

from tools import cli

TOOLS = Path(__file__).resolve().parents[2] / "tools"


def name(path):
    """``tools/bench/suite.py`` → ``tools.bench.suite``."""
    parts = path.relative_to(TOOLS.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports(path, known):
    """The ``tools`` modules (among ``known``) a file imports, anywhere in it."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == "tools":
            for a in node.names:
                full = f"{node.module}.{a.name}"
                out.add(full if full in known else node.module)
        elif isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.startswith("tools.")}
    return out & known


def graph(root=TOOLS):
    modules = {name(p): p for p in root.rglob("*.py")}
    return {m: imports(p, modules.keys()) - {m} for m, p in modules.items()}


def cycle(g):
    """One import cycle as a list of modules, or None."""
    state = {}

    def visit(m, path):
        state[m] = "open"
        for n in sorted(g[m]):
            if state.get(n) == "open":
                return path[path.index(n):] + [n]
            if n not in state and (found := visit(n, path + [n])):
                return found
        state[m] = "done"
        return None

    for m in sorted(g):
        if m not in state and (found := visit(m, [m])):
            return found
    return None


def room(module):
    """The room a module is in (``bench`` for ``tools.bench.suite``), None for a shared one."""
    parts = module.split(".")
    return parts[1] if len(parts) > 2 else None


def test_the_tools_import_one_another_one_way():
    assert cycle(graph()) is None, " -> ".join(cycle(graph()))


def test_a_lazy_import_counts_and_the_cycle_finder_finds_a_cycle(tmp_path):
    lazy = tmp_path / "lazy.py"
    lazy.write_text("import json\nfrom tools.bench import suite\n\ndef run():\n"
                    "    from tools.bench import report\n    import tools.bench.profiler\n"
                    "    from tools.errors import UserError\n")
    known = {"tools.bench.suite", "tools.bench.report", "tools.bench.profiler", "tools.errors",
             "tools.logs.logs"}
    assert imports(lazy, known) == known - {"tools.logs.logs"}
    assert cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": set()}) == ["a", "b", "c", "a"]
    assert cycle({"a": {"b"}, "b": set()}) is None


def test_the_shared_modules_import_no_room():
    g = graph()
    upward = {m: sorted(n for n in g[m] if room(n)) for m in g if room(m) is None and m != "tools.cli"}
    assert not any(upward.values()), {m: v for m, v in upward.items() if v}


def test_no_room_holds_over_a_fifth_of_the_code():
    lines = {p: len(p.read_text().splitlines()) for p in TOOLS.rglob("*.py")}
    total = sum(lines.values())
    per_room = {}
    for p, n in lines.items():
        if (r := room(name(p))):
            per_room[r] = per_room.get(r, 0) + n
    assert len(per_room) >= 6
    assert max(per_room.values()) <= total / 5, per_room


def test_each_command_is_a_module_named_after_it_in_a_room():
    for command, module in cli.COMMANDS.items():
        path = TOOLS / (module.replace(".", "/") + ".py")
        assert path.is_file() and path.stem == command and path.parent != TOOLS, (command, module)
        sub = next(a for a in cli.parser(command)._actions if a.dest == "command")
        assert set(sub.choices) == {command}, (command, sorted(sub.choices))     # it registers itself


def test_no_module_imports_relatively():
    """Relative imports would slip past the graphs above (which read absolute names)."""
    root = TOOLS.parent
    relative = [str(p.relative_to(root)) for d in ("tools", "emulator", "firmware", "hal", "protocol")
                for p in (root / d).rglob("*.py")
                if any(isinstance(n, ast.ImportFrom) and n.level for n in ast.walk(ast.parse(p.read_text())))]
    assert not relative, relative


def test_the_bench_is_split_into_its_ideas():
    g = graph()
    assert {"tools.bench.suite", "tools.bench.report", "tools.bench.profiler"} <= g["tools.bench.bench"]
    assert "tools.bench.bench" not in set().union(*(g[m] for m in g if m != "tools.cli"))


def project_imports(path):
    """Every module of the project's packages a file imports, anywhere in it."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and not node.level:
            out |= {node.module} | {f"{node.module}.{a.name}" for a in node.names}
        elif isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
    return {m for m in out if m.split(".")[0] in ("emulator", "firmware", "hal", "protocol", "tools")}


def test_the_plant_knows_no_board_and_the_bikes_tools_know_only_the_plant():
    root = TOOLS.parent
    plant = {p: project_imports(p) for p in (root / "emulator" / "plant").glob("*.py")}
    assert not {p.name: sorted(m for m in ms if m.startswith("emulator.") and not m.startswith("emulator.plant"))
                for p, ms in plant.items() if any(m.startswith("emulator.") and not m.startswith("emulator.plant")
                                                  for m in ms)}
    bikes_only = [*(TOOLS / "identify").glob("*.py"), TOOLS / "design" / "lqr.py",
                  TOOLS / "design" / "shaping.py", TOOLS / "design" / "design.py", TOOLS / "bench" / "metrics.py"]
    board = {p.name: sorted(m for m in project_imports(p) if m.startswith("emulator.") and
                            not m.startswith("emulator.plant")) for p in bikes_only}
    assert not any(board.values()), board
