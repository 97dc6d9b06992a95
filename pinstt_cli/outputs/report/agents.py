"""Several agents side by side, the report's view of a fleet (``task.agents``): every agent in
its own colour (top view, frames and their GIF), the fleet's training, one row per agent (its
certificate's status and weakest margin, its rollouts), the fleet certificate, one row per
rollout and the spec with the agents.

The same functions as :mod:`.detail` (one agent in detail), which
:func:`~.build.build_report` calls on the one path; the pairs' section is
:mod:`.separation`'s. The inputs: the :class:`~pinstt_cli.tube.FleetTube`, the fleet
certificate's JSON data (schema_version 4) and the
:class:`~pinstt_cli.sim.rollout_metrics.FleetRollouts`.
"""

from __future__ import annotations

import math
from typing import Any

from ...spec import Spec, agent_spec, agent_specs, spec_sha256
from ..labels import shown_rollouts
from . import tables
from .assemble import Inputs
from .model import Section, Table
from .tables import TUBE_KINDS, fmt

NAME = "fleet"  # the report's name without a spec name ("unnamed fleet")
PROVES = "fleet"  # what a certificate proves something about
ROLLOUT_ROWS = 20


def feasibility(inp: Inputs) -> list[Section]:
    """The Feasibility section when training proved the fleet infeasible through one agent
    ("agent NAME, even alone: ...", docs/train.md, "Fleets"), for that agent."""
    proof = _infeasible_agent(inp.spec, inp.run or {})
    if proof is None:
        return []
    sub, summary = proof
    figs = inp.fig(
        "feasibility",
        f"Why no tube exists for agent {sub.name}",
        "Even alone, this agent has no tube. Grey: cells where no tube centre can be at "
        "any time of their slab; green: an over-approximation of the centres reachable "
        "from its start at the speed bound. Its target is outside it.",
        lambda: _figures().feasibility(sub, summary.get("blocked_boxes", []),
                                       summary.get("reachable_boxes", [])),
    )  # fmt: skip
    return [Section("Feasibility", (tables.feasibility_table(summary),), tuple(figs))]


def overview(inp: Inputs) -> Section:
    F = _figures()
    spec, tube, fr = inp.spec, inp.tube, inp.rollouts
    over = inp.fig(
        "overview",
        "The fleet: workspace, tubes and trajectories",
        "Every agent in its own colour: its start (dashed) and target (solid) balls, "
        "snapshots of its tube B(c_i(t), r_i(t)) at evenly spaced times, its tube centre "
        "(dotted) and its robots' trajectories (up to 10 rollouts).",
        lambda: F.agents_top_view(spec, tube, fr),
    )
    if spec.dim >= 2 and (tube is not None or fr is not None):
        over += inp.fig(
            "frames",
            "The fleet at evenly spaced times",
            "Each agent's tube ball and robots at t (its colour), the paths so far."
            + (
                " A 3-D fleet: the frames show the x-y plane, the animation the three "
                "projections (x-y, x-z, y-z planes, each labelled) side by side."
                if spec.dim == 3 and inp.animate
                else ""
            ),
            lambda: F.agents_frames_png(spec, tube, fr, inp.frames),
            (lambda: F.agents_animation_gif(spec, tube, fr)) if inp.animate else None,
            cost=1.0 + 0.03 * spec.task.agent_count,  # drawing costs: render_jobs' order
            gif_cost=(3.0 + 0.1 * spec.task.agent_count) * (3 if spec.dim == 3 else 1),
        )
    return Section("Overview", figures=tuple(over))


def training(inp: Inputs) -> Section:
    return Section("Tube and training", (training_table(inp.tube),))


def agents(inp: Inputs) -> list[Section]:
    return [Section("Agents", (agent_table(inp.spec, inp.own, inp.rollouts),))]


def certificate_tables(inp: Inputs) -> tuple[Table, ...]:
    return (certificate_table(inp.certificate or {}),)


