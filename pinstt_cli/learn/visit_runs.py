"""Runs of a visit base curve pulled taut and timed at one cruise speed (docs/train.md, "Visits").

The visit base curve stops at every anchor: each leg runs from rest to rest with a smooth-step
time profile, whose top speed is 1.5 times the leg's mean, on the route the search found
(which keeps to the middle of corridors). Where some leg is above the speed bound L_c so, a
*run* — a held anchor (the start, a ``during`` window, a hold), the instants after it (the τ of
``within`` visits without a hold), the next held anchor — is made again: its legs' routes are
joined, pulled taut (the instants' points free to move in their eroded regions) and rounded,
and every leg gets the time its length asks at one common cruise speed v, with a smooth-step
speed-up and slow-down of RAMP_S seconds (:func:`leg_profile`): v = L / (D - m RAMP_S) for m
legs of total length L in the time D (:func:`cruise_speed`), nearly the mean speed instead of
1.5 times it. Each visit's τ becomes the time its leg ends; a run whose τ leaves a window, or
whose top speed is not below the bound, is not used.

Pulling taut (:func:`taut`), on the polyline in 2-D or 3-D with only static obstacles:

1. shortcut: from each vertex, the farthest later vertex of the same leg seen along a segment
   whose sampled clearance (spacing SAMPLE_M) is >= ``need``;
2. ROUNDS rounds: the polygon cut into pieces of at most SPLIT_M, then sweeps (red-black)
   where every free vertex moves toward the nearest point of the chord between its neighbours
   (a visit's vertex then projected into its region) by the largest of 1, 1/2, 1/4, 1/8 of
   the way that keeps both its segments clear; then shortcuts again;
3. rounding: the taut polygon subdivided into pieces of at most ROUND_M and cut by Chaikin's
   corner cutting (two rounds), which moves a corner inward by at most a quarter of a piece:
   ``need`` asks CUT_SPARE beyond the base radius's clearance for that.

A heuristic for the base curve only: the tube is then trained and proved as always.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..geometry import Obstacles
from ..spec import Spec
from ..spec.visits import Region, eroded
from ..tube import KNOT_QUANTUM
from .visit_legs import LEG_KNOT_SPACING, LEG_MAX_KNOTS
from .visit_legs import clearance as _clearance
from .visit_legs import leg_polyline as _leg_polyline
from .visit_legs import snap as _snap

SAMPLE_M = 0.02  # m between the clearance samples of a segment
ROUND_M = 0.1  # m: the pieces cut by Chaikin's rounding
SWEEPS = 30  # sweeps per round, each round on the polygon subdivided anew
ROUNDS = 4
SPLIT_M = 0.5  # m: the pieces of a round's subdivision
RAMP_S = 0.1  # s: the speed-up and the slow-down of each leg of a run
CUT_SPARE = 0.015  # m of clearance asked beyond the base radius's need (the rounding's cut)


def _segment_clear(
    clear: Callable[[np.ndarray, int], np.ndarray], a: np.ndarray, b: np.ndarray, leg: int,
    need: float,
) -> bool:  # fmt: skip
    """Is the sampled clearance along [a, b] (for leg ``leg``'s obstacles) >= need?"""
    k = max(2, int(np.ceil(float(np.linalg.norm(b - a)) / SAMPLE_M)) + 1)
    u = np.linspace(0.0, 1.0, k)[:, None]
    return bool(clear(a + u * (b - a), leg).min() >= need)


def _shortcut(
    pts: np.ndarray, legs: np.ndarray, keep: np.ndarray, clear: Callable, need: float
) -> np.ndarray:
    """The indices of the vertices kept when a straight clear segment skips the others
    (within one leg; kept vertices — the legs' ends — stay). pts (N, n), legs (N,) the leg of
    the segment from each vertex."""
    out = [0]
    i = 0
    n = len(pts)
    while i < n - 1:
        j = i + 1
        k = j
        while k + 1 < n and not keep[k] and legs[k] == legs[i]:
            k += 1
            if _segment_clear(clear, pts[i], pts[k], int(legs[i]), need):
                j = k
        out.append(j)
        i = j
    return np.asarray(out)


def _toward(x: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The point of the segment [a, b] nearest x."""
    d = b - a
    dd = float(d @ d)
    u = 0.0 if dd == 0.0 else float(np.clip((x - a) @ d / dd, 0.0, 1.0))
    return a + u * d


def _into(reg: Region | None, x: np.ndarray) -> np.ndarray:
    if reg is None:
        return x
    if reg.kind == "ball":
        d = x - reg.center
        nd = float(np.linalg.norm(d))
        return x if nd <= reg.radius else reg.center + d * (reg.radius / nd)
    return np.clip(x, reg.lower, reg.upper)


def _subdivide(
    pts: np.ndarray, lg: np.ndarray, kp: np.ndarray, tag: np.ndarray, step: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Every segment cut into pieces of at most ``step`` (the new vertices free, untagged)."""
    P, L, K, T = [pts[0]], [], [kp[0]], [tag[0]]
    for i in range(len(pts) - 1):
        k = max(1, int(np.ceil(float(np.linalg.norm(pts[i + 1] - pts[i])) / step)))
        for j in range(1, k + 1):
            P.append(pts[i] + (j / k) * (pts[i + 1] - pts[i]))
            L.append(lg[i])
            K.append(kp[i + 1] if j == k else False)
            T.append(tag[i + 1] if j == k else -1)
    L.append(lg[-1])
    return np.asarray(P), np.asarray(L), np.asarray(K), np.asarray(T)


def _segments_clear(
    clear: Callable, a: np.ndarray, b: np.ndarray, legs: np.ndarray, need: float
) -> np.ndarray:
    """(P,) bool: is the sampled clearance along each segment [a_p, b_p] >= need?"""
    longest = float(np.max(np.linalg.norm(b - a, axis=1))) if len(a) else 0.0
    m = max(2, int(np.ceil(longest / SAMPLE_M)) + 1)
    u = np.linspace(0.0, 1.0, m)[None, :, None]
    x = a[:, None, :] + u * (b - a)[:, None, :]  # (P, m, n)
    low = np.empty(len(a))
    for g in np.unique(legs):
        sel = legs == g
        low[sel] = clear(x[sel].reshape(-1, x.shape[2]), int(g)).reshape(-1, m).min(axis=1)
    return low >= need


def _sweep(
    pts: np.ndarray, lg: np.ndarray, kp: np.ndarray, tag: np.ndarray,
    regions: dict[int, Region], clear: Callable, need: float, parity: int,
) -> float:  # fmt: skip
    """Move every free vertex of one parity toward the chord of its neighbours (in place;
    a visit's vertex projected into its region) by the largest fraction of 1, 1/2, 1/4, 1/8
    that keeps both its segments clear; returns the largest move."""
    idx = np.arange(2 - parity, len(pts) - 1, 2)
    idx = idx[(~kp[idx]) | (tag[idx] >= 0)]
    if not len(idx):
        return 0.0
    x, a, b = pts[idx], pts[idx - 1], pts[idx + 1]
    d = b - a
    dd = np.maximum(np.sum(d * d, axis=1), 1e-300)
    w = np.clip(np.sum((x - a) * d, axis=1) / dd, 0.0, 1.0)
    goal = a + w[:, None] * d

    def project(c: np.ndarray) -> np.ndarray:
        for j in np.flatnonzero(tag[idx] >= 0):
            c[j] = _into(regions.get(int(tag[idx[j]])), c[j])
        return c

    goal = project(goal)
    done = np.zeros(len(idx), bool)
    moved = 0.0
    for frac in (1.0, 0.5, 0.25, 0.125):
        todo = np.flatnonzero(~done)
        if not len(todo):
            break
        cand = project(x + frac * (goal - x))[todo]
        ok = _segments_clear(clear, a[todo], cand, lg[idx[todo] - 1], need) & \
            _segments_clear(clear, cand, b[todo], lg[idx[todo]], need)  # fmt: skip
        hit = todo[ok]
        if len(hit):
            moved = max(moved, float(np.max(np.linalg.norm(cand[ok] - x[hit], axis=1))))
            pts[idx[hit]] = cand[ok]
            done[hit] = True
    return moved


def taut(
    poly: np.ndarray, legs: np.ndarray, keep: np.ndarray, regions: dict[int, Region],
    clear: Callable[[np.ndarray, int], np.ndarray], need: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """The polyline pulled taut (module docstring): vertices (N, n), the leg of the segment
    from each (N,), and which are kept (the legs' ends: start, visits, end). ``regions``: the
    eroded region of each kept interior vertex (by its index in ``poly``) it may move in."""
    tag = np.full(len(poly), -1)
    for i in regions:
        tag[i] = i
    idx = _shortcut(poly, legs, keep, clear, need)
    pts, lg, kp, tag = poly[idx].copy(), legs[idx], keep[idx], tag[idx]
    for _ in range(ROUNDS):
        pts, lg, kp, tag = _subdivide(pts, lg, kp, tag, SPLIT_M)
        for _ in range(SWEEPS):
            moved = max(_sweep(pts, lg, kp, tag, regions, clear, need, parity)
                        for parity in (1, 0))  # fmt: skip
            if moved < 1e-4:
                break
        idx = _shortcut(pts, lg, kp, clear, need)
        pts, lg, kp, tag = pts[idx], lg[idx], kp[idx], tag[idx]
    return pts, lg, tag


def rounded(pts: np.ndarray, lg: np.ndarray, tag: np.ndarray) -> tuple[np.ndarray, np.ndarray,
                                                                       dict[int, int]]:  # fmt: skip
    """The taut polygon subdivided (pieces <= ROUND_M) and cut twice by Chaikin: points (M, n),
    the leg of each point, and for each region tag the index of the point nearest its tagged
    vertex (two tags may share a point: two visits met at one vertex of the taut path, as
    overlapping regions of held-out RandomMultitarget seed 16 do). The ends stay."""
    sub, sl, st = [pts[0]], [lg[0]], [tag[0]]
    for i in range(len(pts) - 1):
        k = max(1, int(np.ceil(float(np.linalg.norm(pts[i + 1] - pts[i])) / ROUND_M)))
        for j in range(1, k + 1):
            sub.append(pts[i] + (j / k) * (pts[i + 1] - pts[i]))
            sl.append(lg[i] if j < k else lg[min(i + 1, len(lg) - 1)])
            st.append(-1 if j < k else tag[i + 1])
    p, legs, tags = np.asarray(sub), np.asarray(sl), np.asarray(st)
    marks = {int(t): p[i].copy() for i, t in enumerate(tags) if t >= 0}
    for _ in range(2):
        q = 0.75 * p[:-1] + 0.25 * p[1:]
        r = 0.25 * p[:-1] + 0.75 * p[1:]
        mid = np.empty((2 * len(q), p.shape[1]))
        mid[0::2], mid[1::2] = q, r
        p = np.vstack([p[:1], mid, p[-1:]])
        legs = np.concatenate([legs[:1], np.repeat(legs[:-1], 2), legs[-1:]])
    at = {t: int(np.argmin(np.linalg.norm(p - x, axis=1))) for t, x in marks.items()}
    return p, legs, at


def leg_profile(u: np.ndarray, duration: float, ramp: float) -> np.ndarray:
    """Arc length (fraction of the leg) at the time fractions u in [0, 1] of a leg from rest
    to rest: a smooth-step speed-up over ``ramp`` seconds, a constant cruise, a smooth-step
    slow-down (the speed's shape 3x^2 - 2x^3, so the top speed is L / (D - ramp))."""
    ta = min(ramp, 0.5 * duration) / duration
    v = 1.0 / (1.0 - ta)

    def up(x: np.ndarray) -> np.ndarray:  # ∫_0^x of the smooth-step speed, x <= ta
        y = np.clip(x / ta, 0.0, 1.0)
        return v * ta * (y**3 - 0.5 * y**4)

    u = np.asarray(u, float)
    out = np.where(u <= ta, up(u), v * ta * 0.5 + v * (u - ta))
    out = np.where(u >= 1.0 - ta, 1.0 - up(1.0 - u), out)
    return np.clip(out, 0.0, 1.0)


def leg_times(length: float, duration: float, ramp: float, turns: np.ndarray) -> np.ndarray:
    """Knot times of a leg (fractions of its duration): four in each ramp, one every
    LEG_SPACING_M of cruise, and at the arc lengths ``turns`` of the rounded corners."""
    ta = min(ramp, 0.5 * duration) / duration
    count = int(np.clip(np.ceil(length / LEG_KNOT_SPACING) + 1, 3, LEG_MAX_KNOTS))
    grid = np.linspace(0.0, 1.0, 4001)
    frac = leg_profile(grid, duration, ramp)
    at_arc = np.interp(np.concatenate([np.linspace(0.0, 1.0, count),
                                       np.asarray(turns, float) / max(length, 1e-300)]),
                       frac, grid)  # fmt: skip
    ramps = np.concatenate([ta * np.array([0.25, 0.5, 0.75, 1.0]),
                            1.0 - ta * np.array([0.25, 0.5, 0.75, 1.0])])  # fmt: skip
    return np.unique(np.clip(np.concatenate([at_arc, ramps]), 0.0, 1.0))


def cruise_speed(length: float, duration: float, legs: int = 1) -> float:
    """The top speed of ``legs`` rest-to-rest legs of :func:`leg_profile` over ``length`` in
    ``duration``, each leg given the time its length asks at one common speed."""
    ramp = min(RAMP_S, 0.25 * duration / legs)
    free = duration - legs * ramp
    return length / free if free > 0 else float("inf")


def run_path(
    polys: list[np.ndarray], regions: list[Region | None], clear: Callable, need: float,
) -> tuple[np.ndarray, np.ndarray] | None:  # fmt: skip
    """The rounded taut path through a run's leg polylines (each from one anchor to the
    next; ``regions[k]``: the eroded region the point between leg k and k + 1 may move in):
    points (M, n) and, per interior anchor, the index of its point; None when a leg's own
    polyline is not clear (no taut path from it)."""
    pts, legs, keep, where = [polys[0][0]], [], [True], {}
    for k, poly in enumerate(polys):
        for x in poly[1:]:
            legs.append(k)
            pts.append(x)
            keep.append(False)
        keep[-1] = True
        if k + 1 < len(polys) and regions[k] is not None:
            where[len(pts) - 1] = regions[k]
    legs.append(len(polys) - 1)
    p, lg, kp = np.asarray(pts, float), np.asarray(legs), np.asarray(keep)
    for i in range(len(p) - 1):
        if not _segment_clear(clear, p[i], p[i + 1], int(lg[i]), 0.0):
            return None
    t_pts, t_lg, tag = taut(p, lg, kp, where, clear, need)
    r_pts, _, at = rounded(t_pts, t_lg, tag)
    order = sorted(int(t) for t in tag if t >= 0)
    idx = np.array([at[t] for t in order], int)
    return r_pts, idx


def anchor_positions(path: np.ndarray, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Arc length along ``path`` at every point (M,) and at the anchors' points (A,)."""
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
    return arc, arc[idx] if len(idx) else np.zeros(0)


TURN_RAD = 0.05  # rad: a path point where the direction turns more than this is a knot


def turning_points(path: np.ndarray, arc: np.ndarray) -> np.ndarray:
    """Arc lengths of the path points where its direction turns by more than TURN_RAD (the
    rounded corners, whose shape a knot every LEG_KNOT_SPACING would cut)."""
    d = np.diff(path, axis=0)
    d = d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-300)
    cos = np.clip(np.sum(d[:-1] * d[1:], axis=1), -1.0, 1.0)
    return arc[1:-1][np.arccos(cos) > TURN_RAD]


TAUT_SHARE = 0.995  # a run is pulled taut only when its top speed stays below this * L_c


def taut_run(
    spec: Spec,
    seq: list[Any],
    k: int,
    branches: list,
    leg_obstacles: Any,
    route: bool,
    s_begin: float,
    too_slow: list[SlowRun] | None = None,
) -> tuple[int, list[tuple[float, np.ndarray, np.ndarray, float]], dict[int, float]] | None:
    """The knots of the run from seq[k] through the instants after it to the next held
    anchor seq[q] (:mod:`.visit_runs`: the legs' routes joined and pulled taut, the instants'
    points free in their regions, every leg at one cruise speed), with the instants' new τ:
    (q, [(s, point, slope d/ds, radius)], {visit: τ}). None where the legs stay as they are:
    no instant, a moving obstacle, no leg above L_c with the smooth step, a path not clear,
    a top speed not below TAUT_SHARE * L_c, a τ outside its window. Under an acceleration
    bound, a run whose path no timing fits (:func:`.accel_timing.least_time` above its time)
    is appended to ``too_slow`` (:class:`SlowRun`)."""
    from scipy.interpolate import CubicSpline

    task, cfg = spec.task, spec.tube
    t_c, r_d, margin = float(task.horizon), float(task.min_radius), float(cfg.margin)
    lc = float(cfg.lipschitz.center)
    accel = cfg.lipschitz.acceleration  # with a bound: every run timed for it (accel_timing)
    q = k + 1
    while q < len(seq) - 1 and seq[q].t0 == seq[q].t1 and seq[q].visit is not None:
        q += 1
    if (q == k + 1 and accel is None) or task.dim not in (2, 3):
        return None
    obs_all = Obstacles.from_task(task)
    if obs_all.count and float(np.max(obs_all.speed_bound())) > 0.0:
        return None
    s_end = 1.0 if q == len(seq) - 1 else _snap(seq[q].t0 / t_c, "down")
    t0, t1 = s_begin * t_c, s_end * t_c
    polys, obs_legs, slow = [], [], False
    for j in range(k, q):
        a, b = seq[j], seq[j + 1]
        obs = leg_obstacles(a.t1)
        poly, _ = _leg_polyline(
            spec, obs, a.point, b.point, a.t1, b.t0, a.rho, b.rho, route, speed=1e3 * lc
        )  # the path only: the run is timed anew
        length = float(np.linalg.norm(np.diff(poly, axis=0), axis=1).sum())
        slow |= 1.5 * length > lc * max(b.t0 - a.t1, 1e-12) or accel is not None
        polys.append(poly)
        obs_legs.append(obs)
    if accel is not None and q == k + 1 and len(polys[0]) == 2:  # one straight leg: its
        from .accel_timing import ACCEL_SHARE  # smooth step peaks at 6 L / D² (kept if <= A)

        length = float(np.linalg.norm(polys[0][1] - polys[0][0]))
        if 6.0 * length / max(seq[q].t0 - seq[k].t1, 1e-12) ** 2 <= ACCEL_SHARE * accel:
            return None
    if not slow:
        return None
    ws = task.workspace
    floor = r_d + 1.5 * margin  # the base radius on a tight spot
    need = floor + margin + CUT_SPARE
    regions = []
    for j in range(k + 1, q):
        v = task.visit_list[seq[j].visit]
        regions.append(eroded(Region.of(v, branches[seq[j].visit]), need))
    if any(g is None for g in regions):
        return None

    def clear(x: np.ndarray, leg: int) -> np.ndarray:
        return _clearance(obs_legs[leg], ws, x, np.zeros(len(x)))

    got = run_path(polys, regions, clear, need)
    if got is None:
        return None
    path, idx = got
    arc, at = anchor_positions(path, idx)
    length, dur = float(arc[-1]), t1 - t0
    legs = q - k
    if accel is not None:
        from .accel_timing import run_knots

        timed = run_knots(path, arc, at, t0, t1, t_c, lc, float(accel))  # rest to rest
        if timed is None:
            if too_slow is not None:
                _note_slow(spec, too_slow, path, q, k == 0, t1 - t0, lc, float(accel))
            return None
        s_k, pts, sl, s_at = timed
        new_taus = {}
        for j, sj in zip(range(k + 1, q), s_at[1:-1], strict=True):
            lo, hi = task.visit_list[seq[j].visit].window
            if not lo <= sj * t_c <= hi:
                return None
            new_taus[seq[j].visit] = sj * t_c
        return q, _run_radii(spec, seq, k, q, branches, s_k, pts, sl, s_at, clear, floor), new_taus
    speed = cruise_speed(length, dur, legs)
    if speed > TAUT_SHARE * lc:
        return None
    ends = np.concatenate([[0.0], at, [length]])  # arc length at the run's anchors
    ramp = min(RAMP_S, 0.25 * dur / legs)
    times = t0 + np.concatenate([[0.0], np.cumsum(np.diff(ends) / speed + ramp)])
    new_taus: dict[int, float] = {}
    s_at = [s_begin]
    for j in range(k + 1, q):
        i = seq[j].visit
        tau = _snap(times[j - k] / t_c, "nearest") * t_c
        lo, hi = task.visit_list[i].window
        if not lo <= tau <= hi:
            return None
        new_taus[i] = tau
        s_at.append(tau / t_c)
    s_at.append(s_end)
    zero = np.zeros(task.dim)
    turn = turning_points(path, arc)
    s_all_k, pts_all_k, sl_all_k = [], [], []
    for j in range(legs):  # each leg from rest to rest at the cruise speed
        sa, sb, la, lb = s_at[j], s_at[j + 1], ends[j], ends[j + 1]
        u = leg_times(lb - la, (sb - sa) * t_c, ramp, turn[(turn > la) & (turn < lb)] - la)
        sk = np.unique(np.round((sa + u * (sb - sa)) / KNOT_QUANTUM) * KNOT_QUANTUM)
        sk = np.concatenate([[sa], sk[(sk > sa) & (sk < sb)], [sb]])
        frac = leg_profile((sk - sa) / (sb - sa), (sb - sa) * t_c, ramp)
        p = np.stack([np.interp(la + frac * (lb - la), arc, path[:, i])
                      for i in range(task.dim)], 1)  # fmt: skip
        sl = CubicSpline(sk, p, bc_type=((1, zero), (1, zero))).derivative()(sk)
        if float(np.max(np.linalg.norm(sl, axis=1))) / t_c > TAUT_SHARE * lc:
            return None
        s_all_k.append(sk[1:])  # a leg's first knot is the last one's end (or s_begin)
        pts_all_k.append(p[1:])
        sl_all_k.append(sl[1:])
    s_k = np.concatenate([[s_begin], *s_all_k])
    pts = np.concatenate([path[:1], *pts_all_k])
    sl = np.concatenate([zero[None], *sl_all_k])
    return q, _run_radii(spec, seq, k, q, branches, s_k, pts, sl, s_at, clear, floor), new_taus


@dataclass(frozen=True)
class SlowRun:
    """A run no timing of its path fits: it ends at seq[q], its path is ``length`` m, the
    least time to drive it (:func:`.accel_timing.least_time`, the whole bounds, any speed at
    its end, at the start the tracked robot's speed or any) is ``need`` s > ``time`` s."""

    q: int
    length: float
    need: float
    time: float


def _note_slow(
    spec: Spec, slow: list[SlowRun], path: np.ndarray, q: int, from_start: bool, dur: float,
    lc: float, accel: float,
) -> None:  # fmt: skip
    from ..spec.robot_speed import tracked_start_velocity
    from .accel_timing import least_time

    v0 = tracked_start_velocity(spec) if from_start else None
    start = None if v0 is None else float(np.linalg.norm(v0))
    need = least_time(path, lc, accel, start, None)
    length = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
    if need > dur:
        slow.append(SlowRun(q, length, need, dur))


def _run_radii(
    spec: Spec, seq: list[Any], k: int, q: int, branches: list, s_k: np.ndarray,
    pts: np.ndarray, sl: np.ndarray, s_at: list[float], clear: Callable, floor: float,
) -> list[tuple[float, np.ndarray, np.ndarray, float]]:  # fmt: skip
    """A run's interior knots (s, point, slope, radius): the radius half way between r_d and
    the clearance (the region's margin at each instant), between ``floor`` and the cap."""
    task = spec.task
    r_d = float(task.min_radius)
    anchor_s = s_at[1:-1]
    leg_at = np.searchsorted(np.asarray(anchor_s), s_k, side="right")
    clear_k = np.array([float(clear(pts[m : m + 1], int(leg_at[m]))[0])
                        for m in range(len(s_k))])  # fmt: skip
    low = np.full(len(s_k), floor)
    for sj, j in zip(anchor_s, range(k + 1, q), strict=True):
        m = int(np.argmin(np.abs(s_k - sj)))
        reg = Region.of(task.visit_list[seq[j].visit], branches[seq[j].visit])
        clear_k[m] = min(clear_k[m], float(reg.margin(pts[m : m + 1], np.zeros(1))[0]))
        # the rounding cuts a turn back at an instant (up to a quarter of ROUND_M), so its
        # point may lie less deep than the region was eroded: there the radius may go down to
        # r_d + margin (held-out Doors-ordered-3-7: 0.097 m inside the key, r = floor 0.08:
        # a visit margin of 0.017 at three τ, 570 epochs, 14.5 s of CPU)
        low[m] = min(floor, r_d + float(spec.tube.margin))
    cap = max(float(task.start.radius), float(task.target.radius))
    rho = np.clip(r_d + 0.5 * (clear_k - r_d), low, max(cap, floor))
    return [(float(s_k[m]), pts[m], sl[m], float(rho[m])) for m in range(1, len(s_k) - 1)]
