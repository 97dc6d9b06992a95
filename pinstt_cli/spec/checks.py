"""Checks across the fields of a spec: dimensions agree, sets nest, start and target are clear,
the plant exists and takes the parameters given."""

from __future__ import annotations

import difflib
from typing import Any

from .. import geometry, plants
from .agents import fleet_problems
from .model import Spec
from .surprises import surprise_problems
from .union import union_problems
from .visits import visit_problems


def semantic_problems(spec: Spec) -> list[tuple[tuple[Any, ...], str]]:
    """Checks across fields: dimensions agree, sets nest, start and target are clear.

    Returns a list of (field path, message); empty when the spec is consistent.
    """

    task = spec.task
    if task.agents is not None:  # fleet boundary: each agent's checks, those across agents
        return fleet_problems(spec, semantic_problems)
    if spec.simulation.surprises:  # docs/replan.md: checked alone (one robot, no visits)
        problems = surprise_problems(spec)
        if problems:
            return problems
    n = task.dim
    out: list[tuple[tuple[Any, ...], str]] = []

    def dim_check(loc: tuple[Any, ...], got: int) -> bool:
        if got != n:
            out.append(
                (
                    loc,
                    f"has dimension {got}, but the task has dimension {n} (from task.start.center)",
                )
            )
            return False
        return True

    ok = True
    for loc, ball in task.target_members:  # the target, each any_of member, or none (free)
        ok &= dim_check((*loc, "center"), len(ball.center))
    ws = task.workspace
    if ws is None:
        out.append(
            (
                ("task", "workspace"),
                "required field is missing (it may be left out only with task.map, whose "
                "extent is then the workspace)",
            )
        )
        ok = False
    elif ws.ball is not None:
        ok &= dim_check(("task", "workspace", "ball", "center"), len(ws.ball.center))
    else:
        ok &= dim_check(("task", "workspace", "box", "lower"), len(ws.box.lower))
    if task.map is not None and n != 2:
        out.append(
            (("task", "map"), f"an occupancy-grid map is 2-D, but the task has dimension {n}")
        )
        ok = False
    for j, ob in enumerate(task.obstacles):
        base = ("task", "obstacles", j)
        if ob.ball is not None:
            ok &= dim_check((*base, "ball", "center"), len(ob.ball.center))
        else:
            ok &= dim_check((*base, "box", "lower"), len(ob.box.lower))
        m = ob.motion
        if m is not None and m.oscillate is not None and m.oscillate.axis >= n:
            out.append(
                (
                    (*base, "motion", "oscillate", "axis"),
                    f"must be < {n}, the task's dimension (got {m.oscillate.axis})",
                )
            )
            ok = False
        if m is not None and m.linear is not None:
            ok &= dim_check((*base, "motion", "linear", "velocity"), len(m.linear.velocity))
        if m is not None and m.waypoints is not None:
            ok &= dim_check((*base, "motion", "waypoints", "offsets"), len(m.waypoints.offsets[0]))
    names = [task.obstacle_name(j) for j in range(len(task.obstacles))]
    for j, nm in enumerate(names):
        if names.index(nm) != j:
            out.append((("task", "obstacles", j, "name"), f"duplicate obstacle name '{nm}'"))
    out.extend(_map_name_problems(task, names))
    for loc, ball in ((("task", "start"), task.start), *task.target_members):
        if task.min_radius > ball.radius:
            key = " ".join(map(str, loc[1:])).replace("target any_of", "target any_of member")
            out.append(
                (
                    ("task", "min_radius"),
                    f"must be <= the {key} radius {ball.radius} (got {task.min_radius})",
                )
            )
    if spec.system.initial_state is not None and len(spec.system.initial_state) < n:
        out.append(
            (
                ("system", "initial_state"),
                f"has {len(spec.system.initial_state)} entr"
                f"{'y' if len(spec.system.initial_state) == 1 else 'ies'}, fewer than the output "
                f"dimension {n} (the first {n} entries are the output y = x_1)",
            )
        )
    if spec.controller.gains is not None and len(spec.controller.gains) > 16:
        out.append((("controller", "gains"), "allows at most 16 stages"))
    out.extend(_plant_problems(spec))
    if not ok:
        return out  # geometry below needs consistent dimensions

    ends = [(loc, ball, task.horizon) for loc, ball in task.target_members]
    for loc, ball, t in ((("task", "start"), task.start, 0.0), *ends):
        key = loc[1]
        c = geometry.np.asarray(ball.center, dtype=float)
        slack = geometry.ball_in_workspace_margin(c, ball.radius, geometry.disc_workspace(task))
        if slack < 0:
            out.append((loc, f"ball is not inside the workspace (sticks out by {-slack:.4g} m)"))
        for j, ob in enumerate(task.obstacles):
            if key != "start" and _door_gone_at_end(task, ob):
                continue  # a door whose key may come before t_c: perhaps gone then (F2)
            clear = geometry.point_obstacle_distance(c, ob, t) - ball.radius
            if clear <= 0:
                when = "t=0" if key == "start" else f"t={t:g} (the horizon)"
                out.append(
                    (
                        loc,
                        f"ball touches obstacle '{names[j]}' at {when} (clearance {clear:.4g} m)",
                    )
                )
        if task.grid_map is not None:
            out.extend(_map_clear_problems(task.grid_map, key, c, float(ball.radius)))
    out.extend(visit_problems(spec))
    out.extend(union_problems(spec))
    return out


