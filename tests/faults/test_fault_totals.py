"""The README states the campaign's figures (its "Fault campaign" table and totals); this
runs after the rest of ``tests/faults`` and holds the README to what they measured —
when the whole campaign ran (a selection of it says nothing of the totals)."""
from pathlib import Path

import pytest

from tests.faults.ledger import LEDGER, PLAN

README = Path(__file__).resolve().parents[2] / "README.md"


def test_the_readme_states_what_the_campaign_measured():
    counts = {kind: sum(line.kind == kind for line in LEDGER.lines) for kind in PLAN}
    if counts != PLAN:
        pytest.skip("only part of the campaign ran")
    text = README.read_text()
    summary = LEDGER.summary()
    assert all(line.survived for line in LEDGER.lines)
    assert summary[-1] in text, f"README should say: {summary[-1]}"
    for line in summary[1:-1]:
        kind, injected = line[:28].strip(), line[28:37].strip()
        assert f"| {kind} | {injected} |" in text, f"README's table should have: | {kind} | {injected} |"