def rollouts(inp: Inputs) -> Section:
    """The rollouts' table, each agent's e_1 over time and its inputs (small multiples, the
    worst agents when there are many)."""
    from .. import figures as F

    spec, ro = inp.spec, inp.rollouts
    total = len(ro.agent_rollouts)
    shown = len(F.worst_agents(ro))
    which = f"the {shown} of {total} agents with the largest e_1" if shown < total else "each agent"
    first = ro.agent_rollouts[0]
    names = tables.input_names(first.plant, first.u.shape[2], spec.dim, first.order or None)
    limits = first.input_limits
    figs = inp.fig(
        "e1",
        "Normalized error e_1(t) per agent",
        f"One panel for {which}: e_1 < 1 means the agent is inside its tube; a rollout that "
        "reaches 1 is stopped and reported as violating (black, x where it stopped).",
        lambda: F.agents_e1(spec, ro),
        cost=0.5 + 0.1 * shown,  # a panel per agent shown
    )
    figs += inp.fig(
        "controls",
        "Control inputs per agent",
        f"One panel for {which}: the inputs of its first rollout (held over each step)"
        + ("; dashed: ±system.input_limits." if limits else "."),
        lambda: F.agents_controls(spec, ro, names, limits),
        cost=0.5 + 0.13 * shown,
    )
    return Section("Rollouts", (rollout_table(ro),), tuple(figs))


def spec_tables(spec: Spec, sha256: str | None = None) -> tuple[Table, ...]:
    """The spec's tables as for one robot (agent 0's settings), with the fleet's rows;
    ``sha256``: the spec's (:func:`~pinstt_cli.spec.spec_sha256`) when known."""
    # agent 0's table with the fleet's hash (its last row), not agent 0's own
    out = list(tables.spec_tables(agent_spec(spec, 0), sha256 or spec_sha256(spec)))
    first = out[0]
    rows = [r for r in first.rows if r[0] not in ("start S", "target T")]
    rows.insert(4, ("agents", f"{len(spec.task.agents)}: " + ", ".join(spec.task.agent_names)))
    rows.insert(5, ("separation", f"{fmt(float(spec.task.separation_m))} m"))
    out[0] = Table(first.title, first.headers, tuple(rows), first.note)
    return tuple(out)


# the headline's and the summary's parts
def headline_lead(spec: Spec) -> list[str]:
    return [f"{spec.task.agent_count} agents"]


def certified_extra(cert: dict[str, Any]) -> str:
    """A certified fleet certificate's weakest pair, for the headline."""
    w = cert.get("weakest_pair")
    return f" (weakest pair {' / '.join(w['agents'])}: {fmt(w.get('min_margin'))} m)" if w else ""


def rollouts_verdict(fr: Any) -> tuple[str, bool]:
    return f"{int(fr.satisfied.sum())}/{fr.count} rollouts satisfy the fleet task", bool(
        fr.all_satisfied
    )


def spec_summary(spec: Spec) -> str:
    return (
        f"{spec.name or '—'} ({spec.task.agent_count} agents, n={spec.dim}, "
        f"t_c={fmt(spec.task.horizon)} s)"
    )


def certificate_summary(cert: dict[str, Any]) -> str:
    w = cert.get("weakest_pair")
    txt = str(cert.get("status"))
    if w:
        txt += f", weakest pair {' / '.join(w['agents'])} {fmt(w.get('min_margin'))} m"
    return txt


def rollouts_summary(fr: Any) -> str:
    s = fr.summary()
    return (
        f"{s['satisfied']}/{s['rollouts']} satisfy, closest robots {fmt(s['min_distance'])} m apart"
    )


# the tables
def agent_table(spec: Spec, cert: dict[str, Any] | None, fr: Any) -> Table:
    """Per agent: start, target, its certificate's status and weakest margin, its rollouts."""
    rows = []
    subs = (cert or {}).get("agent_certificates") or []
    runs = None if fr is None else fr.agent_rollouts
    for a, (name, sub) in enumerate(zip(spec.task.agent_names, agent_specs(spec), strict=True)):
        c = subs[a] if a < len(subs) else None
        margin, weakest = _own_margin(c) if c is not None else (None, None)
        row = [
            name,
            tables._ball(sub.task.start),
            tables._ball(sub.task.target),
            "—" if c is None else str(c.get("status")),
            "—" if c is None else f"{fmt(margin)} ({weakest})",
        ]
        if runs is not None:
            r = runs[a]
            row += [
                f"{int(r.satisfied.sum())}/{r.count}",
                fmt(float(r.worst_e1.max())),
                fmt(float(r.min_clearance.min())),
                fmt(float(r.target_distance.max())),
            ]
        rows.append(tuple(row))
    head = ["agent", "start S_i", "target T_i", "certificate", "weakest proved margin [m]"]
    if runs is not None:
        head += ["rollouts ok", "worst e_1", "min clearance [m]", "max to target [m]"]
    note = "" if cert is not None else "No certificate of this fleet: no proved margins."
    return Table("Agents", tuple(head), tuple(rows), note)


