"""The ``pinstt`` command line: a thin Typer layer over the library.

Each command lives in its own module here and only parses, calls one library function, writes
and prints. Heavy imports (torch, matplotlib, mcap) happen inside the commands, so
``pinstt --help`` and ``pinstt validate`` start instantly.
"""

from __future__ import annotations

from .early import start_report_drawer

# `pinstt report` that draws: its drawer forked before the imports below (cli.early)
start_report_drawer()

import importlib  # noqa: E402
import sys  # noqa: E402

import typer  # noqa: E402

from .._version import __version__  # noqa: E402
from ..errors import EXIT_INTERRUPTED  # noqa: E402
from .help_format import install as _install_help_format  # noqa: E402

_install_help_format()

app = typer.Typer(
    name="pinstt",
    help="Learn, certify and follow spatiotemporal tubes for temporal reach-avoid-stay tasks.\n\n"
    "Exit codes: 0 success, 1 the task failed honestly, 2 bad input, 70 internal error "
    "(a bug in pinstt), 130 interrupted.",
    no_args_is_help=True,
    add_completion=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
    context_settings={"help_option_names": ["-h", "--help"]},
)


_done = [False]  # set by leave_when_done(): nothing left for the interpreter's teardown


def leave_when_done() -> None:
    """Called by a command that has written and printed everything (``pinstt report``): when
    it then succeeds, the process ends at once (:func:`_leave_now`) instead of tearing the
    interpreter down, which frees every module's objects one by one (matplotlib, numpy,
    pydantic...): about 0.15 s of a report's CPU and wall time that no one waits for. Only
    through :func:`main`, the console script (not for ``app`` called in a process that goes
    on, e.g. tests); files are written and closed by then (atomic writes), stdout and stderr
    flushed."""
    _done[0] = True


def _version(value: bool) -> None:
    if value:
        typer.echo(f"pinstt {__version__}")
        raise typer.Exit(0)


@app.callback()
def _root(
    version: bool = typer.Option(
        False, "--version", callback=_version, is_eager=True, help="Print the version."
    ),
) -> None:
    """pinstt: learn, certify and follow spatiotemporal tubes (PINSTT)."""


# Each command module registers itself on `app`; this order is the order of `pinstt --help`.
COMMAND_MODULES = ("validate", "train", "verify", "simulate", "report", "run", "batch", "export")
for _module in COMMAND_MODULES:
    importlib.import_module(f"{__name__}.{_module}")


def main() -> None:
    _accept_click_completion_order()
    _done[0] = False
    try:
        app()
    except SystemExit as exc:
        if exc.code == EXIT_INTERRUPTED:
            _leave_now(EXIT_INTERRUPTED)
        if _done[0] and exc.code in (None, 0):
            _leave_now(0)
        raise


def _leave_now(code: int) -> None:
    """After a Ctrl-C the command has cleaned up and said so: exit at once with ``code``.

    The interpreter's teardown after an interrupted training (torch, BLAS and OpenMP threads,
    rich's console) can take a second SIGINT path and end the process with -SIGINT instead of
    130 (seen in about one run in six); the exit code is part of the contract (docs/errors.md).
    """
    import contextlib
    import os

    for stream in (sys.stdout, sys.stderr):
        # a reader gone (`| head`) or a closed stream: nothing more can reach it, and the
        # exit code stays the command's
        with contextlib.suppress(OSError, ValueError):
            stream.flush()
    os._exit(code)


def _accept_click_completion_order() -> None:
    """Typer reads ``_PINSTT_COMPLETE=source_bash``; click's documentation (and most guides)
    write ``bash_source``. Accept both orders (docs/cli.md, "Shell completion")."""
    import os

    value = os.environ.get("_PINSTT_COMPLETE", "")
    shell, _, instruction = value.partition("_")
    if shell in ("bash", "zsh", "fish") and instruction in ("source", "complete"):
        os.environ["_PINSTT_COMPLETE"] = f"{instruction}_{shell}"
