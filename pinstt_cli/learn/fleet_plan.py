"""The warm start of a fleet: base curves planned agent by agent with space-time reservations.

Agents are planned in priority order (the fleet's order). Agent k's route is searched by the
route search of the hard-tasks planner (:func:`~pinstt_cli.learn.route.find_routes`) among the
task's obstacles plus one *reservation* per agent planned before it: a ball that follows that
agent's base curve (waypoints every ``t_c / RESERVATION_STEPS``), of radius its travel radius
plus the separation, the margin and the largest distance between its spline and the
waypoints' polyline. So the space-time search routes agent k around (or before, or after) the
agents already planned. Every agent's radius is capped at its *travel radius*
min(r_S, r_T) between the ends (:func:`~pinstt_cli.learn.base_curve.radius_profile`), which
keeps the reservations thin; it ramps to r_S and r_T at the ends at the rate limit.

The result is a warm start, not a proof: joint training (:mod:`.fleet_training`) and the
separation proof (:mod:`pinstt_cli.proof.separation`) decide. When the straight tubes of all
agents are clear of the obstacles and of each other (densely sampled) there is no search.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from ..geometry import Obstacles
from ..spec import Spec
from ..tube import BaseCurve, Boundary
from .base_curve import base_curve
from .planning import ROUTE_BUDGET_S, SEARCH_DIMS, deadline_check

RESERVATION_STEPS = 48  # waypoints of a reservation over [0, t_c]
DENSE = 400  # samples over [0, t_c] of the straight-tube and deviation checks
_DEV_SAMPLES = 8  # samples per waypoint interval when measuring a reservation's deviation


def travel_radius(spec: Spec) -> float:
    """An agent's radius between its ends: min(r_S, r_T), at least r_d + 1.5 x margin."""
    t = spec.task
    rs, rt = float(t.start.radius), float(t.target.radius)
    floor = float(t.min_radius) + 1.5 * float(spec.tube.margin)
    return max(min(rs, rt), min(floor, max(rs, rt)))


def straight_tubes(subs: list[Spec], t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The straight tubes' centers (T, A, n) and radii (T, A) (the paper's ansatz, N = 0)."""
    s = (t / float(subs[0].task.horizon))[:, None]
    cs = np.array([sp.task.start.center for sp in subs], float)
    ct = np.array([sp.task.target.center for sp in subs], float)
    rs = np.array([sp.task.start.radius for sp in subs], float)
    rt = np.array([sp.task.target.radius for sp in subs], float)
    c = (1.0 - s)[:, :, None] * cs + s[:, :, None] * ct
    return c, (1.0 - s) * rs + s * rt


def pair_gaps(c: np.ndarray, r: np.ndarray, separation: float) -> np.ndarray:
    """||c_i - c_j|| - r_i - r_j - separation for every pair i < j: (T, P)."""
    i, j = np.triu_indices(c.shape[1], 1)
    d = np.linalg.norm(c[:, i] - c[:, j], axis=-1)
    return d - r[:, i] - r[:, j] - separation


def plan_fleet(spec: Spec, subs: list[Spec]) -> tuple[list[BaseCurve | None], dict[str, Any]]:
    """Base curves per agent (None: the straight line) and the planning record."""
    t0 = time.perf_counter()
    task, cfg = spec.task, spec.tube
    for sub in subs:
        deadline_check(sub)  # raises TaskInfeasible: an agent cannot arrive in time
    sep, margin = task.separation_m, float(cfg.margin)
    rec: dict[str, Any] = {"method": "straight lines", "feasibility": "not searched"}
    t = np.linspace(0.0, float(task.horizon), DENSE)
    from .route import find_routes, straight_line_clear, true_clearance

    obs = Obstacles.from_task(subs[0].task)
    ws = task.workspace
    clear = [
        straight_line_clear(obs, ws, np.asarray(s.task.start.center, float),
                            np.asarray(s.task.target.center, float), float(s.task.start.radius),
                            float(s.task.target.radius), float(task.horizon),
                            float(s.task.min_radius), margin)
        for s in subs
    ]  # fmt: skip
    c, r = straight_tubes(subs, t)
    if all(clear) and (pair_gaps(c, r, sep) >= margin).all():
        rec.update(method="straight lines (clear)", feasibility="feasible")
        return [None] * len(subs), _done(rec, t0)
    if cfg.boundary != "exact" or task.dim not in SEARCH_DIMS:
        rec["message"] = "no route search (penalty boundary or n not 2 or 3): straight lines"
        return [None] * len(subs), _done(rec, t0)
    bases: list[BaseCurve | None] = []
    res_names: list[str] = []
    res_radius: list[float] = []
    res_points: list[np.ndarray] = []
    wp_t = np.linspace(0.0, float(task.horizon), RESERVATION_STEPS + 1)
    labels, search_s, cells = [], 0.0, 0
    budget = ROUTE_BUDGET_S / max(1, len(subs)) * 2.0
    for k, sub in enumerate(subs):
        tk = sub.task
        here = obs
        if res_names:
            here = obs.with_moving_balls(tuple(res_names), np.array(res_radius), wp_t,
                                         np.stack(res_points))  # fmt: skip
        cs, ct = np.asarray(tk.start.center, float), np.asarray(tk.target.center, float)
        rs, rt = float(tk.start.radius), float(tk.target.radius)
        r_min = float(tk.min_radius)
        search = find_routes(
            here, ws, cs, ct, rs, rt, float(task.horizon), r_min, float(cfg.lipschitz.center),
            margin=margin, candidates=1, time_budget_s=budget,
        )  # fmt: skip
        search_s += float(search.elapsed_s)
        cells += int(search.cells)
        cap = travel_radius(sub)
        if search.routes:
            route = search.routes[0]
            times, points = route.times, route.points
            labels.append(f"{tk_name(spec, k)}: {route.label}")
        else:  # no route among the reservations: the straight line, training decides
            times = np.array([0.0, float(task.horizon)])
            points = np.vstack([cs, ct])
            labels.append(f"{tk_name(spec, k)}: straight line ({search.message})")

        def clearance_at(x: np.ndarray, tt: np.ndarray, here: Obstacles = here) -> np.ndarray:
            return true_clearance(here, ws, x, tt)

        bc = Boundary.from_spec(sub)
        clr = clearance_at(points, times)
        base = base_curve(times, points, clr, bc, r_min, margin, float(cfg.lipschitz.radius),
                          clearance_at, cap=cap)  # fmt: skip
        bases.append(base)
        # the reservation of agent k for the agents after it
        pts = base.evaluate(wp_t / float(task.horizon))[0][:, :-1]
        fine = np.linspace(0.0, float(task.horizon), RESERVATION_STEPS * _DEV_SAMPLES + 1)
        exact = base.evaluate(fine / float(task.horizon))[0]
        lin = np.stack([np.interp(fine, wp_t, pts[:, i]) for i in range(pts.shape[1])], axis=1)
        dev = float(np.linalg.norm(exact[:, :-1] - lin, axis=1).max())
        res_names.append(f"agent-{k}")
        res_radius.append(float(np.max(np.minimum(exact[:, -1], cap))) + dev + sep + margin)
        res_points.append(pts)
    rec.update(method="prioritized space-time routes", feasibility="route found",
               labels=labels, cells=cells, search_s=search_s)  # fmt: skip
    return bases, _done(rec, t0)


def tk_name(spec: Spec, k: int) -> str:
    names = spec.task.agent_names or ()
    return names[k] if k < len(names) else f"agent-{k}"


def _done(rec: dict[str, Any], t0: float) -> dict[str, Any]:
    return {**rec, "time_s": time.perf_counter() - t0}
