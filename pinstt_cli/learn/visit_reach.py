"""A visit that no centre path reaches in time, proved by the sound prover when a leg has no way.

Called by the planner (``learn/planning.robot_candidates``) only when the mission's base curve
has a leg with no route (``straight (no route)``), so routable missions pay nothing. For each
visit in turn and each member R of it (one, or every ``any_of`` member), E = R eroded by r_d
(the centres of balls of radius >= r_d inside R, rounded outward):

* a tube that meets the visit has c(τ) in E at some τ <= b (``within [a, b]``, also with a
  ``hold``), or at τ = a (``during [a, b]``), with c(0) = c_S (``tube.boundary: exact``);
* when E lies inside F (every point of it at distance >= r_d from every lasting obstacle, and
  inside the box workspace shrunk by r_d; proved on E's outward-rounded box or ball, distances
  rounded down), the centre can go on from c(τ) straight to E's centre c_E inside E (convex)
  within ρ_E / L_c, ρ_E an upper bound of the farthest point of E from c_E, and wait there;
* so a centre path from c_S at 0 to c_E at h = τ_max + ρ_E / L_c (rounded up) exists in F,
  obstacles with ``until`` left out (a superset of the free space: a door that opens only
  helps). When :func:`~pinstt_cli.proof.infeasibility.prove_infeasible` proves that none does
  for every member, no tube meets the visit: TaskInfeasible, with the prover's reason; the
members of an ``any_of`` so proved are returned, and the planner builds the base curve again
without them (its member was chosen by straight distances).

A region that its walls touch from outside (a key box fitted inside its ring): E's outward
rounding comes nearer than r_d to the walls, but c(τ) lies in the *exact* erosion of R, whose
every point is at least r_d from an obstacle that meets no interior point of R (exact
comparisons of boxes) and inside the workspace shrunk by r_d when R is in the workspace; with
c_E proved in it too, the way from c(τ) to c_E stays in it, and the argument above holds.

Keys behind each other's doors: let K be the ``within`` visits that some door waits for
(``until``). Whichever key of K has the least τ, every door until a key of K is present on all
of [0, τ] (closed), so its centre path reaches the key's E by τ <= b with those doors as
lasting obstacles, and goes on inside E (E inside F with the doors) to c_E. When the prover
shows, for every key of K and each of its members, that no such path exists, no key can be
the first one reached: TaskInfeasible (two keys, each inside a room whose door waits for the
other's τ). A door until a ``during`` visit is left out (a superset of the free space).

Anything else (a union or ball workspace, a map, moving obstacles, E not proved free, any
member undecided) proves nothing and training goes on as before. Never a guess: the prover
errs on the side of "reachable", and each step above is a necessary condition of a tube.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from ..errors import TaskInfeasible
from ..geometry import Obstacles
from ..spec import Spec
from ..spec.visits import Region, add_hi, eroded, region_gap, sub_hi, sub_lo

NO_ROUTE = "straight (no route)"


def _reach_hi(e: Region) -> float:
    """An upper bound of the distance from E's centre to its farthest point."""
    if e.kind == "ball":
        return math.nextafter(float(e.radius), math.inf)
    # the centre (lo + hi) / 2 is rounded to nearest: bound both halves of each axis
    half = [max(sub_hi(float(h), float(c)), sub_hi(float(c), float(lo)))
            for lo, h, c in zip(e.lower, e.upper, e.center, strict=True)]  # fmt: skip
    total = 0.0
    for x in half:
        total = add_hi(total, math.nextafter(abs(x) * abs(x), math.inf))
    return math.nextafter(math.sqrt(total), math.inf)


