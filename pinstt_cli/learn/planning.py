"""Before gradient descent: is the straight tube clear, which routes go around, is it impossible?

:func:`plan` decides what training starts from (docs/train.md, "Hard tasks"):

1. the deadline test: ||c_T - c_S|| > L_c t_c means no tube can arrive in time (proved, with
   rounding in favour of "undecided");
2. the straight tube (the paper's ansatz, radius interpolated) densely checked: when it is
   clear there is no search, and training starts from the straight line as before;
3. otherwise a global route search (:mod:`.route`), whose candidates become base curves
   (:mod:`.base_curve`), tried in order by the escalation ladder;
4. when no route is found, the infeasibility prover (:mod:`pinstt_cli.proof.infeasibility`):
   "infeasible" is a proof (training stops, :class:`~pinstt_cli.errors.TaskInfeasible`);
   otherwise the task is "undecided" and training goes on from the straight line.

Only n = 2 and 3 are searched; other dimensions keep the straight line and say so.
:func:`robot_candidates` is what training starts one robot from (a mission's base curve
through its regions, the straight line with ``--no-route``, else :func:`plan`'s candidates);
a fleet's is :func:`.fleet_plan.fleet_candidates`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import TaskInfeasible
from ..geometry import Obstacles, point_obstacle_distance
from ..spec import Spec
from ..tube import BaseCurve, Boundary
from .base_curve import DeferredBase, base_curve

SEARCH_DIMS = (2, 3)
ROUTE_BUDGET_S = 2.0  # the route search's time budget
PROOF_BUDGET_S = 2.5  # the infeasibility prover's


@dataclass(frozen=True)
class Plan:
    """What training starts from: base curves in the order to try (None: the straight line),
    and the record of how they were found (training metadata, docs/train.md)."""

    bases: tuple[BaseCurve | DeferredBase | None, ...]  # DeferredBase: plan(lazy=True)
    record: dict[str, Any] = field(default_factory=dict)


def plan(spec: Spec, *, candidates: int = 3, lazy: bool = False) -> Plan:
    """The plan for ``spec``; raises TaskInfeasible when no tube can exist (proved).
    ``lazy``: the routes' base curves as :class:`~.base_curve.DeferredBase` (built when
    training first tries them; training resolves them in :class:`~.team.Team`)."""
    t0 = time.perf_counter()
    task, cfg = spec.task, spec.tube
    rec: dict[str, Any] = {"method": "straight line", "feasibility": "not searched"}
    if cfg.boundary != "exact":
        rec["message"] = "tube.boundary: penalty trains without a base curve"
        return Plan((None,), _done(rec, t0))
    cs, ct = np.asarray(task.start.center, float), np.asarray(task.target.center, float)
    speed = float(cfg.lipschitz.center)
    deadline_check(spec)
    if task.dim not in SEARCH_DIMS:
        rec["message"] = f"no route search for n = {task.dim} (only 2 and 3): straight line"
        return Plan((None,), _done(rec, t0))
    from .route import find_routes, straight_line_clear, true_clearance

    obs = Obstacles.from_task(task)
    ws, margin, r_min = task.workspace, float(cfg.margin), float(task.min_radius)
    rs, rt = float(task.start.radius), float(task.target.radius)
    if straight_line_clear(obs, ws, cs, ct, rs, rt, task.horizon, r_min, margin):
        rec.update(method="straight line (clear)", feasibility="feasible")
        return Plan((None,), _done(rec, t0))
    search = find_routes(
        obs, ws, cs, ct, rs, rt, float(task.horizon), r_min, speed,
        margin=margin, candidates=candidates, time_budget_s=ROUTE_BUDGET_S, seed=int(cfg.seed),
    )  # fmt: skip
    rec.update(
        method=search.method,
        cells=int(search.cells),
        resolution=float(search.resolution),
        search_s=float(search.elapsed_s),
        candidates=len(search.routes),
        labels=[r.label for r in search.routes],
    )
    if search.routes:
        bc = Boundary.from_spec(spec)
        lip_r = float(cfg.lipschitz.radius)

        def clearance_at(x: np.ndarray, t: np.ndarray) -> np.ndarray:
            return true_clearance(obs, ws, x, t)  # obstacles and the workspace boundary

        ease = _eases(spec, obs)
        accel = cfg.lipschitz.acceleration  # issue 27: corners and starts timed for it
        if accel is not None and obs.count and float(np.max(obs.speed_bound())) > 0.0:
            accel = None  # moving obstacles fix the route's times

        def timed(r: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            if accel is not None:
                from .accel_timing import accel_route

                got = accel_route(r.points, clearance_at, float(task.horizon), speed,
                                  float(accel), r_min + 2 * margin,
                                  0.0 if ease else None)  # fmt: skip
                if got is not None:
                    return got[0], got[1], clearance_at(got[1], got[0])
            return (_eased(r.times, task.horizon) if ease else r.times), r.points, r.clearance

        def make(r: Any) -> Any:
            return lambda: base_curve(*timed(r), bc, r_min, margin, lip_r, clearance_at)

        makers = [make(r) for r in search.routes]
        bases = tuple(DeferredBase(m) if lazy else m() for m in makers)
        rec["feasibility"] = "route found"
        if obs.count and float(np.max(obs.speed_bound())) > 0.0:  # issue 30: moving obstacles
            slower = _slower_routes(bases, rec, float(task.horizon), speed, lambda share: (
                find_routes(obs, ws, cs, ct, rs, rt, float(task.horizon), r_min, share * speed,
                            margin=margin, candidates=candidates,
                            time_budget_s=ROUTE_BUDGET_S, seed=int(cfg.seed))),
                lambda r: DeferredBase(make(r)) if lazy else make(r)())  # fmt: skip
            bases = (*slower, *bases)
        if not obs.count or float(np.max(obs.speed_bound())) == 0.0:
            fast = _too_fast(bases, float(task.horizon), speed)
            if fast is not None:  # training then ends after a short try (learn/training.py)
                rec["base_speed"] = fast
                rec["message"] = (f"every route's base curve needs speed {fast:.3g} m/s > the "
                                  f"bound {speed:.3g} m/s (a spline over a route of mean speed "
                                  "within it)")  # fmt: skip
        return Plan((*bases, None), _done(rec, t0))
    rec["message"] = search.message
    from ..proof.moving_walls import wall_blocks

    wall = wall_blocks(obs, ws, cs, rs, ct, rt, float(task.horizon), r_min)
    if wall is not None:  # a linearly moving wall with no opening of 2 r_d (proved)
        rec.update(feasibility="infeasible", reason=wall[0], blocking=list(wall[1]))
        rec.update(proof="moving wall")
        raise TaskInfeasible(wall[0], blocking=wall[1], record=_done(rec, t0))
    from ..proof.infeasibility import prove_infeasible

    proof = prove_infeasible(
        obs, ws, cs, ct, float(task.horizon), r_min, speed, time_budget_s=PROOF_BUDGET_S
    )
    rec.update(proof_s=float(proof.elapsed_s), proof_cells=int(proof.cells))
    if proof.status == "infeasible":
        reason = proof.reason
        if proof.path_lb is not None:  # static obstacles: the shortest horizon it allows
            reason += deadline_advice(proof.path_lb, float(task.horizon), speed)
        rec.update(feasibility="infeasible", reason=reason, blocking=list(proof.blocking))
        raise TaskInfeasible(
            reason,
            blocking=tuple(proof.blocking),
            record=_done(rec, t0),
            blocked_boxes=np.asarray(proof.blocked_boxes),
            reachable_boxes=np.asarray(proof.reachable_boxes),
        )
    rec["feasibility"] = "undecided"
    return Plan((None,), _done(rec, t0))


Candidates = list[tuple[BaseCurve | DeferredBase | None, ...]]  # warm starts to try: one per agent


def robot_candidates(
    spec: Spec, subs: list[Spec], route: bool, after_easy: bool
) -> tuple[Candidates, dict[str, Any], dict[str, float]]:
    """One robot's warm starts in the order to try (each a one-agent tuple), the planning
    record (deterministic) and its timings: a mission's base curve through its regions
    (:func:`.visits.visit_base_curve`), the straight line when ``route`` is off, else
    :func:`plan`'s candidates (without the straight line when the easy attempt from it ran,
    ``after_easy``). Raises TaskInfeasible when no tube exists (proved)."""
    if spec.task.visits:  # a mission: the base curve through the regions (learn/visits.py)
        from .visits import visit_base_curve

        t0 = time.perf_counter()
        base, rec = visit_base_curve(spec, route)
        if route:  # a leg with no way: is its visit out of reach in time? (proved or nothing)
            from .visit_reach import unreachable_visit

            try:
                out = unreachable_visit(spec, rec, PROOF_BUDGET_S)
            except TaskInfeasible as exc:  # with the planning's time, as the planner's own
                exc.record.setdefault("time_s", time.perf_counter() - t0)
                raise
            chosen = rec.get("visit_branches") or ()
            if any((i, k) in out for i, k in enumerate(chosen)):  # a member out of reach
                base, rec = visit_base_curve(spec, route, excluded=out)
        took = time.perf_counter() - t0
        return [(base,)], {**rec, "feasibility": "route found"}, {"time_s": took, "search_s": took}
    if not route:
        return [(None,)], {"method": "straight line (route off)"}, {}
    the_plan = plan(spec, lazy=True)  # a candidate's spline is built when it is tried
    rec, times = split_timing(the_plan.record)
    bases = tuple(b for b in the_plan.bases if b is not None) if after_easy else the_plan.bases
    if _tracked(spec) and None in the_plan.bases:
        # an acceleration-limited robot: a route's corners ask more than its limit, the
        # straight line bent by the network often less: it goes first (again after easy)
        bases = (None, *(b for b in bases if b is not None))
    return [(b,) for b in bases or (None,)], rec, times


def _tracked(spec: Spec) -> bool:
    from ..spec.robot_speed import tracked_start_velocity

    return tracked_start_velocity(spec) is not None


def deadline_check(spec: Spec) -> None:
    """Raise TaskInfeasible when ||c_T - c_S|| > L_c t_c: no tube can arrive in time.

    With ``tube.boundary: exact`` the ansatz pins c(0) = c_S and c(t_c) = c_T; with
    ``penalty`` only Γ(0) ⊆ S and Γ(t_c) ⊆ T are asked (what the verifier checks), so a centre
    may start r_S - r_d from c_S and end r_T - r_d from c_T, and the test allows for that.
    Decided in favour of "undecided": the distance rounded down and the least speed it needs
    rounded down (:func:`~pinstt_cli.spec.visits.speed_lo`) must be above L_c; a speed within
    L_c in exact arithmetic is never refused. Then the visits' windows (the same rounding).
    """
    from ..spec.visits import (
        add_hi,
        distance_lo,
        speed_conflicts,
        speed_lo,
        strict_digits,
        sub_hi,
        sub_lo,
    )

    t0 = time.perf_counter()
    task, speed = spec.task, float(spec.tube.lipschitz.center)
    horizon = float(task.horizon)
    dist = distance_lo(task.start.center, task.target.center)
    between = "the straight distance"
    if spec.tube.boundary != "exact":
        r_d = float(task.min_radius)
        room = add_hi(sub_hi(float(task.start.radius), r_d), sub_hi(float(task.target.radius), r_d))
        dist = max(0.0, sub_lo(dist, max(room, 0.0)))
        between = "the least distance between centres that Γ(0) ⊆ S and Γ(t_c) ⊆ T allow:"
    need = speed_lo(dist, horizon)
    if need > speed:
        d = strict_digits(speed, need)
        reason = (
            f"reaching T by t_c needs a speed of at least {need:.{d}g} m/s, above "
            f"L_c = tube.lipschitz.center = {speed:.{d}g} m/s ({between} "
            f"{dist:.{d}g} m in {horizon:.{d}g} s){deadline_advice(dist, horizon, speed)}"
        )
        rec = {"method": "deadline test", "feasibility": "infeasible", "reason": reason}
        raise TaskInfeasible(reason, blocking=(), record=_done(rec, t0))
    reason = speed_conflicts(spec)  # the visits' windows against L_c (spec/visits.py)
    if reason is not None:
        rec = {"method": "visit windows test", "feasibility": "infeasible", "reason": reason}
        raise TaskInfeasible(reason, blocking=(), record=_done(rec, t0))
    from ..spec.union_reach import disconnected_reason

    reason = disconnected_reason(spec)  # a union workspace's pieces (spec/union.py)
    if reason is not None:
        rec = {"method": "union components test", "feasibility": "infeasible", "reason": reason}
        raise TaskInfeasible(reason, blocking=(), record=_done(rec, t0))
    found = chosen_end_blocked(spec)  # a free end's ball put inside an obstacle
    if found is not None:
        reason, name = found
        rec = {"method": "end ball test", "feasibility": "infeasible", "reason": reason}
        raise TaskInfeasible(reason, blocking=(name,), record=_done(rec, t0))


END_TOLERANCE = 1e-9  # m: a penetration claimed must exceed the rounding of the distance


def chosen_end_blocked(spec: Spec) -> tuple[str, str] | None:
    """(reason, obstacle name) when the end ball that training chose (``task.end_choice``: a
    free end's candidate, learn/target_end.py; an any_of member, which validate already keeps
    clear) meets an obstacle at t_c in every tube that may end in it; else None.

    A free end's candidates are put at a visit region's eroded centre without looking at the
    obstacles, so one may lie in an obstacle (RandomMultitarget seed 1, 3 groups: 5000 epochs
    of a tube that cannot end there). The exact ansatz pins the tube's ball at t_c to the end
    ball B(c_T, r_T): it meets the obstacle when sd(c_T) < r_T (sd the exact signed distance
    of a box or a rounded box), claimed only beyond END_TOLERANCE. Nothing is claimed with
    ``tube.boundary: penalty`` (a smaller ball inside T may end clear; visits, and so open
    ends, need ``exact`` anyway) nor from obstacles with ``until`` (gone after a τ that
    training chooses)."""
    task = spec.task
    if task.end_choice is None or task.target is None or spec.tube.boundary != "exact":
        return None
    c, r_t = np.asarray(task.target.center, float), float(task.target.radius)
    horizon = float(task.horizon)
    for j, ob in enumerate(task.obstacles):
        if getattr(ob, "until", None) is not None:
            continue
        sd = point_obstacle_distance(c, ob, horizon)
        if sd < r_t - END_TOLERANCE:
            name = task.obstacle_name(j)
            where = ", ".join(f"{x:.4g}" for x in c)
            return (
                f"the end ball chosen by training (centre ({where}), radius {r_t:.4g} m) "
                f"meets obstacle '{name}' at t_c (signed distance of its centre {sd:.4g} m)",
                name,
            )
    return None


def deadline_advice(dist_lo: float, horizon: float, speed: float) -> str:
    """What the deadline test asks, from the distance it used (``dist_lo``, a float <= the
    true distance), the horizon and L_c: ``: a tube needs t_c ≥ 5.65 s at this L_c; try
    task.horizon: 5.66, or tube.lipschitz.center: 11.4``. The bound on t_c is
    ``dist_lo / L_c`` rounded down (exactly, in decimal), so it is true of every tube; the
    horizon and the speed offered are rounded up, so the test (which refuses only
    ``speed_lo(dist_lo, t_c) > L_c``) passes with either (tests/test_diagnosis.py)."""
    from decimal import ROUND_CEILING, ROUND_FLOOR, Context, Decimal

    from .diagnosis import round_up

    exact = Decimal(dist_lo)  # a float's exact value
    lo = Context(prec=40, rounding=ROUND_FLOOR).divide(exact, Decimal(speed))
    hi = Context(prec=40, rounding=ROUND_CEILING).divide(exact, Decimal(speed))
    fast = Context(prec=40, rounding=ROUND_CEILING).divide(exact, Decimal(horizon))
    need = _beyond(lo, Decimal(horizon))
    return (
        f": a tube needs t_c ≥ {need} s at this L_c; try task.horizon: "
        f"{round_up(hi, 3)}, or tube.lipschitz.center: {round_up(fast, 3)}"
    )


def _beyond(lo: Any, horizon: Any) -> str:
    """``lo`` rounded down to 3 significant digits, or to as many more as it takes to exceed
    ``horizon`` (both Decimals; the test refused, so ``lo > horizon``): "needs t_c ≥ 1.59 s"
    of a spec whose t_c is 1.5984 s is true but reads as met; "≥ 1.5985 s" is not."""
    from decimal import Decimal

    from .diagnosis import round_down

    for digits in range(3, 28):  # the decimal context holds 28 digits
        text = round_down(lo, digits)
        if Decimal(text) > horizon:
            return text
    return round_down(lo, 3)  # lo == horizon to 27 digits: the 3 digits stay true


def _too_fast(bases: tuple[Any, ...], horizon: float, speed: float) -> float | None:
    """None when some route's base curve keeps ||dc/dt|| <= L_c = ``speed`` at its samples
    (:func:`.base_curve.peak_speed`); else the least peak speed among them. The curves are
    built in order and the first within L_c stops the test: training builds that one first
    anyway (a DeferredBase caches it), so a task that trains today costs one sampling more."""
    from .base_curve import peak_speed, resolve_base

    least = math.inf
    for b in bases:
        curve = resolve_base(b)
        if curve is None:
            continue
        fast = peak_speed(curve, horizon)
        if fast <= speed:
            return None
        least = min(least, fast)
    return None if least == math.inf else least


SLOWER_SHARES = (0.9, 0.8)  # issue 30: a space-time route whose spline breaks L_c is searched
# again at these shares of L_c in turn (the moving-gap windows keep 0.6-0.9 of it: route/gaps.py)


def _slower_routes(
    bases: tuple[Any, ...],
    rec: dict[str, Any],
    horizon: float,
    speed: float,
    search: Callable[[float], Any],
    make: Callable[[Any], Any],
) -> list[Any]:
    """Among moving obstacles, the base curves of searches at SLOWER_SHARES of L_c when the
    first route's base curve breaks L_c = ``speed`` (:func:`.base_curve.peak_speed`), to be
    tried before the first search's (else []). The space-time grid times its route at up to
    L_c and the spline through it overshoots that at the corners (a door or a gap crossed at
    full speed: 1.05-1.17 L_c on moving_gap-ok-37 and door-ok-7 of benchmarks/batch.py), so
    gradient steps had to slow it among obstacles that move (843-1 203 epochs). The searches
    stop at the first whose route's spline keeps within L_c (or that finds no route); the last
    search's routes go first. A route whose spline keeps within L_c is not searched again (no
    change), and the first search's routes stay as later candidates, so nothing is lost;
    ``rec`` gets the added labels first, their cells and their time. ``make``: a route's
    (deferred) base curve."""
    from .base_curve import peak_speed, resolve_base

    curve = resolve_base(bases[0]) if bases else None  # built first by training anyway
    if curve is None or peak_speed(curve, horizon) <= speed:
        return []
    found: list[Any] = []
    for share in SLOWER_SHARES:
        again = search(share)
        rec["search_s"] = float(rec.get("search_s", 0.0)) + float(again.elapsed_s)
        rec["cells"] = int(rec.get("cells", 0)) + int(again.cells)
        if not again.routes:
            break
        made = [make(r) for r in again.routes]
        found = made + found
        rec["candidates"] = len(made) + int(rec.get("candidates", 0))
        rec["labels"] = [f"{r.label} at {share:g} L_c (a faster route's spline broke L_c)"
                         for r in again.routes] + list(rec.get("labels", []))  # fmt: skip
        if peak_speed(resolve_base(made[0]), horizon) <= speed:
            break
    return found


def _done(rec: dict[str, Any], t0: float) -> dict[str, Any]:
    """The record (deterministic: same spec, same record) and, apart, the time it took."""
    return {**rec, "time_s": time.perf_counter() - t0}


def split_timing(rec: dict[str, Any]) -> tuple[dict[str, Any], dict[str, float]]:
    """(the deterministic part of a planning record, its timings)."""
    keys = ("time_s", "search_s", "proof_s")
    return {k: v for k, v in rec.items() if k not in keys}, {
        k: float(v) for k, v in rec.items() if k in keys
    }


def _eases(spec: Spec, obs: Obstacles) -> bool:
    """Whether a route is retimed to start and end at rest (:func:`_eased`): a double
    integrator the tracking law follows from rest (``tracked_start_velocity``), among static
    obstacles (moving ones fix the route's times)."""
    from ..spec.robot_speed import tracked_start_velocity

    v0 = tracked_start_velocity(spec)
    if v0 is None or any(v != 0.0 for v in v0):
        return False
    return not obs.count or float(np.max(obs.speed_bound())) == 0.0


def _eased(times: np.ndarray, horizon: float) -> np.ndarray:
    """A route's times (at constant speed) retimed so the route's arc fraction follows
    smoothstep w(u) = 3 u² - 2 u³ of u = t / t_c: at rest at both ends, 1.5x the mean speed
    halfway, acceleration at most 6 x length / t_c². The time of arc fraction σ is
    t_c w⁻¹(σ), w⁻¹(σ) = 1/2 - sin(asin(1 - 2 σ) / 3)."""
    sigma = np.clip(np.asarray(times, float) / horizon, 0.0, 1.0)
    out = horizon * (0.5 - np.sin(np.arcsin(1.0 - 2.0 * sigma) / 3.0))
    out[0], out[-1] = 0.0, horizon
    return np.maximum.accumulate(out)
