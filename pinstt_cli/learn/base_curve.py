"""From a route to the base curve of the exact ansatz (:class:`~pinstt_cli.tube.BaseCurve`).

The route's time-stamped points become the knots of a cubic Hermite spline in s = t / t_c:

* centers: the slopes of the natural C² cubic spline through the points (so the center is C²,
  which the second-order plants' controllers want), values the route points themselves;
* radius: at each point half way between r_d and the route's clearance (so the tube keeps the
  same slack from the radius floor and from the nearest obstacle), capped at the larger of the
  start and target radii, then limited to a rate of half of L_r by a min-plus pass, with the
  slopes of a monotone PCHIP interpolant (no overshoot, so the radius never exceeds what the
  clearance allows between knots);
* the first and last knots carry (c_S, r_S) and (c_T, r_T) exactly, and knots are rounded to
  multiples of 2^-24 (so the spline hits them exactly in floating point, docs/train.md).

The network's correction starts at zero on top of it; training and the verifier do the rest.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ..tube import KNOT_QUANTUM, BaseCurve, Boundary

RADIUS_RATE_SHARE = 0.5  # the base radius changes at most at this share of L_r


class DeferredBase:
    """A candidate's base curve, built on first use (``build()`` once, then cached).

    Training tries a plan's candidates in order and usually meets every constraint from the
    first: the others' splines (a clearance-bounded fit each) need not be built at all. The
    curve is the same pure function of the route whenever it is built, so deferring it
    changes no tube (tests/test_planning.py). Not None, so ``b is None`` still tells the
    straight line apart."""

    def __init__(self, make: Callable[[], BaseCurve]) -> None:
        self._make: Callable[[], BaseCurve] | None = make
        self._curve: BaseCurve | None = None

    def build(self) -> BaseCurve:
        if self._curve is None:
            assert self._make is not None
            self._curve, self._make = self._make(), None
        return self._curve


def resolve_base(base: BaseCurve | DeferredBase | None) -> BaseCurve | None:
    """The base curve itself (a :class:`DeferredBase` built now; None: the straight line)."""
    return base.build() if isinstance(base, DeferredBase) else base


def base_curve(
    times: np.ndarray,
    points: np.ndarray,
    clearance: np.ndarray,
    bc: Boundary,
    r_min: float,
    margin: float,
    lip_radius: float,
    clearance_at: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
    cap: float | None = None,
) -> BaseCurve:
    """The base curve through a route: times (M,) from 0 to t_c, points (M, n), clearance (M,).

    With ``clearance_at(points, times)`` (the true clearance), the route is first resampled
    uniformly in time, about every KNOT_SPACING of path (at most MAX_KNOTS knots), so the
    spline stays close to the route's polyline at its corners, and the radius follows the
    clearance at the new knots.
    """

    if clearance_at is not None:
        times, points = _resample(np.asarray(times, float), np.asarray(points, float))
        clearance = clearance_at(points, times)

    s = np.round(np.asarray(times, float) / bc.horizon / KNOT_QUANTUM) * KNOT_QUANTUM
    s = np.clip(np.maximum.accumulate(s), 0.0, 1.0)
    s[0], s[-1] = 0.0, 1.0
    idx = np.flatnonzero(np.concatenate([[True], np.diff(s) > 0]))  # knots rounding merged: once
    idx[-1] = len(s) - 1  # the route's end replaces the knot it merged with
    s, pts = s[idx], np.asarray(points, float)[idx].copy()
    clear = np.asarray(clearance, float)[idx]
    pts[0], pts[-1] = bc.c_start, bc.c_target
    if len(s) > 2:  # issue 27: an end ball nearer a constraint than the margin leaves it fast
        s, pts, clear = end_knots(s, pts, clear, bc, margin, lip_radius, clearance_at)
    rho = radius_profile(s * bc.horizon, clear, bc, r_min, margin, lip_radius, cap)
    if len(s) == 2:
        slope_c = np.tile(pts[1] - pts[0], (2, 1))
        slope_r = np.full(2, rho[1] - rho[0])
    else:
        slope_c = spline_slopes(s, pts)
        slope_r = pchip_slopes(s, rho)
    values = np.concatenate([pts, rho[:, None]], axis=1)
    slopes = np.concatenate([slope_c, slope_r[:, None]], axis=1)
    values[0, :-1], values[-1, :-1] = bc.c_start, bc.c_target
    values[0, -1], values[-1, -1] = bc.r_start, bc.r_target
    return BaseCurve.from_arrays(s, values, slopes)


def end_knots(
    s: np.ndarray, pts: np.ndarray, clear: np.ndarray, bc: Boundary, margin: float,
    lip_radius: float, clearance_at: Callable[[np.ndarray, np.ndarray], np.ndarray] | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """The knots (s, points, clearance) with one knot added next to an end whose ball is
    nearer a constraint than ``margin`` (clearance - r < margin: a valid start ball against an
    obstacle or a wall), at the time the radius ramp (RADIUS_RATE_SHARE L_r) takes to bring it
    2 margins inside the end knot's clearance, at most half the first (last) piece. Without it
    the radius left the ball along the whole first piece (PCHIP from r_S to the next knot,
    0.25 s of an accel-timed route) and the collocation points inside it asked a margin no
    weights reached (held-out NarrowPassage moved, seed 10: 5000 epochs, not converged, on a
    tube verify certifies). The point added lies on the natural spline through the knots, so
    the centre's spline is the same; only the radius profile gets the knot. Ends with room keep
    their knots exactly."""
    rate = RADIUS_RATE_SHARE * lip_radius
    for end, r_end in ((0, bc.r_start), (-1, bc.r_target)):
        short = r_end + margin - float(clear[end])
        if short <= 0.0 or rate <= 0.0:
            continue
        a, b = (0, 1) if end == 0 else (len(s) - 2, len(s) - 1)
        dt = min((short + margin) / rate / bc.horizon, 0.5 * (s[b] - s[a]))
        s_new = float(np.round((s[a] + dt if end == 0 else s[b] - dt) / KNOT_QUANTUM)
                      * KNOT_QUANTUM)  # fmt: skip
        if not s[a] < s_new < s[b]:
            continue
        slopes = spline_slopes(s, pts)
        h = s[b] - s[a]
        tau = (s_new - s[a]) / h
        t2, t3 = tau * tau, tau**3
        p = ((2 * t3 - 3 * t2 + 1) * pts[a] + (t3 - 2 * t2 + tau) * h * slopes[a]
             + (3 * t2 - 2 * t3) * pts[b] + (t3 - t2) * h * slopes[b])  # fmt: skip
        if clearance_at is not None:
            c_new = float(clearance_at(p[None], np.array([s_new * bc.horizon]))[0])
        else:
            c_new = float(min(clear[a], clear[b]))
        s = np.insert(s, b, s_new)
        pts = np.insert(pts, b, p, axis=0)
        clear = np.insert(clear, b, c_new)
    return s, pts, clear


def peak_speed(base: BaseCurve, horizon: float, per_piece: int = 8) -> float:
    """The largest centre speed ||dc/dt|| of ``base`` found at ``per_piece`` + 1 evenly spaced
    points of each piece (knots included): a value the curve takes, so at most its supremum
    (training uses it only to cut a budget short, never to decide feasibility)."""
    tau = np.linspace(0.0, 1.0, per_piece + 1)
    k, d = base.knots[:-1, None], np.diff(base.knots)[:, None]
    _, der = base.evaluate((k + d * tau[None, :]).reshape(-1))
    return float(np.linalg.norm(der[:, :-1], axis=1).max() / horizon)


KNOT_SPACING = 0.1  # m of path between knots after resampling ...
MAX_KNOTS = 800  # ... at most this many knots


def _resample(times: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The route's polyline (linear in time) at evenly spaced times, ends kept exactly."""
    length = float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())
    count = int(np.clip(math.ceil(length / KNOT_SPACING) + 1, len(times), MAX_KNOTS))
    if count <= len(times):
        return times, points
    t = np.linspace(times[0], times[-1], count)
    t[0], t[-1] = times[0], times[-1]
    pts = np.stack([np.interp(t, times, points[:, i]) for i in range(points.shape[1])], axis=1)
    pts[0], pts[-1] = points[0], points[-1]
    return t, pts