def _free(e: Region, task: Any, lasting: list[Any], r_d: float, reg: Region) -> bool:
    """Is every point of E an admissible centre (proved: distances rounded down)? Or, where
    E's outward rounding comes nearer than r_d to a wall that only touches the region R from
    outside (a key box fitted inside its walls; R inside the workspace), is every point of the
    *exact* erosion of R, where c(τ) lies and the way to c_E runs, at least r_d from it?"""
    ws = task.workspace.box
    lo_ok = all(float(x) >= add_hi(float(w), r_d) for x, w in zip(e.lower, ws.lower, strict=True))
    hi_ok = all(add_hi(float(x), r_d) <= float(w) for x, w in zip(e.upper, ws.upper, strict=True))
    exact = _centre_in_erosion(e, reg, r_d)  # the way from c(τ) to c_E inside the exact one
    if not (lo_ok and hi_ok) and not (exact and _box_inside(reg, ws)):
        return False
    return all(region_gap(e, Region.of(ob)) > r_d or (exact and _outside(reg, ob))
               for ob in lasting)  # fmt: skip


def _centre_in_erosion(e: Region, reg: Region, r_d: float) -> bool:
    """Is E's (rounded) centre c_E in the exact erosion of the box R by r_d (proved with
    outward rounding)? Then the segment from any c(τ) of it to c_E stays in it (convex)."""
    if reg.kind != "box":
        return False
    return all(sub_lo(float(c), r_d) >= float(lo) and add_hi(float(c), r_d) <= float(hi)
               for c, lo, hi in zip(e.center, reg.lower, reg.upper, strict=True))  # fmt: skip


def _box_inside(reg: Region, box: Any) -> bool:
    """Is the box region R inside the box (exact comparisons)? Then every centre of a ball of
    radius r_d inside R is at least r_d inside the box."""
    if reg.kind != "box":
        return False
    return all(float(w) <= float(x) for x, w in zip(reg.lower, box.lower, strict=True)) and all(
        float(x) <= float(w) for x, w in zip(reg.upper, box.upper, strict=True)
    )


def _outside(reg: Region, ob: Any) -> bool:
    """Does the box obstacle lie outside the box region R's interior (exact comparisons: some
    axis parts them)? Then a ball of radius r_d inside R is at least r_d from its centre to
    the obstacle: the exact erosion of R keeps r_d from it."""
    if reg.kind != "box" or ob.box is None:
        return False
    return any(float(h) <= float(lo) or float(oh) <= float(rl)
               for rl, h, lo, oh in zip(reg.lower, reg.upper, ob.box.lower, ob.box.upper,
                                        strict=True))  # fmt: skip


def unreachable_visit(
    spec: Spec, record: dict[str, Any], budget_s: float = 2.5
) -> frozenset[tuple[int, int]]:
    """Raise TaskInfeasible when a visit is proved out of reach in time (module docstring);
    otherwise the (visit, member) pairs of ``any_of`` visits proved out of reach (the base
    curve then chooses among the others). ``record``: the mission's planning record (its
    ``legs``); ``budget_s``: each prover run's budget (counted in work, as the planner's)."""
    none: frozenset[tuple[int, int]] = frozenset()
    if NO_ROUTE not in record.get("legs", ()):
        return none
    task, cfg = spec.task, spec.tube
    ws = task.workspace
    if (cfg.boundary != "exact" or ws is None or ws.box is None or ws.union is not None
            or task.map is not None or task.dim not in (2, 3)):  # fmt: skip
        return none
    lasting = [ob for ob in task.obstacles if ob.until is None]
    if any(ob.motion is not None for ob in task.obstacles):
        return none
    relaxed = task.model_copy(update={"obstacles": tuple(lasting)})
    obs = Obstacles.from_task(relaxed)
    r_d, speed = float(task.min_radius), float(cfg.lipschitz.center)
    c_s = np.asarray(task.start.center, float)

    def reach(e: Region, reg: Region, by: float, obs: Obstacles, kept: list[Any]) -> str | None:
        return _out_of_reach(task, ws, obs, kept, e, reg, by, r_d, speed, c_s, budget_s)

    out: set[tuple[int, int]] = set()
    for i, v in enumerate(task.visit_list):
        by = v.window[1] if v.mode == "within" else v.window[0]
        members = range(len(v.any_of)) if v.any_of is not None else (None,)
        why = []
        for k in members:
            reg = Region.of(v, k)
            e = eroded(reg, r_d)
            reason = None if e is None else reach(e, reg, by, obs, lasting)
            if reason is not None:
                why.append(reason)
                if k is not None:
                    out.add((i, k))
        if len(why) == len(members):
            name = task.visit_name(i)
            which = "any member of its any_of" if v.any_of is not None else "its region"
            raise TaskInfeasible(
                f"visit {name}: no centre path from the start reaches {which} by t = {by:g} s "
                f"(the sound prover, run from the start to the centre of each region shrunk by "
                f"r_d at t = {by:g} s plus the time to cross it, obstacles with until left "
                f"out: {'; '.join(why)})",
                blocking=(),
                # no end ball is read: the claim holds whatever the end (learn/target_end)
                record={
                    "method": "visit reach test",
                    "feasibility": "infeasible",
                    "end_independent": True,
                },  # fmt: skip
            )
    _first_key_out_of_reach(spec, lasting, reach)
    return frozenset(out)


