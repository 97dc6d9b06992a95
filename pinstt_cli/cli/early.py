"""``pinstt report``'s drawer, forked as soon as the command line's package is imported.

A report that draws forks a process that imports matplotlib and then builds the report
(:mod:`pinstt_cli.pipeline.drawer`); forked here, before the command line imports typer, rich
and its commands, its half-second import overlaps theirs as well as the loading of the
artifacts. Only for the ``pinstt`` program itself (its console script or ``python -m
pinstt_cli``) running ``report`` with figures (not ``--no-figures``, ``--help`` or shell
completion), and only with a core free (:func:`~pinstt_cli.pipeline.cores.figure_workers`,
decided here: the drawer would be counted later). The report command takes it
(:func:`~pinstt_cli.pipeline.drawer.take_early`); one never taken (bad arguments) is ended at
exit.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

PROGRAMS = ("pinstt", "__main__.py")  # argv[0]: the console script, python -m pinstt_cli
NOT_DRAWING = frozenset({"--no-figures", "-h", "--help"})


def start_report_drawer(argv: list[str] | None = None) -> None:
    """Fork the report's drawer now when ``argv`` (default ``sys.argv``) is a ``pinstt
    report`` that draws and a core is free (see the module)."""
    argv = sys.argv if argv is None else argv
    if not draws(argv):
        return
    one_blas_thread()
    # what the drawer needs as well (numpy, pydantic, the spec's models, the tube), imported
    # once here; the rest (the artifacts' loading, YAML's writer, typer) after the fork
    from .. import spec, tube  # noqa: F401
    from ..outputs import lean_matplotlib
    from ..pipeline import cores
    from ..pipeline.drawer import start_early

    lean_matplotlib.arm()  # the drawer (forked below) imports matplotlib lean
    workers = cores.figure_workers()
    if workers > 1:
        start_early(workers)


def one_blas_thread() -> None:
    """OpenBLAS with one thread in this process and those it forks, unless the user chose
    (``OPENBLAS_NUM_THREADS``): read when numpy loads it, so before numpy is imported, which
    nothing here has done yet (``pinstt_cli`` imports its spec lazily). A report's products
    are small (the proof's are single-threaded anyway: ``proof.blas``); what OpenBLAS's threads
    cost is their start, about 0.1 s of CPU on the other core for each process that imports
    numpy, the core the drawer draws on (the demo's report, ten alternations of whole
    processes: 2.30 against 2.72 s of CPU, 1.46 against 1.64 s of wall)."""
    if "numpy" not in sys.modules:
        os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def draws(argv: list[str]) -> bool:
    """``argv`` is the pinstt program's ``report`` command with figures."""
    return (
        len(argv) >= 2
        and Path(argv[0]).name in PROGRAMS
        and argv[1] == "report"
        and not NOT_DRAWING.intersection(argv[2:])
        and "_PINSTT_COMPLETE" not in os.environ
    )
