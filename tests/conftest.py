"""Test configuration: Dr.Jit kernels are cached inside the work tree."""

import os
from pathlib import Path

os.environ.setdefault("DRJIT_CACHE_DIR", str(Path(__file__).resolve().parents[1] / ".drjit-cache"))

import pytest

from sunsim.cli import main

SLOW_FOLDERS = ("system", "validation")


def pytest_collection_modifyitems(items):
    """Everything under tests/system and tests/validation renders, so it is slow: ``pytest -m
    "not slow"`` runs the unit tests alone, in well under a minute."""
    for item in items:
        parts = Path(str(item.fspath)).relative_to(Path(__file__).parent).parts
        if parts[0] in SLOW_FOLDERS:
            item.add_marker(pytest.mark.slow)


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
