"""The route search's geometry: obstacles frozen as rounded boxes, exact clearance on grids,
the workspace margin, the straight-line check and polyline thinning (see the package docstring)."""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...geometry import Obstacles, workspace_bounds

MAX_SLABS = 400  # time slabs of the space-time search
MAX_POINTS = 200  # waypoints of a returned route
_STATIC_CELLS = {2: 1_500_000, 3: 1_200_000}  # largest static grid
_SPACETIME_CELLS = 12_000_000  # largest (cells x slabs) of a space-time level
_CHUNK = 1_000_000  # floats per vectorized block
_TOO_LARGE = "the space-time grid would exceed its cell budget"
_MAX_PATCHES = 16  # refined patches along one path before a finer level is preferred


@dataclass(frozen=True)
class Route:
    """A time-stamped route of the tube center."""

    times: np.ndarray  # (M,) strictly increasing, times[0] = 0.0, times[-1] = horizon exactly
    points: np.ndarray  # (M, n), points[0] = c_start exactly, points[-1] = c_target exactly
    clearance: np.ndarray  # (M,) min over obstacles (at that time) and the workspace boundary
    label: str  # short description of the candidate


@dataclass(frozen=True)
class RouteSearch:
    """Result of :func:`find_routes`."""

    routes: tuple[Route, ...]  # distinct candidates, best first; empty when none found
    method: str  # "static grid" | "space-time grid" | "none: straight line clear" | ...
    cells: int  # grid cells examined (cells x slabs for the space-time grid)
    resolution: float  # finest grid spacing used (m)
    elapsed_s: float
    message: str  # why no route, if none


# ---------------------------------------------------------------------------------------------
# shapes, distances, workspace


@dataclass(frozen=True)
class _Shapes:
    """Obstacles frozen in place: rounded boxes (center, half-widths, radius)."""

    center: np.ndarray  # (K, n)
    half: np.ndarray  # (K, n)
    radius: np.ndarray  # (K,)

    @property
    def count(self) -> int:
        return len(self.radius)

    def take(self, idx: np.ndarray) -> _Shapes:
        return _Shapes(self.center[idx], self.half[idx], self.radius[idx])

    def near(self, x: np.ndarray, reach: float) -> _Shapes:
        """Those whose bounding box lies within ``reach`` of the box around the points x."""
        if self.count == 0:
            return self
        lo, hi = x.min(axis=0) - reach, x.max(axis=0) + reach
        ext = self.half + self.radius[:, None]
        keep = np.all((self.center + ext >= lo) & (self.center - ext <= hi), axis=1)
        return self.take(np.nonzero(keep)[0])


