"""``pinstt train`` and ``pinstt verify`` for a fleet (``task.agents``): what they print."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import typer
from rich.markup import escape
from rich.table import Table

from ..errors import EXIT_OK, EXIT_TASK_FAILED, TaskInfeasible
from .common import console, print_json


def train_fleet_command(spec: Any, out: Path, seed: Any, epochs: Any, device: Any,
                        update: Any, route: bool) -> None:  # fmt: skip
    """Train, write the fleet checkpoint, print one line; exits 0 converged, 1 not."""
    from ..learn.checkpoint import file_sha256, save_tube
    from ..learn.training import train

    try:
        fleet = train(spec, seed=seed, epochs=epochs, device=device, progress=update,
                      route=route).tube  # fmt: skip
    except TaskInfeasible as exc:
        console.print(f"[red]infeasible (proved)[/red]: {escape(exc.reason)}; no tube written",
                      highlight=False)  # fmt: skip
        raise typer.Exit(EXIT_TASK_FAILED) from None
    save_tube(fleet, out)
    tr = fleet.metadata["training"]
    name = escape(spec.name or out.stem)
    timing = f"{tr['optimization_time_s']:.2f} s optimizing, {tr['wall_time_s']:.2f} s in all"
    plan = tr.get("route", {})
    verified = ""
    if tr.get("verified") is not None:
        verified = (f"; verifier: {tr['verified']} after {tr['refinement_rounds']} refinement "
                    "round(s)")  # fmt: skip
    how = f"; warm start: {escape(str(plan.get('method', '')))}"
    sha = file_sha256(out)[:12]
    agents = len(fleet.tubes)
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


def _margin(x: float) -> str:
    return "-inf" if x == -math.inf else f"{x:.4g}"


def verify_fleet_command(fleet: Any, out: Path, budgets: tuple[int, float | None, int],
                         as_json: bool, console: Any, style: dict[str, str]) -> None:  # fmt: skip
    """Verify, write the fleet certificate, print the agents and the weakest pairs.

    ``budgets``: (max_depth, time_budget, max_pieces) as ``pinstt verify`` takes them."""
    from ..atomic import atomic_write_text
    from ..proof.verification import verify
    from ..spec import spec_sha256

    max_depth, time_budget, max_pieces = budgets
    cert = verify(fleet, max_depth=max_depth, time_budget=time_budget, max_pieces=max_pieces)
    atomic_write_text(out, cert.to_json())
    table = Table(title=f"agents of {escape(fleet.spec.name or out.stem)}")
    table.add_column("agent")
    table.add_column("proved min margin (m)", justify="right")
    table.add_column("proved max speed (m/s)", justify="right")
    table.add_column("status")
    for name, c in zip(fleet.agents, cert.agent_certificates, strict=True):
        st = style.get(c.status, "")
        v = c.speed_limit("center")
        top = "—" if v is None else ("inf" if v.max_speed == math.inf else f"{v.max_speed:.4g}")
        table.add_row(escape(name), _margin(c.min_margin), top, f"[{st}]{c.status}[/{st}]")
    console.print(table)
    pairs = sorted(cert.constraints, key=lambda p: (p.min_margin, p.sampled_margin))
    ptable = Table(title=f"separation: the {min(5, len(pairs))} weakest of {len(pairs)} pairs")
    ptable.add_column("pair")
    ptable.add_column("proved min margin (m)", justify="right")
    ptable.add_column("weakest piece, mid t (s)", justify="right")
    ptable.add_column("status")
    for p in pairs[:5]:
        st = style.get(p.status, "")
        ptable.add_row(escape(" / ".join(p.agents)), _margin(p.min_margin),
                       f"{p.worst_time:.4g}", f"[{st}]{p.status}[/{st}]")  # fmt: skip
    console.print(ptable)
    st = style[cert.status]
    line = f"[{st}]{cert.status}[/{st}]: {len(fleet.agents)} agents, {cert.elapsed_s:.3f} s"
    if cert.counterexample is not None:
        cex = cert.counterexample
        unit = "m/s" if cex.constraint.startswith("speed:") else "m"
        line += (f"; counterexample: {escape(cex.constraint)} ({escape(', '.join(cex.agents))})"
                 f" at t={cex.time:.6g} s (margin {cex.margin:.4g} {unit})")  # fmt: skip
    elif cert.status == "inconclusive":
        line += f"; stopped: {escape(str(cert.reason))}"
    console.print(f"{line}; wrote {escape(str(out))}", highlight=False)
    code = EXIT_OK if cert.status == "certified" else EXIT_TASK_FAILED
    if as_json:
        print_json("verify", code, ok=code == EXIT_OK, status=cert.status,
                   certificate_path=str(out), tube_sha256=fleet.sha256,
                   spec_sha256=spec_sha256(fleet.spec),
                   certificate=json.loads(out.read_text(encoding="utf-8")))  # fmt: skip
    raise typer.Exit(code)
