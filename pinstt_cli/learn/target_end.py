"""The end ball that training chooses (issue 27): ``task.target.any_of`` and a free end.

The exact ansatz pins c(t_c) = c_T and r(t_c) = r_T, so a tube needs one concrete end ball.
When the spec leaves the choice to training, :func:`end_candidates` lists the concrete specs
(:meth:`~pinstt_cli.spec.model.Spec.with_end`: the same canonical form and hash as the
user's) in the order they are tried, and :func:`train_open_end` trains them one after the
other until one certifies:

* ``target: {any_of: [B_0, ...]}``: every member, the nearest first by the route search's
  way around the lasting obstacles (:func:`route_lengths`; from the region of the visit
  that ends last, or from the start without visits). The STL meaning is
  F_[t_c, t_c] (Γ = B_0 ∨ Γ = B_1 ∨ ...): the task is infeasible exactly when it is so for
  every member, so "infeasible (proved)" is said only when every member's own spec is proved
  infeasible, with each member's reason.
* no target, with visits (a free end): the tube ends wherever it is at t_c, inside the
  workspace (which every tube's proof already covers at t = t_c). The end ball is put in the
  region of a visit that ends last (its eroded centre, or the clear point of it that
  :mod:`.visit_points` moves an anchor to when a lasting obstacle covers the centre; the
  radius of a visit anchor, :func:`.visits._anchor_radius`, kept a margin from that
  obstacle), first where the shortest way through the ``within`` visits ends
  (:func:`free_tour_costs`), so the route holds still there after the last visit.
  Those are choices of ours, not of the task, so a free end is never proved infeasible here:
  when every candidate is, training ends undecided (:class:`~pinstt_cli.errors.TaskUndecided`).

The choice is recorded: the tube's spec holds it (``spec.task.end_choice``), the checkpoint
writes it (``target_end``), the certificate proves and names it (``target`` row, member
index), and ``metadata["training"]["target_end"]`` says what was tried.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from ..errors import TaskInfeasible, TaskUndecided
from ..spec import Spec
from ..spec.visits import Region, eroded

FREE_END_CANDIDATES = 3  # end balls tried for a free end at most


def _reference(spec: Spec) -> np.ndarray:
    """The point the end should be near: the centre of the region of the visit that ends
    last (its first member), else the start's centre."""
    task = spec.task
    visits = task.visit_list
    if not visits:
        return np.asarray(task.start.center, float)
    last = max(range(len(visits)), key=lambda i: (visits[i].window[1] + visits[i].hold_s, -i))
    return Region.of(visits[last], 0 if visits[last].any_of is not None else None).center


def free_end_balls(spec: Spec) -> list[tuple[np.ndarray, float]]:
    """Candidate end balls (center (n,), radius) for a free end, in the order tried: the
    eroded centre of a region of a visit that ends last; among those, the region where the
    shortest way from the start through one member of every such visit ends first
    (:func:`free_tour_costs`)."""
    from .visit_points import ClearPoints
    from .visits import _anchor_radius, _project

    task = spec.task
    r_d, margin = float(task.min_radius), float(spec.tube.margin)
    cap = float(task.start.radius)
    clear = ClearPoints(spec, r_d + margin, margin)  # as the visits' anchors (visit_points)
    visits = task.visit_list
    end = [visits[i].window[1] + visits[i].hold_s for i in range(len(visits))]
    cands: list[tuple[float, int, int | None, np.ndarray, float]] = []
    tiers: dict[tuple[int, int], int] = {}
    costs = free_tour_costs(spec, tiers)
    for i in range(len(visits)):
        v = visits[i]
        for k in range(len(v.any_of)) if v.any_of is not None else (None,):
            reg = Region.of(v, k)
            er = eroded(reg, r_d + margin)
            x = reg.center if er is None else _project(reg.center, [er])
            if er is not None:  # a lasting obstacle over the centre: a clear point of it
                x = clear.point(reg, er, np.asarray(x, float))
            rho = _anchor_radius([reg], x, r_d, margin, cap)
            room = float(clear.clearance(np.asarray(x, float)[None])[0])
            if room < rho + margin:  # a moved point: the ball kept clear of the obstacle
                rho = max(min(rho, room - margin), r_d)
            ik = (i, 0 if k is None else k)
            key = (tiers.get(ik, 0), costs.get(ik, np.inf))
            cands.append((-end[i], key, i, np.asarray(x, float), float(rho)))  # type: ignore[arg-type]
    cands.sort(key=lambda c: (c[0], c[1], c[2]))
    return [(c[3], c[4]) for c in cands[:FREE_END_CANDIDATES]]


