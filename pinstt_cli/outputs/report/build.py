"""Building a report: :func:`build_report` from the spec and any subset of the artifacts.

:func:`build_report` is pure: it takes the spec and any subset of the tube, the certificate
(JSON data), the rollouts (:class:`~.model.RolloutData`) and the run record (``run.json`` data)
and returns a :class:`~.model.Report` holding PNG figures (bytes) and tables (strings). Missing
artifacts are named in ``Report.missing`` and in the report itself; the figures that need them
are left out.
"""

from __future__ import annotations

import math
from typing import Any

from ...spec import Spec
from ..figures import is_dynamic
from . import tables
from .assemble import assemble_report, why
from .model import FigureItem, Report, RolloutData, Section
from .tables import NOT_FOR_THIS_TUBE, TUBE_KINDS, fmt
from .visit_table import visit_table


def build_report(
    spec: Spec,
    *,
    tube: Any = None,
    certificate: dict[str, Any] | None = None,
    certificate_problem: str | None = None,
    rollouts: RolloutData | None = None,
    run: dict[str, Any] | None = None,
    missing: tuple[str, ...] | list[str] = (),
    warnings: tuple[str, ...] | list[str] = (),
    sources: dict[str, str] | None = None,
    animate: bool = True,
    frames: int = 6,
    figures: bool = True,
) -> Report:
    """Figures and tables for the artifacts given (any subset; ``missing`` says what is not).

    ``certificate`` is the certificate's JSON data; ``certificate_problem`` why it does not
    vouch for this tube and spec (:func:`pinstt_cli.proof.certificate.certificate_mismatch`):
    then the report says "not certified for this tube" in red, shows the certificate only for
    reference and draws none of its bounds. ``run`` the run.json data. A fleet spec
    (``task.agents``) gets :func:`.fleet.build_fleet_report` (``tube`` a FleetTube,
    ``rollouts`` a FleetRollouts). ``animate``:
    add an animated GIF for tasks with moving obstacles (about a second of rendering);
    ``figures=False``: tables only (no matplotlib).
    """
    from .. import figures as F

    missing = list(missing)
    for what, have in (("tube", tube), ("certificate", certificate), ("rollouts", rollouts)):
        if have is None and not any(m.split(":")[0].strip() == what for m in missing):
            missing.append(f"{what}: not given")
    if spec.task.is_fleet:  # task.agents: every agent and the pairs (fleet.py)
        from .fleet import build_fleet_report

        return build_fleet_report(
            spec, tube=tube, certificate=certificate, certificate_problem=certificate_problem,
            rollouts=rollouts, run=run, missing=missing, warnings=list(warnings),
            sources=sources, animate=animate, frames=frames, figures=figures,
        )  # fmt: skip

    def fig(key: str, title: str, caption: str, draw: Any, gif: Any = None) -> list[FigureItem]:
        if not figures:
            return []
        return [FigureItem(key, title, caption, F.png(draw()), gif() if gif else None)]

    sections: list[Section] = []
    if run is not None:
        sections.append(Section("Run", (tables.run_table(run),)))
        proof = _infeasible(run)
        if proof is not None:  # proved: no tube exists (docs/train.md, "Hard tasks")
            figs = fig(
                "feasibility",
                "Why no tube exists",
                "Grey: cells where no tube centre can be at any time of their slab (every point "
                "is within r_d of an obstacle or of the workspace boundary); green: an "
                "over-approximation of the centres reachable from S at the speed bound. T is "
                "outside it, so no tube with r >= r_d and |dc/dt| <= L_c exists.",
                lambda: F.feasibility(
                    spec, proof.get("blocked_boxes", []), proof.get("reachable_boxes", [])
                ),
            )
            sections.append(Section("Feasibility", (tables.feasibility_table(proof),), tuple(figs)))

    over = fig(
        "overview",
        "Workspace, tube and trajectories",
        _overview_caption(spec, tube, rollouts),
        lambda: F.overview(spec, tube, rollouts),
    )
    if F.is_dynamic(spec) and spec.dim >= 2:
        over += fig(
            "frames",
            "Frames at evenly spaced times",
            "The obstacles (red) and the tube ball (coloured by time) at each time, the "
            "tube center and the trajectories so far."
            + (
                " A 3-D task: one row per time, its three projections (x-y, x-z, y-z planes, "
                "each labelled), so a path that passes over a sphere is not seen to cross it."
                if spec.dim == 3
                else ""
            ),
            lambda: F.frames(spec, tube, rollouts, frames),
            (lambda: F.animation_gif(spec, tube, rollouts)) if animate else None,
        )
    sections.append(Section("Overview", figures=tuple(over)))

    own = certificate if certificate_problem is None else None  # this tube's certificate
    if tube is not None:
        bounds = "" if own else " (no certificate of this tube: no bounds)"
        figs = fig(
            "tube",
            "Tube center and radius over time",
            "c(t) with the band c ± r (the tube's extent along each axis) and the "
            "rollouts' outputs; r(t) against the minimum radius r_d.",
            lambda: F.tube_vs_time(spec, tube, rollouts),
        )
        figs += fig(
            "clearance",
            "Clearance and margins over time",
            "Solid: margins of the tube evaluated densely; dashed: the proved lower "
            f"bound over all of [0, t_c] from the certificate{bounds}.",
            lambda: F.clearance(spec, tube, own),
        )
        training = tube.metadata.get("training", {})
        hist = training.get("history") or {}
        if hist.get("loss"):
            figs += fig(
                "loss",
                "Training loss",
                "The weighted physics loss per epoch (downsampled); training stops "
                "when it is exactly zero.",
                lambda: F.loss_curve(hist, training.get("converged")),
            )
        sections.append(Section("Tube and training", (tables.training_table(tube),), tuple(figs)))
    else:
        sections.append(Section("Tube and training", missing=why(missing, "tube")))

    boxes = spec.task.obstacle_count - len(spec.task.obstacles)  # the map's, one table row
    if certificate is not None and certificate_problem is not None:
        warning = (
            f"{NOT_FOR_THIS_TUBE.upper()}: {certificate_problem}. The certificate below is shown "
            "for reference only; it proves nothing about this tube."
        )
        tabs = tables.certificate_tables(certificate, NOT_FOR_THIS_TUBE, boxes)
        sections.append(Section("Certificate", tabs, warning=warning))
    elif certificate is not None:
        sections.append(Section("Certificate", tables.certificate_tables(certificate, None, boxes)))
    else:
        sections.append(Section("Certificate", missing=why(missing, "certificate")))

    visits = visit_table(spec, tube, own, rollouts)
    if visits is not None:
        sections.append(Section("Visits", (visits,)))

    if rollouts is not None:
        names = tables.input_names(
            rollouts.plant, rollouts.u.shape[2], spec.dim, rollouts.order or None
        )
        limits = rollouts.input_limits
        figs = fig(
            "e1",
            "Normalized error e_1(t)",
            "e_1 < 1 means the output is inside the tube; a rollout that reaches 1 is "
            "stopped and reported as violating.",
            lambda: F.e1_curves(rollouts),
        )
        figs += fig(
            "controls",
            "Control inputs",
            "The inputs the controller applied (held over each step)"
            + (
                "; dashed: the input limits ±system.input_limits (a command beyond them "
                "was saturated)."
                if limits
                else "."
            ),
            lambda: F.controls(rollouts, names, limits),
        )
        sections.append(Section("Rollouts", tables.rollout_tables(rollouts), tuple(figs)))
    else:
        sections.append(Section("Rollouts", missing=why(missing, "rollouts")))

    sections.append(Section("Spec", tables.spec_tables(spec)))
    headline, ok = _headline(spec, tube, certificate, rollouts, certificate_problem)
    return assemble_report(
        title=f"pinstt report: {spec.name or 'unnamed spec'}",
        headline=headline,
        ok=ok,
        sections=sections,
        summary=_summary(spec, tube, certificate, rollouts, missing, certificate_problem),
        missing=missing,
        warnings=list(warnings),
        certificate_problem=certificate_problem,
        sources=sources,
    )


