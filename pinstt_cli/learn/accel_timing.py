"""Timing a path for an acceleration bound (``tube.lipschitz.acceleration``, issue 27).

A base curve timed for the speed bound alone (a route at constant speed, legs with a
smooth-step, runs with 0.1 s ramps) turns its corners at full speed and starts and stops in a
fraction of a second: far more than a bound A of 0.5 m/s², which training then cannot bend
away. Here a polyline is timed as a robot of bounded acceleration would drive it, the classic
two-pass velocity profile along a path (forward: speed up at most a_t; backward: slow down at
most a_t; everywhere at most the speed bound and the speed sqrt(a_n / κ) at which the path's
curvature κ asks the normal acceleration a_n), then stretched to the time it is given
(stretching by λ >= 1 divides every speed by λ and every acceleration by λ²).

The two shares split A: a_t² + a_n² <= (ACCEL_SHARE A)², so the path's own acceleration stays
under ACCEL_SHARE A wherever the profile holds; the rest is the network's and the spline's.
The curvature of a polyline vertex is its turning angle over the mean of its two segments,
after the path is cut into pieces of at most STEP_M: a sharp corner is driven slowly. A
heuristic for the base curve only: the tube's acceleration is then trained and proved as
always (proof/acceleration.py).
"""

from __future__ import annotations

import itertools
import math

import numpy as np

ACCEL_SHARE = 0.9  # of A, for the base curve's own acceleration
TANGENT_SHARE = 0.7  # of that, along the path (a_t); the normal share: sqrt(1 - 0.49)
SPEED_SHARE = 0.95  # of the speed bound L_c
STEP_M = 0.02  # m: the path's pieces for the profile
WINDOW_M = 0.2  # m of path over which a vertex's curvature is measured
KNOT_M = 0.1  # m of path per knot of a timed route (evenly in time) ...
MAX_KNOTS = 800  # ... at most this many (learn/base_curve.py's)
CHAIKIN_ROUNDS = 3
ROUND_PIECES_M = (0.8, 0.4, 0.2, 0.1)  # corner roundings tried, the widest clear one first


def densify(points: np.ndarray, step: float = STEP_M) -> np.ndarray:
    """The polyline (K, n) with every segment cut into pieces of at most ``step`` (its
    vertices kept)."""
    pts = np.asarray(points, float)
    out = [pts[:1]]
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        k = max(1, math.ceil(float(np.linalg.norm(b - a)) / step))
        u = np.arange(1, k + 1, dtype=float)[:, None] / k
        out.append(a + u * (b - a))
    return np.concatenate(out)


def chaikin(points: np.ndarray, piece: float, rounds: int = CHAIKIN_ROUNDS) -> np.ndarray:
    """The polyline cut into pieces of at most ``piece``, then ``rounds`` of Chaikin's corner
    cutting (each segment's points at 1/4 and 3/4; the ends kept): a corner moves inward by at
    most about a quarter of a piece, and turns along a radius of the order of a piece."""
    pts = densify(points, piece)
    for _ in range(rounds):
        if len(pts) < 3:
            break
        a, b = pts[:-1], pts[1:]
        cut = np.empty((2 * len(a), pts.shape[1]))
        cut[0::2], cut[1::2] = 0.75 * a + 0.25 * b, 0.25 * a + 0.75 * b
        pts = np.concatenate([pts[:1], cut[1:-1], pts[-1:]])
    return pts


def vertex_curvature(points: np.ndarray) -> np.ndarray:
    """κ at each vertex (K,): its turning angle over the mean of its two segments (0 at the
    ends): for a path whose every vertex is a real one (a rounded polygon, not densified)."""
    d = np.diff(points, axis=0)
    ln = np.linalg.norm(d, axis=1)
    u = d / np.maximum(ln, 1e-300)[:, None]
    cos = np.clip(np.sum(u[:-1] * u[1:], axis=1), -1.0, 1.0)
    kappa = np.zeros(len(points))
    kappa[1:-1] = np.arccos(cos) / np.maximum(0.5 * (ln[:-1] + ln[1:]), 1e-300)
    return kappa