def _out_of_reach(
    task: Any, ws: Any, obs: Obstacles, kept: list[Any], e: Region, reg: Region, by: float,
    r_d: float, speed: float, c_s: np.ndarray, budget_s: float,
) -> str | None:  # fmt: skip
    """The sound prover's reason when no centre path from the start reaches E (the region
    ``reg`` eroded by r_d) by ``by`` plus the time to cross E, with the obstacles ``obs`` (the
    list ``kept``), E proved free of them; None when that is not proved."""
    from ..proof.infeasibility import prove_infeasible

    if not _free(e, task, kept, r_d, reg):
        return None
    horizon = add_hi(float(by), math.nextafter(_reach_hi(e) / speed, math.inf))
    proof = prove_infeasible(obs, ws, c_s, e.center, horizon, r_d, speed,
                             time_budget_s=budget_s)  # fmt: skip
    if proof.status != "infeasible":
        return None
    return proof.reason.replace("joins S to T", "joins the start to it")


def _first_key_out_of_reach(
    spec: Spec, lasting: list[Any], reach: Callable[..., str | None]
) -> None:
    """Raise TaskInfeasible when no key can be the first one reached (module docstring, "keys
    behind each other's doors"): the keys K are the ``within`` visits some door waits for;
    whichever of them has the least τ, every door until a key of K is present on all of
    [0, τ], so when each key is proved out of reach by its window's end with those doors kept
    (as lasting obstacles; doors until a ``during`` visit left out), no tube exists.
    ``reach``: :func:`_out_of_reach` bound to the task, as :func:`unreachable_visit` uses it."""
    task = spec.task
    names = {task.visit_name(i): i for i, v in enumerate(task.visit_list) if v.mode == "within"}
    doors = [ob for ob in task.obstacles if ob.until is not None and ob.until in names]
    keys = sorted({names[ob.until] for ob in doors})
    if not keys:
        return
    shut = [*lasting, *doors]
    r_d = float(task.min_radius)
    obs = Obstacles.from_task(task.model_copy(update={"obstacles": tuple(shut)}))
    why = []
    for i in keys:
        v = task.visit_list[i]
        members = range(len(v.any_of)) if v.any_of is not None else (None,)
        for k in members:
            reg = Region.of(v, k)
            e = eroded(reg, r_d)
            if e is None:
                continue  # no ball of radius r_d fits: this member is met by no tube
            reason = reach(e, reg, float(v.window[1]), obs, shut)
            if reason is None:
                return  # not proved
            why.append(f"{task.visit_name(i)}: {reason}")
    raise TaskInfeasible(
        "no key can be reached first: whichever of "
        + ", ".join(task.visit_name(i) for i in keys)
        + " has the least τ, every door until one of them is still there on [0, τ], and with "
        "those doors kept no centre path from the start reaches any of them by its window's "
        f"end (the sound prover, as for a visit out of reach: {'; '.join(why)})",
        blocking=(),
        record={
            "method": "visit reach test (first key)",
            "feasibility": "infeasible",
            "end_independent": True,
        },  # fmt: skip
    )