def free_tour_costs(
    spec: Spec, tiers: dict[tuple[int, int], int] | None = None
) -> dict[tuple[int, int], float]:
    """For each (visit, member) of the ``within`` visits (at most TOUR_MAX of them): the
    length of the shortest way from the start through one member of every ``within`` visit
    that ends there (Held-Karp over subsets, straight distances between the members' eroded
    centres, as :func:`.visits.tour` without the target). Empty when there are too many.

    As in the tour, a member blocked by a lasting obstacle (:func:`.visits.blocked_members`)
    counts before the length: the way with the fewest blocked members, the shortest of
    those; ``tiers``, when given, receives that count per (visit, member)."""
    from .visits import TOUR_MAX, _project, blocked_members

    task = spec.task
    within = [i for i, v in enumerate(task.visit_list) if v.mode == "within"]
    if not within or len(within) > TOUR_MAX:
        return {}
    r_d = float(task.min_radius) + float(spec.tube.margin)
    cs = np.asarray(task.start.center, float)
    pts = []
    for i in within:
        v = task.visit_list[i]
        row = []
        for k in range(len(v.any_of)) if v.any_of is not None else (None,):
            reg = Region.of(v, k)
            er = eroded(reg, r_d)
            row.append(reg.center if er is None else _project(reg.center, [er]))
        pts.append(row)
    m = len(within)
    pen = blocked_members(spec, pts, r_d)
    best: dict[tuple[int, int, int], tuple[int, float]] = {}  # (blocked, length)
    for j in range(m):
        for k, p in enumerate(pts[j]):
            best[(1 << j, j, k)] = (int(pen[j][k]), float(np.linalg.norm(p - cs)))
    for mask in range(1, 1 << m):
        for j in range(m):
            for k in range(len(pts[j])):
                here = best.get((mask, j, k))
                if here is None:
                    continue
                for j2 in range(m):
                    if mask >> j2 & 1:
                        continue
                    for k2, p2 in enumerate(pts[j2]):
                        key = (mask | 1 << j2, j2, k2)
                        cost = (here[0] + int(pen[j2][k2]),
                                here[1] + float(np.linalg.norm(p2 - pts[j][k])))  # fmt: skip
                        if key not in best or cost < best[key]:
                            best[key] = cost
    full = (1 << m) - 1
    done = {(within[j], k): c for (mask, j, k), c in best.items() if mask == full}
    if tiers is not None:
        tiers.update({key: c[0] for key, c in done.items()})
    return {key: c[1] for key, c in done.items()}


def end_candidates(spec: Spec) -> list[tuple[Spec, int | None]]:
    """The concrete specs to train for an open end, in the order tried, each with its
    ``any_of`` member (None: a free end); ``[(spec, None)]`` when the end is not open."""
    task = spec.task
    if not task.end_open:
        return [(spec, None)]
    if task.target is not None:
        members = task.target.any_of
        ref = _reference(spec)
        length = route_lengths(spec, ref)
        dist = [float(np.linalg.norm(np.asarray(b.center, float) - ref)) for b in members]
        order = sorted(range(len(members)), key=lambda k: (length[k], dist[k], k))
        return [(spec.with_end(None, 0.0, k), k) for k in order]
    return [(spec.with_end(c, r, None), None) for c, r in free_end_balls(spec)]


ROUTE_ORDER_BUDGET_S = 0.5  # the route search's budget (in work) per target member


def route_lengths(spec: Spec, ref: np.ndarray) -> list[float]:
    """Per member of ``task.target.any_of``: the length of the route search's way (the first
    route of :func:`.route.find_routes`, the lasting obstacles only: static, no ``until``)
    from ``ref`` to the member's centre, at L_c over t_c; the straight distance when the
    straight segment is clear; inf when no way is found (tried last, by straight
    distance). The member nearer in
    a straight line may have the longer way (held-out NarrowPassage moved, seed 10: 5.3 m
    straight and 15.9 m of way against 6.9 and 10.5 m), so the members are tried by this."""
    from ..geometry import Obstacles
    from .route import find_routes
    from .visit_points import lasting_indices

    task, cfg = spec.task, spec.tube
    obs = Obstacles.from_task(task)
    obs = obs.take(np.asarray(lasting_indices(spec, obs), dtype=int))
    r_d = float(task.min_radius)
    out = []
    for b in task.target.any_of:
        found = find_routes(
            obs, task.workspace, ref, b.center, r_d, float(b.radius), float(task.horizon), r_d,
            float(cfg.lipschitz.center), margin=float(cfg.margin), candidates=1,
            time_budget_s=ROUTE_ORDER_BUDGET_S,
        )  # fmt: skip
        pts = found.routes[0].points if found.routes else None
        out.append(np.inf if pts is None
                   else float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum()))  # fmt: skip
    return out


