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
from .common import (
    JSON_OPTION_HELP,
    err_console,
    handle_errors,
    is_tty,
    output_console,
    print_json,
)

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
    as_json: bool = typer.Option(False, "--json", help=JSON_OPTION_HELP),
) -> None:
    """Train the tube of SPEC (a PINN on time collocation points) and write its checkpoint.

    Exit 0 when every constraint holds with the margin at every collocation point (at t = 0
    and t_c, where the tube is pinned to the start and target balls, the constraint itself;
    next to an end ball, or a fleet pair's end, nearer a constraint than the margin, only its
    own margin + 0.5 m/s times the time from that end: docs/train.md), 1 when the
    epoch budget ran out (the checkpoint is still written, marked not converged; a short
    diagnosis says what blocked, where, and what to change in the spec) or the task is proved
    infeasible (nothing written), 2 for bad input, 70 internal error.

    Example: pinstt train specs/omnibot-dynamic.yaml -o runs/omnibot/tube.pt
    """
    spec = load_spec(spec_path)
    if device is not None and device not in DEVICES:
        raise InputError(f"--device must be one of {', '.join(DEVICES)} (got '{device}')")
    out = prepare_output(output)
    console = output_console(as_json)

    from ..errors import TaskInfeasible
    from ..learn.checkpoint import file_sha256, save_tube
    from ..learn.training import train as run_training

    budget = spec.tube.epochs if epochs is None else epochs
    try:
        with _progress_bar(not quiet and not as_json and is_tty(), max(budget, 1)) as update:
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
        if as_json:
            print_json("train", EXIT_TASK_FAILED, ok=False, status="infeasible",
                       reason=exc.reason, blocking=list(exc.blocking), tube_path=None,
                       tube_sha256=None, file_sha256=None)  # fmt: skip
        raise typer.Exit(EXIT_TASK_FAILED) from None
    save_tube(result.tube, out)
    tr = result.tube.metadata["training"]
    name = escape(spec.name or spec_path.stem)
    where = escape(str(out))
    digest = file_sha256(out)
    # the file's bytes are the same for the same spec, seed and pinstt (docs/train.md)
    sha = f"file sha256 {digest[:12]}"
    timing = f"{tr['optimization_time_s']:.2f} s optimizing, {tr['wall_time_s']:.2f} s in all"
    verified = ""
    if tr.get("verified") is not None:
        verified = (f"; verifier: {tr['verified']} after {tr['refinement_rounds']} refinement "
                    "round(s)")  # fmt: skip
    fleet = spec.task.agent_count > 1
    if fleet:
        verified += f"; warm start: {escape(str(tr.get('route', {}).get('method', '')))}"
    else:
        if len(result.attempts) > 1:  # escalation restarted training (docs/train.md)
            verified += (
                f"; {len(result.attempts)} attempts, trained hidden "
                f"{escape(str(list(result.hidden)))}, {result.activation}"
            )
        verified += _route_text(result.route, getattr(result, "route_search_time_s", 0.0))
    agents = f"{spec.task.agent_count} agents, " if fleet else ""
    diagnosis = None
    if result.converged:
        points = f"{len(result.collocation_times)} collocation points"
        met = (f"every constraint and every pair met at the {points}" if fleet
               else f"every constraint met at {points}")  # fmt: skip
        if tr["epochs"] == 0 and not result.collocation_times:  # the warm start met as it was
            met = "the warm start kept as planned (no training needed)"
        console.print(
            f"[green]converged[/green] {name}: {agents}{tr['epochs']} epochs ({timing}), {met}"
            f"{verified}; wrote {where} ({sha})",
            highlight=False,
        )
    else:
        from ..learn.diagnosis import diagnose

        diagnosis = diagnose(spec, result.tube, tr.get("route"))
        spent = (f"stalled after {tr['epochs']} epochs (no progress in the last 1000)"
                 if tr.get("stalled") else f"budget of {tr['epochs']} epochs spent")  # fmt: skip
        violated = "" if fleet else f", {_violated_text(result.violated_points)} points"
        console.print(
            f"[red]not converged[/red] {name}: {agents}{spent} ({timing}), loss "
            f"{tr['final_loss']:.3e}{violated}{verified}; wrote {where} ({sha}, marked not "
            "converged)",
            highlight=False,
        )
        if diagnosis.text():
            console.print(escape(diagnosis.text()), highlight=False)
    choice = tr.get("speed_choice")  # speeds chosen from system.input_limits (robot_speed)
    if choice:
        console.print(escape(str(choice.get("text", ""))), highlight=False)
    code = EXIT_OK if result.converged else EXIT_TASK_FAILED
    if as_json:
        print_json(
            "train",
            code,
            ok=bool(result.converged),
            status="converged" if result.converged else "not_converged",
            tube_path=str(out),
            file_sha256=digest,
            tube_sha256=result.tube.sha256,
            epochs=tr["epochs"],
            final_loss=tr["final_loss"],
            violated_points=tr.get("violated_points", {}),
            verified=tr.get("verified"),
            route=tr.get("route", {}),
            diagnosis=None if diagnosis is None else diagnosis.to_dict(),
            training=tr,
        )
    raise typer.Exit(code)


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
        ) + (f" ({escape(str(route['message']))})" if route.get("message") else "")
    message = str(route.get("message", "")).removeprefix("no route found: ")
    return f"; no route found ({escape(message)}), feasibility undecided"
