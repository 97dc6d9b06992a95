"""``pinstt report``: figures and tables of a run folder (or of explicit artifacts)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import typer
from rich.markup import escape

from ..errors import InputError
from . import app, leave_when_done
from .common import console, handle_errors

if TYPE_CHECKING:
    from ..outputs.report import Report


def print_summary(rep: Report, files: dict[str, Path] | None = None) -> None:
    """The report's summary (shared with ``pinstt run``): a table on a terminal; piped, one
    plain ``label: value`` line per row that never wraps or splits a value."""
    from rich.table import Table

    colour = {None: "blue", True: "green", False: "red"}[rep.ok]
    console.print(f"[{colour}]{escape(rep.headline)}[/{colour}]")
    if not console.is_terminal:
        for label, value in rep.summary:
            console.print(f"{label}: {value}", markup=False, soft_wrap=True)
    else:
        table = Table(show_header=False, box=None, padding=(0, 1))
        table.add_column(style="bold")
        table.add_column()
        for label, value in rep.summary:
            style = {"missing": "yellow", "warning": "bold red"}.get(label, "")
            if value.startswith("not certified for this tube"):
                style = "bold red"
            text = escape(value)
            table.add_row(escape(label), f"[{style}]{text}[/{style}]" if style else text)
        console.print(table)
    if files:
        html = next((p for k, p in files.items() if k.endswith(".html")), None)
        md = next((p for k, p in files.items() if k.endswith(".md")), None)
        figs = sum(1 for k in files if k.endswith(".png"))
        console.print(f"wrote {escape(str(html))} and {escape(str(md))} ({figs} figures)")


@app.command()
@handle_errors
def report(
    run_dir: Path | None = typer.Argument(
        None, metavar="RUN_DIR", help="A run folder (tube.pt, certificate.json, rollout.mcap)."
    ),
    tube: Path | None = typer.Option(None, "--tube", help="A tube checkpoint."),
    certificate: Path | None = typer.Option(None, "--certificate", help="A certificate."),
    rollout: Path | None = typer.Option(None, "--rollout", help="A rollout log (MCAP)."),
    spec: Path | None = typer.Option(
        None, "--spec", help="The spec (needed only without a tube, which carries its spec)."
    ),
    out: Path | None = typer.Option(
        None,
        "-o",
        "--out",
        help="Folder for report.html, report.md, figures/ (default: "
        "RUN_DIR, else the current folder).",
    ),
    no_animation: bool = typer.Option(False, "--no-animation", help="Skip the animated GIF."),
    no_figures: bool = typer.Option(
        False, "--no-figures", help="Tables only (no figures; faster, for CI logs)."
    ),
) -> None:
    """Write report.html (self-contained) and report.md (+ figures/) from whatever exists.

    Any subset of the artifacts works: the report says what is missing. Explicit paths win
    over the run folder's files. A certificate counts only for the tube and spec it names
    (by hash); one of another tube is marked "not certified for this tube" in red. Exit 0
    when the report was written, 2 for bad input, 70 internal error.

    Example: pinstt report runs/omnibot-dynamic
    """
    if run_dir is None and tube is None and certificate is None and rollout is None:
        raise InputError("nothing to report: give a RUN_DIR or --tube/--certificate/--rollout")
    from rich.table import Table  # noqa: F401 - print_summary's, imported while a drawer draws

    from ..outputs import lean_matplotlib
    from ..pipeline import generate_report

    lean_matplotlib.arm()  # if drawn here (no drawer: one core free), matplotlib imported lean
    rep, files = generate_report(
        run_dir,
        tube=tube,
        certificate=certificate,
        rollout=rollout,
        spec=spec,
        out_dir=out,
        animate=not no_animation,
        figures=not no_figures,
    )
    print_summary(rep, files)
    leave_when_done()  # the interpreter's teardown skipped (cli.main)
