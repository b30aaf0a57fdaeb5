"""The rich console the commands print on: at least 120 columns, so tables stay readable when
the output is piped or the terminal is narrow."""

from __future__ import annotations

from rich.console import Console

MIN_WIDTH = 120


def wide_console() -> Console:
    return Console(width=max(Console().width, MIN_WIDTH))