def curvature(points: np.ndarray, window: float = WINDOW_M) -> np.ndarray:
    """κ at each vertex (K,): the turn between the chords to the path's points ``window`` / 2
    before and after it (by arc length), over ``window`` / 2 (1 / R on a circle of radius
    R >> window; 0 on straight stretches and at the ends). Over a window, not per vertex, so
    the collinear points :func:`densify` adds do not make kinks of a rounded path's vertices."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    half = 0.5 * window

    def at(a: np.ndarray) -> np.ndarray:
        return np.stack([np.interp(a, arc, points[:, i]) for i in range(points.shape[1])], 1)

    lo, hi = at(np.maximum(arc - half, 0.0)), at(np.minimum(arc + half, arc[-1]))
    u, w = points - lo, hi - points
    nu, nw = np.linalg.norm(u, axis=1), np.linalg.norm(w, axis=1)
    ok = (nu > 1e-12) & (nw > 1e-12)
    cos = np.ones(len(points))
    cos[ok] = np.sum(u[ok] * w[ok], axis=1) / (nu[ok] * nw[ok])
    kappa = np.zeros(len(points))
    turn = np.arccos(np.clip(cos[ok], -1.0, 1.0))
    kappa[ok] = turn / np.maximum(0.5 * (nu[ok] + nw[ok]), 1e-12)
    return kappa


def profile(
    points: np.ndarray, speed: float, accel: float, v_start: float = 0.0,
    v_end: float | None = 0.0, per_vertex: bool = False, stops: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """The least-time times (K,) of the vertices of ``points`` (K, n) for a speed bound and an
    acceleration bound (module docstring), starting at ``v_start`` and ending at ``v_end``
    (None: any speed), at rest at the vertices ``stops`` (indices), with the arc length at
    each vertex (K,). The curvature over a window (:func:`curvature`), or ``per_vertex``
    (:func:`vertex_curvature`)."""
    v, seg, arc = _speeds(points, speed, accel, v_start, v_end, per_vertex, stops)
    mean = 0.5 * (v[:-1] + v[1:])  # constant acceleration on a piece: its time is ds / mean
    dt = np.where(seg > 0, seg / np.maximum(mean, 1e-12), 0.0)
    return np.concatenate([[0.0], np.cumsum(dt)]), arc


def _speeds(
    points: np.ndarray, speed: float, accel: float, v_start: float, v_end: float | None,
    per_vertex: bool, stops: np.ndarray | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """:func:`profile`'s speeds at the vertices (K,), the segments' lengths and the arc."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    a = ACCEL_SHARE * accel
    a_t, a_n = TANGENT_SHARE * a, math.sqrt(1.0 - TANGENT_SHARE**2) * a
    kappa = vertex_curvature(points) if per_vertex else curvature(points)
    with np.errstate(divide="ignore"):
        top = np.minimum(SPEED_SHARE * speed, np.sqrt(a_n / np.maximum(kappa, 1e-300)))
    v = top.copy()
    v[0] = min(v[0], v_start)
    if stops is not None:
        v[stops] = 0.0
    for i in range(1, len(v)):  # forward: speed up at most a_t
        v[i] = min(v[i], math.sqrt(v[i - 1] ** 2 + 2.0 * a_t * seg[i - 1]))
    if v_end is not None:
        v[-1] = min(v[-1], v_end)
    for i in range(len(v) - 2, -1, -1):  # backward: slow down at most a_t
        v[i] = min(v[i], math.sqrt(v[i + 1] ** 2 + 2.0 * a_t * seg[i]))
    return v, seg, arc


