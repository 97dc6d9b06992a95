"""The report's tables: each artifact (spec, tube, certificate, rollouts, run.json) as
:class:`~.model.Table` s of strings, and :func:`fmt`, the one number format of every cell."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ... import plants
from ...sim.limits import saturation_text
from ...spec import Spec, spec_sha256
from ..labels import short_list, summarize_constraints
from .model import RolloutData, Table

# the certificate's worst_time is the midpoint of the weakest piece (docs/verify.md): "worst t"
# read as the time of the minimum, which it is not (0.125 s for a minimum at t = 0)
WEAKEST_PIECE = "weakest piece, mid t [s]"


# Formatting


def seconds(x: Any) -> str:
    """A time in s, or where it is when the file does not hold it: tube.pt and
    certificate.json hold no clock readings (their bytes repeat), run.json does."""
    return "— (not in the file; the run table has the stage's time)" if x is None else f"{fmt(x)} s"


def fmt(x: Any, digits: int = 4) -> str:
    """A number for a table: 4 significant digits, '∞', '—' for None."""
    if x is None:
        return "—"
    if isinstance(x, bool | np.bool_):
        return "yes" if x else "no"
    if isinstance(x, int | np.integer):
        return str(int(x))
    if isinstance(x, float | np.floating):
        x = float(x)
        if math.isnan(x):
            return "nan"
        if math.isinf(x):
            return "∞" if x > 0 else "-∞"
        if x == 0:
            return "0"
        if 1e-3 <= abs(x) < 1e5:
            return f"{x:.{digits}g}"
        return f"{x:.{digits - 1}e}"
    return str(x)


def _vec(v: Any) -> str:
    return "[" + ", ".join(fmt(float(a)) for a in v) + "]"


def _ball(b: Any) -> str:
    return f"B({_vec(b.center)}, {fmt(b.radius)})"


def _motion(ob: Any) -> str:
    m = ob.motion
    if m is None:
        return "static"
    if m.oscillate is not None:
        o = m.oscillate
        return (
            f"oscillate: axis {o.axis}, amplitude {fmt(o.amplitude)} m, period {fmt(o.period)} s, "
            f"phase {fmt(o.phase)}"
        )
    if m.linear is not None:
        return f"linear: velocity {_vec(m.linear.velocity)} m/s"
    w = m.waypoints
    return f"waypoints: {len(w.times)} at t = {_vec(w.times)} s"


def _kv(title: str, pairs: list[tuple[str, Any]], note: str = "") -> Table:
    return Table(
        title, ("", ""), tuple((k, v if isinstance(v, str) else fmt(v)) for k, v in pairs), note
    )


TUBE_KINDS = ("workspace", "radius", "obstacle")  # start/target margins are 0 by construction
NOT_FOR_THIS_TUBE = "not certified for this tube"  # a certificate that names another tube/spec
BODY_FRAME = {"omnidirectional_robot": ("v_1", "v_2")}  # inputs given in the body frame


def input_labels(plant: str, m: int, n: int, order: int | None = None) -> list[tuple[str, str]]:
    """(name, unit) of the m inputs of ``plant`` (docs/simulate.md lists them)."""
    return plants.input_labels(plant, n, order or None, m)


def input_names(plant: str, m: int, n: int, order: int | None = None) -> list[str]:
    """Axis labels of the inputs with their units, e.g. "v [m/s]", "v_1 (body) [m/s]"."""
    body = BODY_FRAME.get(plant, ())
    out = []
    for name, unit in input_labels(plant, m, n, order):
        label = f"{name} (body)" if name in body else name
        out.append(f"{label} [{unit}]" if unit else label)
    return out


# the labels of the robots' inputs, by plant (kept for callers of the earlier table)
INPUT_NAMES = {
    name: input_names(name, m, 2)
    for name, m in (("omnidirectional_robot", 3), ("unicycle", 2), ("kinematic_bicycle", 2))
}


# ----------------------------------------------------------------------------------------
# Tables
def spec_tables(spec: Spec, sha256: str | None = None) -> tuple[Table, ...]:
    t = spec.task
    ws = t.workspace
    wsd = (
        f"box {_vec(ws.box.lower)} to {_vec(ws.box.upper)}"
        if ws.box is not None
        else f"ball {_ball(ws.ball)}"
    )
    d = spec.system.disturbance
    pairs: list[tuple[str, Any]] = [
        ("name", spec.name or "—"),
        ("description", spec.description or "—"),
        ("dimension n", t.dim),
        ("horizon t_c", f"{fmt(t.horizon)} s"),
        ("workspace Y", wsd),
        ("start S", _ball(t.start)),
        ("target T", _target(t)),
        ("minimum radius r_d", f"{fmt(t.min_radius)} m"),
        ("obstacles", _obstacle_count(t)),
        ("plant", spec.system.plant),
        ("input limits", _limits_text(spec)),
        ("disturbance", f"{d.kind}, |w|_inf <= {fmt(d.bound)}"),
        (
            "tube network",
            f"hidden {list(spec.tube.hidden)}, {spec.tube.activation}, "
            f"{spec.tube.boundary} boundary, margin {fmt(spec.tube.margin)} m",
        ),
        ("simulation", f"dt {fmt(spec.simulation.dt)} s, {spec.simulation.rollouts} rollout(s)"),
        ("spec sha256", (sha256 or spec_sha256(spec))[:16]),
    ]
    if t.grid_map is not None:
        pairs.insert(4, ("map", _map_text(t)))
    out = [_kv("Task and settings", pairs)]
    if t.obstacles:
        rows = []
        for j, ob in enumerate(t.obstacles):
            shape = (
                _ball(ob.ball)
                if ob.ball is not None
                else f"box {_vec(ob.box.lower)} to {_vec(ob.box.upper)}"
            )
            rows.append((t.obstacle_name(j), shape, _motion(ob)))
        out.append(Table("Obstacles", ("name", "set at t = 0", "motion"), tuple(rows)))
    return tuple(out)


def _obstacle_count(t: Any) -> str | int:
    if t.grid_map is None:
        return len(t.obstacles)
    return f"{len(t.obstacles)} (and the map's {t.grid_map.count} static boxes)"


def _map_text(t: Any) -> str:
    g, m = t.grid_map, t.map
    occ, free, unknown = g.cells
    return (
        f"{m.file} ({g.image}): {g.shape[0]} x {g.shape[1]} cells of {fmt(g.resolution)} m, "
        f"origin ({fmt(g.origin[0])}, {fmt(g.origin[1])}), {g.mode}; {occ} occupied, "
        f"{free} free, {unknown} unknown cells (unknown: {m.unknown}), inflate "
        f"{fmt(m.inflate)} m; {g.count} merged boxes map-0 ... map-{max(g.count - 1, 0)}"
    )


def _limits_text(spec: Spec) -> str:
    lim = spec.system.input_limits
    if lim is None:
        return "none (unbounded inputs)"
    try:
        plant = plants.make_plant(spec)
        labels = input_labels(spec.system.plant, plant.input_dim, spec.dim, plant.order)
    except (KeyError, ValueError, TypeError):
        labels = [(f"u_{i + 1}", "") for i in range(len(lim))]
    return _bounds_text(labels, lim)


def _bounds_text(labels: list[tuple[str, str]], lim: Any) -> str:
    """'|v| <= 1 m/s; |omega| <= 3 rad/s'."""
    pairs = zip(labels, lim, strict=False)
    return "; ".join(f"|{a}| <= {fmt(v)}{' ' + u if u else ''}" for (a, u), v in pairs)


def training_table(tube: Any) -> Table:
    tr = tube.metadata.get("training", {}) if tube is not None else {}
    arch = tube.metadata.get("architecture", {}) if tube is not None else {}
    col = tr.get("collocation", {})  # nested (older checkpoints) or flat collocation_* keys
    points = tr.get("collocation_points", col.get("points"))
    extra = tr.get("collocation_extra_points", col.get("extra_points", 0))
    spacing = tr.get("collocation_spacing", col.get("spacing"))
    pairs: list[tuple[str, Any]] = [
        ("converged", tr.get("converged")),
        ("epochs", tr.get("epochs")),
        ("optimization time", seconds(tr.get("optimization_time_s"))),
        ("wall time", seconds(tr.get("wall_time_s"))),
        ("refinement rounds", tr.get("refinement_rounds")),
        ("started from", _route_text(tr)),
        ("verifier in the loop", tr.get("verified") or "—"),
        (
            "collocation points",
            f"{fmt(points)} (+{fmt(extra)} added by refinement), spacing {fmt(spacing)} s",
        ),
        ("final loss", tr.get("final_loss")),
        (
            "seed / device / dtype",
            f"{tr.get('seed', '—')} / {tr.get('device', '—')} / {tr.get('dtype', '—')}",
        ),
        (
            "network",
            f"1 → {arch.get('hidden', '?')} → {arch.get('output', '?')}, "
            f"{arch.get('activation', tube.activation if tube is not None else '?')}",
        ),
    ]
    return _kv("Training", pairs)


def _route_text(tr: dict[str, Any]) -> str:
    """How training started: the route search's method, size, time and the candidate used."""
    route = tr.get("route") or {}
    if not route:
        return "the straight line (no planning record)"
    method = str(route.get("method", "straight line"))
    if not route.get("candidates"):
        extra = f"; {route['message']}" if route.get("message") else ""
        return f"{method}{extra} (planning {fmt(tr.get('planning_time_s', 0.0))} s)"
    return (
        f"{route.get('candidate')} ({route.get('candidates')} candidate(s)), {method}, "
        f"{fmt(route.get('cells'))} cells at {fmt(route.get('resolution'))} m, search "
        f"{fmt(tr.get('route_search_time_s', 0.0))} s of {fmt(tr.get('planning_time_s', 0.0))} s"
        " planning"
    )


