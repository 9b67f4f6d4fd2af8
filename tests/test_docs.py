"""The repository stands alone: its code and docs cite pages of ``docs/`` that exist
(docs/protocol.md by a section it has), never a file outside it; the README's links and
the docs' links lead somewhere; and the README starts with the two commands."""
import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TEXT = (".py", ".md", ".toml", ".c", ".h", ".txt", ".cfg")
OUTSIDE = re.compile(r"\.\./shared|\bDESIGN\.md|\bPROTOCOL\.md")
PAGE = re.compile(r"\bdocs/([\w-]+\.md)")
# a protocol section cited: "docs/protocol.md §6", or a link "[protocol.md](protocol.md) §6"
SECTION = re.compile(r"protocol\.md\)?\s*§(\d+)")
LINK = re.compile(r"\]\(([^)#\s]+)?(?:#([^)\s]*))?\)")


def slug(heading):
    """A heading's anchor as GitHub makes it."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def anchors(page):
    return {slug(h) for h in re.findall(r"^#+ (.+)$", page.read_text(), re.M)}


def tracked():
    names = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True,
                           check=True).stdout.split()
    return [ROOT / n for n in names if n.endswith(TEXT) and (ROOT / n).is_file()]


def test_nothing_cites_a_file_outside_the_repository():
    hits = [f"{p.relative_to(ROOT)}:{n}" for p in tracked()
            for n, line in enumerate(p.read_text().splitlines(), 1) if OUTSIDE.search(line)]
    assert not hits, hits


def test_every_docs_page_cited_exists_and_every_protocol_section_too():
    sections = set(re.findall(r"^## §(\d+)", (ROOT / "docs" / "protocol.md").read_text(), re.M))
    assert sections >= {str(n) for n in range(1, 8)}
    missing, bad = set(), set()
    for p in tracked():
        text = p.read_text()
        missing |= {m for m in PAGE.findall(text) if not (ROOT / "docs" / m).is_file()}
        bad |= {f"{p.relative_to(ROOT)}: §{s}" for s in SECTION.findall(text) if s not in sections}
    assert not missing and not bad, (missing, bad)


def test_the_readme_and_the_docs_link_to_files_and_headings_that_exist():
    broken = []
    for page in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        for target, anchor in LINK.findall(page.read_text()):
            if re.match(r"[a-z]+://", target):
                continue
            to = page.parent / target if target else page
            if not to.exists():
                broken.append(f"{page.name} → {target}")
            elif anchor and to.suffix == ".md" and anchor not in anchors(to):
                broken.append(f"{page.name} → {target}#{anchor}")
    assert not broken, broken


def test_the_readme_is_a_guide_that_starts_with_the_two_commands():
    lines = (ROOT / "README.md").read_text().splitlines()
    assert lines[:4] == ["```sh", lines[1], lines[2], "```"]
    assert lines[1].startswith("make bench") and lines[2].startswith("make test")
    assert len(lines) <= 300


def test_the_checks_find_what_they_look_for():
    cited = "see " + "../" + "shared/" + "DESIGN" + ".md §3"        # not spelt out: this file is tracked too
    assert OUTSIDE.search(cited)
    assert SECTION.findall("docs/protocol.md §6, [protocol.md](protocol.md)\n§9") == ["6", "9"]
    assert PAGE.findall("see " + "docs/" + "x-y.md and " + "docs/" + "z.md") == ["x-y.md", "z.md"]
    assert LINK.findall("[a](pages/x.md#y) [b](https://e.org) [c](#here)") == \
        [("pages/x.md", "y"), ("https://e.org", ""), ("", "here")]
    assert slug("§6 HIL agent (mode 2): the HAL") == "6-hil-agent-mode-2-the-hal"


def test_the_tuning_pages_table_is_the_firmwares():
    """docs/tuning.md's table of parameters: every row of firmware.params, in order, with
    its id, unit, bounds and default as mrs param shows them."""
    from firmware.params import Params
    from tools.field import parameters

    rows = parameters.table_rows(Params().values)
    doc = re.findall(r"^\| (\d+) \| `(\w+)` \| ([^|]+) \| ([^|]+) \| ([^|]+) \|", (ROOT / "docs" / "tuning.md").read_text(),
                     re.M)
    assert [(int(i), name) for i, name, *_ in doc] == [(r.id, r.name) for r in rows]
    for (_, name, unit, bounds, default), r in zip(doc, rows):
        shown = [r.show(v).replace("-", "−") if r.name not in parameters.ENUMS else str(v)
                 for v in (r.min, r.max)]
        assert bounds.strip().startswith(f"{shown[0]} … {shown[1]}"), (name, bounds)
        assert unit.strip() == (r.unit or "–"), (name, unit)
        shown = r.show(r.default).replace("-", "−")
        assert default.strip() in (shown, f"`{shown}` ({r.default})"), (name, default)