def _overview_caption(spec: Spec, tube: Any, ro: RolloutData | None) -> str:
    parts = []
    if spec.dim == 2:
        parts.append(
            "Left: space-time view (x, y, t); the tube Γ(t) is the surface coloured by "
            "time, each moving obstacle a red surface swept by its motion, static obstacles "
            "upright (their footprints on the floor when there are more than a handful). "
            "Right: top view."
        )
        if spec.task.grid_map is not None:
            parts.append(
                "The map's occupied cells (grey) are the space-time view's floor and the top "
                "view's background."
            )
    elif spec.dim == 3:
        parts.append("A 3-D view and the projections onto xy, xz and yz.")
    if tube is not None:
        parts.append("Tube snapshots (balls B(c(t), r(t))) are coloured by time, dark at t = 0.")
    if is_dynamic(spec):
        parts.append(
            "A moving obstacle is drawn dashed at t = 0 with a faint band of the "
            "positions it takes over [0, t_c]."
        )
    if ro is not None:
        parts.append(f"{ro.count} rollout(s) in orange (black: a rollout that failed).")
    return " ".join(parts)


def _infeasible(run: dict[str, Any]) -> dict[str, Any] | None:
    """The train stage's summary when it proved the task infeasible, else None."""
    for stage in run.get("stages", []) or []:
        summary = stage.get("summary") or {}
        if stage.get("name") == "train" and summary.get("infeasible"):
            return summary
    return None


