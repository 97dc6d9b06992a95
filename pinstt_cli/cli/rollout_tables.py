"""What ``pinstt simulate`` prints of its rollouts: one robot's table (with its saturation),
or a fleet's with its agents and its closest pairs, chosen by the rollouts' type (single
dispatch: :func:`print_rollouts`), so that the command has one path."""

from __future__ import annotations

from functools import singledispatch
from pathlib import Path
from typing import Any

from rich.markup import escape

from ..outputs.labels import shown_rollouts
from ..sim.rollout_metrics import FleetRollouts
from .common import fmt_cell
from .tables import Column, print_table

TABLE_ROWS = 20


def _size(n: int) -> str:
    return f"{n / 1e6:.1f} MB" if n >= 1e6 else f"{n / 1e3:.0f} kB"


def _rollout_table(console: Any, title: str, cols: list[Column], count: int, satisfied: Any,
                   cells_of: Any) -> None:  # fmt: skip
    """The rollout table of a robot or a fleet: the first rollout, then the failures
    (TABLE_ROWS at most), each row ``cells_of(i)``; and how many rollouts are not shown."""
    rows = shown_rollouts(count, satisfied, TABLE_ROWS)
    print_table(console, title, cols, [cells_of(i) for i in rows])
    if len(rows) < count:
        console.print(f"({count - len(rows)} more rollout(s) not shown)")


def _status(ok: bool) -> str:
    return "[green]ok[/green]" if ok else "[red]violated[/red]"


def _failures(console: Any, summary: dict[str, Any]) -> None:
    for f in summary["failures"][:10]:
        console.print(f"rollout {f['rollout']} violated: {escape(f['reason'])}", highlight=False)


@singledispatch
def print_rollouts(ro: Any, console: Any, title: str, out: Path, log_bytes: int, period: float,
                   guarantee: tuple[bool, Any]) -> dict[str, Any]:  # fmt: skip
    """Print the rollouts (``guarantee``: whether the robots' guarantee holds, and the spec its
    conditions were checked for); returns the rest of the --json document. One robot's
    :class:`~pinstt_cli.sim.rollout_metrics.Rollouts`: its table, then its saturation."""
    json_doc = print_robot(console, ro, title, out, log_bytes, period)
    if ro.input_limits is not None:
        from ..sim.limits import saturation_text

        console.print(saturation_text(ro.summary(), ro.plant, *guarantee), highlight=False)
    return json_doc


@print_rollouts.register
def _(ro: FleetRollouts, console: Any, title: str, out: Path, log_bytes: int, period: float,
      guarantee: tuple[bool, Any]) -> dict[str, Any]:  # fmt: skip
    return print_fleet(console, ro, title, out, log_bytes, period)


def print_robot(console: Any, ro: Any, title: str, out: Path, log_bytes: int,
                period: float) -> dict[str, Any]:  # fmt: skip
    """One robot's rollouts: the table, the visits, the failures, the verdict and saturation;
    returns the rest of the --json document."""
    summary = ro.summary()
    from ..plants import effort_units, input_labels

    labels = input_labels(ro.plant, ro.n, ro.order, ro.u.shape[2])
    l1_unit, _ = effort_units([u for _, u in labels])
    limited = ro.input_limits is not None
    cols = [Column("rollout"), Column("T-RAS", "left"), Column("worst e1"),
            Column("min clear [m]", rank=1), Column("to target [m]", rank=1),
            Column(f"∫‖u‖dt [{l1_unit}]", rank=3),
            *(Column(f"max |{a}| [{u}]", rank=2) for a, u in labels)]  # fmt: skip
    cols += [Column("saturated steps", rank=1)] if limited else []
    nv = len(ro.visits)
    cols += [Column("visits met", rank=1)] if nv else []

    def cells(i: int) -> list[str]:
        m = ro.metrics(i)
        return [
            str(m["rollout"]),
            _status(m["satisfied"]),
            fmt_cell(m["worst_e1"]),
            fmt_cell(m["min_clearance"]),
            # at t_c only: a rollout that stopped early has no state there
            fmt_cell(m["target_distance"] if m["in_tube"] else None),
            fmt_cell(m["effort_l1"]),
            *(fmt_cell(v) for v in m["u_max_inputs"]),
            *([f"{100 * m['saturated_share']:.2g}%"] if limited else []),
            *([f"{sum(m['visited'])}/{nv}"] if nv else []),
        ]  # fmt: skip

    _rollout_table(console, f"rollouts of {title} ({ro.plant})", cols, ro.count, ro.satisfied,
                   cells)  # fmt: skip
    for v in summary["visits"]:  # "visited pick during [3, 4]: 5/5 rollouts"
        console.print(
            f"visited {escape(v['label'])}: {v['visited']}/{v['rollouts']} rollouts",
            highlight=False,
        )
    _failures(console, summary)
    us = 1e6 * (summary["controller_time_per_step"] or 0.0)
    verdict = "[green]all satisfy[/green]" if ro.all_satisfied else "[red]not all satisfy[/red]"
    console.print(
        f"{verdict} the task: {summary['satisfied']}/{summary['rollouts']} rollouts; worst e1 "
        f"{fmt_cell(summary['worst_e1'])}, min clearance {fmt_cell(summary['min_clearance'])} m; "
        f"controller {us:.1f} us/step per rollout; wrote {escape(str(out))} "
        f"({_size(log_bytes)}, states every {period:.4g} s)",
        highlight=False,
    )
    return {
        "plant": ro.plant,
        "inputs": [{"name": a, "unit": u} for a, u in labels],
        "summary": summary,
        "rollouts": [ro.metrics(i) for i in range(ro.count)],
    }


