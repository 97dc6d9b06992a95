"""A fleet's report (``task.agents``): :func:`build_fleet_report`, called by
:func:`.build.build_report` for a fleet spec.

Inputs as for one robot, for a fleet: the :class:`~pinstt_cli.tube.FleetTube`, the fleet
certificate's JSON data (schema_version 4) and the
:class:`~pinstt_cli.sim.rollout_metrics.FleetRollouts`. Sections: the run, the overview (every
agent in its own colour: top view, frames and, with ``animate``, their animated GIF), the
agents (per agent: its certificate's status and weakest margin, its rollouts), the separation
(the tubes' least pair margin and the robots' least pairwise distance over time; the weakest
pairs of the certificate with the robots' closest approach), the certificate, the rollouts and
the spec.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ...spec import Spec, spec_sha256
from ..labels import shown_rollouts
from . import tables
from .assemble import assemble_report, why
from .model import FigureItem, Report, Section, Table
from .tables import NOT_FOR_THIS_TUBE, TUBE_KINDS, fmt

WEAKEST_PAIRS = 10  # rows of the weakest-pairs table
ROLLOUT_ROWS = 20


def build_fleet_report(
    spec: Spec,
    *,
    tube: Any = None,
    certificate: dict[str, Any] | None = None,
    certificate_problem: str | None = None,
    rollouts: Any = None,
    run: dict[str, Any] | None = None,
    missing: list[str],
    warnings: list[str],
    sources: dict[str, str] | None = None,
    animate: bool = True,
    frames: int = 6,
    figures: bool = True,
) -> Report:
    """The fleet's report (see the module doc; the arguments as build_report's)."""
    from .. import figures as F

    def fig(key: str, title: str, caption: str, draw: Any, gif: Any = None) -> list[FigureItem]:
        if not figures:
            return []
        return [FigureItem(key, title, caption, F.png(draw()), gif() if gif else None)]

    own = certificate if certificate_problem is None else None
    fr = rollouts
    sections: list[Section] = []
    if run is not None:
        sections.append(Section("Run", (tables.run_table(run),)))
        proof = _infeasible_agent(spec, run)
        if proof is not None:  # proved through one agent: no fleet can (docs/train.md)
            sub, summary = proof
            figs = fig(
                "feasibility",
                f"Why no tube exists for agent {sub.name}",
                "Even alone, this agent has no tube. Grey: cells where no tube centre can be at "
                "any time of their slab; green: an over-approximation of the centres reachable "
                "from its start at the speed bound. Its target is outside it.",
                lambda: F.feasibility(sub, summary.get("blocked_boxes", []),
                                      summary.get("reachable_boxes", [])),
            )  # fmt: skip
            sections.append(
                Section("Feasibility", (tables.feasibility_table(summary),), tuple(figs))
            )
    over = fig(
        "overview",
        "The fleet: workspace, tubes and trajectories",
        "Every agent in its own colour: its start (dashed) and target (solid) balls, "
        "snapshots of its tube B(c_i(t), r_i(t)) at evenly spaced times, its tube centre "
        "(dotted) and its robots' trajectories (up to 10 rollouts).",
        lambda: F.fleet_top_view(spec, tube, fr),
    )
    if spec.dim >= 2 and (tube is not None or fr is not None):
        over += fig(
            "frames",
            "The fleet at evenly spaced times",
            "Each agent's tube ball and robots at t (its colour), the paths so far."
            + (
                " A 3-D fleet: the frames show the x-y plane, the animation the three "
                "projections (x-y, x-z, y-z planes, each labelled) side by side."
                if spec.dim == 3 and animate
                else ""
            ),
            lambda: F.fleet_frames(spec, tube, fr, frames),
            (lambda: F.fleet_animation_gif(spec, tube, fr)) if animate else None,
        )
    sections.append(Section("Overview", figures=tuple(over)))
    if tube is not None:
        sections.append(Section("Tube and training", (training_table(tube),)))
    else:
        sections.append(Section("Tube and training", missing=why(missing, "tube")))
    sections.append(Section("Agents", (agent_table(spec, own, fr),)))

    proved = None
    if own is not None and own.get("weakest_pair"):
        proved = own["weakest_pair"].get("min_margin")
    sep_figs = []
    if tube is not None or fr is not None:
        sep_figs = fig(
            "separation",
            "Separation over time",
            "Black: the least margin over all pairs of the tubes, ‖c_i − c_j‖ − r_i − "
            "r_j − separation (≥ 0: the tubes are apart by the separation); dashed: "
            "the certificate's proved lower bound. Orange: the robots' least "
            "pairwise distance per rollout at the recorded samples; dotted red: the "
            "separation. Robots inside their own tubes are always more than the "
            "separation apart.",
            lambda: F.separation_plot(spec, tube, fr, proved),
        )
    # only this fleet's certificate gives proved pair margins (another's: none, a warning)
    pairs = pair_table(own, fr) if own is not None or fr is not None else None
    foreign = "" if certificate_problem is None else f"{NOT_FOR_THIS_TUBE}: no proved margins"
    sections.append(
        Section(
            "Separation",
            (pairs,) if pairs else (),
            tuple(sep_figs),
            missing="" if pairs else why(missing, "certificate"),
            warning=foreign,
        )
    )
    if certificate is not None:
        warning = ""
        if certificate_problem is not None:
            warning = (
                f"{NOT_FOR_THIS_TUBE.upper()}: {certificate_problem}. The certificate "
                "below is shown for reference only; it proves nothing about this fleet."
            )
        sections.append(Section("Certificate", (certificate_table(certificate),), warning=warning))
    else:
        sections.append(Section("Certificate", missing=why(missing, "certificate")))
    if fr is not None:
        sections.append(Section("Rollouts", (rollout_table(fr),)))
    else:
        sections.append(Section("Rollouts", missing=why(missing, "rollouts")))
    sections.append(Section("Spec", spec_tables(spec)))

    headline, ok = _headline(spec, tube, certificate, fr, certificate_problem)
    return assemble_report(
        title=f"pinstt report: {spec.name or 'unnamed fleet'}",
        headline=headline,
        ok=ok,
        sections=sections,
        summary=_summary(spec, tube, certificate, fr, missing, certificate_problem),
        missing=missing,
        warnings=list(warnings),
        certificate_problem=certificate_problem,
        sources=sources,
    )


def _infeasible_agent(spec: Spec, run: dict[str, Any]) -> tuple[Spec, dict[str, Any]] | None:
    """(the agent's spec, the train stage's summary) when training proved the fleet
    infeasible through one agent ("agent NAME, even alone: ..."), else None."""
    from ...spec import agent_spec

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


def agent_table(spec: Spec, cert: dict[str, Any] | None, fr: Any) -> Table:
    """Per agent: start, target, its certificate's status and weakest margin, its rollouts."""
    rows = []
    subs = (cert or {}).get("agent_certificates") or []
    for a, ag in enumerate(spec.task.agents):
        c = subs[a] if a < len(subs) else None
        margin, name = _own_margin(c) if c is not None else (None, None)
        row = [
            ag.name,
            tables._ball(ag.start),
            tables._ball(ag.target),
            "—" if c is None else str(c.get("status")),
            "—" if c is None else f"{fmt(margin)} ({name})",
        ]
        if fr is not None:
            r = fr.agent_rollouts[a]
            row += [
                f"{int(r.satisfied.sum())}/{r.count}",
                fmt(float(r.worst_e1.max())),
                fmt(float(r.min_clearance.min())),
                fmt(float(r.target_distance.max())),
            ]
        rows.append(tuple(row))
    head = ["agent", "start S_i", "target T_i", "certificate", "weakest proved margin [m]"]
    if fr is not None:
        head += ["rollouts ok", "worst e_1", "min clearance [m]", "max to target [m]"]
    note = "" if cert is not None else "No certificate of this fleet: no proved margins."
    return Table("Agents", tuple(head), tuple(rows), note)


