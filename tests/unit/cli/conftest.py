"""Shared fixtures for the command-line tests."""

import pytest

from sunsim.cli import main


@pytest.fixture
def run_cli(capsys):
    """``run_cli(argv)``: run ``sunsim argv`` in process; (exit code, stdout, stderr)."""

    def run(argv):
        try:
            main(argv)
            code = 0
        except SystemExit as exc:
            code = exc.code
        out = capsys.readouterr()
        return code, out.out, out.err

    return run
