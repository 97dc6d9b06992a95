"""``pinstt simulate`` on a fleet's checkpoint: simulate every agent together, write the fleet's
log, print the rollouts (with the robots' pairwise separation) and each agent's line."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer
from rich.markup import escape
from rich.table import Table

from ..errors import EXIT_OK, EXIT_TASK_FAILED
from ..outputs.labels import shown_rollouts
from .common import fmt_cell, lipschitz_speed_check, print_json

TABLE_ROWS = 20


def fleet_speed_check(spec: Any, cert: Any) -> str | None:
    """Each agent's input-limit check (its own certificate's Lipschitz bounds): the first
    warning or note, printed; the message to keep in the log (None when all are ok)."""
    from ..spec import agent_specs

    subs = agent_specs(spec)
    certs = getattr(cert, "agent_certificates", None) or [None] * len(subs)
    for name, sub, c in zip(spec.task.agent_names, subs, certs, strict=True):
        check = lipschitz_speed_check(sub, c, who=f"agent {escape(name)}: ")
        if check is not None and check.level != "ok":
            return f"agent {name}: {check.message}" if check.level == "warning" else None
    return None


def simulate_fleet_command(
    fleet: Any,
    spec: Any,
    out: Path,
    status: str,
    cert: Any,
    stride: int,
    step: float,
    start_ns: int,
    as_json: bool,
    console: Any,
    progress_bar: Any,
    options: dict[str, Any],
) -> None:
    """Simulate, write the log, print; exits 0 when every rollout satisfies the fleet task."""
    from ..outputs.mcap_log import write_rollouts
    from ..plants import input_labels
    from ..sim.simulation import simulate

    warned = fleet_speed_check(spec, cert)
    with progress_bar as progress:
        fr = simulate(fleet, spec, record_every=stride, progress=progress, **options)
    write_rollouts(
        out,
        fr,
        fleet,
        spec=spec,
        certificate_status=status,
        speed_check=warned,
        log_start_ns=start_ns,
    )
    log_bytes = out.stat().st_size
    summary = fr.summary()
    first = fr.agent_rollouts[0]
    labels = input_labels(first.plant, first.n, first.order, first.u.shape[2])

    table = Table(
        title=f"rollouts of {escape(spec.name or out.stem)} ({len(fr.agents)} "
        f"{escape(first.plant)} agents, separation {fr.separation_m:g} m)"
    )
    cols = [
        "rollout",
        "fleet T-RAS",
        "agents ok",
        "min distance [m]",
        "closest pair",
        "at t [s]",
        "in own tubes",
    ]
    for col in cols:
        table.add_column(escape(col), justify="left" if "T-RAS" in col else "right", no_wrap=True)
    rows = shown_rollouts(fr.count, fr.satisfied, TABLE_ROWS)  # the first, then the failures
    for i in rows:
        m = fr.metrics(i)
        table.add_row(
            str(m["rollout"]),
            "[green]ok[/green]" if m["satisfied"] else "[red]violated[/red]",
            f"{sum(m['agents_satisfied'])}/{len(fr.agents)}",
            fmt_cell(m["min_distance"]),
            escape(" / ".join(m["closest_agents"])),
            fmt_cell(m["closest_time"]),
            "yes" if m["in_tubes"] else "no",
        )
    console.print(table)
    if len(rows) < fr.count:
        console.print(f"({fr.count - len(rows)} more rollout(s) not shown)")
    agents = Table(title="agents")
    for col in ("agent", "T-RAS", "worst e1", "min clear [m]", "to target [m]"):
        agents.add_column(col, justify="left" if col in ("agent", "T-RAS") else "right")
    for pa in summary["per_agent"]:
        ok = pa["satisfied"] == pa["rollouts"]
        agents.add_row(
            escape(pa["agent"]),
            f"[{'green' if ok else 'red'}]{pa['satisfied']}/{pa['rollouts']}[/]",
            fmt_cell(pa["worst_e1"]),
            fmt_cell(pa["min_clearance"]),
            fmt_cell(pa["max_target_distance"]),
        )
    console.print(agents)
    for f in summary["failures"][:10]:
        console.print(f"rollout {f['rollout']} violated: {escape(f['reason'])}", highlight=False)
    close = summary["closest"] or {}
    verdict = "[green]all satisfy[/green]" if fr.all_satisfied else "[red]not all satisfy[/red]"
    console.print(
        f"{verdict} the fleet task: {summary['satisfied']}/{summary['rollouts']} rollouts; "
        f"closest robots {escape(' / '.join(close.get('agents', [])))} "
        f"{fmt_cell(summary['min_distance'])} m apart at t={fmt_cell(close.get('time'))} s "
        f"(rollout {close.get('rollout')}); {summary['in_tubes_rollouts']}/{summary['rollouts']} "
        f"with every robot in its own tube; wrote {escape(str(out))} ({log_bytes / 1e3:.0f} kB, "
        f"states every {stride * step:.4g} s)",
        highlight=False,
    )
    code = EXIT_OK if fr.all_satisfied else EXIT_TASK_FAILED
    if as_json:
        print_json(
            "simulate",
            code,
            ok=fr.all_satisfied,
            log_path=str(out),
            log_bytes=log_bytes,
            log_state_period_s=stride * step,
            certificate_status=status,
            plant=first.plant,
            inputs=[{"name": a, "unit": u} for a, u in labels],
            agents=list(fr.agents),
            separation_m=fr.separation_m,
            agent_seeds=list(fr.agent_seeds),
            summary=summary,
            rollouts=[fr.metrics(i) for i in range(fr.count)],
            agent_rollouts=[
                {
                    "agent": name,
                    "summary": r.summary(),
                    "rollouts": [r.metrics(i) for i in range(r.count)],
                }
                for name, r in zip(fr.agents, fr.agent_rollouts, strict=True)
            ],
        )
    raise typer.Exit(code)
