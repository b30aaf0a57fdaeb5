"""The ``sunsim`` command line: a thin Typer layer over the Python API.

Each command group lives in its own module and registers itself on :data:`app`.
"""

from __future__ import annotations

import sys

import typer

from sunsim.errors import JitUnavailableError, SunsimInputError

app = typer.Typer(
    name="sunsim",
    help="Physically based optical simulator of spacecraft sun-sensor hardware.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def _register() -> None:
    # Command modules import heavy libraries lazily inside their commands, so --help stays fast.
    from sunsim.cli import accuracy, device, render, scene, study, validate

    for module in (scene, render, accuracy, study, validate, device):
        module.register(app)


def main() -> None:
    """Console-script entry point: one-line errors with exit code 2 for bad input."""
    _register()
    try:
        app(standalone_mode=False)
    except (SunsimInputError, JitUnavailableError) as exc:
        print(f"sunsim: error: {exc}", file=sys.stderr)
        sys.exit(2)
    except typer.Exit as exc:
        sys.exit(exc.exit_code)
    except typer.Abort:
        print("sunsim: aborted", file=sys.stderr)
        sys.exit(130)
    except Exception as exc:  # click usage errors arrive here in non-standalone mode
        import click

        if isinstance(exc, click.exceptions.ClickException):
            exc.show()
            sys.exit(exc.exit_code)
        raise