def training_table(fleet: Any) -> Table:
    """The fleet's training record (``metadata["training"]``)."""
    tr = fleet.metadata.get("training", {})
    route = tr.get("route") or {}
    pairs: list[tuple[str, Any]] = [
        ("converged", tr.get("converged")),
        ("epochs", tr.get("epochs")),
        ("optimization time", tables.seconds(tr.get("optimization_time_s"))),
        ("wall time", tables.seconds(tr.get("wall_time_s"))),
        ("final loss", tr.get("final_loss")),
        ("refinement rounds", tr.get("refinement_rounds")),
        ("verifier in the loop", tr.get("verified") or "—"),
        ("started from", str(route.get("method") or "—")),
        (
            "agents' tubes",
            f"{len(fleet.agent_tubes)}, hidden {list(fleet.spec.tube.hidden)}, "
            f"{fleet.spec.tube.activation}",
        ),
        ("fleet sha256", fleet.sha256[:16]),
    ]
    return tables._kv("Training", pairs)


def certificate_table(cert: dict[str, Any]) -> Table:
    w = cert.get("weakest_pair") or {}
    ce = cert.get("counterexample")
    pairs: list[tuple[str, Any]] = [
        ("status", str(cert.get("status"))),
        ("agents", ", ".join(cert.get("agents", []))),
        (
            "agents certified",
            f"{sum(c.get('status') == 'certified' for c in cert.get('agent_certificates', []))}"
            f"/{len(cert.get('agent_certificates', []))}",
        ),
        (
            "pairs proved",
            f"{sum(c.get('status') == 'proved' for c in cert.get('constraints', []))}"
            f"/{len(cert.get('constraints', []))}",
        ),
        (
            "weakest pair",
            f"{' / '.join(w.get('agents', []))}: {fmt(w.get('min_margin'))} m" if w else "—",
        ),
        (
            "counterexample",
            "—"
            if not ce
            else f"{ce.get('constraint')} ({', '.join(ce.get('agents', []))}) at t = "
            f"{fmt(ce.get('time'))} s, margin {fmt(ce.get('margin'))}",
        ),
        ("reason", cert.get("reason") or "—"),
        ("elapsed", tables.seconds(cert.get("elapsed_s"))),
        ("tube sha256", str(cert.get("tube_sha256", ""))[:16]),
    ]
    return tables._kv("Fleet certificate", pairs)


def rollout_table(fr: Any) -> Table:
    rows = []
    idx = shown_rollouts(fr.count, fr.satisfied, ROLLOUT_ROWS)
    for i in idx:
        m = fr.metrics(i)
        rows.append(
            (
                str(m["rollout"]),
                "ok" if m["satisfied"] else "violated",
                f"{sum(m['agents_satisfied'])}/{len(fr.agents)}",
                fmt(m["min_distance"]),
                " / ".join(m["closest_agents"]),
                fmt(m["closest_time"]),
                fmt(m["in_tubes"]),
                m["reason"] or "—",
            )
        )
    note = f"{len(idx)} of {fr.count} rollouts shown." if len(idx) < fr.count else ""
    head = (
        "rollout",
        "fleet T-RAS",
        "agents ok",
        "min distance [m]",
        "closest pair",
        "at t [s]",
        "every robot in its tube",
        "first violation",
    )
    return Table("Rollouts", head, tuple(rows), note)


def _figures() -> Any:
    from .. import figures

    return figures


def _infeasible_agent(spec: Spec, run: dict[str, Any]) -> tuple[Spec, dict[str, Any]] | None:
    """(the agent's spec, the train stage's summary) when training proved the fleet
    infeasible through one agent ("agent NAME, even alone: ..."), else None."""
    for stage in run.get("stages", []) or []:
        summary = stage.get("summary") or {}
        reason = str(summary.get("reason", ""))
        if stage.get("name") != "train" or not summary.get("infeasible"):
            continue
        for i, name in enumerate(spec.task.agent_names or ()):
            if reason.startswith(f"agent {name}, "):
                return agent_spec(spec, i), summary
    return None


def _own_margin(cert: dict[str, Any]) -> tuple[float | None, str | None]:
    """An agent certificate's weakest proved margin over its tube constraints and its name."""
    mm = [
        (-math.inf if c.get("min_margin") is None else c["min_margin"], c.get("name"))
        for c in cert.get("constraints", [])
        if c.get("kind") in TUBE_KINDS
    ]
    return min(mm) if mm else (None, None)
