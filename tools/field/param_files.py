"""Writing the plant's parameter files (``emulator/plant/data``): a file copied with some
of its values replaced, each new one with its own ``source`` (its unit, min and max
kept, or the ones given), every other line (comments, units, the other sources) kept as it was, so that an identified bike reads and diffs
like the file it came from. The copy is parsed and checked again before it is written.
"""
import re
import tomllib
from pathlib import Path

from tools.errors import UserError

_SECTION = re.compile(r"^\s*\[([^\]]+)\]\s*$")


def _quote(text):
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def replaced(text, values, strings=None, limits=None):
    """The text of a parameter file with ``values`` ({"section.key": (number, source)})
    and ``strings`` ({"section.key": text}) replaced, and the min and max of the keys in
    ``limits`` ({"section.key": (min, max)}: the bounds a fit was given) in place of the
    file's; UserError for a key it lacks."""
    strings, limits = strings or {}, limits or {}
    lines = text.splitlines(keepends=True)
    section = None
    left = set(values) | set(strings)
    for i, line in enumerate(lines):
        m = _SECTION.match(line)
        if m:
            section = m.group(1).strip()
            continue
        key = line.split("=", 1)[0].strip() if "=" in line else None
        name = f"{section}.{key}"
        if name in values:
            number, source = values[name]
            unit = re.search(r'unit\s*=\s*("(?:[^"\\]|\\.)*")', line)
            if name in limits:
                kept = f", min = {float(limits[name][0])!r}, max = {float(limits[name][1])!r}"
            else:
                kept = "".join(f", {k} = {m.group(1)}" for k in ("min", "max")
                               if (m := re.search(rf"\b{k}\s*=\s*([-+0-9.eE]+)", line)))
            unit_part = f", unit = {unit.group(1)}" if unit else ""
            lines[i] = (f"{key} = {{ value = {float(number)!r}{kept}{unit_part}, "
                        f"source = {_quote(source)} }}\n")
            left.discard(name)
        elif name in strings:
            lines[i] = f"{key} = {_quote(strings[name])}\n"
            left.discard(name)
    if left:
        raise UserError(f"no key {', '.join(sorted(left))} in the parameter file")
    return "".join(lines)


def write(source_path, out_path, values, strings=None, limits=None):
    """Write ``out_path``: the file at ``source_path`` with ``values`` (and ``limits``)
    replaced."""
    text = replaced(Path(source_path).read_text(), values, strings, limits)
    tomllib.loads(text)
    try:
        Path(out_path).write_text(text)
    except OSError as e:
        raise UserError(f"{out_path}: cannot write ({e.strerror})") from None
    return Path(out_path)
