import pytest

from tests.faults.ledger import LEDGER


@pytest.fixture
def ledger():
    return LEDGER


def pytest_terminal_summary(terminalreporter):
    if LEDGER.lines:
        terminalreporter.section("fault campaign")
        for line in LEDGER.summary():
            terminalreporter.write_line(line)
