"""The modules of ``tools/`` import one another one way: no cycle, counting the imports
made inside functions too (a lazy import hides a cycle from Python, not from a reader)."""
import ast
from pathlib import Path

TOOLS = Path(__file__).resolve().parents[2] / "tools"


def imports(path):
    """The ``tools`` modules a file imports, anywhere in it."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module:
            if node.module == "tools":
                out |= {a.name for a in node.names}
            elif node.module.startswith("tools."):
                out.add(node.module.split(".")[1])
        elif isinstance(node, ast.Import):
            out |= {a.name.split(".")[1] for a in node.names if a.name.startswith("tools.")}
    return out


def graph():
    modules = {p.stem: p for p in TOOLS.glob("*.py")}
    return {m: imports(p) & modules.keys() for m, p in modules.items()}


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


def test_the_tools_import_one_another_one_way():
    assert cycle(graph()) is None, " -> ".join(cycle(graph()))


def test_a_lazy_import_counts_and_the_cycle_finder_finds_a_cycle(tmp_path):
    lazy = tmp_path / "lazy.py"
    lazy.write_text("import json\nfrom tools import suite\n\ndef run():\n"
                    "    from tools import report\n    import tools.profiler\n")
    assert imports(lazy) == {"suite", "report", "profiler"}
    assert cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": set()}) == ["a", "b", "c", "a"]
    assert cycle({"a": {"b"}, "b": set()}) is None


def test_the_bench_is_split_into_its_ideas():
    g = graph()
    assert {"suite", "report", "profiler"} <= g["bench"]
    assert "bench" not in set().union(*(g[m] for m in g if m != "cli"))
