"""Missions with visits (``task.visits``): the base curve through the regions, and their loss.

The base curve (docs/train.md, "Visits"). Every visit becomes an *anchor*: a time interval and
a point where the base curve holds still — ``during [a, b]``: [a, b] at the region's centre (at
c_S for a window that includes t = 0, at c_T for one that includes t_c; overlapping windows of
meeting regions share one anchor, a point of both); ``within [a, b]``: one instant τ, chosen by
a search over the window (the τ that asks the least speed of the legs on both sides, clear of
the other anchors). Between two anchors a *leg*: the straight segment, or, when it is not
clear, the route search of the hard tasks on that leg (obstacles shifted in time), traversed
with a smooth-step time profile from rest to rest; its centre slopes come from a clamped cubic
spline per leg (zero velocity at the anchors, so the Hermite pieces of a ``during`` window are
exactly constant). The radius is r_d + half the room left by the region at an anchor, r_d +
half the clearance on a leg, rate-limited like :func:`.base_curve.radius_profile`. Window
knots are rounded outward on the 2^-24 grid, so the curve holds still over the whole window.
τ of each ``within`` visit is recorded in :attr:`BaseCurve.visit_times`. Where a leg is too
fast so (its top speed 1.5 times its mean, above L_c), the legs between two held anchors are
pulled taut and timed at one cruise speed instead (:mod:`.visit_runs`), their τ moved.

The loss (:func:`visit_violations`): at each collocation point inside a visit's window (or at
τ), ReLU(margin - m) of the containment margins m: ball r_V - ||c - c_V|| - r; box c_i - r -
lower_i and upper_i - c_i - r per face.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..geometry import Obstacles
from ..spec import Spec
from ..spec.visits import Region, eroded, until_times
from ..tube import KNOT_QUANTUM, BaseCurve, Boundary
from .base_curve import RADIUS_RATE_SHARE
from .visit_legs import LEG_KNOT_SPACING, LEG_MAX_KNOTS
from .visit_legs import clearance as _clearance
from .visit_legs import leg_polyline as _leg_polyline
from .visit_legs import snap as _snap
from .visit_points import ClearPoints, lasting_indices

TAU_CANDIDATES = 41  # τ candidates per `within` window


@dataclass(frozen=True)
class Anchor:
    t0: float
    t1: float
    point: np.ndarray
    rho: float  # the base radius while held
    visit: int | None = None  # the `within` visit whose τ this is (None: during, start, end)


def _project(point: np.ndarray, regs: list[Region], iters: int = 50) -> np.ndarray:
    """A point of every region (alternating projections; the regions are convex)."""
    x = point.copy()
    for _ in range(iters):
        for g in regs:
            if g.kind == "ball":
                d = x - g.center
                nd = float(np.linalg.norm(d))
                if nd > g.radius:
                    x = g.center + d * (g.radius / nd)
            else:
                x = np.clip(x, g.lower, g.upper)
    return x


def blocked_members(spec: Spec, points: list[list[np.ndarray]], r_d: float,
                    regions: list[list[Region]] | None = None) -> list[list[bool]]:  # fmt: skip
    """Per visit's row of member anchor points: whether a member is *blocked* — its point
    (the centre of its eroded region, or the clear point of it that
    :mod:`.visit_points` moves it to) lies within r_d of a lasting obstacle (static, no
    ``until``; a map's boxes included) — while another member of the same row is clear.
    A blocked member is chosen only after the clear ones (its legs would find no way in:
    RandomMultitarget seed 15, 4 groups). A row of one member, or whose members are all
    blocked, is not marked, so a mission with no such choice is untouched.

    With ``regions`` (each point's member region), a member is also blocked when its point
    lies near a lasting obstacle (within r_d + 3 margins, one more than a moved anchor is
    asked) and less than r_d + margin deep in its region (``r_d`` is the caller's: the
    smallest ball training asks, min_radius + margin): a strip between the obstacle and the
    region's edge, where that ball holds the margin on neither side (review F4, held-out
    RandomMultitarget seed 65: a 0.18 m strip chosen over its twin's 0.27 m, 5000 epochs,
    not converged; seed 69 the same)."""
    margin = float(spec.tube.margin)
    obs = Obstacles.from_task(spec.task)
    keep = lasting_indices(spec, obs)
    out = []
    for row in points:
        near = [False] * len(row)
        if keep and len(row) > 1:
            finite = [k for k, p in enumerate(row) if np.all(np.isfinite(p))]
            if finite:
                x = np.stack([row[k] for k in finite])
                sd = obs.signed_distance(x, np.zeros(len(finite)))[:, keep].min(axis=1)
                for k, d in zip(finite, sd, strict=True):
                    near[k] = bool(d < r_d)
                    if regions is not None and not near[k] and d < r_d + 3 * margin:
                        deep = float(regions[len(out)][k].margin(row[k][None], np.zeros(1))[0])
                        near[k] = deep < r_d + margin  # F4's strip (docstring)
        out.append(near if not all(near) and any(near) else [False] * len(row))
    return out


def _anchor_radius(
    regs: list[Region], x: np.ndarray, r_d: float, margin: float, cap: float
) -> float:
    room = min(float(g.margin(x[None], np.zeros(1))[0]) for g in regs)
    return float(
        np.clip(r_d + 0.5 * (room - r_d), r_d + 1.5 * margin, max(cap, r_d + 1.5 * margin))
    )


def during_anchors(spec: Spec) -> list[Anchor]:
    """The anchors of the `during` visits, overlapping windows merged (sorted by time). A
    lone region whose eroded centre a lasting obstacle covers holds at a clear point of it
    (:mod:`.visit_points`, as a ``within`` anchor); merged windows keep their centre."""
    task = spec.task
    t_c, r_d, margin = float(task.horizon), float(task.min_radius), float(spec.tube.margin)
    cap = max(float(task.start.radius), float(task.target.radius))
    items = sorted((v.window, i) for i, v in enumerate(task.visit_list) if v.mode == "during")
    groups: list[tuple[float, float, list[Region]]] = []
    for (a, b), i in items:
        reg = Region.of(task.visit_list[i], during_branch(spec, i))
        if groups and a <= groups[-1][1]:
            g = groups[-1]
            groups[-1] = (g[0], max(g[1], b), [*g[2], reg])
        else:
            groups.append((a, b, [reg]))
    out = []
    cs, ct = np.asarray(task.start.center, float), np.asarray(task.target.center, float)
    clear = ClearPoints(spec, r_d + margin, margin)  # as the within anchors (choose_taus)
    for a, b, regs in groups:
        moved = False
        if a <= 0.0:
            x = cs.copy()
        elif b >= t_c:
            x = ct.copy()
        else:
            er = [e for e in (eroded(g, r_d + margin) for g in regs) if e is not None]
            x = _project(np.mean([g.center for g in regs], axis=0), er or regs)
            if len(regs) == 1 and len(er) == 1:  # a lasting obstacle over the centre
                y = clear.point(regs[0], er[0], x)
                moved, x = bool(np.any(y != x)), y
        rho = _anchor_radius(regs, x, r_d, margin, cap)
        if moved:  # the ball kept a margin from the obstacle it was moved away from
            rho = max(min(rho, float(clear.clearance(x[None])[0]) - margin), r_d)
        out.append(Anchor(a, b, x, rho))
    return out


def during_branch(spec: Spec, i: int) -> int | None:
    """The member of a `during` visit's ``any_of`` that the base curve holds in: the one
    whose (eroded) centre is nearest the straight way from c_S to c_T (None without any_of)."""
    task = spec.task
    v = task.visit_list[i]
    if v.any_of is None:
        return None
    r_d = float(task.min_radius) + float(spec.tube.margin)
    cs, ct = np.asarray(task.start.center, float), np.asarray(task.target.center, float)

    def cost(k: int) -> float:
        reg = Region.of(v, k)
        er = eroded(reg, r_d)
        x = reg.center if er is None else _project(reg.center, [er])
        return float(np.linalg.norm(x - cs) + np.linalg.norm(ct - x)) - 1e3 * (er is not None)

    return min(range(len(v.any_of)), key=cost)


def choose_taus(
    spec: Spec, fixed: list[Anchor], excluded: frozenset[tuple[int, int]] = frozenset()
) -> tuple[list[float | None], list[Anchor], list[int | None]]:
    """τ for every `within` visit (None for `during`), the anchors of all visits, sorted, and
    the member chosen for each `any_of` visit (None for the others): the (member, τ) whose
    legs on both sides ask the least speed, a hold [τ, τ + hold] clear of the other anchors.
    ``excluded``: (visit, member) pairs never chosen (proved out of reach: learn/visit_reach)."""
    task = spec.task
    t_c, r_d, margin = float(task.horizon), float(task.min_radius), float(spec.tube.margin)
    cap = max(float(task.start.radius), float(task.target.radius))
    cs, ct = np.asarray(task.start.center, float), np.asarray(task.target.center, float)
    anchors = list(fixed)
    taus: list[float | None] = [None] * len(task.visit_list)
    branches: list[int | None] = [during_branch(spec, i) for i in range(len(task.visit_list))]
    within = [i for i, v in enumerate(task.visit_list) if v.mode == "within"]
    within.sort(key=lambda i: sum(task.visit_list[i].window))
    clear = ClearPoints(spec, r_d + margin, margin)  # an anchor clear of lasting obstacles
    toured = None if fixed else tour(spec, within, excluded)
    if toured is not None:  # the shortest order and members, times along the way
        for i, k, tau in toured:
            v = task.visit_list[i]
            if v.any_of is not None:
                branches[i] = k
            reg = Region.of(v, branches[i])
            er = eroded(reg, r_d + margin)
            x = reg.center if er is None else clear.point(reg, er, _project(reg.center, [er]))
            taus[i] = tau
            anchors.append(Anchor(tau, tau + v.hold_s, x,
                                  _anchor_radius([reg], x, r_d, margin, cap), i))  # fmt: skip
        within = []
    for i in within:
        v = task.visit_list[i]
        a, b = v.window
        hold = v.hold_s
        pts = [(0.0, 0.0, cs), *((x.t0, x.t1, x.point) for x in anchors), (t_c, t_c, ct)]
        best: tuple[float, float, int] | None = None
        cands = np.linspace(a, b, TAU_CANDIDATES) if b > a else np.array([a])
        members = range(len(v.any_of) if v.any_of is not None else 1)
        points, regs = [], []
        for k in members:
            reg = Region.of(v, k if v.any_of is not None else None)
            er = None if (i, k) in excluded else eroded(reg, r_d + margin)
            points.append(np.full(len(cs), np.inf) if er is None
                          else clear.point(reg, er, _project(reg.center, [er])))  # fmt: skip
            regs.append(reg)
        near = blocked_members(spec, [points], r_d + margin, [regs])[0]
        for k in members:
            if (i, k) in excluded:
                continue
            reg = Region.of(v, k if v.any_of is not None else None)
            er = eroded(reg, r_d + margin)
            x = reg.center if er is None else clear.point(reg, er, _project(reg.center, [er]))
            for tau in cands:
                end = tau + hold
                if any(x0 <= end and tau <= x1 for x0, x1, _ in pts[1:-1]) and 0 < tau < t_c:
                    continue  # held elsewhere at that time
                prev = max((p for p in pts if p[1] <= tau), key=lambda p: p[1], default=None)
                nxt = min((p for p in pts if p[0] >= end), key=lambda p: p[0], default=None)
                cost = (0.0 if er is not None else 1e6) + (1e3 if near[k] else 0.0)
                for p, dt in ((prev, None if prev is None else tau - prev[1]),
                              (nxt, None if nxt is None else nxt[0] - end)):  # fmt: skip
                    if p is None:
                        continue
                    dist = float(np.linalg.norm(p[2] - x))
                    cost = max(
                        cost, math.inf if dt <= 0 and dist > 0 else (dist / dt if dt > 0 else 0.0)
                    )
                if best is None or cost < best[0] - 1e-12:
                    best = (cost, float(tau), k)
        tau = float(a if best is None else best[1])
        if v.any_of is not None:
            branches[i] = 0 if best is None else best[2]
        reg = Region.of(v, branches[i])
        er = eroded(reg, r_d + margin)
        s = _snap(tau / t_c, "nearest")
        tau_rec = s * t_c
        if not a <= tau_rec <= b:  # rounding at a window edge: the knot just inside
            s = _snap(tau / t_c, "up" if tau_rec < a else "down")
            tau_rec = s * t_c
        if not a <= tau_rec <= b:
            tau_rec = tau
        taus[i] = tau_rec
        x = reg.center if er is None else clear.point(reg, er, _project(reg.center, [er]))
        anchors.append(Anchor(tau_rec, tau_rec + hold, x,
                              _anchor_radius([reg], x, r_d, margin, cap), i))  # fmt: skip
    anchors.sort(key=lambda x: (x.t0, x.t1))
    return taus, anchors, branches


TOUR_MAX = 8  # `within` visits at most for the exact order search (Held-Karp, 2^k states)


def tour(
    spec: Spec, within: list[int], excluded: frozenset[tuple[int, int]] = frozenset()
) -> list[tuple[int, int, float]] | None:
    """The order and members of the `within` visits that make the shortest way from c_S
    through one member of each to c_T (Held-Karp over subsets, straight distances between the
    members' eroded centres; fewer blocked members first, :func:`blocked_members`), with each
    τ placed along the way in proportion to the distance (the holds' time set apart):
    [(visit, member, τ)] in time order. None when there are more
    than TOUR_MAX visits, or a τ so placed (snapped to a knot) misses its window or leaves a
    hold's end past t_c: the greedy τ search of :func:`choose_taus` decides then."""
    task = spec.task
    if not within or len(within) > TOUR_MAX:
        return None
    t_c, r_d = float(task.horizon), float(task.min_radius) + float(spec.tube.margin)
    cs, ct = np.asarray(task.start.center, float), np.asarray(task.target.center, float)
    pts: list[list[np.ndarray]] = []
    regions: list[list[Region]] = []
    clear = ClearPoints(spec, r_d, float(spec.tube.margin))  # as choose_taus' anchors
    for i in within:
        v = task.visit_list[i]
        row, regs = [], []
        for k in range(len(v.any_of) if v.any_of is not None else 1):
            reg = Region.of(v, k if v.any_of is not None else None)
            er = None if (i, k) in excluded else eroded(reg, r_d)
            row.append(np.full(len(cs), np.inf) if er is None
                       else clear.point(reg, er, _project(reg.center, [er])))  # fmt: skip
            regs.append(reg)
        pts.append(row)
        regions.append(regs)
    m = len(within)
    pen = blocked_members(spec, pts, r_d, regions)  # a blocked member after the clear ones
    # best[(mask, j, k)] = ((blocked, length), previous state): visited `mask`, last visit j
    # at member k; compared blocked members first, then length
    best: dict[tuple[int, int, int], tuple[tuple[int, float], Any]] = {}
    for j in range(m):
        for k, p in enumerate(pts[j]):
            best[(1 << j, j, k)] = ((int(pen[j][k]), float(np.linalg.norm(p - cs))), None)
    for mask in range(1, 1 << m):
        for j in range(m):
            for k in range(len(pts[j])):
                here = best.get((mask, j, k))
                if here is None or not np.isfinite(here[0][1]):
                    continue
                for j2 in range(m):
                    if mask >> j2 & 1:
                        continue
                    for k2, p2 in enumerate(pts[j2]):
                        cost = (
                            here[0][0] + int(pen[j2][k2]),
                            here[0][1] + float(np.linalg.norm(p2 - pts[j][k])),
                        )
                        key = (mask | 1 << j2, j2, k2)
                        if key not in best or cost < best[key][0]:
                            best[key] = (cost, (mask, j, k))
    full = (1 << m) - 1
    ends = [((v[0][0], v[0][1] + float(np.linalg.norm(ct - pts[j][k]))), (full, j, k))
            for (mask, j, k), v in best.items() if mask == full]  # fmt: skip
    if not ends:
        return None
    (_, total), state = min(ends, key=lambda e: e[0])
    if not np.isfinite(total):
        return None
    chain = []
    while state is not None:
        chain.append(state)
        state = best[state][1]
    chain.reverse()
    holds = sum(task.visit_list[within[j]].hold_s for _, j, _ in chain)
    free = t_c - holds
    if free <= 0 or total <= 0:
        return None
    share = _accel_shares(spec, [cs, *(pts[j][k] for _, j, k in chain), ct])
    out, here, length, held = [], cs, 0.0, 0.0
    for n, (_, j, k) in enumerate(chain):
        i = within[j]
        v = task.visit_list[i]
        length += float(np.linalg.norm(pts[j][k] - here))
        here = pts[j][k]
        part = length / total if share is None else share[n]
        tau = _snap((held + free * part) / t_c, "nearest") * t_c
        a, b = v.window
        if not a <= tau <= b or tau + v.hold_s > t_c:
            return None
        out.append((i, k, tau))
        held += v.hold_s
    return out


def _accel_shares(spec: Spec, stops: list[np.ndarray]) -> list[float] | None:
    """Under an acceleration bound A: the share of the free time up to each visit of the
    tour (the legs between ``stops``, straight), each leg's time in proportion to its least
    time from rest to rest at 0.95 L_c and 0.9 A (L / v + v / a, or 2 sqrt(L / a) when it
    never reaches v), so every leg is stretched alike; None without a bound (in proportion
    to the length, as before). A hold's τ by length left its last leg too short to stop in
    (held-out EitherOr moved by seed 8: 2.43 m in 3.75 s, 1.03 m/s² with A = 0.5)."""
    accel = spec.tube.lipschitz.acceleration
    if accel is None:
        return None
    from .accel_timing import ACCEL_SHARE, SPEED_SHARE

    v, a = SPEED_SHARE * float(spec.tube.lipschitz.center), ACCEL_SHARE * float(accel)
    legs = [float(np.linalg.norm(q - p)) for p, q in zip(stops[:-1], stops[1:], strict=True)]
    need = [x / v + v / a if x > v * v / a else 2.0 * math.sqrt(x / a) for x in legs]
    total = sum(need)
    if total <= 0:
        return None
    return [float(x) / total for x in np.cumsum(need)[:-1]]


def visit_base_curve(
    spec: Spec, route: bool = True, excluded: frozenset[tuple[int, int]] = frozenset()
) -> tuple[BaseCurve, dict[str, Any]]:
    """The base curve through the visits (module docstring) and a record of how it was made;
    ``excluded``: (visit, member) pairs of ``any_of`` visits not to choose."""
    from scipy.interpolate import CubicSpline, PchipInterpolator

    from .visit_runs import taut_run

    task, cfg = spec.task, spec.tube
    t_c, r_d, margin = float(task.horizon), float(task.min_radius), float(cfg.margin)
    bc = Boundary.from_spec(spec)
    cap = max(bc.r_start, bc.r_target)
    taus, anchors, branches = choose_taus(spec, during_anchors(spec), excluded)
    obs_all = Obstacles.from_task(task)
    gone = until_times(task, taus)  # a door is gone after the τ of its key

    def leg_obstacles(t0: float) -> Obstacles:
        """The obstacles a leg from t0 on must avoid: a door is there until its key's τ (on
        [0, τ], closed: a leg that starts at τ, at the key, is past it; the proof still asks
        the tube clear of the door at τ itself)."""
        keep = np.flatnonzero(gone > t0)
        return obs_all if len(keep) == obs_all.count else obs_all.take(keep)

    start = Anchor(0.0, 0.0, bc.c_start, bc.r_start)
    end = Anchor(t_c, t_c, bc.c_target, bc.r_target)
    seq = [start]
    for x in anchors:  # an anchor inside an earlier hold is met by that hold or not at all
        if x.t0 > seq[-1].t1 or (x.t0 == seq[-1].t1 == 0.0 and len(seq) == 1):
            seq.append(x)
    seq.append(end)
    s_all: list[float] = []
    pts_all: list[np.ndarray] = []
    slope_all: list[np.ndarray] = []
    rho_all: list[float] = []
    kinds: list[str] = []

    def add(s: float, p: np.ndarray, m: np.ndarray, rho: float) -> None:
        if s_all and s <= s_all[-1]:
            return
        s_all.append(s), pts_all.append(p), slope_all.append(m), rho_all.append(rho)

    zero = np.zeros(task.dim)
    through = 0
    k = -1
    while k + 1 < len(seq):
        k += 1
        a = seq[k]
        s0 = 0.0 if k == 0 else _snap(a.t0 / t_c, "down" if a.t1 > a.t0 else "nearest")
        s1 = 1.0 if k == len(seq) - 1 else _snap(a.t1 / t_c, "up" if a.t1 > a.t0 else "nearest")
        add(s0, a.point, zero, a.rho)
        if s1 > s0:
            add(s1, a.point, zero, a.rho)
        if k == len(seq) - 1:
            break
        slow: list = []
        run = taut_run(spec, seq, k, branches, leg_obstacles, route, s_all[-1], slow)
        if run is None and k == 0 and slow and slow[0].q == len(seq) - 1:  # one run, too
            from .visit_orders import give_up_if_no_order  # slow for any timing: undecided?

            chosen = [(x.visit, branches[x.visit]) for x in seq[1:-1]]
            give_up_if_no_order(spec, chosen, slow[0].length, slow[0].need, t_c)
        if run is not None:  # the legs up to seq[q] pulled taut, at one cruise speed
            q, knots, new_taus = run
            for s_k, p_k, m_k, r_k in knots:
                add(s_k, p_k, m_k, r_k)
            for i, tau in new_taus.items():
                taus[i] = tau
            gone = until_times(task, taus)
            kinds.extend(["taut"] * (q - k))
            through += 1
            k = q - 1
            continue
        b = seq[k + 1]
        sb = _snap(b.t0 / t_c, "down" if b.t1 > b.t0 else "nearest")
        if k + 1 == len(seq) - 1:
            sb = 1.0
        if sb <= s_all[-1]:
            continue
        obs = leg_obstacles(s_all[-1] * t_c)
        poly, kind = _leg_polyline(spec, obs, pts_all[-1], b.point, s_all[-1] * t_c, sb * t_c,
                                   rho_all[-1], b.rho, route)  # fmt: skip
        kinds.append(kind)
        seg = np.linalg.norm(np.diff(poly, axis=0), axis=1)
        arc = np.concatenate([[0.0], np.cumsum(seg)])
        length = float(arc[-1])
        count = int(np.clip(math.ceil(length / LEG_KNOT_SPACING) + 1, 3, LEG_MAX_KNOTS))
        u = np.linspace(0.0, 1.0, count)
        frac = (3 * u**2 - 2 * u**3) * length
        p = np.stack([np.interp(frac, arc, poly[:, i]) for i in range(task.dim)], axis=1)
        sa = s_all[-1]
        sk = np.round((sa + u * (sb - sa)) / KNOT_QUANTUM) * KNOT_QUANTUM
        sk[0], sk[-1] = sa, sb
        keep = np.concatenate([[True], np.diff(sk) > 0])
        keep[-1] = True
        sk, p = sk[keep], p[keep]
        if len(sk) >= 3 and np.all(np.diff(sk) > 0):
            sl = CubicSpline(sk, p, bc_type=((1, zero), (1, zero))).derivative()(sk)
        else:
            sl = np.zeros_like(p)
        clear = _clearance(obs, task.workspace, p, sk * t_c)
        rho = np.clip(r_d + 0.5 * (clear - r_d), r_d + 1.5 * margin, max(cap, r_d + 1.5 * margin))
        for j in range(1, len(sk) - 1):
            add(float(sk[j]), p[j], sl[j], float(rho[j]))
    s = np.asarray(s_all)
    pts = np.asarray(pts_all)
    slopes_c = np.asarray(slope_all)
    rho = np.asarray(rho_all)
    t = s * t_c
    rate = RADIUS_RATE_SHARE * float(cfg.lipschitz.radius)
    rho = (rho[None, :] + rate * np.abs(t[:, None] - t[None, :])).min(axis=1)
    rho[0], rho[-1] = bc.r_start, bc.r_target
    slope_r = PchipInterpolator(s, rho).derivative()(s)
    values = np.concatenate([pts, rho[:, None]], axis=1)
    slopes = np.concatenate([slopes_c, slope_r[:, None]], axis=1)
    values[0, :-1], values[-1, :-1] = bc.c_start, bc.c_target
    values[0, -1], values[-1, -1] = bc.r_start, bc.r_target
    chosen = branches if any(v.any_of is not None for v in task.visit_list) else None
    base = BaseCurve.from_arrays(s, values, slopes, taus, chosen)
    routed = sum(k == "route" for k in kinds)
    passed = f", {through} run(s) pulled taut" if through else ""
    rec = {"method": f"visits: {len(anchors)} anchor(s), {routed} of {len(kinds)} leg(s) "
                     f"routed{passed}",
           "candidates": 1, "legs": kinds, "anchors": len(anchors),
           "visit_times": [None if x is None else float(x) for x in taus],
           "visit_branches": chosen}  # fmt: skip
    return base, rec


# ----------------------------------------------------------------------------------------
# The loss
def visit_constants(
    spec: Spec, times: np.ndarray, visit_times: Any, visit_branches: Any = None
) -> dict[str, Any] | None:
    """Per visit: the mask of collocation times where it applies (a `within` visit's τ, or
    [τ, τ + hold]) and its region, the chosen member of an ``any_of`` (numpy)."""
    visits = spec.task.visit_list
    if not visits:
        return None
    t = np.asarray(times, float)
    tol = 1e-9 * float(spec.task.horizon)
    out = []
    for i, v in enumerate(visits):
        if v.mode == "during":
            a, b = v.window
            mask = (t >= a - tol) & (t <= b + tol)
        else:
            tau = None if visit_times is None else visit_times[i]
            hold = v.hold_s
            mask = (np.zeros(t.shape, bool) if tau is None
                    else (t >= tau - tol) & (t <= tau + hold + tol))  # fmt: skip
        branch = None if visit_branches is None else visit_branches[i]
        if v.any_of is not None and branch is None:
            branch = 0  # no choice recorded: the first member (the proof needs a recorded one)
        out.append((mask, Region.of(v, branch)))
    return {"visits": out}


def visit_violations(c: Any, r: Any, margin: Any, consts: dict[str, Any]) -> Any:
    """ReLU(margin - containment margin) where each visit applies: (M, m) torch tensor."""
    import torch

    cols = []
    for mask, reg in consts["visits"]:
        w = torch.as_tensor(mask, dtype=c.dtype, device=c.device)[:, None]
        if reg.kind == "ball":
            cen = torch.as_tensor(reg.center, dtype=c.dtype, device=c.device)
            m = (reg.radius - torch.linalg.vector_norm(c - cen, dim=-1) - r)[:, None]
        else:
            lo = torch.as_tensor(reg.lower, dtype=c.dtype, device=c.device)
            hi = torch.as_tensor(reg.upper, dtype=c.dtype, device=c.device)
            m = torch.cat([c - lo, hi - c], dim=1) - r[:, None]
        cols.append(torch.relu(margin[:, None] - m) * w)
    return torch.cat(cols, dim=1)
