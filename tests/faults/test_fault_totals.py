"""docs/faults.md states the campaign's figures (its table and totals); this runs after
the rest of ``tests/faults`` and holds the page to what they measured —
when the whole campaign ran (a selection of it says nothing of the totals)."""
from pathlib import Path

import pytest

from tests.faults.ledger import LEDGER, PLAN

PAGE = Path(__file__).resolve().parents[2] / "docs" / "faults.md"


def readme_row(kind, n, survived, worst, safe, records):
    worst = "–" if worst is None else f"{worst:.1f}"
    return f"| {kind} | {n} | {survived} | {worst} | {safe} | {records} |"


def test_the_faults_page_states_what_the_campaign_measured():
    counts = {kind: sum(line.kind == kind for line in LEDGER.lines) for kind in PLAN}
    if counts != PLAN:
        pytest.skip("only part of the campaign ran")
    text = PAGE.read_text()
    assert LEDGER.total() in text, f"docs/faults.md should say: {LEDGER.total()}"
    for kind, n, survived, worst, safe, records, _ in LEDGER.rows():
        row = readme_row(kind, n, survived, worst, safe, records)
        assert row in text, f"docs/faults.md's table should have: {row}"
