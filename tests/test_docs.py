"""The repository stands alone: its code and docs cite pages of ``docs/`` that exist
(docs/protocol.md by a section it has), never a file outside it; the README's links and
the docs' links lead somewhere; and the README starts with the two commands."""
import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TEXT = (".py", ".md", ".toml", ".c", ".h", ".txt", ".cfg")


def tracked():
    names = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True,
                           check=True).stdout.split()
    return [ROOT / n for n in names if n.endswith(TEXT) and (ROOT / n).is_file()]


def test_nothing_cites_a_file_outside_the_repository():
    outside = re.compile(r"\.\./shared|\bDESIGN\.md|\bPROTOCOL\.md")
    hits = [f"{p.relative_to(ROOT)}:{n}" for p in tracked()
            for n, line in enumerate(p.read_text().splitlines(), 1) if outside.search(line)]
    assert not hits, hits


def test_every_docs_page_cited_exists_and_every_protocol_section_too():
    sections = set(re.findall(r"^## §(\d+)", (ROOT / "docs" / "protocol.md").read_text(), re.M))
    assert sections >= {str(n) for n in range(1, 8)}
    missing, bad = set(), set()
    for p in tracked():
        text = p.read_text()
        missing |= {m for m in re.findall(r"\bdocs/([\w-]+\.md)", text) if not (ROOT / "docs" / m).is_file()}
        bad |= {f"{p.relative_to(ROOT)}: §{s}" for s in re.findall(r"docs/protocol\.md §(\d+)", text)
                if s not in sections}
    assert not missing and not bad, (missing, bad)


def test_the_readme_and_the_docs_link_to_files_that_exist():
    broken = []
    for page in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", page.read_text()):
            if not re.match(r"[a-z]+://", target) and not (page.parent / target).exists():
                broken.append(f"{page.name} → {target}")
    assert not broken, broken


def test_the_readme_is_a_guide_that_starts_with_the_two_commands():
    lines = (ROOT / "README.md").read_text().splitlines()
    assert lines[:4] == ["```sh", lines[1], lines[2], "```"]
    assert lines[1].startswith("make bench") and lines[2].startswith("make test")
    assert len(lines) <= 300


def test_the_checks_find_what_they_look_for():
    cited = "see " + "../" + "shared/" + "DESIGN" + ".md §3"        # not spelt out: this file is tracked too
    assert re.search(r"\.\./shared|\bDESIGN\.md", cited)
    assert re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", "[a](pages/x.md#y) [b](https://e.org)") == \
        ["pages/x.md", "https://e.org"]