def spline_slopes(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """First derivatives at the knots of the natural C² cubic spline through (x, y): (M, ...).

    The tridiagonal system h_k m_{k-1} + 2 (h_{k-1} + h_k) m_k + h_{k-1} m_{k+1} =
    3 (h_k d_{k-1} + h_{k-1} d_k) (d the secant slopes), with 2 m_0 + m_1 = 3 d_0 and
    m_{M-2} + 2 m_{M-1} = 3 d_{M-2} at the ends (zero curvature), solved by
    ``scipy.linalg.solve_banded`` (scipy.interpolate's import alone costs ~0.1 s of every
    planned training; tests compare with its CubicSpline(bc_type="natural")).
    """
    from scipy.linalg import solve_banded

    h = np.diff(x)
    d = np.diff(y, axis=0) / h.reshape(-1, *([1] * (y.ndim - 1)))
    m = len(x)
    ab = np.zeros((3, m))
    ab[1, 0], ab[0, 1], ab[1, -1], ab[2, -2] = 2.0, 1.0, 2.0, 1.0
    ab[1, 1:-1] = 2.0 * (h[:-1] + h[1:])
    ab[0, 2:] = h[:-1]  # super-diagonal: the coefficient of m_{k+1} in row k is h_{k-1}
    ab[2, :-2] = h[1:]  # sub-diagonal: the coefficient of m_{k-1} in row k is h_k
    rhs = np.empty_like(y, dtype=float)
    rhs[0], rhs[-1] = 3.0 * d[0], 3.0 * d[-1]
    hk = h[1:].reshape(-1, *([1] * (y.ndim - 1)))
    hk1 = h[:-1].reshape(-1, *([1] * (y.ndim - 1)))
    rhs[1:-1] = 3.0 * (hk * d[:-1] + hk1 * d[1:])
    return solve_banded((1, 1), ab, rhs)


def pchip_slopes(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The monotone (Fritsch-Butland) slopes of PCHIP at the knots: no overshoot between
    them (the formula of scipy's PchipInterpolator; tests compare with it). y: (M,)."""
    h = np.diff(x)
    d = np.diff(y) / h
    m = np.zeros_like(y, dtype=float)
    w1, w2 = 2.0 * h[1:] + h[:-1], h[1:] + 2.0 * h[:-1]
    same = (np.sign(d[:-1]) * np.sign(d[1:])) > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        inner = (w1 + w2) / (w1 / d[:-1] + w2 / d[1:])
    m[1:-1] = np.where(same, inner, 0.0)
    m[0] = _pchip_end(h[0], h[1], d[0], d[1])
    m[-1] = _pchip_end(h[-1], h[-2], d[-1], d[-2])
    return m


def _pchip_end(h0: float, h1: float, d0: float, d1: float) -> float:
    """The three-point end slope of PCHIP, kept shape-preserving."""
    e = ((2.0 * h0 + h1) * d0 - h0 * d1) / (h0 + h1)
    if np.sign(e) != np.sign(d0):
        return 0.0
    if np.sign(d0) != np.sign(d1) and abs(e) > abs(3.0 * d0):
        return 3.0 * d0
    return float(e)


def radius_profile(
    t: np.ndarray,
    clear: np.ndarray,
    bc: Boundary,
    r_min: float,
    margin: float,
    lip: float,
    cap: float | None = None,
) -> np.ndarray:
    """Radius at the knots: between r_d and the clearance, capped, rate-limited, exact ends.

    With ``cap`` below an end's radius (a fleet's travel radius), the radius also ramps from
    that end at the rate limit (a max-plus pass from the two ends), so it leaves r_S and
    reaches r_T no faster than the rate allows.
    """
    top = max(bc.r_start, bc.r_target)
    cap = top if cap is None else float(cap)
    rho = np.clip(r_min + 0.5 * (clear - r_min), min(r_min + 1.5 * margin, cap), cap)
    rho[0], rho[-1] = bc.r_start, bc.r_target
    rate = RADIUS_RATE_SHARE * lip
    # min-plus pass: rho_i <= rho_j + rate |t_i - t_j| for all j (lowers values only)
    lim = rho[None, :] + rate * np.abs(t[:, None] - t[None, :])
    rho = lim.min(axis=1)
    # ramps from the fixed ends: rho_i >= r_end - rate |t_i - t_end| (necessary for any tube:
    # without them a narrow route before a large target ball jumped to r_T at the last knot)
    rho = np.maximum(rho, bc.r_start - rate * (t - t[0]))
    rho = np.maximum(rho, bc.r_target - rate * (t[-1] - t))
    rho[0], rho[-1] = bc.r_start, bc.r_target
    return rho