def _headline(
    spec: Spec, tube: Any, cert: Any, ro: RolloutData | None, problem: str | None = None
) -> tuple[str, bool | None]:
    parts, oks = [], []
    if tube is not None:
        conv = bool(tube.metadata.get("training", {}).get("converged", False))
        parts.append("trained (converged)" if conv else "trained (NOT converged)")
        oks.append(conv)
    if cert is not None and problem is not None:
        parts.append(NOT_FOR_THIS_TUBE)
        oks.append(False)
    elif cert is not None:
        st = str(cert.get("status", "?"))
        mm = [
            c.get("min_margin") for c in cert.get("constraints", []) if c.get("kind") in TUBE_KINDS
        ]
        mm = [-math.inf if m is None else m for m in mm]
        extra = f" (min proved margin {fmt(min(mm))} m)" if mm and st == "certified" else ""
        parts.append(f"{st}{extra}")
        oks.append(st == "certified")
    if ro is not None:
        s = ro.summary
        parts.append(f"{s.get('satisfied')}/{s.get('rollouts')} rollouts satisfy the task")
        oks.append(bool(s.get("all_satisfied")))
    name = spec.name or "spec"
    return f"{name}: " + (" · ".join(parts) if parts else "no artifacts"), (
        all(oks) if oks else None
    )


def _summary(
    spec: Spec, tube: Any, cert: Any, ro: Any, missing: list[str], problem: str | None = None
) -> list[tuple]:
    out: list[tuple[str, str]] = [
        ("spec", f"{spec.name or '—'} (n={spec.dim}, t_c={fmt(spec.task.horizon)} s)")
    ]
    if tube is not None:
        tr = tube.metadata.get("training", {})
        out.append(
            (
                "training",
                f"{'converged' if tr.get('converged') else 'NOT converged'}, "
                f"{tr.get('epochs', '?')} epochs, "
                f"{fmt(tr.get('wall_time_s'))} s",
            )
        )
    if cert is not None:
        ce = cert.get("counterexample")
        mm = [
            (-math.inf if c.get("min_margin") is None else c["min_margin"], c.get("name"))
            for c in cert.get("constraints", [])
            if c.get("kind") in TUBE_KINDS
        ]
        worst = min(mm) if mm else None
        txt = str(cert.get("status"))
        if worst is not None:
            txt += f", weakest {worst[1]} {fmt(worst[0])} m"
        if ce:
            txt += f", counterexample at t = {fmt(ce.get('time'))} s"
        if problem is not None:
            txt = f"{NOT_FOR_THIS_TUBE} (the file says {txt}, but {problem})"
        out.append(("certificate", txt))
    if ro is not None:
        s = ro.summary
        out.append(
            (
                "rollouts",
                f"{s.get('satisfied')}/{s.get('rollouts')} satisfy, worst e_1 "
                f"{fmt(s.get('worst_e1'))}, min clearance "
                f"{fmt(s.get('min_clearance'))} m",
            )
        )
    for m in missing:
        out.append(("missing", m))
    return out
