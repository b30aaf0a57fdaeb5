"""Console outputs shown in the docs are what the commands print: every ```console block of
README.md and docs/*.md is run (its `$ sunsim …` lines, in a scratch folder) and its printed
lines compared with the block's, whitespace and the console's line wrapping aside."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

from sunsim.cli import main

ROOT = Path(__file__).resolve().parents[3]
BLOCK = re.compile(r"```console\n(.*?)```", re.S)


def blocks() -> list[tuple[str, str, list[str]]]:
    """(file, command, expected lines) of every console block."""
    out = []
    for path in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        for text in BLOCK.findall(path.read_text()):
            lines = text.strip().splitlines()
            if lines and lines[0].startswith("$ sunsim "):
                out.append((path.name, lines[0][2:], lines[1:]))
    return out


def words(lines: list[str]) -> list[str]:
    return " ".join(lines).split()


@pytest.mark.slow
@pytest.mark.parametrize(("where", "command", "expected"), blocks(),
                         ids=[f"{w}: {c}" for w, c, _ in blocks()])
def test_console_block_is_what_the_command_prints(where, command, expected, tmp_path,
                                                  monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("COLUMNS", "200")
    code = 0
    try:
        main(shlex.split(command)[1:])
    except SystemExit as exc:
        code = exc.code
    assert code in (0, None)
    # progress bars (rich draws them with ━) are live output, not the printed result
    printed = [line for line in capsys.readouterr().out.splitlines() if "━" not in line]
    assert words(printed) == words(expected), f"{where}: update the block of `{command}`"
