"""One agent in detail, the report's view of a one-robot task: its overview (space and time,
frames and their GIF with moving obstacles), its tube and training over time, its certificate's
constraints and proof routes, its rollouts' tables, errors and inputs.

The same functions as :mod:`.agents` (the view of several agents), which
:func:`~.build.build_report` calls on the one path; the inputs are one robot's: a
:class:`~pinstt_cli.tube.Tube`, its certificate's JSON data and a :class:`~.model.RolloutData`.
"""

from __future__ import annotations

import math
from typing import Any

from ...spec import Spec
from ..figures import is_dynamic
from . import tables
from .assemble import Inputs
from .model import RolloutData, Section, Table
from .tables import NOT_FOR_THIS_TUBE, TUBE_KINDS, fmt

NAME = "spec"  # the report's name without a spec name ("unnamed spec")
PROVES = "tube"  # what a certificate proves something about


def feasibility(inp: Inputs) -> list[Section]:
    """The Feasibility section when training proved that no tube exists (docs/train.md, "Hard
    tasks"): the prover's table and its blocked cells and reachable set."""
    proof = _infeasible(inp.run or {})
    if proof is None:
        return []
    spec = inp.spec
    figs = inp.fig(
        "feasibility",
        "Why no tube exists",
        "Grey: cells where no tube centre can be at any time of their slab (every point "
        "is within r_d of an obstacle or of the workspace boundary); green: an "
        "over-approximation of the centres reachable from S at the speed bound. T is "
        "outside it, so no tube with r >= r_d and |dc/dt| <= L_c exists.",
        lambda: _figures().feasibility(
            spec, proof.get("blocked_boxes", []), proof.get("reachable_boxes", [])
        ),
    )
    return [Section("Feasibility", (tables.feasibility_table(proof),), tuple(figs))]


def overview(inp: Inputs) -> Section:
    F = _figures()
    spec, tube, ro = inp.spec, inp.tube, inp.rollouts
    over = inp.fig(
        "overview",
        "Workspace, tube and trajectories",
        _overview_caption(spec, tube, ro),
        lambda: F.overview(spec, tube, ro),
        cost=3.0,  # the space-time view's 3-D axes (drawing costs: render_jobs' order)
    )
    if F.is_dynamic(spec) and spec.dim >= 2:
        over += inp.fig(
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
            lambda: F.frames_png(spec, tube, ro, inp.frames),
            (lambda: F.animation_gif(spec, tube, ro)) if inp.animate else None,
            cost=0.8,
            gif_cost=3.5 * (3 if spec.dim == 3 else 1),  # a 3-D task: three planes a frame
        )
    return Section("Overview", figures=tuple(over))


def training(inp: Inputs) -> Section:
    """The tube over time, its margins against the proved bounds and the training loss."""
    F = _figures()
    spec, tube, ro, own = inp.spec, inp.tube, inp.rollouts, inp.own
    bounds = "" if own else " (no certificate of this tube: no bounds)"
    figs = inp.fig(
        "tube",
        "Tube center and radius over time",
        "c(t) with the band c ± r (the tube's extent along each axis) and the "
        "rollouts' outputs; r(t) against the minimum radius r_d.",
        lambda: F.tube_vs_time(spec, tube, ro),
        cost=1.4,
    )
    figs += inp.fig(
        "clearance",
        "Clearance and margins over time",
        "Solid: margins of the tube evaluated densely; dashed: the proved lower "
        f"bound over all of [0, t_c] from the certificate{bounds}.",
        lambda: F.clearance(spec, tube, own),
        cost=1.7,
    )
    record = tube.metadata.get("training", {})
    hist = record.get("history") or {}
    if hist.get("loss"):
        figs += inp.fig(
            "loss",
            "Training loss",
            "The weighted physics loss per epoch (downsampled); training stops "
            "when it is exactly zero.",
            lambda: F.loss_curve(hist, record.get("converged")),
        )
    return Section("Tube and training", (tables.training_table(tube),), tuple(figs))


def agents(inp: Inputs) -> list[Section]:
    """No Agents section: the one agent's details are the report."""
    return []


def certificate_tables(inp: Inputs) -> tuple[Table, ...]:
    boxes = inp.spec.task.obstacle_count - len(inp.spec.task.obstacles)  # the map's: one row
    mark = None if inp.problem is None else NOT_FOR_THIS_TUBE
    return tables.certificate_tables(inp.certificate or {}, mark, boxes)


def rollouts(inp: Inputs) -> Section:
    """The rollouts' tables, e_1 over time and the control inputs."""
    F = _figures()
    ro = inp.rollouts
    names = tables.input_names(ro.plant, ro.u.shape[2], inp.spec.dim, ro.order or None)
    limits = ro.input_limits
    figs = inp.fig(
        "e1",
        "Normalized error e_1(t)",
        "e_1 < 1 means the output is inside the tube; a rollout that reaches 1 is "
        "stopped and reported as violating.",
        lambda: F.e1_curves(ro),
        cost=0.7,
    )
    figs += inp.fig(
        "controls",
        "Control inputs",
        "The inputs the controller applied (held over each step)"
        + (
            "; dashed: the input limits ±system.input_limits (a command beyond them was saturated)."
            if limits
            else "."
        ),
        lambda: F.controls(ro, names, limits),
        cost=1.4,
    )
    from .replan_table import replan_table  # docs/replan.md: the surprises' timeline

    extra = replan_table(ro.replans)
    return Section("Rollouts", (*tables.rollout_tables(ro), *extra), tuple(figs))


def spec_tables(spec: Spec, sha256: str | None = None) -> tuple[Table, ...]:
    return tables.spec_tables(spec, sha256)


# the headline's and the summary's parts
def headline_lead(spec: Spec) -> list[str]:
    return []


def certified_extra(cert: dict[str, Any]) -> str:
    """A certified certificate's weakest proved margin, for the headline."""
    mm = [c.get("min_margin") for c in cert.get("constraints", []) if c.get("kind") in TUBE_KINDS]
    mm = [-math.inf if m is None else m for m in mm]
    return f" (min proved margin {fmt(min(mm))} m)" if mm else ""


def rollouts_verdict(ro: RolloutData) -> tuple[str, bool]:
    s = ro.summary
    return f"{s.get('satisfied')}/{s.get('rollouts')} rollouts satisfy the task", bool(
        s.get("all_satisfied")
    )


def spec_summary(spec: Spec) -> str:
    return f"{spec.name or '—'} (n={spec.dim}, t_c={fmt(spec.task.horizon)} s)"


def certificate_summary(cert: dict[str, Any]) -> str:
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
    return txt


def rollouts_summary(ro: RolloutData) -> str:
    s = ro.summary
    return (
        f"{s.get('satisfied')}/{s.get('rollouts')} satisfy, worst e_1 "
        f"{fmt(s.get('worst_e1'))}, min clearance "
        f"{fmt(s.get('min_clearance'))} m"
    )


def _figures() -> Any:
    from .. import figures

    return figures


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
