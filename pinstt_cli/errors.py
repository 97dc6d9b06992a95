"""Errors that reach the user, and the exit codes they map to.

Exit codes (docs/errors.md): 0 success, 1 the task failed honestly (not certified, T-RAS
violated, training budget spent), 2 bad input (spec, checkpoint, paths), 70 an internal error
(a bug in pinstt: any exception that is not a PinsttError; EX_SOFTWARE of sysexits.h),
130 interrupted. The library raises these; only the CLI turns them into exit codes.
"""

from __future__ import annotations

EXIT_OK = 0
EXIT_TASK_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_INTERNAL = 70  # EX_SOFTWARE: a bug in pinstt, never bad input
EXIT_INTERRUPTED = 130


class PinsttError(Exception):
    """Base class of every error pinstt reports to a user (never with a traceback)."""

    exit_code = EXIT_BAD_INPUT


class InputError(PinsttError):
    """Bad input: a path, an option, a file that cannot be read."""


class SpecError(InputError):
    """A spec failed to parse or validate. Holds every problem found, not just the first.

    Each problem is (file, line, field_path, message) and prints as
    ``file:line: field.path: message``.
    """

    def __init__(self, problems: list[tuple[str, int | None, str, str]]):
        self.problems = list(problems)
        super().__init__("\n".join(self.format_problem(*p) for p in self.problems))

    def __reduce__(self) -> tuple:
        """Pickled as its problems (an exception is otherwise remade from its message, which
        this constructor does not take): one sent between processes arrives whole."""
        return _remake, (type(self), (self.problems,), {})

    @staticmethod
    def format_problem(file: str, line: int | None, field: str, message: str) -> str:
        where = f"{file}:{line}" if line is not None else file
        return f"{where}: {field}: {message}" if field else f"{where}: {message}"


class TaskInfeasible(PinsttError):
    """Proved: no tube exists for the task (exit 1, an honest failure, not bad input).

    ``reason`` names what blocks; ``blocking`` the obstacles that bound the reachable set;
    ``record`` the planning record (search and proof times); the boxes are the prover's removed
    cells at the frontier and its reachable set, for a figure (docs/train.md, "Hard tasks").
    """

    exit_code = EXIT_TASK_FAILED

    def __init__(
        self,
        reason: str,
        *,
        blocking: tuple[str, ...] = (),
        record: dict | None = None,
        blocked_boxes: object = None,
        reachable_boxes: object = None,
    ) -> None:
        self.reason = reason
        self.blocking = tuple(blocking)
        self.record = dict(record or {})
        self.blocked_boxes = blocked_boxes
        self.reachable_boxes = reachable_boxes
        super().__init__(f"infeasible (proved): {reason}")

    def __reduce__(self) -> tuple:
        """Pickled as its reason and keywords (remade from its message alone, the reason would
        read "infeasible (proved): ..." twice and the boxes and record would be lost)."""
        kwargs = {
            "blocking": self.blocking,
            "record": self.record,
            "blocked_boxes": self.blocked_boxes,
            "reachable_boxes": self.reachable_boxes,
        }
        return _remake, (type(self), (self.reason,), kwargs)


class TaskUndecided(PinsttError):
    """No tube was found and none is proved impossible (exit 1): an open end's candidates
    (learn/target_end.py) were each refused, but the task itself may admit a tube."""

    exit_code = EXIT_TASK_FAILED


class ArtifactError(InputError):
    """A checkpoint, certificate or log that is corrupt, mismatched or of an unknown version."""


def _remake(cls: type, args: tuple, kwargs: dict) -> Exception:
    """An error of ``cls`` made again from its constructor's arguments (unpickling)."""
    return cls(*args, **kwargs)
