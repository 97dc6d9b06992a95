"""What every command shares: error handling at the edge, consoles, shared options."""

from __future__ import annotations

import functools
import sys
from collections.abc import Callable
from typing import Any, TypeVar

import typer
from rich.console import Console

from ..errors import EXIT_BAD_INPUT, EXIT_INTERRUPTED, PinsttError

F = TypeVar("F", bound=Callable[..., Any])

console = Console(highlight=False, soft_wrap=True)
err_console = Console(stderr=True, highlight=False, soft_wrap=True)


def error(message: str) -> None:
    """Print an error for the user on stderr (plain text, no markup interpretation)."""
    err_console.print(f"error: {message}", markup=False, soft_wrap=True)


def handle_errors(fn: F) -> F:
    """Turn library errors into exit codes and one clear message; never a traceback.

    PinsttError -> its exit code (2 for bad input); Ctrl-C -> 130 with one line; any other
    exception is a bug in pinstt: one line saying so, exit 2 (not 1: it is not an honest
    failure of the task).
    """

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except typer.Exit:
            raise
        except PinsttError as exc:
            error(str(exc))
            raise typer.Exit(exc.exit_code) from None
        except KeyboardInterrupt:
            error("interrupted; no partial artifact was written")
            raise typer.Exit(EXIT_INTERRUPTED) from None
        except MemoryError:
            error("out of memory")
            raise typer.Exit(EXIT_BAD_INPUT) from None
        except Exception as exc:  # noqa: BLE001 - the last line of defence at the edge
            error(f"internal error ({type(exc).__name__}: {exc}); please report it")
            raise typer.Exit(EXIT_BAD_INPUT) from None

    return wrapper  # type: ignore[return-value]


def is_tty() -> bool:
    return sys.stderr.isatty()