def feasibility_table(proof: dict[str, Any]) -> Table:
    """What the infeasibility proof found (the train stage's summary in run.json)."""
    blocking = proof.get("blocking") or []
    return _kv(
        "Feasibility",
        [
            ("status", "infeasible (proved)"),
            ("reason", proof.get("reason", "—")),
            ("blocking obstacles", ", ".join(map(str, blocking)) if blocking else "—"),
        ],
    )


def certificate_tables(
    cert: dict[str, Any], problem: str | None = None, map_boxes: int = 0
) -> tuple[Table, ...]:
    """The certificate's tables; ``problem`` (it is not this tube's) replaces its status.

    The constraints of a map's ``map_boxes`` boxes are one row, and of many obstacles a
    handful (:func:`~pinstt_cli.outputs.labels.summarize_constraints`).
    """
    ce = cert.get("counterexample")
    ce_text = (
        "none"
        if ce is None
        else f"{ce.get('constraint')} at t = {fmt(ce.get('time'))} s, "
        f"margin {fmt(ce.get('margin'))}"
    )
    pieces = cert.get("unproved_pieces") or []
    pairs: list[tuple[str, Any]] = [
        (
            "status",
            str(cert.get("status", "?")).upper()
            if problem is None
            else f"{problem.upper()} (the file says {str(cert.get('status', '?')).upper()})",
        ),
        ("reason", cert.get("reason") or "—"),
        ("counterexample", ce_text),
        ("pieces proved", cert.get("pieces_proved")),
        ("unproved pieces", len(pieces)),
        ("max depth reached", cert.get("max_depth_reached")),
        ("verification time", seconds(cert.get("elapsed_s"))),
        ("tube sha256", (cert.get("tube_sha256") or "—")[:16]),
        ("spec sha256", (cert.get("spec_sha256") or "—")[:16]),
    ]
    rows = []
    for c in summarize_constraints(cert.get("constraints", []), map_boxes):
        mm = c.get("min_margin")
        rows.append(
            (
                c.get("name", "?"),
                c.get("kind", "?"),
                fmt(-math.inf if mm is None else mm),
                fmt(c.get("sampled_margin")),
                fmt(c.get("worst_time")),
                c.get("status", "?"),
            )
        )
    cons = Table(
        "Constraints over the whole horizon",
        (
            "constraint",
            "kind",
            "proved min margin [m]",
            "sampled min [m]",
            WEAKEST_PIECE,
            "status",
        ),
        tuple(rows),
        "proved min margin: a rounding-safe lower bound over every t in [0, t_c] (route 1, the "
        "interval proof); sampled min: the smallest margin at the collocation points; weakest "
        "piece: the middle of the piece of [0, t_c] whose bound is the smallest (the margin's "
        "minimum lies somewhere in that piece, not necessarily at its middle), or the time of "
        "the counterexample of a violated constraint.",
    )
    lip = cert.get("lipschitz") or {}
    speeds = lip.get("obstacle_speed_bounds") or {}
    lpairs: list[tuple[str, Any]] = [
        ("condition holds", lip.get("condition_holds")),
        ("L_c ≥ sup ||dc/dt||", f"{fmt(lip.get('center_bound'))} m/s"),
        ("L_r ≥ sup |dr/dt|", f"{fmt(lip.get('radius_bound'))} m/s"),
        ("epsilon (collocation covering radius)", f"{fmt(lip.get('epsilon'))} s"),
        ("eta_hat", f"{fmt(lip.get('eta_hat'))} m"),
        ("obstacle speed bounds v_U [m/s]", _speeds_text(speeds)),
        (
            "collocation points",
            f"{fmt(lip.get('collocation_points'))} ({lip.get('collocation_source', '?')})",
        ),
    ]
    failing = [c.get("name") for c in lip.get("checks", []) if not c.get("holds", True)]
    if failing:
        lpairs.append(("constraints where it fails", short_list([str(f) for f in failing])))
    lips = _kv(
        "Lipschitz route (the paper's sufficient condition, reported beside the proof)",
        lpairs,
        "Holds when every sampled margin >= L * epsilon, with L = L_c + L_r (+ v_U for a moving "
        "obstacle). More conservative than the interval proof; never used for 'certified'.",
    )
    return (_kv("Result", pairs), cons, lips)