def _good(res: Any) -> bool:
    return bool(res.converged) and res.verified in (None, "certified")


def train_open_end(spec: Spec, run: Callable[..., Any], **kw: Any) -> Any:
    """Train ``spec`` whose end is open (module docstring) with ``run(concrete_spec, **kw)``
    (:func:`.training.train`): the first candidate that converges and certifies, else the
    first that trained. Raises TaskInfeasible only when every ``any_of`` member is proved
    infeasible, TaskUndecided when no candidate trained at all (a candidate that ends
    undecided, learn/visit_orders.py, is passed over like a refused one)."""
    free = spec.task.target is None
    tried: list[dict[str, Any]] = []
    refused: list[tuple[int | None, TaskInfeasible]] = []
    undecided: list[tuple[int | None, TaskUndecided]] = []
    first = None
    for cand, member in end_candidates(spec):
        end = cand.task.target
        entry: dict[str, Any] = {"member": member, "center": [float(x) for x in end.center],
                                 "radius": float(end.radius)}  # fmt: skip
        try:
            res = run(cand, **kw)
        except TaskInfeasible as exc:
            if exc.record.get("end_independent"):  # proved without the end (visit_reach)
                raise
            refused.append((member, exc))
            tried.append({**entry, "outcome": "infeasible", "reason": exc.reason})
            continue
        except TaskUndecided as exc:  # no tube tried for it (learn/visit_orders.py): the next
            undecided.append((member, exc))
            tried.append({**entry, "outcome": "undecided", "reason": str(exc)})
            continue
        tried.append({**entry, "outcome": "certified" if _good(res) else "not certified"})
        if first is None:
            first = res
        if _good(res):
            return _annotated(res, tried)
    if first is not None:
        return _annotated(first, tried)
    if undecided and not free:  # a member not proved infeasible: never "infeasible"
        said = sorted([*refused, *undecided], key=_key)
        reasons = "; ".join(f"member {m}: {getattr(exc, 'reason', str(exc))}" for m, exc in said)
        raise TaskUndecided(f"undecided: no tube for any member of task.target.any_of, and "
                            f"not every member is proved infeasible ({reasons})")  # fmt: skip
    if free or not refused:
        said = [*refused, *undecided]
        reasons = "; ".join(f"end ball {i}: {getattr(exc, 'reason', str(exc))}"
                            for i, (_, exc) in enumerate(said))  # fmt: skip
        raise TaskUndecided(
            "undecided: no tube for any end ball tried for the free end (a free end is never "
            f"proved infeasible by its end: another end ball may admit one): {reasons}"
        )
    reasons = "; ".join(f"member {m}: {exc.reason}" for m, exc in sorted(refused, key=_key))
    blocking = tuple(dict.fromkeys(b for _, exc in refused for b in exc.blocking))
    raise TaskInfeasible(
        f"every member of task.target.any_of is proved infeasible ({reasons})",
        blocking=blocking,
        record={"time_s": sum(float(exc.record.get("time_s", 0.0)) for _, exc in refused)},
    )


def _key(item: tuple[int | None, Any]) -> int:
    return -1 if item[0] is None else int(item[0])


def _annotated(res: Any, tried: list[dict[str, Any]]) -> Any:
    """``res`` with what was tried in its training record (``target_end``)."""
    from .result import TrainResult

    res.tube.metadata.setdefault("training", {})["target_end"] = tried
    return TrainResult.from_dict(res.tube.metadata["training"], res.tube)


def prove_open_end(spec: Spec, prove: Callable[[Spec], Any]) -> Any:
    """The infeasibility decision of an open end, as :func:`train_open_end` makes it:
    ``prove`` (spec -> TaskInfeasible or None) for each candidate end; a claim that reads no
    end (``end_independent``, learn/visit_reach.py) from any of them, else a TaskInfeasible when
    every ``any_of`` member is refused; None for a free end otherwise."""
    found = []
    for cand, member in end_candidates(spec):
        exc = prove(cand)
        if exc is not None and exc.record.get("end_independent"):
            return exc
        found.append((member, exc))
    if spec.task.target is None or any(exc is None for _, exc in found):
        return None
    reasons = "; ".join(f"member {m}: {exc.reason}" for m, exc in sorted(found, key=_key))
    return TaskInfeasible(
        f"every member of task.target.any_of is proved infeasible ({reasons})",
        blocking=tuple(dict.fromkeys(b for _, exc in found for b in exc.blocking)),
    )