def print_fleet(console: Any, fr: Any, title: str, out: Path, log_bytes: int,
                period: float) -> dict[str, Any]:  # fmt: skip
    """A fleet's rollouts (every agent together): the rollout table with the robots' closest
    pair, the agents' table, the failures and the verdict; returns the rest of the --json
    document (with each agent's own summary and rollouts)."""
    from ..plants import input_labels

    summary = fr.summary()
    first = fr.agent_rollouts[0]
    labels = input_labels(first.plant, first.n, first.order, first.u.shape[2])
    cols = [Column("rollout"), Column("fleet T-RAS", "left"), Column("agents ok"),
            Column("min distance [m]"), Column("closest pair", rank=1),
            Column("at t [s]", rank=2), Column("in own tubes", rank=1)]  # fmt: skip

    def cells(i: int) -> list[str]:
        m = fr.metrics(i)
        return [
            str(m["rollout"]),
            _status(m["satisfied"]),
            f"{sum(m['agents_satisfied'])}/{len(fr.agents)}",
            fmt_cell(m["min_distance"]),
            escape(" / ".join(m["closest_agents"])),
            fmt_cell(m["closest_time"]),
            "yes" if m["in_tubes"] else "no",
        ]  # fmt: skip

    title_line = (f"rollouts of {title} ({len(fr.agents)} {first.plant} agents, "
                  f"separation {fr.separation_m:g} m)")  # fmt: skip
    _rollout_table(console, title_line, cols, fr.count, fr.satisfied, cells)
    acols = [Column("agent", "left"), Column("T-RAS", "left"), Column("worst e1"),
             Column("min clear [m]", rank=1), Column("to target [m]", rank=1)]  # fmt: skip
    arows = []
    for pa in summary["per_agent"]:
        ok = pa["satisfied"] == pa["rollouts"]
        arows.append([
            escape(pa["agent"]),
            f"[{'green' if ok else 'red'}]{pa['satisfied']}/{pa['rollouts']}[/]",
            fmt_cell(pa["worst_e1"]),
            fmt_cell(pa["min_clearance"]),
            fmt_cell(pa["max_target_distance"]),
        ])  # fmt: skip
    print_table(console, "agents", acols, arows)
    _failures(console, summary)
    close = summary["closest"] or {}
    verdict = "[green]all satisfy[/green]" if fr.all_satisfied else "[red]not all satisfy[/red]"
    console.print(
        f"{verdict} the fleet task: {summary['satisfied']}/{summary['rollouts']} rollouts; "
        f"closest robots {escape(' / '.join(close.get('agents', [])))} "
        f"{fmt_cell(summary['min_distance'])} m apart at t={fmt_cell(close.get('time'))} s "
        f"(rollout {close.get('rollout')}); {summary['in_tubes_rollouts']}/{summary['rollouts']} "
        f"with every robot in its own tube; wrote {escape(str(out))} ({log_bytes / 1e3:.0f} kB, "
        f"states every {period:.4g} s)",
        highlight=False,
    )
    return {
        "plant": first.plant,
        "inputs": [{"name": a, "unit": u} for a, u in labels],
        "agents": list(fr.agents),
        "separation_m": fr.separation_m,
        "agent_seeds": list(fr.agent_seeds),
        "summary": summary,
        "rollouts": [fr.metrics(i) for i in range(fr.count)],
        "agent_rollouts": [
            {"agent": name, "summary": r.summary(),
             "rollouts": [r.metrics(i) for i in range(r.count)]}
            for name, r in zip(fr.agents, fr.agent_rollouts, strict=True)
        ],
    }  # fmt: skip
