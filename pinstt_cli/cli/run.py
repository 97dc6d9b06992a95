"""``pinstt run``: train -> verify -> simulate -> report into one folder."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import typer
from rich.markup import escape

from . import app
from .common import (
    JSON_OPTION_HELP,
    err_console,
    handle_errors,
    is_tty,
    output_console,
    print_json,
)

if TYPE_CHECKING:
    from rich.console import Console

    from ..pipeline import RunRecord

_STYLE = {"ok": "green", "failed": "red", "error": "bold red", "not_run": "dim"}


@app.command()
@handle_errors
def run(
    spec_path: Path = typer.Argument(..., metavar="SPEC", help="The spec file (YAML)."),
    out: Path | None = typer.Option(
        None, "-o", "--out", help="Run folder (default: runs/<spec name>)."
    ),
    force: bool = typer.Option(False, "--force", "-f", help="Rerun every stage."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress bar."),
    no_animation: bool = typer.Option(False, "--no-animation", help="Skip the animated GIF."),
    no_figures: bool = typer.Option(
        False, "--no-figures", help="Tables only (no figures; faster, for CI logs)."
    ),
    route: bool = typer.Option(
        True, "--route/--no-route", help="Plan first (route search, infeasibility proof)."
    ),
    as_json: bool = typer.Option(False, "--json", help=JSON_OPTION_HELP),
) -> None:
    """Run train -> verify -> simulate -> report for SPEC into one folder.

    Writes tube.pt, certificate.json, rollout.mcap, report.html, report.md and run.json (each
    stage's inputs and outputs with sha256, status and time). A stage whose inputs are
    unchanged since its last success is skipped (--force reruns it). Stops at the first stage
    that fails and still writes the report of what it has.

    A stage reads the folder's artifacts only for the spec file SPEC: a tube trained for
    another spec, or a certificate of another tube or spec, is not taken as this run's. One
    run per folder at a time: a second is refused at once (exit 2, "run folder DIR is in use
    (pid N)"); the lock file goes away with the run.

    Exit 0 when every stage succeeded, 1 when one failed honestly (not converged, not
    certified, a rollout violated the task), 2 for bad input, 70 internal error.

    Example: pinstt run specs/omnibot-dynamic.yaml
    """
    from ..outputs import lean_matplotlib
    from ..pipeline import run_pipeline
    from ..spec import load_spec
    from .train import _progress_bar

    lean_matplotlib.arm()  # the report stage's figures: matplotlib imported lean

    console = output_console(as_json)

    printed: set[str] = set()  # the lines already printed as their stage ran

    def log(msg: str) -> None:
        printed.add(msg)
        name, _, rest = msg.partition(": ")
        console.print(f"[bold]{escape(name)}[/bold]: {escape(rest)}" if rest else escape(msg))

    spec = load_spec(spec_path)  # bad spec: exit 2 before anything else
    bar = not quiet and not as_json and is_tty()
    with _progress_bar(bar, max(spec.tube.epochs, 1)) as update:
        record = run_pipeline(
            spec_path,
            out,
            force=force,
            log=log,
            animate=not no_animation,
            figures=not no_figures,
            train_progress=update,
            route=route,
        )
    _print_record(record, console, printed)
    if as_json:
        print_json(
            "run",
            record.exit_code,
            ok=record.ok,
            status=record.status,
            out_dir=str(record.out_dir),
            report_path=str(Path(record.out_dir) / "report.html"),
            run=record.to_dict(),
        )
    raise typer.Exit(record.exit_code)


def _print_record(record: RunRecord, console: Console, printed: set[str] = frozenset()) -> None:
    """The stages' status and time, once each: a stage's message is left out when its line
    was printed as the stage ended (``printed``), so nothing is said twice. On a terminal a
    table; piped, one plain line per stage (no wrapping, no box drawing)."""
    from rich.table import Table

    def message(s: Any) -> str:
        said = f"{s.name}: {s.message}" in printed or (  # a skipped stage's line said it
            s.skipped and any(line.startswith(f"{s.name}: skipped") for line in printed)
        )
        return "" if said else s.message

    if not console.is_terminal:
        for s in record.stages:
            time = "-" if s.status == "not_run" else f"{s.elapsed_s:.2f} s"
            skipped = " (skipped)" if s.skipped else ""
            line = f"{s.name}: {s.status}{skipped}, {time}"
            line += f"; {message(s)}" if message(s) else ""
            console.print(line, markup=False, soft_wrap=True)
        _print_verdict(record, console)
        return
    table = Table(title=None, show_edge=False, pad_edge=False)
    table.add_column("stage", no_wrap=True)
    table.add_column("status", no_wrap=True)
    table.add_column("time", justify="right", no_wrap=True)
    table.add_column("message", overflow="fold")
    for s in record.stages:
        style = _STYLE.get(s.status, "")
        status = f"[{style}]{s.status}[/{style}]" + (" [dim](skipped)[/dim]" if s.skipped else "")
        time = "-" if s.status == "not_run" else f"{s.elapsed_s:.2f} s"
        table.add_row(s.name, status, time, escape(message(s)))
    console.print(table)
    _print_verdict(record, console)


def _print_verdict(record: RunRecord, console: Console) -> None:
    verdict = {
        "ok": "[green]ok[/green]",
        "failed": "[red]FAILED[/red]",
        "infeasible": "[red]INFEASIBLE (proved)[/red]",
    }.get(record.status, "[bold red]error[/bold red]")
    html = Path(record.out_dir) / "report.html"
    console.print(f"run {verdict} in {record.elapsed_s:.2f} s; report: {escape(str(html))}")
    if record.status != "ok":
        err_console.print(f"see {escape(str(html))} for what failed", highlight=False)
