"""``pinstt train``: learn the tube of a spec and write its checkpoint."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import typer
from rich.markup import escape

from ..atomic import prepare_output
from ..errors import EXIT_OK, EXIT_TASK_FAILED, InputError
from ..spec import load_spec
from . import app
from .common import console, err_console, handle_errors, is_tty

DEVICES = ("cpu", "cuda")


def _violated_text(violated: dict[str, int]) -> str:
    bad = {k: v for k, v in violated.items() if v}
    if not bad:
        return "none violated"
    return "violated: " + ", ".join(f"{k} {v}" for k, v in bad.items())


@contextlib.contextmanager
def _progress_bar(enabled: bool, budget: int) -> Iterator[Any]:
    """A rich progress bar on stderr (epoch, loss, violated points); None when disabled."""
    if not enabled:
        yield None
        return
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

    bar = Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("epochs  loss {task.fields[loss]}  {task.fields[violated]}"),
        console=err_console,
        transient=True,
    )
    with bar:
        task = bar.add_task("training", total=budget, loss="-", violated="")

        def update(p: Any) -> None:
            label = {"adam": "training", "lbfgs": "L-BFGS", "verify": "verifying"}.get(
                p.phase, "training"
            )
            if p.round:
                label += f" (refinement {p.round})"
            bar.update(
                task,
                completed=min(p.epoch, budget),
                description=label,
                loss=f"{p.loss:.3e}",
                violated=_violated_text(p.violated),
            )

        yield update


@app.command()
@handle_errors
def train(
    spec_path: Path = typer.Argument(..., metavar="SPEC", help="The spec file (YAML)."),
    output: Path = typer.Option(Path("tube.pt"), "-o", "--output", help="Checkpoint to write."),
    device: str | None = typer.Option(
        None, "--device", help="cpu or cuda (default: the spec's tube.device)."
    ),
    seed: int | None = typer.Option(None, "--seed", help="Override tube.seed."),
    epochs: int | None = typer.Option(None, "--epochs", help="Override tube.epochs (budget)."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress bar."),
    route: bool = typer.Option(
        True, "--route/--no-route", help="Plan first (route search, infeasibility proof)."
    ),
) -> None:
    """Train the tube of SPEC (a PINN on time collocation points) and write its checkpoint.

    Exit 0 when every constraint holds with the margin at every collocation point, 1 when the
    epoch budget ran out (the checkpoint is still written, marked not converged), 2 for bad
    input, 70 internal error.

    Example: pinstt train specs/omnibot-dynamic.yaml -o runs/omnibot/tube.pt
    """
    spec = load_spec(spec_path)
    if device is not None and device not in DEVICES:
        raise InputError(f"--device must be one of {', '.join(DEVICES)} (got '{device}')")
    out = prepare_output(output)

    from ..errors import TaskInfeasible
    from ..learn.checkpoint import file_sha256, save_tube
    from ..learn.training import train as run_training

    budget = spec.tube.epochs if epochs is None else epochs
    try:
        with _progress_bar(not quiet and is_tty(), max(budget, 1)) as update:
            result = run_training(
                spec, seed=seed, epochs=epochs, device=device, progress=update, route=route
            )
    except TaskInfeasible as exc:  # proved: no tube exists; nothing is written
        blocking = f" (blocking: {', '.join(exc.blocking)})" if exc.blocking else ""
        console.print(
            f"[red]infeasible (proved)[/red]: {escape(exc.reason)}{escape(blocking)}; "
            f"no tube written ({exc.record.get('time_s', 0.0):.2f} s)",
            highlight=False,
        )
        raise typer.Exit(EXIT_TASK_FAILED) from None
    save_tube(result.tube, out)
    if spec.task.agent_count > 1:  # a fleet's line: its agents, its pairs, its warm start
        _fleet_line(spec, result, out)

    name = escape(spec.name or spec_path.stem)
    where = escape(str(out))
    timing = f"{result.optimization_time_s:.2f} s optimizing, {result.wall_time_s:.2f} s in all"
    verified = ""
    if result.verified is not None:
        verified = (
            f"; verifier: {result.verified} after {result.refinement_rounds} refinement round(s)"
        )
    if len(result.attempts) > 1:  # escalation restarted training (docs/train.md)
        verified += (
            f"; {len(result.attempts)} attempts, trained hidden "
            f"{escape(str(list(result.hidden)))}, {result.activation}"
        )
    verified += _route_text(result.route, getattr(result, "route_search_time_s", 0.0))
    sha = file_sha256(out)[:12]
    if result.converged:
        console.print(
            f"[green]converged[/green] {name}: {result.epochs} epochs ({timing}), every "
            f"constraint met at {len(result.collocation_times)} collocation points{verified}; "
            f"wrote {where} (sha256 {sha})",
            highlight=False,
        )
        raise typer.Exit(EXIT_OK)
    console.print(
        f"[red]not converged[/red] {name}: budget of {result.epochs} epochs spent ({timing}), "
        f"loss {result.final_loss:.3e}, {_violated_text(result.violated_points)} points"
        f"{verified}; "
        f"wrote {where} (sha256 {sha}, marked not converged)"
        f"{'; feasibility undecided' if result.route.get('feasibility') == 'undecided' else ''}",
        highlight=False,
    )
    raise typer.Exit(EXIT_TASK_FAILED)


def _fleet_line(spec: Any, result: Any, out: Path) -> None:
    """A fleet's one line (every agent's constraints and every pair met, or not); exits 0
    converged, 1 not."""
    from ..learn.checkpoint import file_sha256

    tr = result.tube.metadata["training"]
    name = escape(spec.name or out.stem)
    timing = f"{tr['optimization_time_s']:.2f} s optimizing, {tr['wall_time_s']:.2f} s in all"
    verified = ""
    if tr.get("verified") is not None:
        verified = (f"; verifier: {tr['verified']} after {tr['refinement_rounds']} refinement "
                    "round(s)")  # fmt: skip
    how = f"; warm start: {escape(str(tr.get('route', {}).get('method', '')))}"
    sha = file_sha256(out)[:12]
    agents = spec.task.agent_count
    if tr["converged"]:
        console.print(
            f"[green]converged[/green] {name}: {agents} agents, {tr['epochs']} epochs ({timing}),"
            f" every constraint and every pair met at the collocation points{verified}{how}; "
            f"wrote {escape(str(out))} (sha256 {sha})",
            highlight=False,
        )
        raise typer.Exit(EXIT_OK)
    spent = (f"stalled after {tr['epochs']} epochs (no progress in the last 1000)"
             if tr.get("stalled") else f"budget of {tr['epochs']} epochs spent")  # fmt: skip
    console.print(
        f"[red]not converged[/red] {name}: {agents} agents, {spent} ({timing}), loss "
        f"{tr['final_loss']:.3e}{verified}{how}; wrote "
        f"{escape(str(out))} (sha256 {sha}, marked not converged)",
        highlight=False,
    )
    raise typer.Exit(EXIT_TASK_FAILED)


def _route_text(route: dict, seconds: float = 0.0) -> str:
    """How training started (docs/train.md, "Hard tasks"): '' for a clear straight line."""
    method = str(route.get("method", ""))
    if not route or method.startswith("straight line"):
        if route.get("message"):
            return f"; {escape(str(route['message']))}"
        return ""
    if route.get("candidates"):
        return (
            f"; route: {escape(method)}, {route['candidates']} candidate(s) in "
            f"{seconds:.2f} s, trained {escape(str(route.get('candidate')))}"
        )
    return f"; no route found ({escape(str(route.get('message', '')))}), feasibility undecided"
