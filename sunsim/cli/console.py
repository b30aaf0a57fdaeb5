"""The rich console the commands print on: at least 120 columns, so tables stay readable when
the output is piped or the terminal is narrow."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager

from rich.console import Console

MIN_WIDTH = 120


def wide_console() -> Console:
    return Console(width=max(Console().width, MIN_WIDTH))


@contextmanager
def staged_progress(console: Console) -> Iterator[Callable[[str, int, int], None]]:
    """Rich progress bars, one per named stage; yields ``progress(stage, done, total)``."""
    from rich.progress import BarColumn, Progress, TaskProgressColumn, TimeElapsedColumn

    with Progress("[progress.description]{task.description}", BarColumn(),
                  TaskProgressColumn(), TimeElapsedColumn(), console=console,
                  transient=True) as bar:
        tasks: dict[str, int] = {}

        def progress(stage: str, done: int, total: int) -> None:
            if stage not in tasks:
                tasks[stage] = bar.add_task(stage, total=max(total, 1))
            bar.update(tasks[stage], completed=done, total=max(total, 1))

        yield progress