def _speeds_text(speeds: dict[str, Any]) -> str:
    """The moving obstacles' speed bounds by name (a handful), the static ones counted."""
    moving = [f"{k} {fmt(v)}" for k, v in speeds.items() if v]
    static = len(speeds) - len(moving)
    parts = [short_list(moving)] if moving else []
    if static:
        parts.append(f"{static} static obstacle(s) 0" if moving else f"all {static} static: 0")
    return "; ".join(parts) or "—"


def _per_input(values: Any, labels: list[tuple[str, str]]) -> str:
    """'v 0.98 m/s, omega 1.7 rad/s' (— when not recorded: a log before input limits)."""
    values = list(values or [])
    if len(values) != len(labels):
        return "—"
    return ", ".join(
        f"{a} {fmt(v)}{' ' + u if u else ''}" for (a, u), v in zip(labels, values, strict=True)
    )


def rollout_tables(ro: RolloutData, most: int = 20) -> tuple[Table, ...]:
    s = ro.summary
    us = s.get("controller_time_per_step")
    labels = input_labels(ro.plant, ro.u.shape[2], ro.y.shape[2], ro.order)
    l1_unit, sq_unit = plants.effort_units([u for _, u in labels])
    mixed = l1_unit == plants.MIXED
    limits = s.get("input_limits", ro.input_limits)
    pairs: list[tuple[str, Any]] = [
        ("rollouts satisfying the task", f"{s.get('satisfied')} / {s.get('rollouts')}"),
        ("worst e_1", s.get("worst_e1")),
        ("min clearance to obstacles", f"{fmt(s.get('min_clearance'))} m"),
        (
            f"max distance to target center at t_c ({s.get('reached_t_c', '?')} rollout(s)"
            " reached t_c)",
            f"{fmt(s.get('max_target_distance'))} m",
        ),
        ("mean control effort ∫||u|| dt", f"{fmt(s.get('mean_effort_l1'))} {l1_unit}"),
        ("mean ∫||u||² dt", f"{fmt(s.get('mean_effort'))} {sq_unit}"),
        ("max |u_i| per input", _per_input(s.get("u_max_inputs"), labels)),
        ("input limits", _bounds_text(labels, limits) if limits else "none (unbounded inputs)"),
        ("saturation", saturation_text(s, ro.plant) if limits else "—"),
        ("controller time per step", "—" if us is None else f"{fmt(us * 1e6)} µs"),
        (
            "plant / disturbance / dt",
            f"{ro.plant or '—'} / {ro.disturbance or '—'} / {fmt(ro.dt)} s",
        ),
    ]
    if ro.speed_check:
        pairs.insert(8, ("tube speed vs limits", ro.speed_check))
    shown = ro.metrics[:most]  # the rows shown (a log's are made as they are read)
    nv = max((len(m.get("visited") or []) for m in shown), default=0)
    rows = []
    for m in shown:
        ct = m.get("controller_time")
        share = m.get("saturated_share")
        rows.append(
            (
                str(m.get("rollout")),
                fmt(m.get("satisfied")),
                fmt(m.get("worst_e1")),
                fmt(m.get("min_clearance")),
                fmt(m.get("target_distance")),
                fmt(m.get("effort_l1")),
                fmt(m.get("effort")),
                _per_input(m.get("u_max_inputs"), labels),
                "—" if share is None or not limits else f"{fmt(100 * share)} %",
                "—" if ct is None else fmt(ct * 1e6),
                *([f"{sum(m.get('visited') or [])}/{nv}"] if nv else []),
                m.get("reason") or "",
            )
        )
    note = f"first {most} of {len(ro.metrics)} rollouts" if len(ro.metrics) > most else ""
    if mixed:
        note = (note + "; " if note else "") + (
            "the inputs have different units: ||u|| adds their SI values as plain numbers"
        )
    per = Table(
        "Per rollout",
        (
            "rollout",
            "satisfied",
            "worst e_1",
            "min clearance [m]",
            "target dist. [m]",
            f"∫||u|| dt [{l1_unit}]",
            f"∫||u||² dt [{sq_unit}]",
            "max |u_i|",
            "saturated steps",
            "µs/step",
            *(["visits met"] if nv else []),
            "reason",
        ),
        tuple(rows),
        note,
    )
    return (_kv("Summary", pairs), per)


