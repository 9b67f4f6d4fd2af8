"""The in-process ``mrs``: a command line run through ``tools.cli.main`` with its output
captured — the user's path without a process start for every call."""
import pytest

from tools import cli


@pytest.fixture
def mrs_here(capsys):
    """``mrs_here(*args)`` → (exit code, stdout, stderr)."""
    def run(*args):
        code = cli.main([str(a) for a in args])
        out, err = capsys.readouterr()
        return code, out, err
    return run
