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


#: Plain words for typer's Python type names in ``--help`` (typer >= 0.29 prints ``<bool>``,
#: ``<list[str]>``, ``<int range>``): click's own words, as most command lines show them.
TYPE_WORDS = {"int": "INTEGER", "float": "FLOAT", "str": "TEXT", "bool": "BOOLEAN",
              "path": "PATH", "file": "FILE", "directory": "DIR", "dir": "DIR"}


def plain_type(label: str | None) -> str:
    """``<list[str]>`` -> ``TEXT``, ``<int range>`` -> ``INTEGER``, ``<a|b>`` -> ``a|b``."""
    text = (label or "").strip().removeprefix("<").removesuffix(">").strip()
    while text.startswith("list[") and text.endswith("]"):
        text = text[5:-1]
    text = text.removesuffix(" range")
    if "|" in text:  # a choice: its values, not a type
        return text
    return TYPE_WORDS.get(text.lower(), text.upper())


def plain_metavars() -> None:
    """Show plain words instead of Python types in every ``--help`` (idempotent).

    A flag shows no type; an option with its own metavar keeps it; anything else shows
    :func:`plain_type` of typer's label. Older typer versions (no ``display_type_rich``) print
    click's words already and are left alone.
    """
    try:
        from typer.core import TyperArgument, TyperOption
    except ImportError:  # pragma: no cover - an old typer
        return
    if getattr(TyperOption, "_sunsim_plain", False) or not hasattr(TyperOption,
                                                                    "display_type_rich"):
        return

    def option_type(self, ctx):
        if self.metavar is not None:
            return self.metavar
        if self.is_flag and not self.count:
            return ""
        word = plain_type(self.display_type(ctx))
        return word + "..." if self.nargs != 1 else word

    def argument_type(self, ctx):
        return plain_type(self.display_type(ctx))

    TyperOption.display_type_rich = option_type
    TyperArgument.display_type_rich = argument_type
    TyperOption._sunsim_plain = True


def reflow(text: str | None) -> str | None:
    """A docstring as help text: paragraphs kept, the line breaks inside each joined (typer's
    rich mode would print the source's line breaks)."""
    if not text:
        return text
    import inspect

    paragraphs = inspect.cleandoc(text).split("\n\n")
    return "\n\n".join(p if p.startswith("\b") else " ".join(p.split()) for p in paragraphs)


def reflow_help(app) -> None:
    """Give every command and group of ``app`` (recursively) its reflowed help text."""
    for info in app.registered_commands:
        info.help = reflow(info.help or (info.callback.__doc__ if info.callback else None))
    for group in app.registered_groups:
        group.help = reflow(group.help) if isinstance(group.help, str) else group.help
        sub = group.typer_instance
        if isinstance(sub.info.help, str):
            sub.info.help = reflow(sub.info.help)
        reflow_help(sub)
