"""Witnesses for the held-out sweep (benchmarks/stlpy_sweep.py): a curve that meets a spec.

A witness is built without pinstt: a grid of centre positions whose ball of radius
``r_d + MARGIN`` is clear (exact box/ball distances to every obstacle present at that stage and
to the workspace, or inside one member of a union workspace), least-cost paths on it
(``skimage.graph.MCP_Geometric``, a well-kept library, as docs/performance.md says), shortened
by straight segments checked at 0.01 m, and timed rest to rest on each segment with speed
``0.9 L_c`` and acceleration ``0.9 A`` (so both bounds hold with room, and a dwell is a stop).
The order of the stages (which member of an ``any_of``, which key first) is chosen by brute
force over the grid's path lengths. The sweep then checks the witness with the same dense
sampling as every certificate (``stlpy._dense_check``): a task with a witness is feasible.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from typing import Any

import numpy as np

MARGIN = 0.04  # m: the witness's ball is r_d + MARGIN, clear of everything
H = 0.05  # m: the grid step of the witness's paths


def _box_dist(p: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Euclidean distance from points p (..., 2) to the box [lo, hi] (0 inside)."""
    q = np.maximum(np.maximum(lo - p, p - hi), 0.0)
    return np.linalg.norm(q, axis=-1)


def _inside_depth(p: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """How deep points p lie inside the box (negative outside): the least face distance."""
    return np.min(np.concatenate([p - lo, hi - p], axis=-1), axis=-1)


def _obstacle_boxes(task: dict, opened: frozenset[str]) -> list[tuple[np.ndarray, ...]]:
    out = []
    for ob in task.get("obstacles", []):
        if ob.get("until") in opened:
            continue
        if "box" in ob:
            out.append(("box", np.array(ob["box"]["lower"]), np.array(ob["box"]["upper"])))
        else:
            out.append(("ball", np.array(ob["ball"]["center"]), float(ob["ball"]["radius"])))
    return out


def clearance(task: dict, p: np.ndarray, opened: frozenset[str] = frozenset()) -> np.ndarray:
    """How far the ball of points p (..., 2) may grow and stay free: obstacles (those whose
    ``until`` key is not yet in ``opened``) and the workspace (a union: one member's depth)."""
    p = np.asarray(p, float)
    ws = task["workspace"]
    if "union" in ws:
        d = np.max([_inside_depth(p, np.array(m["box"]["lower"]), np.array(m["box"]["upper"]))
                    for m in ws["union"]], axis=0)  # fmt: skip
    else:
        d = _inside_depth(p, np.array(ws["box"]["lower"]), np.array(ws["box"]["upper"]))
    for kind, a, b in _obstacle_boxes(task, opened):
        d = np.minimum(d, _box_dist(p, a, b) if kind == "box"
                       else np.linalg.norm(p - a, axis=-1) - b)  # fmt: skip
    return d


@dataclass
class Grid:
    lo: np.ndarray
    shape: tuple[int, int]
    h: float

    def point(self, ij: Any) -> np.ndarray:
        return self.lo + self.h * np.asarray(ij, float)

    def index(self, p: Any) -> tuple[int, int]:
        i = np.clip(np.round((np.asarray(p) - self.lo) / self.h).astype(int), 0,
                    np.array(self.shape) - 1)  # fmt: skip
        return int(i[0]), int(i[1])


def _bounds(task: dict) -> tuple[np.ndarray, np.ndarray]:
    ws = task["workspace"]
    if "union" in ws:
        lo = np.min([m["box"]["lower"] for m in ws["union"]], axis=0)
        hi = np.max([m["box"]["upper"] for m in ws["union"]], axis=0)
        return np.asarray(lo, float), np.asarray(hi, float)
    return np.array(ws["box"]["lower"], float), np.array(ws["box"]["upper"], float)


class Planner:
    """Least-cost paths of the centre on the clear grid, one cost map per set of open doors."""

    def __init__(self, task: dict, r_d: float) -> None:
        self.task, self.need = task, r_d + MARGIN
        lo, hi = _bounds(task)
        self.h = H / 2 if "union" in task["workspace"] else H  # thin overlaps: a finer grid
        shape = tuple(int(x) for x in np.floor((hi - lo) / self.h) + 1)
        self.grid = Grid(lo, shape, self.h)
        ij = np.stack(np.meshgrid(np.arange(shape[0]), np.arange(shape[1]), indexing="ij"), -1)
        self.pts = self.grid.point(ij)
        self._maps: dict[frozenset[str], Any] = {}

    def free(self, opened: frozenset[str]) -> np.ndarray:
        if opened not in self._maps:
            self._maps[opened] = clearance(self.task, self.pts, opened) >= self.need + 0.002
        return self._maps[opened]

    def clear_segment(self, a: np.ndarray, b: np.ndarray, opened: frozenset[str]) -> bool:
        k = max(2, int(np.ceil(np.linalg.norm(b - a) / 0.01)) + 1)
        s = a + np.linspace(0, 1, k)[:, None] * (b - a)
        return bool(np.all(clearance(self.task, s, opened) >= self.need))

    def path(self, a: np.ndarray, b: np.ndarray, opened: frozenset[str]) -> list | None:
        """A polyline from a to b, every point of it clear, or None."""
        from skimage.graph import MCP_Geometric

        if self.clear_segment(a, b, opened):
            return [a, b]
        if "union" in self.task["workspace"] and not self.task.get("obstacles"):
            return self._union_path(a, b)
        free = self.free(opened)
        ia, ib = self.grid.index(a), self.grid.index(b)
        if not (free[ia] and free[ib]):
            return None
        mcp = MCP_Geometric(np.where(free, 1.0, np.inf))
        costs, _ = mcp.find_costs([ia], [ib])
        if not np.isfinite(costs[ib]):
            return None
        cells = [self.grid.point(c) for c in mcp.traceback(ib)]
        pts = [a, *cells[1:-1], b]
        if not (self.clear_segment(a, pts[1], opened) and self.clear_segment(pts[-2], b, opened)):
            pts = [a, *cells, b]
        out, i = [pts[0]], 0  # shortcut: the farthest point seen in a straight clear line
        while i < len(pts) - 1:
            j = len(pts) - 1
            while j > i + 1 and not self.clear_segment(pts[i], pts[j], opened):
                j -= 1
            if j == i + 1 and not self.clear_segment(pts[i], pts[j], opened):
                return None
            out.append(pts[j])
            i = j
        return out

    def _union_path(self, a: np.ndarray, b: np.ndarray) -> list | None:
        """Through a union of boxes (no obstacles): member to member through the centres of
        their overlaps deep enough for the ball (each straight piece inside one convex box)."""
        import heapq

        boxes = [(np.array(m["box"]["lower"], float), np.array(m["box"]["upper"], float))
                 for m in self.task["workspace"]["union"]]  # fmt: skip

        def deep(p: np.ndarray) -> list[int]:
            return [k for k, (lo, hi) in enumerate(boxes)
                    if _inside_depth(p, lo, hi) >= self.need]  # fmt: skip

        starts, goals = deep(a), set(deep(b))
        hop: dict[tuple[int, int], np.ndarray] = {}
        for i, (li, hi_) in enumerate(boxes):
            for j, (lj, hj) in enumerate(boxes):
                lo, hi = np.maximum(li, lj), np.minimum(hi_, hj)
                if i != j and np.all(lo <= hi):
                    mid = (lo + hi) / 2
                    if (_inside_depth(mid, li, hi_) >= self.need
                            and _inside_depth(mid, lj, hj) >= self.need):  # fmt: skip
                        hop[(i, j)] = mid
        heap = [(0.0, k, (a,)) for k in starts]
        seen: set[int] = set()
        while heap:
            d, k, pts = heapq.heappop(heap)
            if k in seen:
                continue
            seen.add(k)
            if k in goals:
                return [*pts, b]
            for (i, j), mid in hop.items():
                if i == k and j not in seen:
                    heapq.heappush(heap, (d + float(np.linalg.norm(mid - pts[-1])), j,
                                          (*pts, mid)))  # fmt: skip
        return None

    def spot(self, region: dict, opened: frozenset[str]) -> np.ndarray | None:
        """A clear centre whose ball of radius ``need`` lies in the region (a ball or box)."""
        if "box" in region:
            lo, hi = np.array(region["box"]["lower"]), np.array(region["box"]["upper"])
            inside = _inside_depth(self.pts, lo, hi) >= self.need + 0.005
            mid = (lo + hi) / 2
        else:
            reg = region.get("ball", region)
            mid, rad = np.array(reg["center"], float), float(reg["radius"])
            inside = rad - np.linalg.norm(self.pts - mid, axis=-1) >= self.need + 0.005
        ok = inside & self.free(opened)
        if not ok.any():
            return None
        cand = self.pts[ok]
        return cand[np.argmin(np.linalg.norm(cand - mid, axis=1))]


def _length(path: list) -> float:
    return float(sum(np.linalg.norm(b - a) for a, b in itertools.pairwise(path)))


def _seg_time(length: float, v: float, a: float) -> float:
    if length <= v * v / a:
        return 2.0 * np.sqrt(length / a)
    return length / v + v / a


@dataclass
class Witness:
    """A rest-to-rest timed polyline: knots (K, 2) at times (K,), radius r; visit choices."""

    knots: list = field(default_factory=list)
    times: list = field(default_factory=list)
    radius: float = 0.09
    v: float = 0.9
    a: float = 0.45
    visit_times: list = field(default_factory=list)
    branches: list = field(default_factory=list)

    def add(self, p: np.ndarray) -> None:
        if not self.knots:
            self.knots, self.times = [np.asarray(p, float)], [0.0]
            return
        L = float(np.linalg.norm(p - self.knots[-1]))
        self.knots.append(np.asarray(p, float))
        self.times.append(self.times[-1] + (_seg_time(L, self.v, self.a) if L > 0 else 0.0))

    def wait(self, until: float) -> None:
        if until > self.times[-1]:
            self.knots.append(self.knots[-1])
            self.times.append(float(until))

    @property
    def end(self) -> float:
        return self.times[-1]

    # the tube protocol of stlpy._dense_check
    def evaluate(self, t: Any) -> tuple[np.ndarray, np.ndarray]:
        t = np.atleast_1d(np.asarray(t, float))
        knots, times = np.array(self.knots), np.array(self.times)
        k = np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2)
        t0, t1 = times[k], times[k + 1]
        a, b = knots[k], knots[k + 1]
        L = np.linalg.norm(b - a, axis=1)
        s = np.clip(t - t0, 0.0, None)
        dur = t1 - t0
        frac = np.zeros_like(t)
        for i in range(len(t)):
            if L[i] == 0 or dur[i] == 0:
                frac[i] = 1.0 if s[i] >= dur[i] else 0.0
                continue
            frac[i] = _profile(min(s[i], dur[i]), L[i], self.v, self.a) / L[i]
        c = a + frac[:, None] * (b - a)
        return c, np.full(len(t), self.radius)

    @property
    def base(self) -> Witness:
        return self

    def branch(self, i: int) -> int:
        return self.branches[i]