def _sd(q_diff: np.ndarray, half: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """Signed distance from the difference x - center (..., n) (the geometry module's formula)."""
    q = np.abs(q_diff) - half
    return np.linalg.norm(np.maximum(q, 0.0), axis=-1) + np.minimum(q.max(axis=-1), 0.0) - radius


def _sd_min(x: np.ndarray, shapes: _Shapes) -> np.ndarray:
    """min over the shapes of the signed distance of each point (N, n) -> (N,); inf if none."""
    out = np.full(len(x), np.inf)
    k, n = shapes.count, x.shape[1]
    if k == 0 or len(x) == 0:
        return out
    step = max(1, _CHUNK // (k * n))
    for a in range(0, len(x), step):
        d = _sd(x[a : a + step, None, :] - shapes.center, shapes.half, shapes.radius)
        out[a : a + step] = d.min(axis=1)
    return out


def _sd_min_per_point(
    x: np.ndarray, center: np.ndarray, half: np.ndarray, radius: np.ndarray
) -> np.ndarray:
    """Like :func:`_sd_min` with per-point shapes: x (N, n), center/half (N, K, n) -> (N,)."""
    out = np.full(len(x), np.inf)
    if center.shape[1] == 0 or len(x) == 0:
        return out
    step = max(1, _CHUNK // (center.shape[1] * x.shape[1]))
    for a in range(0, len(x), step):
        s = slice(a, a + step)
        out[s] = _sd(x[s, None, :] - center[s], half[s], radius).min(axis=1)
    return out


def _ws_margin(x: np.ndarray, ws: Any) -> np.ndarray:
    """Distance of the points (N, n) to the workspace boundary (negative outside) -> (N,)."""
    if ws.ball is not None:
        c = np.asarray(ws.ball.center, dtype=float)
        return float(ws.ball.radius) - np.linalg.norm(x - c, axis=-1)
    lo, hi = workspace_bounds(ws)
    return np.minimum((x - lo).min(axis=-1), (hi - x).min(axis=-1))


_CULL_MIN = 16  # obstacles from which true_clearance culls per block of points
_CULL_BLOCK = 64  # points per block (consecutive: a path's samples lie close together)
_CULL_SLACK = 1e-6  # m: what a culled obstacle's distance exceeds the block's bound by, at least


def _static(obstacles: Obstacles) -> np.ndarray:
    """(K,) the obstacles that never move (and never go): their position is their center."""
    still = (obstacles.omega == 0) & ~np.any(obstacles.velocity != 0, axis=1)
    still[list(obstacles.wp_index)] = False
    if obstacles.gone is not None:
        still &= ~np.isfinite(obstacles.gone)
    return still


def true_clearance(obstacles: Obstacles, ws: Any, x: np.ndarray, t: np.ndarray,
                   cull: bool = True) -> np.ndarray:  # fmt: skip
    """Exact clearance of points x (N, n) at times t (N,): obstacles and workspace -> (N,).

    With many obstacles (a map's boxes), each block of consecutive points leaves out the
    static obstacles that cannot be the nearest anywhere in it: over the block's bounding box
    B, an obstacle's distance is at least its distance to B (less its ball radius), and every
    point's clearance is at most U = min(the largest workspace margin, the smallest distance
    of a static obstacle's box to the farthest point of B, less its radius: per axis
    max(|B's ends - center|) - half, at least 0); an obstacle whose lower bound
    exceeds U by _CULL_SLACK (far beyond rounding) is never the minimum. The others are the
    same numbers (:meth:`Obstacles.take`), so the result is the same, bit for bit, as without
    culling (``cull=False``; tests/test_route.py compares the two).
    """
    out = _ws_margin(x, ws)
    k = obstacles.count
    if k == 0:
        return out
    if cull and k >= _CULL_MIN and len(x) > 0:
        return _culled_clearance(obstacles, x, t, out)
    step = max(1, _CHUNK // (k * x.shape[1]))
    for a in range(0, len(x), step):
        s = slice(a, a + step)
        sd = np.asarray(obstacles.signed_distance(x[s], t[s]))
        out[s] = np.minimum(out[s], sd.min(axis=1))
    return out


def _culled_clearance(obstacles: Obstacles, x: np.ndarray, t: np.ndarray,
                      out: np.ndarray) -> np.ndarray:  # fmt: skip
    still = _static(obstacles)
    moving = np.flatnonzero(~still)
    c, half, r = obstacles.center[still], obstacles.half[still], obstacles.radius[still]
    lo, hi = c - half, c + half
    ids = np.flatnonzero(still)
    for a in range(0, len(x), _CULL_BLOCK):
        s = slice(a, a + _CULL_BLOCK)
        blo, bhi = x[s].min(axis=0), x[s].max(axis=0)
        gap = np.maximum(np.maximum(lo - bhi, blo - hi), 0.0)
        lower = np.sqrt((gap * gap).sum(axis=1)) - r
        far = np.maximum(np.maximum(np.abs(blo - c), np.abs(bhi - c)) - half, 0.0)
        upper = float(out[s].max())
        if len(c):
            upper = min(upper, float((np.sqrt((far * far).sum(axis=1)) - r).min()))
        idx = np.concatenate([ids[lower <= upper + _CULL_SLACK], moving])
        if len(idx) == 0:
            continue
        sub = obstacles.take(np.sort(idx))
        step = max(1, _CHUNK // (len(idx) * x.shape[1]))
        for b in range(a, min(a + _CULL_BLOCK, len(x)), step):
            q = slice(b, min(b + step, a + _CULL_BLOCK))
            sd = np.asarray(sub.signed_distance(x[q], t[q]))
            out[q] = np.minimum(out[q], sd.min(axis=1))
    return out


# ---------------------------------------------------------------------------------------------
# grid


@dataclass(frozen=True)
class _Grid:
    origin: np.ndarray  # (n,) coordinates of node (0, ..., 0)
    h: float
    shape: tuple[int, ...]

    @property
    def n(self) -> int:
        return len(self.shape)

    @property
    def size(self) -> int:
        return int(np.prod(self.shape))

    def coords(self, idx: np.ndarray) -> np.ndarray:
        return self.origin + np.asarray(idx) * self.h

    def all_coords(self) -> np.ndarray:
        return self.coords(np.indices(self.shape).reshape(self.n, -1).T)

    def box_indices(self, c: np.ndarray, reach: float) -> np.ndarray:
        """Indices (P, n) of the nodes in the box c +- reach."""
        shp = np.array(self.shape)
        lo = np.clip(np.floor((c - reach - self.origin) / self.h).astype(int), 0, shp - 1)
        hi = np.clip(np.ceil((c + reach - self.origin) / self.h).astype(int), 0, shp - 1)
        axes = [np.arange(a, b + 1) for a, b in zip(lo, hi, strict=True)]
        return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, self.n)


def _make_grid(lo: np.ndarray, hi: np.ndarray, h: float) -> _Grid:
    ext = hi - lo
    counts = np.maximum(np.floor(ext / h + 1e-9).astype(int), 2)
    origin = lo + (ext - (counts - 1) * h) / 2
    return _Grid(origin, float(h), tuple(int(c) for c in counts))


def _grid_clearance(grid: _Grid, shapes: _Shapes, cap: float) -> np.ndarray:
    """min(cap, exact signed distance to the nearest shape) at every node of the grid.

    Nodes are grouped in tiles of B^n; every (tile, shape) pair whose index boxes come within
    ``cap`` is evaluated exactly, in vectorized chunks; the rest is left at ``cap``.
    """
    n, shp = grid.n, np.array(grid.shape)
    if shapes.count == 0:
        return np.full(grid.shape, cap)
    b = 16 if n == 2 else 8
    nt = -(-shp // b)
    ext = shapes.half + shapes.radius[:, None] + cap
    ilo = np.floor((shapes.center - ext - grid.origin) / grid.h).astype(np.int64)
    ihi = np.ceil((shapes.center + ext - grid.origin) / grid.h).astype(np.int64)
    keep = np.nonzero(np.all((ihi >= 0) & (ilo <= shp - 1), axis=1))[0]
    tiles = np.full((int(nt.prod()), b**n), cap)
    if len(keep):
        tlo = np.clip(ilo[keep], 0, shp - 1) // b
        dims = np.clip(ihi[keep], 0, shp - 1) // b - tlo + 1
        counts = dims.prod(axis=1)
        ob = np.repeat(np.arange(len(keep)), counts)
        rem = np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts, counts)
        tidx = np.empty((len(ob), n), dtype=np.int64)
        for a in reversed(range(n)):
            d = dims[ob, a]
            tidx[:, a] = tlo[ob, a] + rem % d
            rem = rem // d
        tid = np.ravel_multi_index(tuple(tidx.T), tuple(nt))
        order = np.argsort(tid, kind="stable")
        tid, tidx, ob = tid[order], tidx[order], keep[ob[order]]
        offs = np.indices((b,) * n).reshape(n, -1).T
        step = max(1, _CHUNK // (b**n * n))
        for a in range(0, len(tid), step):
            s = slice(a, a + step)
            x = grid.coords(tidx[s, None, :] * b + offs[None])
            sd = _sd(x - shapes.center[ob[s], None, :], shapes.half[ob[s], None, :], 0.0)
            sd = sd - shapes.radius[ob[s], None]
            u, first = np.unique(tid[s], return_index=True)
            tiles[u] = np.minimum(tiles[u], np.minimum.reduceat(sd, first, axis=0))
    full = tiles.reshape(*nt, *(b,) * n)
    full = full.transpose([i for a in range(n) for i in (a, a + n)]).reshape(*(nt * b))
    return np.ascontiguousarray(full[tuple(slice(0, s) for s in grid.shape)])


def _corner_lower_bound(grid: _Grid, clr: np.ndarray, x: np.ndarray) -> np.ndarray:
    """A lower bound of the clearance at points x (S, n) from 1-Lipschitz node values: the
    best over the 2^n corners of each point's cell of clr(node) - ||x - node||.

    The corners are taken in one (2^n, S, n) array (each entry the same operations as one
    corner at a time, and the max is exact, so the same floats in a few numpy calls: the
    route searches' shortcut checks call this thousands of times on a few points)."""
    shp = np.array(grid.shape)
    i0 = np.clip(np.floor((x - grid.origin) / grid.h).astype(int), 0, shp - 2)
    idx = i0[None] + _corners(grid.n)[:, None, :]
    val = clr[tuple(np.moveaxis(idx, -1, 0))] - np.linalg.norm(x - grid.coords(idx), axis=-1)
    return val.max(axis=0) if len(x) else np.full(0, -np.inf)


@functools.cache
def _corners(n: int) -> np.ndarray:
    """The 2^n corner offsets of a cell, (2^n, n), in itertools.product order."""
    out = np.array(list(itertools.product((0, 1), repeat=n)), dtype=int)
    out.setflags(write=False)
    return out


def _segment_samples(p: np.ndarray, q: np.ndarray, spacing: float) -> np.ndarray:
    count = max(2, math.ceil(float(np.linalg.norm(q - p)) / spacing) + 1)
    f = np.linspace(0.0, 1.0, count)[:, None]
    return p + f * (q - p)


# ---------------------------------------------------------------------------------------------
# straight line


def straight_line_clear(
    obstacles: Obstacles,
    workspace: Any,
    c_start: Any,
    c_target: Any,
    r_start: float,
    r_target: float,
    horizon: float,
    r_min: float,
    margin: float,
    samples: int | None = None,
) -> bool:
    """Whether the straight center line c(t) = lerp(c_S, c_T, t / t_c) keeps, at every instant,
    clearance >= min(lerp(r_S, r_T), r_d + margin) (obstacles at that time and workspace).

    Dense check: between two of the ``samples`` times the clearance can drop by at most
    (line speed + fastest obstacle) * dt / 2, which is demanded on top at the samples
    (``samples`` None: enough for a drop of about margin / 2, 33 to 8193 samples).
    """
    cs, ct = np.asarray(c_start, dtype=float), np.asarray(c_target, dtype=float)
    v_line = float(np.linalg.norm(ct - cs)) / horizon
    static, moving = _split(obstacles, len(cs))
    v_obs = float(moving.speed_bound().max()) if moving is not None else 0.0
    lip = (v_line + v_obs) * horizon  # clearance change over the whole line (m)
    if samples is None:
        drop = max(margin, 0.1 * r_min) / 2
        samples = int(min(max(math.ceil(lip / (2 * drop)) + 1, 33), 8193))
    samples = max(int(samples), 2)
    s = np.linspace(0.0, 1.0, samples)
    x = cs + s[:, None] * (ct - cs)
    need = np.minimum(r_start + s * (r_target - r_start), r_min + margin)
    need = need + lip / (samples - 1) / 2
    if np.any(_ws_margin(x, workspace) < need):
        return False
    reach = float(need.max()) + 1.0
    for a in range(0, samples, 256):
        blk = slice(a, a + 256)
        if np.any(_sd_min(x[blk], static.near(x[blk], reach)) < need[blk]):
            return False
    if moving is not None:
        return bool(np.all(true_clearance(moving, workspace, x, s * horizon) >= need))
    return True


def _split(obstacles: Obstacles, n: int) -> tuple[_Shapes, Obstacles | None]:
    """The static obstacles frozen at their place, and the moving ones (None if none)."""
    k = obstacles.count
    if k == 0:
        return _Shapes(np.zeros((0, n)), np.zeros((0, n)), np.zeros(0)), None
    is_moving = obstacles.speed_bound() > 0
    stat = np.nonzero(~is_moving)[0]
    pos0 = obstacles.position(np.array([0.0]))[0]
    static = _Shapes(pos0[stat], obstacles.half[stat], obstacles.radius[stat])
    moving = obstacles.take(np.nonzero(is_moving)[0]) if is_moving.any() else None
    return static, moving


# ---------------------------------------------------------------------------------------------
# thinning


def _thin(count: int, ok: Callable[[int, int], bool], fixed: set[int]) -> list[int]:
    """Greedy farthest-reach thinning of indices 0..count-1 (0, count-1 and ``fixed`` kept).

    ok(i, j) tells whether the shortcut i -> j may replace the points between them; ok(i, i+1)
    is assumed true. Exponential probing then bisection keeps the number of checks small.
    """
    keep, i, last = [0], 0, count - 1
    stops = sorted(fixed | {last})
    while i < last:
        limit = next(s for s in stops if s > i)
        good, step = i + 1, 2
        bad = None
        while good < limit:
            j = min(i + step, limit)
            if ok(i, j):
                good = j
                step *= 2
            else:
                bad = j
                break
        if bad is not None:
            while bad - good > 1:
                mid = (good + bad) // 2
                if ok(i, mid):
                    good = mid
                else:
                    bad = mid
        keep.append(good)
        i = good
    return keep


def _point_segment_distance(x: np.ndarray, p: np.ndarray, q: np.ndarray) -> np.ndarray:
    d = q - p
    dd = float(d @ d)
    if dd == 0.0:
        return np.linalg.norm(x - p, axis=-1)
    f = np.clip((x - p) @ d / dd, 0.0, 1.0)
    return np.linalg.norm(x - (p + f[:, None] * d), axis=-1)


def _near_nodes(grid: _Grid, mask: np.ndarray, c: np.ndarray, reach: float) -> np.ndarray:
    idx = grid.box_indices(c, reach)
    keep = (np.linalg.norm(grid.coords(idx) - c, axis=-1) <= reach) & mask[tuple(idx.T)]
    return idx[keep]


class WorkBudget:
    """The search's budget in grid-node visits, in place of a clock: the same task gives the
    same route on an idle or a loaded machine (a wall-clock budget would not)."""

    def __init__(self, limit: float) -> None:
        self.limit, self.used = float(limit), 0.0

    def add(self, visits: float) -> None:
        self.used += float(visits)

    def spent(self) -> bool:
        return self.used > self.limit

    def would_exceed(self, visits: float) -> bool:
        return self.used + float(visits) > self.limit