def pair_table(cert: dict[str, Any] | None, fr: Any) -> Table | None:
    """The weakest pairs of the certificate (proved margin, where, status) and the robots'
    closest approach per pair over all rollouts; without a certificate, the closest pairs."""
    closest: dict[tuple[str, str], tuple[float, float]] = {}
    if fr is not None and fr.count:
        for p in range(fr.pairs.shape[0]):
            k = int(np.argmin(fr.pair_min_distance[:, p]))
            a, b = fr.pair_names(p)
            closest[(a, b)] = (float(fr.pair_min_distance[k, p]), float(fr.pair_min_time[k, p]))
    rows = []
    if cert is not None and cert.get("constraints"):
        cons = sorted(
            cert["constraints"],
            key=lambda c: -math.inf if c.get("min_margin") is None else c["min_margin"],
        )
        for c in cons[:WEAKEST_PAIRS]:
            key = (c["agents"][0], c["agents"][1])
            d, t = closest.get(key, (None, None))
            rows.append(
                (
                    " / ".join(key),
                    fmt(c.get("min_margin")),
                    fmt(c.get("worst_time")),
                    str(c.get("status")),
                    fmt(c.get("sampled_margin")),
                    fmt(d),
                    fmt(t),
                )
            )
        title = f"The {len(rows)} weakest of {len(cons)} pairs"
        head = (
            "pair",
            "proved min margin [m]",
            "weakest piece, mid t [s]",
            "status",
            "sampled margin [m]",
            "robots' closest [m]",
            "at t [s]",
        )
        note = (
            "margin = ‖c_i − c_j‖ − r_i − r_j − separation, proved over [0, t_c]; the "
            "robots' closest approach is over every simulation step of every rollout."
        )
        return Table(title, head, tuple(rows), note)
    if not closest:
        return None
    for key, (d, t) in sorted(closest.items(), key=lambda kv: kv[1][0])[:WEAKEST_PAIRS]:
        rows.append((" / ".join(key), fmt(d), fmt(t)))
    return Table(
        "The closest pairs of robots",
        ("pair", "closest [m]", "at t [s]"),
        tuple(rows),
        "No certificate: the robots' closest approach over every step of every rollout.",
    )