def _profile(s: float, L: float, v: float, a: float) -> float:
    """Distance covered at time s on a rest-to-rest segment of length L (trapezoid/triangle)."""
    if v * v / a >= L:
        th = np.sqrt(L / a)
        return 0.5 * a * s * s if s <= th else L - 0.5 * a * (2 * th - s) ** 2
    ta, tc = v / a, L / v - v / a
    if s <= ta:
        return 0.5 * a * s * s
    if s <= ta + tc:
        return 0.5 * a * ta * ta + v * (s - ta)
    return L - 0.5 * a * max(2 * ta + tc - s, 0.0) ** 2


def build(spec: dict) -> Witness | None:
    """A witness for the spec dict (the sweep's forms: visits within [a, b] with or without a
    hold and any_of, doors until keys, box or union workspace, a target ball, any_of or none),
    or None when the brute force finds none. The horizon is not enforced here: the caller
    compares ``Witness.end`` with it (and the dense check does again)."""
    task = spec["task"]
    r_d = float(task["min_radius"])
    lip = spec["tube"]["lipschitz"]
    v = 0.9 * float(lip["center"])
    acc = 0.9 * float(lip.get("acceleration") or 50.0)
    pl = Planner(task, r_d)
    visits = task.get("visits", [])
    keys_of = {ob["until"] for ob in task.get("obstacles", []) if ob.get("until")}
    start = np.array(task["start"]["center"], float)
    tg = task.get("target")
    ends = [None] if tg is None else (
        [np.array(b["center"], float) for b in tg["any_of"]] if "any_of" in tg
        else [np.array(tg["center"], float)])  # fmt: skip
    best = None
    options = [list(range(len(v_.get("any_of", [v_])))) for v_ in visits]
    if keys_of:  # doors: every order of the visits, every member, every end, planned in full
        tries = [(o, c, e) for o in itertools.permutations(range(len(visits)))
                 for c in itertools.product(*options) for e in ends]  # fmt: skip
    else:  # the shortest (order, members, end) by the grid's path lengths, then that one
        tries = _by_length(pl, visits, options, start, ends)
    for order, choice, end in tries:
        w = _try(pl, task, visits, order, choice, start, end, keys_of, v, acc)
        if w is not None and (best is None or w.end < best.end):
            best = w
            if not keys_of:
                break
    if best is not None:
        best.radius = r_d + MARGIN
    return best