def arc_at(q: np.ndarray, t: np.ndarray, arc: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The arc length at the times ``q`` of a profile whose vertices are at times ``t``, arc
    lengths ``arc`` and speeds ``v``, each piece at its constant acceleration (exact where a
    linear interpolation of arc in time is not: near a stop it puts the path's last piece,
    driven from v to 0, at its mean speed)."""
    k = np.clip(np.searchsorted(t, q, side="right") - 1, 0, len(t) - 2)
    dt = t[k + 1] - t[k]
    tau = np.clip(q - t[k], 0.0, dt)
    acc = np.where(dt > 0, (v[k + 1] - v[k]) / np.where(dt > 0, dt, 1.0), 0.0)
    return np.minimum(arc[k] + v[k] * tau + 0.5 * acc * tau * tau, arc[k + 1])


def least_time(
    points: np.ndarray, speed: float, accel: float, v_start: float | None = None,
    v_end: float | None = None,
) -> float:  # fmt: skip
    """The least time (s) to drive the polyline ``points`` (K, n) with speed <= ``speed`` and
    the whole acceleration ||a|| <= ``accel`` (no shares: the friction circle a_t² +
    (κ v²)² <= A², κ of :func:`vertex_curvature` at the vertices, a segment's the lesser of
    its ends': a corner's turn is taken at its vertex), starting at ``v_start`` and ending at
    ``v_end`` (None: any speed, up to the bound). The most a base curve on this path could
    be given: where even this exceeds the time there is, no timing of the path fits (a
    statement about this path only, not about every curve: learn/visit_runs.py's gate)."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    kappa = vertex_curvature(points)
    with np.errstate(divide="ignore"):
        top = np.minimum(speed, np.sqrt(accel / np.maximum(kappa, 1e-300)))
    v = top.copy()
    if v_start is not None:
        v[0] = min(v[0], v_start)

    bend = np.minimum(kappa[:-1], kappa[1:])  # a segment's curvature: its ends' lesser one

    def a_t(j: int, vi: float) -> float:  # the tangential room on segment j at speed vi
        return math.sqrt(max(accel**2 - (bend[j] * vi * vi) ** 2, 0.0))

    for i in range(1, len(v)):  # forward: speed up with the room left on the segment
        v[i] = min(v[i], math.sqrt(v[i - 1] ** 2 + 2.0 * a_t(i - 1, v[i - 1]) * seg[i - 1]))
    if v_end is not None:
        v[-1] = min(v[-1], v_end)
    for i in range(len(v) - 2, -1, -1):  # backward: slow down likewise
        v[i] = min(v[i], math.sqrt(v[i + 1] ** 2 + 2.0 * a_t(i, v[i + 1]) * seg[i]))
    mean = 0.5 * (v[:-1] + v[1:])
    with np.errstate(divide="ignore"):
        dt = np.where(seg > 0, seg / np.maximum(mean, 1e-300), 0.0)
    return float(np.sum(dt))


def timed_path(
    points: np.ndarray, duration: float, speed: float, accel: float,
    v_end: float | None = 0.0,
) -> tuple[np.ndarray, np.ndarray] | None:  # fmt: skip
    """Times from 0 to ``duration``, even, and the path's points then (one about every KNOT_M
    of path): the least-time profile from rest stretched to fill it; None when even that
    profile needs more than ``duration``."""
    pts = densify(points)
    t, _ = profile(pts, speed, accel, 0.0, v_end)
    if not np.isfinite(t[-1]) or t[-1] > duration:
        return None
    if t[-1] <= 0.0:
        return None
    times = t * (duration / t[-1])
    times[-1] = duration
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    count = int(np.clip(math.ceil(float(arc[-1]) / KNOT_M) + 1, 3, MAX_KNOTS))
    tk = np.linspace(0.0, duration, count)  # knots even in time: the spline smooths the
    ak = np.interp(tk, times, arc)  # rounded path's small kinks instead of following them
    out = np.stack([np.interp(ak, arc, pts[:, i]) for i in range(pts.shape[1])], axis=1)
    out[0], out[-1] = pts[0], pts[-1]
    return tk, out


def max_acceleration(curve, horizon: float, samples: int = 20001) -> float:  # noqa: ANN001
    """The largest ||d²c/dt²|| (m/s²) of a base curve's centre at ``samples`` times (second
    differences: a sampled check, not a bound)."""
    s = np.linspace(0.0, 1.0, samples)
    val, _ = curve.evaluate(s)
    c = val[:, :-1]
    h = horizon / (samples - 1)
    return float(np.max(np.linalg.norm(c[2:] - 2 * c[1:-1] + c[:-2], axis=1)) / h**2)


def shortcut(points: np.ndarray, clear_at, need: float) -> np.ndarray:  # noqa: ANN001
    """The polyline with the vertices a straight clear segment skips left out: from each kept
    vertex, the farthest later one seen along a segment whose sampled clearance (pieces of
    STEP_M) is >= ``need`` (a route's grid staircase becomes its few real corners)."""
    out, i, n = [0], 0, len(points)
    while i < n - 1:
        j = i + 1
        for k in range(n - 1, i + 1, -1):
            seg = densify(points[[i, k]])
            if float(np.min(clear_at(seg, np.zeros(len(seg))))) >= need:
                j = k
                break
        out.append(j)
        i = j
    return points[out]


def accel_route(
    points: np.ndarray, clear_at, duration: float, speed: float, accel: float,  # noqa: ANN001
    need: float, v_end: float | None = None,
) -> tuple[np.ndarray, np.ndarray] | None:  # fmt: skip
    """A static route's polyline rounded (the widest rounding of ROUND_PIECES_M whose points
    keep a clearance ``clear_at(x, t)`` >= ``need``) and timed for the acceleration bound
    (:func:`timed_path`, from rest, ending at ``v_end``): (times, points), or None when no
    rounding is clear or none fits ``duration``."""
    points = shortcut(np.asarray(points, float), clear_at, need)
    for piece in ROUND_PIECES_M:
        pts = densify(chaikin(points, piece))
        if float(np.min(clear_at(pts, np.zeros(len(pts))))) < need:
            continue
        got = timed_path(pts, duration, speed, accel, v_end)
        if got is not None:
            return got
    return None


def run_knots(
    path: np.ndarray, arc: np.ndarray, at: np.ndarray, t0: float, t1: float, t_c: float,
    speed: float, accel: float, free_end: bool = False,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[float]] | None:  # fmt: skip
    """The knots of a visit run (learn/visit_runs.py) on ``path`` (M, n) with arc lengths
    ``arc`` (M,), its instants at the arc lengths ``at``, timed for the acceleration bound over
    [t0, t1] (from rest, to rest unless ``free_end``; the instants passed at speed): knots s
    (K,) on the 2^-24 grid from t0 / t_c to t1 / t_c, points (K, n), slopes d/ds (K, n) of the
    clamped C² spline through them (at rest at both ends), and [s0, s of each instant, s1].
    None when the profile needs more than t1 - t0."""
    from scipy.interpolate import CubicSpline

    from ..tube import KNOT_QUANTUM
    from .visit_legs import LEG_KNOT_SPACING, LEG_MAX_KNOTS, snap

    # an instant where the path turns back (a region entered and left the way it came) is a
    # stop: the profile comes to rest there and the spline is cut there, at rest on both
    # sides; one C² spline through it, the profile passing at a few cm/s, bent far beyond the
    # profile (held-out RandomMultitarget seed 39, 6 groups: 0.545 m/s² at a reversal with
    # A = 0.5; its training took 3886 epochs and 45 s of CPU)
    back = [float(a) for a in at if 0.0 < a < arc[-1] and turn_angle(path, arc, a) >= STOP_TURN]
    rest = None
    if back:  # the instant's vertex (and its twin: a turn back repeats the point)
        gap = np.abs(arc[:, None] - np.asarray(back)[None, :])
        rest = np.flatnonzero(np.any(gap <= gap.min(axis=0) + 1e-12, axis=1))
    v, _, _ = _speeds(path, speed, accel, 0.0, None if free_end else 0.0, True, rest)
    t, _ = profile(path, speed, accel, 0.0, None if free_end else 0.0, per_vertex=True,
                   stops=rest)  # fmt: skip
    dur = t1 - t0
    if not np.isfinite(t[-1]) or t[-1] <= 0.0 or t[-1] > dur:
        return None
    v = v * (t[-1] / dur)  # stretched to fill [t0, t1]
    t = t0 + t * (dur / t[-1])
    t[-1] = t1
    s0, s1 = snap(t0 / t_c, "nearest"), snap(t1 / t_c, "nearest")
    s_tau = [snap(float(x) / t_c, "nearest") for x in np.interp(at, arc, t)]
    count = int(np.clip(math.ceil(float(arc[-1]) / LEG_KNOT_SPACING) + 1, 3,
                        LEG_MAX_KNOTS * (len(at) + 1)))  # fmt: skip
    sk = np.round(np.linspace(s0, s1, count) / KNOT_QUANTUM) * KNOT_QUANTUM
    # a uniform knot within half a spacing of an instant's knot goes: a short interval there
    # bends the spline through the path's turn at the instant far beyond the profile's
    # acceleration (the sweep's DoorPuzzle-3 at 60 s: 0.69 m/s² at key 2 with A = 0.5)
    gap = 0.5 * (s1 - s0) / max(count - 1, 1)
    near = np.any(np.abs(sk[:, None] - np.asarray(s_tau)[None, :]) < gap, axis=1)
    sk = np.unique(np.concatenate([sk[~near | (sk <= s0) | (sk >= s1)], s_tau]))
    sk = np.concatenate([[s0], sk[(sk > s0) & (sk < s1)], [s1]])
    # with a stop, the knots at the profile's own arc lengths (each piece at its constant
    # acceleration); without, as they were (a linear interpolation: the same tubes)
    a_k = arc_at(sk * t_c, t, arc, v) if back else np.interp(sk * t_c, t, arc)
    pts = np.stack([np.interp(a_k, arc, path[:, i]) for i in range(path.shape[1])], axis=1)
    pts[0], pts[-1] = path[0], path[-1]
    zero = np.zeros(path.shape[1])
    stops = sorted({float(sk_) for sk_, a in zip(s_tau, at, strict=True)
                    if s0 < sk_ < s1 and float(a) in back})  # fmt: skip
    cuts = [0, *(int(np.searchsorted(sk, x)) for x in stops), len(sk) - 1]
    sl = np.zeros_like(pts)
    for j, (a, b) in enumerate(itertools.pairwise(cuts)):
        last = j == len(cuts) - 2
        ends = ((1, zero), "natural" if free_end and last else (1, zero))
        piece = slice(a, b + 1)
        sl[piece] = CubicSpline(sk[piece], pts[piece], bc_type=ends).derivative()(sk[piece])
    for c in cuts[1:-1]:
        sl[c] = zero
    return sk, pts, sl, [s0, *s_tau, s1]


STOP_TURN = 2.0 * math.pi / 3.0  # rad: a path turning back at least so much at an instant


def turn_angle(path: np.ndarray, arc: np.ndarray, at: float, window: float = WINDOW_M) -> float:
    """The angle (rad) between the chords into and out of the path's point at arc length
    ``at``, from the points ``window`` / 2 before and after it (0 at an end; pi: a reversal)."""

    def point(a: float) -> np.ndarray:
        return np.array([np.interp(a, arc, path[:, i]) for i in range(path.shape[1])])

    p = point(at)
    u = p - point(max(at - 0.5 * window, 0.0))
    w = point(min(at + 0.5 * window, float(arc[-1]))) - p
    nu, nw = float(np.linalg.norm(u)), float(np.linalg.norm(w))
    if nu <= 1e-12 or nw <= 1e-12:
        return 0.0
    return float(np.arccos(np.clip(np.dot(u, w) / (nu * nw), -1.0, 1.0)))