def run_table(run: dict[str, Any]) -> Table:
    rows = []
    for st in run.get("stages", []):
        status = st.get("status", "?")
        if st.get("skipped"):
            status += " (skipped: inputs unchanged)"
        rows.append(
            (st.get("name", "?"), status, fmt(st.get("elapsed_s")), st.get("message", "") or "")
        )
    return Table(
        "Pipeline stages",
        ("stage", "status", "time [s]", "message"),
        tuple(rows),
        (
            f"spec {run.get('spec_path', '?')}; the stages before the report (it runs last)"
            if run.get("status") == "running"
            else f"run.json: {run.get('status', '?')}, spec {run.get('spec_path', '?')}"
        ),
    )


def _target(task: Any) -> str:
    """The target ball with what chose it; before training chose one (no tube: a failed or
    infeasible run), the spec's own form: its any_of members, or a free end."""
    tg = task.target
    if tg is not None and tg.center is not None:
        return _ball(tg) + _end_note(task)
    if tg is None:
        return "none: a free end (where the tube ends, chosen by training)"
    return "any of " + ", ".join(_ball(b) for b in tg.any_of) + " (one, chosen by training)"


def _end_note(task: Any) -> str:
    """What chose the target ball: the spec (nothing), or training (task.target.any_of's
    member, or a free end; learn/target_end.py)."""
    end = task.end_choice
    if end is None:
        return ""
    if end[0] == "free":
        return " (a free end: where the tube ends, chosen by training)"
    return f" (task.target.any_of member {end[1]} of {len(task.target.any_of)}, chosen by training)"