def _by_length(pl: Planner, visits: list, options: list, start: np.ndarray,
               ends: list) -> list:  # fmt: skip
    """(order, members, end) triples, shortest first by grid path lengths (20 at most)."""
    from skimage.graph import MCP_Geometric

    none: frozenset[str] = frozenset()
    free = pl.free(none)
    spots: list[np.ndarray | None] = [start]
    ids = {}
    for i, vis in enumerate(visits):
        for k in options[i]:
            region = vis["any_of"][k] if "any_of" in vis else vis
            ids[(i, k)] = len(spots)
            spots.append(pl.spot(region, none))
    for e, end in enumerate(ends):
        ids[("end", e)] = len(spots)
        spots.append(end)
    n = len(spots)
    dist = np.full((n, n), np.inf)
    mcp = MCP_Geometric(np.where(free, 1.0, np.inf))
    for a in range(n):
        if spots[a] is None or not free[pl.grid.index(spots[a])]:
            continue
        costs, _ = mcp.find_costs([pl.grid.index(spots[a])])
        for b in range(n):
            if spots[b] is not None:
                dist[a, b] = costs[pl.grid.index(spots[b])] * pl.h
    scored = []
    for order in itertools.permutations(range(len(visits))):
        for choice in itertools.product(*options):
            at, total = 0, 0.0
            for i in order:
                nxt = ids[(i, choice[i])]
                total += dist[at, nxt]
                at = nxt
            for e, end in enumerate(ends):
                last = 0.0 if end is None else dist[at, ids[("end", e)]]
                if np.isfinite(total + last):
                    scored.append((total + last, order, choice, end))
    scored.sort(key=lambda s: s[0])
    return [(o, c, e) for _, o, c, e in scored[:20]]


def _try(pl: Planner, task: dict, visits: list, order: tuple, choice: tuple, start: np.ndarray,
         end: np.ndarray | None, keys_of: set, v: float, acc: float) -> Witness | None:  # fmt: skip
    w = Witness(v=v, a=acc, visit_times=[None] * len(visits), branches=list(choice))
    w.add(start)
    opened: frozenset[str] = frozenset()
    for i in order:
        vis = visits[i]
        region = vis["any_of"][choice[i]] if "any_of" in vis else vis
        spot = pl.spot(region, opened)
        if spot is None:
            return None
        path = pl.path(w.knots[-1], spot, opened)
        if path is None:
            return None
        for p in path[1:]:
            w.add(p)
        a, b = vis["within"]
        if w.end > b:
            return None
        w.wait(a)
        w.visit_times[i] = w.end
        w.wait(w.end + float(vis.get("hold", 0.0)) + 0.05)
        if vis.get("name") in keys_of:
            # the door is gone only after τ (until: present on [0, τ]); leave after a pause
            opened = opened | {vis["name"]}
            w.wait(w.end + 0.05)
    if end is not None:
        path = pl.path(w.knots[-1], end, opened)
        if path is None:
            return None
        for p in path[1:]:
            w.add(p)
    return w