def _door_gone_at_end(task: Any, ob: Any) -> bool:
    """True when a door (``until: K``) need not be present at t_c: it is present on [0, τ_K]
    only (docs/spec.md), τ_K in K's window [a, b] (``within``) or a (``during``), so some
    admissible τ_K < t_c takes it away before t_c exactly when a < t_c. (A name that is no
    visit's is refused by the visit checks; the door then counts as present.)"""
    if ob.until is None:
        return False
    keys = [v for i, v in enumerate(task.visit_list) if task.visit_name(i) == ob.until]
    return len(keys) == 1 and keys[0].window[0] < float(task.horizon)


def _map_name_problems(task: Any, names: list[str]) -> list[tuple[tuple[Any, ...], str]]:
    """A user's obstacle may not take the name of a map box (map-0 ... map-<K-1>)."""
    grid = task.grid_map
    if grid is None or not grid.count:
        return []
    out = []
    for j, nm in enumerate(names):
        tail = nm[4:] if nm.startswith("map-") else ""
        if tail.isdigit() and str(int(tail)) == tail and int(tail) < grid.count:
            out.append(
                (
                    ("task", "obstacles", j, "name"),
                    f"'{nm}' is the name of a box of the map (map-0 ... map-{grid.count - 1}); "
                    "choose another name",
                )
            )
    return out


def _map_clear_problems(
    grid: Any, key: str, c: Any, radius: float
) -> list[tuple[tuple[Any, ...], str]]:
    """The start or target ball must lie in the map's free space: clear of every map box."""
    np = geometry.np
    if not grid.count:
        return []
    lower, upper = grid.box_bounds
    q = np.abs(c - (lower + upper) / 2) - (upper - lower) / 2
    d = np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(q.max(axis=1), 0.0)
    j = int(np.argmin(d))
    clear = float(d[j]) - radius
    if clear > 0:
        return []
    p = np.clip(c, lower[j], upper[j])  # the box's point nearest to the centre
    r0, c0, r1, c1 = (int(v) for v in grid.boxes[j])
    row, col = grid.cell_of(float(p[0]), float(p[1]))
    row, col = min(max(row, r0), r1 - 1), min(max(col, c0), c1 - 1)
    hits = int((d - radius <= 0).sum())
    more = f", and {hits - 1} more map box(es)" if hits > 1 else ""
    return [
        (
            ("task", key),
            f"ball is not in the map's free space: it touches the occupied "
            f"{grid.describe_cell(row, col)} (map-{j}, clearance {clear:.4g} m{more})",
        )
    ]


def _plant_problems(spec: Spec) -> list[tuple[tuple[Any, ...], str]]:

    name = spec.system.plant
    known = plants.plant_names()
    if name not in known:
        close = difflib.get_close_matches(name, known, n=1, cutoff=0.6)
        hint = f"did you mean '{close[0]}'? " if close else ""
        return [(("system", "plant"), f"unknown plant '{name}' ({hint}valid: {', '.join(known)})")]
    out = [(("system", *loc), msg) for loc, msg in plants.parameter_problems(spec)]
    if out:
        return out
    try:
        plant = plants.plant_class(name)(spec.dim, spec.system.parameters)
        order, inputs = plant.order, plant.input_dim
    except (KeyError, ValueError, TypeError):
        return out  # the plant could not be built; parameter_problems is the place to say why
    limits = spec.system.input_limits
    if limits is not None and len(limits) != inputs:
        labels = plants.input_labels(name, spec.dim, order, inputs)
        names = ", ".join(f"{a} [{u}]" if u else a for a, u in labels)
        out.append(
            (
                ("system", "input_limits"),
                f"has {len(limits)} entr{'y' if len(limits) == 1 else 'ies'}, but plant {name} "
                f"has {inputs} input(s) ({names}): give one bound per input",
            )
        )
    gains, funnel = spec.controller.gains, spec.controller.funnel
    if gains is not None and len(gains) != order:
        out.append(
            (
                ("controller", "gains"),
                f"has {len(gains)} entr{'y' if len(gains) == 1 else 'ies'}, but plant {name} "
                f"has {order} stage(s): give one gain per stage, or null for the defaults",
            )
        )
    if isinstance(funnel, tuple) and len(funnel) != order - 1:
        out.append(
            (
                ("controller", "funnel"),
                f"lists {len(funnel)} funnel(s), but plant {name} has {order - 1} stage(s) "
                "after the first: give one per stage k >= 2, or a single mapping for all",
            )
        )
    return out