def training_table(fleet: Any) -> Table:
    """The fleet's training record (``metadata["training"]``)."""
    tr = fleet.metadata.get("training", {})
    route = tr.get("route") or {}
    pairs: list[tuple[str, Any]] = [
        ("converged", tr.get("converged")),
        ("epochs", tr.get("epochs")),
        ("optimization time", f"{fmt(tr.get('optimization_time_s'))} s"),
        ("wall time", f"{fmt(tr.get('wall_time_s'))} s"),
        ("final loss", tr.get("final_loss")),
        ("refinement rounds", tr.get("refinement_rounds")),
        ("verifier in the loop", tr.get("verified") or "—"),
        ("started from", str(route.get("method") or "—")),
        (
            "agents' tubes",
            f"{len(fleet.tubes)}, hidden {list(fleet.spec.tube.hidden)}, "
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
        ("elapsed", f"{fmt(cert.get('elapsed_s'))} s"),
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


def spec_tables(spec: Spec) -> tuple[Table, ...]:
    """The spec's tables as for one robot (agent 0's settings), with the fleet's rows."""
    from ...spec import agent_spec

    out = list(tables.spec_tables(agent_spec(spec, 0)))
    first = out[0]
    rows = [r for r in first.rows if r[0] not in ("start S", "target T", "spec sha256")]
    rows.insert(4, ("agents", f"{len(spec.task.agents)}: " + ", ".join(spec.task.agent_names)))
    rows.insert(5, ("separation", f"{fmt(float(spec.task.separation_m))} m"))
    rows.append(("spec sha256", spec_sha256(spec)[:16]))
    out[0] = Table(first.title, first.headers, tuple(rows), first.note)
    return tuple(out)


def _headline(spec: Spec, tube: Any, cert: Any, fr: Any, problem: str | None) -> tuple[str, Any]:
    parts, oks = [f"{len(spec.task.agents)} agents"], []
    if tube is not None:
        conv = bool(tube.metadata.get("training", {}).get("converged", False))
        parts.append("trained (converged)" if conv else "trained (NOT converged)")
        oks.append(conv)
    if cert is not None and problem is not None:
        parts.append(NOT_FOR_THIS_TUBE)
        oks.append(False)
    elif cert is not None:
        st = str(cert.get("status"))
        w = cert.get("weakest_pair")
        extra = (
            f" (weakest pair {' / '.join(w['agents'])}: {fmt(w.get('min_margin'))} m)"
            if w and st == "certified"
            else ""
        )
        parts.append(st + extra)
        oks.append(st == "certified")
    if fr is not None:
        parts.append(f"{int(fr.satisfied.sum())}/{fr.count} rollouts satisfy the fleet task")
        oks.append(fr.all_satisfied)
    return f"{spec.name or 'fleet'}: " + " · ".join(parts), (all(oks) if oks else None)


def _summary(
    spec: Spec, tube: Any, cert: Any, fr: Any, missing: list[str], problem: str | None
) -> list[tuple[str, str]]:
    out = [
        (
            "spec",
            f"{spec.name or '—'} ({len(spec.task.agents)} agents, n={spec.dim}, "
            f"t_c={fmt(spec.task.horizon)} s)",
        )
    ]
    if tube is not None:
        tr = tube.metadata.get("training", {})
        out.append(
            (
                "training",
                f"{'converged' if tr.get('converged') else 'NOT converged'}, "
                f"{tr.get('epochs', '?')} epochs, {fmt(tr.get('wall_time_s'))} s",
            )
        )
    if cert is not None:
        w = cert.get("weakest_pair")
        txt = str(cert.get("status"))
        if w:
            txt += f", weakest pair {' / '.join(w['agents'])} {fmt(w.get('min_margin'))} m"
        if problem is not None:
            txt = f"{NOT_FOR_THIS_TUBE} (the file says {txt}, but {problem})"
        out.append(("certificate", txt))
    if fr is not None:
        s = fr.summary()
        out.append(
            (
                "rollouts",
                f"{s['satisfied']}/{s['rollouts']} satisfy, closest robots "
                f"{fmt(s['min_distance'])} m apart",
            )
        )
    out += [("missing", m) for m in missing]
    return out
