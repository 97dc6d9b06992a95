"""Visits of a mission (``task.visits``): their regions as arrays and the checks across fields.

A visit's region R is a ball or a box. The tube's ball B(c, r) lies in R iff

* ball (centre c_V, radius r_V): r_V - ||c - c_V|| - r >= 0;
* box [lower, upper]: c_i - r - lower_i >= 0 and upper_i - c_i - r >= 0 on every axis,

and since r >= r_d, the centre then lies in the region *eroded* by r_d: the ball of radius
r_V - r_d, or the box [lower + r_d, upper - r_d] (:func:`eroded`). Checks (exit 2, with the
reason): dimensions, a window inside [0, t_c], a region that holds a ball of radius r_d, the
start ball inside the region of a window that includes t = 0 (the end ball's for t_c, or for a
``hold`` that ends at t_c whatever τ), no key inside its own doors (:func:`_covered_keys`), and two
``during`` visits whose windows overlap while their eroded regions are disjoint (no centre can
be in both at once). Distances between eroded regions (:func:`region_gap`) also give the
speed test of :func:`speed_conflicts` (the planner's proof of infeasibility).

Every test that can refuse a task rounds in favour of "undecided": an eroded region is rounded
outward (it contains the exact one), distances are rounded down, time gaps up
(:func:`distance_lo`, :func:`speed_lo`); the spec's floats are the exact inputs. A reason that
states an inequality prints its numbers with :func:`strict_pair`, enough digits that it reads
true.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from decimal import Decimal
from typing import Any

import numpy as np

from .model import Spec


# ----------------------------------------------------------------------------------------
# Rounding in favour of "undecided" (scalars; the exact result of each operation is bracketed)
def _down(x: float) -> float:
    """A float <= v for every real v whose round-to-nearest result is x (one ulp down)."""
    return math.nextafter(x, -math.inf)


def _up(x: float) -> float:
    return math.nextafter(x, math.inf)


def _sum_error(a: float, b: float) -> tuple[float, float]:
    """fl(a + b) and the sign of its rounding error (a + b - fl(a + b)): Knuth's TwoSum."""
    s = a + b
    if not math.isfinite(s):
        return s, -1.0 if s > 0 else 1.0
    bb = s - a
    return s, (a - (s - bb)) + (b - bb)


def add_lo(a: float, b: float) -> float:
    """A float <= a + b (exact when the sum is)."""
    s, e = _sum_error(a, b)
    return _down(s) if e < 0 else s


def add_hi(a: float, b: float) -> float:
    """A float >= a + b (exact when the sum is)."""
    s, e = _sum_error(a, b)
    return _up(s) if e > 0 else s


def sub_lo(a: float, b: float) -> float:
    return add_lo(a, -b)


def sub_hi(a: float, b: float) -> float:
    return add_hi(a, -b)


def _norm_lo(parts: Any) -> float:
    """A float <= ||x|| for a vector x whose entries are >= the given non-negative floats."""
    total = 0.0
    for x in parts:
        sq = 0.0 if x <= 0.0 else max(_down(x * x), 0.0)
        total = add_lo(total, sq)
    return 0.0 if total <= 0.0 else max(_down(math.sqrt(total)), 0.0)


def distance_lo(a: Any, b: Any) -> float:
    """A float <= ||a - b|| (the exact distance of the two float points)."""
    return _norm_lo(
        max(sub_lo(x, y), sub_lo(y, x), 0.0)
        for x, y in zip(map(float, a), map(float, b), strict=True)
    )


def speed_lo(dist_lo: float, dt_hi: float) -> float:
    """A float <= dist / dt for dist >= dist_lo >= 0 and 0 <= dt <= dt_hi: the least speed
    that covers the distance in the time (inf when dt_hi = 0 and dist_lo > 0)."""
    if dist_lo <= 0.0:
        return 0.0
    if dt_hi <= 0.0:
        return math.inf
    return max(_down(dist_lo / dt_hi), 0.0)


def strict_digits(lo: float, hi: float, least: int = 4) -> int:
    """The fewest significant digits (at least ``least``) with which ``lo`` and ``hi`` (lo <
    hi), printed alike, keep lo < hi (17 always does for two floats)."""
    for digits in range(least, 17):
        if Decimal(f"{lo:.{digits}g}") < Decimal(f"{hi:.{digits}g}"):
            return digits
    return 17


def strict_pair(lo: float, hi: float, least: int = 4) -> tuple[str, str]:
    """``lo`` and ``hi`` (lo < hi) printed with :func:`strict_digits`: ``("0.2499999",
    "0.25")``, not ``("0.25", "0.25")``. For the reasons that state an inequality."""
    d = strict_digits(lo, hi, least)
    return f"{lo:.{d}g}", f"{hi:.{d}g}"


# ----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Region:
    """A visit's region as arrays: kind "ball" (center, radius) or "box" (lower, upper)."""

    kind: str
    center: np.ndarray
    radius: float
    lower: np.ndarray
    upper: np.ndarray
    members: tuple[Region, ...] = ()  # kind "any": its regions (the centre and box: the hull)

    @classmethod
    def of(cls, v: Any, branch: int | None = None) -> Region:
        """The region of a visit (or of a :class:`~.model.RegionSpec`): for an ``any_of``
        visit its member ``branch``, or with ``branch`` None the kind "any" of them all."""
        if getattr(v, "any_of", None) is not None:
            if branch is not None:
                return cls.of(v.any_of[branch])
            return cls.any([cls.of(m) for m in v.any_of])
        if v.ball is not None:
            return cls.ball(v.ball.center, v.ball.radius)
        lo, hi = np.asarray(v.box.lower, float), np.asarray(v.box.upper, float)
        return cls("box", (lo + hi) / 2, float(np.min(hi - lo) / 2), lo, hi)

    @classmethod
    def ball(cls, center: Any, radius: float) -> Region:
        """The ball B(center, radius) as a region (its box: center -+ radius)."""
        c = np.asarray(center, float)
        return cls("ball", c, float(radius), c - radius, c + radius)

    @classmethod
    def any(cls, members: list[Region]) -> Region:
        """Any one of ``members`` (a ball in kind "any" is in one of them)."""
        if len(members) == 1:
            return members[0]
        lo = np.min([m.lower for m in members], axis=0)
        hi = np.max([m.upper for m in members], axis=0)
        inner = max(m.inner for m in members)
        return cls("any", (lo + hi) / 2, inner, lo, hi, tuple(members))

    @property
    def inner(self) -> float:
        """The radius of the largest ball inside (ball: r_V; box: half the shortest side)."""
        return self.radius

    def margin(self, c: np.ndarray, r: np.ndarray) -> np.ndarray:
        """Containment margin of balls B(c, r) (T, n), (T,): >= 0 iff inside (float, not proved).

        Kind "any": the largest member margin (>= 0 iff inside one member)."""
        c = np.atleast_2d(np.asarray(c, float))
        r = np.asarray(r, float).reshape(-1)
        if self.kind == "any":
            return np.max([m.margin(c, r) for m in self.members], axis=0)
        if self.kind == "ball":
            return self.radius - np.linalg.norm(c - self.center, axis=1) - r
        faces = np.concatenate([c - self.lower, self.upper - c], axis=1) - r[:, None]
        return faces.min(axis=1)


def eroded(reg: Region, r_min: float) -> Region | None:
    """The region's centres of balls of radius >= r_min inside it, rounded outward (the result
    contains the exact set); None when there is none (proved: not even the rounded set)."""
    if reg.kind == "any":
        kept = [e for e in (eroded(m, r_min) for m in reg.members) if e is not None]
        return Region.any(kept) if kept else None
    if reg.kind == "ball":
        rho = sub_hi(reg.radius, r_min)
        return None if rho < 0 else Region.ball(reg.center, rho)
    lo = np.array([add_lo(float(x), r_min) for x in reg.lower])
    hi = np.array([sub_hi(float(x), r_min) for x in reg.upper])
    if np.any(lo > hi):
        return None
    return Region("box", (lo + hi) / 2, float(np.min(hi - lo) / 2), lo, hi)


def point_gap(reg: Region, x: np.ndarray) -> float:
    """A lower bound (rounded down) of the distance from point x to the region (0 inside)."""
    if reg.kind == "any":
        return min(point_gap(m, x) for m in reg.members)
    x = [float(v) for v in np.asarray(x, float).reshape(-1)]
    if reg.kind == "ball":
        return max(0.0, sub_lo(distance_lo(x, reg.center), reg.radius))
    lower, upper = (float(v) for v in reg.lower), (float(v) for v in reg.upper)
    return _norm_lo(
        max(sub_lo(lo, v), sub_lo(v, hi), 0.0) for v, lo, hi in zip(x, lower, upper, strict=True)
    )


def region_gap(a: Region, b: Region) -> float:
    """A lower bound (rounded down) of the distance between two convex regions (balls or
    boxes, or kind "any" of them: the least over its members; 0 when they meet)."""
    if a.kind == "any":
        return min(region_gap(m, b) for m in a.members)
    if b.kind == "any":
        return min(region_gap(a, m) for m in b.members)
    if a.kind == "ball" and b.kind == "ball":
        d = distance_lo(a.center, b.center)
        return max(0.0, sub_lo(sub_lo(d, a.radius), b.radius))
    if a.kind == "box" and b.kind == "box":
        return _norm_lo(
            max(sub_lo(float(al), float(bh)), sub_lo(float(bl), float(ah)), 0.0)
            for al, ah, bl, bh in zip(a.lower, a.upper, b.lower, b.upper, strict=True)
        )
    ball, box = (a, b) if a.kind == "ball" else (b, a)
    return max(0.0, sub_lo(point_gap(box, ball.center), ball.radius))


def time_gap(w1: tuple[float, float], w2: tuple[float, float]) -> float:
    """An upper bound (rounded up; exact when 0) of the least |t1 - t2| over t1 in w1, t2 in
    w2: 0 exactly when the windows overlap."""
    return max(0.0, sub_hi(w2[0], w1[1]), sub_hi(w1[0], w2[1]))


def best_time_gap(w1: tuple[float, float], m1: str, w2: tuple[float, float], m2: str) -> float:
    """The largest least time between the two visits that their modes allow, rounded up:
    ``during`` holds for every t of its window (the adversary picks), ``within`` for some
    (we pick)."""
    if m1 == "during" and m2 == "during":
        return time_gap(w1, w2)
    if m1 == "within" and m2 == "within":
        return max(abs(sub_hi(w2[1], w1[0])), abs(sub_lo(w2[1], w1[0])),
                   abs(sub_hi(w1[1], w2[0])), abs(sub_lo(w1[1], w2[0])))  # fmt: skip
    wi, wd = (w1, w2) if m1 == "within" else (w2, w1)
    return max(time_gap((wi[0], wi[0]), wd), time_gap((wi[1], wi[1]), wd))


def visit_problems(spec: Spec) -> list[tuple[tuple[Any, ...], str]]:
    """The checks of the module docstring: (field path, message) pairs, empty when fine."""
    task = spec.task
    visits = task.visit_list
    out: list[tuple[tuple[Any, ...], str]] = []
    if not visits:
        return out
    if spec.tube.boundary != "exact":
        out.append((("task", "visits"), "visits need tube.boundary: exact (the base curve "
                    "through the regions is part of the exact ansatz)"))  # fmt: skip
    n, t_c, r_d = task.dim, float(task.horizon), float(task.min_radius)
    regions: list[Region | None] = []
    for i, v in enumerate(visits):
        loc = ("task", "visits", i)
        if v.dim != n:
            out.append(((*loc, v.ball and "ball" or "box"),
                        f"has dimension {v.dim}, but the task has dimension {n}"))  # fmt: skip
            regions.append(None)
            continue
        a, b = v.window
        if a < 0 or b > t_c:
            out.append(((*loc, v.mode), f"window [{a:g}, {b:g}] is outside [0, t_c] = "
                        f"[0, {t_c:g}]"))  # fmt: skip
        reg = Region.of(v)
        members = reg.members or (reg,)
        for k, m in enumerate(members):
            if eroded(m, r_d) is None:
                # proved: even the outward-rounded region is empty, so the exact inner < r_d
                inner, rd = strict_pair(min(m.inner, math.nextafter(r_d, -math.inf)), r_d)
                at = ("any_of", k, m.kind) if v.any_of is not None else (m.kind,)
                out.append(((*loc, *at), f"the region holds no ball of radius r_d = {rd} "
                            f"(its largest ball has radius {inner})"))  # fmt: skip
        er = eroded(reg, r_d)
        if v.hold is not None and b + v.hold_s > t_c:
            longer = " (the hold is longer than the horizon)" if v.hold_s > t_c else ""
            out.append(((*loc, "hold"), f"{v.hold:g} s after the window's end {b:g} is past "
                        f"t_c = {t_c:g} (τ + hold <= t_c: end the window by "
                        f"{max(t_c - v.hold_s, 0.0):g}, or hold less){longer}"))  # fmt: skip
        if a <= 0.0 and (v.mode == "during" or a == b):
            _inside(out, loc, reg, task.start, "the start ball S", "window includes t = 0")
        if b >= t_c and (v.mode == "during" or a == b):
            _end_inside(out, loc, reg, task, f"window includes t_c = {t_c:g}")
        elif v.hold is not None and add_lo(a, v.hold_s) >= t_c:  # every τ + hold = t_c
            _end_inside(out, loc, reg, task, f"hold ends at t_c = {t_c:g} for every τ in "
                        f"[{a:g}, {b:g}] (τ + {v.hold:g} >= t_c)")  # fmt: skip
        regions.append(er)
    for i, vi in enumerate(visits):
        for j in range(i + 1, len(visits)):
            vj = visits[j]
            ri, rj = regions[i], regions[j]
            if ri is None or rj is None or vi.mode != "during" or vj.mode != "during":
                continue
            if time_gap(vi.window, vj.window) == 0.0 and region_gap(ri, rj) > 0.0:
                out.append(((("task", "visits", j, "during")),
                            f"overlaps the window of {task.visit_name(i)} "
                            f"[{vi.window[0]:g}, {vi.window[1]:g}], but no ball of radius "
                            f"r_d = {r_d:g} is in both regions at once (they are "
                            f"{region_gap(ri, rj):.4g} m apart)"))  # fmt: skip
    out.extend(until_problems(spec))
    return out


def until_problems(spec: Spec) -> list[tuple[tuple[Any, ...], str]]:
    """``obstacles[].until`` names one visit of the spec (a unique name)."""
    task = spec.task
    names = [task.visit_name(i) for i in range(len(task.visit_list))]
    out: list[tuple[tuple[Any, ...], str]] = []
    for j, ob in enumerate(task.obstacles):
        if ob.until is None:
            continue
        loc = ("task", "obstacles", j, "until")
        hits = names.count(ob.until)
        if hits == 0:
            known = ", ".join(names) if names else "the spec has no visits"
            out.append((loc, f"'{ob.until}' names no visit of task.visits ({known})"))
        elif hits > 1:
            out.append((loc, f"'{ob.until}' names {hits} visits: give them distinct names"))
        if ob.motion is not None:
            out.append((loc, "an obstacle with until is static (no motion)"))
    out.extend(_covered_keys(spec))
    return out


def _covered_keys(spec: Spec) -> list[tuple[tuple[Any, ...], str]]:
    """A key whose every place is inside its own doors cannot be visited (F3): at τ_K the ball
    Γ(τ_K) (radius >= r_d) is inside one member of K, so its centre is in that member's
    erosion by r_d, and every door until K is present on [0, τ_K] (closed). When each member's
    erosion (rounded outward: it contains the exact one) lies inside one door until K (closed
    sets), the centre lies in a door and the ball meets it: no tube can do both."""
    task = spec.task
    r_d, n = float(task.min_radius), task.dim
    out: list[tuple[tuple[Any, ...], str]] = []
    names = [task.visit_name(i) for i in range(len(task.visit_list))]
    for i, v in enumerate(task.visit_list):
        doors = [(j, ob) for j, ob in enumerate(task.obstacles)
                 if ob.until == names[i] and ob.motion is None and ob.dim == n]  # fmt: skip
        if not doors or v.dim != n or names.count(names[i]) != 1:
            continue
        reg = Region.of(v)
        cover = []
        for m in reg.members or (reg,):
            er = eroded(m, r_d)
            j = next((j for j, ob in doors if er is not None and _inside_obstacle(er, ob)), None)
            if er is None or j is None:
                cover = []
                break
            cover.append(j)
        if cover:
            which = ", ".join(f"'{task.obstacle_name(j)}'" for j in dict.fromkeys(cover))
            out.append((("task", "obstacles", cover[0], "until"),
                        f"the visit '{names[i]}' cannot be made: every ball of radius >= "
                        f"r_d = {r_d:g} inside its region has its centre inside the "
                        f"obstacle {which} (until '{names[i]}'), which is present on [0, τ] "
                        f"(closed), τ the visit's time"))  # fmt: skip
    return out


def _inside_obstacle(er: Region, ob: Any) -> bool:
    """True when the (convex) region ``er``, a ball or a box, lies inside the closed obstacle
    ``ob`` (static ball or box), proved: the region rounded outward, distances rounded up."""
    if er.kind == "ball":  # its box, rounded outward, for a box obstacle
        lo = [sub_lo(float(c), er.radius) for c in er.center]
        hi = [add_hi(float(c), er.radius) for c in er.center]
    else:
        lo, hi = [float(x) for x in er.lower], [float(x) for x in er.upper]
    if ob.box is not None:
        box = zip(ob.box.lower, ob.box.upper, lo, hi, strict=True)
        return all(float(a) <= x and y <= float(b) for a, b, x, y in box)
    c, rad = [float(x) for x in ob.ball.center], float(ob.ball.radius)
    if er.kind == "ball":
        return add_hi(_distance_hi(er.center, c), er.radius) <= rad
    far = [max(sub_hi(y, ci), sub_hi(ci, x)) for x, y, ci in zip(lo, hi, c, strict=True)]
    return _norm_hi(far) <= rad  # the box's corner farthest from the ball's centre


def _norm_hi(parts: Any) -> float:
    """A float >= ||x|| for a vector x whose entries are <= the given non-negative floats."""
    total = 0.0
    for x in parts:
        total = add_hi(total, _up(x * x) if x > 0.0 else 0.0)
    return _up(math.sqrt(total)) if total > 0.0 else 0.0


def _distance_hi(a: Any, b: Any) -> float:
    """A float >= ||a - b||."""
    return _norm_hi(max(sub_hi(float(x), float(y)), sub_hi(float(y), float(x)), 0.0)
                    for x, y in zip(a, b, strict=True))  # fmt: skip


def until_index(task: Any, j: int) -> int | None:
    """The visit whose τ ends obstacle j's presence (``until``), None for a lasting one."""
    name = task.obstacles[j].until if j < len(task.obstacles) else None
    if name is None:
        return None
    return next(i for i in range(len(task.visit_list)) if task.visit_name(i) == name)


def until_times(task: Any, visit_times: Any) -> np.ndarray:
    """Per obstacle of ``Obstacles.from_task(task)`` (K,): the time after which it is gone —
    τ of its ``until`` visit (the window's start a for a ``during`` visit), +inf for a lasting
    obstacle, and +inf too while τ is unknown (``visit_times`` None: present throughout)."""
    out = np.full(task.obstacle_count, np.inf)
    for j in range(len(task.obstacles)):
        i = until_index(task, j)
        if i is None:
            continue
        v = task.visit_list[i]
        if v.mode == "during":
            out[j] = v.window[0]
        elif visit_times is not None and i < len(visit_times) and visit_times[i] is not None:
            out[j] = float(visit_times[i])
    return out


def _upper_margin(reg: Region, c: list[float], r: float) -> float:
    """An upper bound of the containment margin of the ball B(c, r) in the region."""
    if reg.kind == "any":
        return max(_upper_margin(m, c, r) for m in reg.members)
    if reg.kind == "ball":
        return sub_hi(sub_hi(reg.radius, distance_lo(c, reg.center)), r)
    return min(min(sub_hi(sub_hi(x, r), float(lo)), sub_hi(sub_hi(float(hi), x), r))
               for x, lo, hi in zip(c, reg.lower, reg.upper, strict=True))  # fmt: skip


def _inside(out: list, loc: tuple, reg: Region, ball: Any, what: str, why: str) -> None:
    """Refuse when the ball is proved not inside the region (its margin's upper bound < 0)."""
    c, r = [float(x) for x in ball.center], float(ball.radius)
    m = _upper_margin(reg, c, r)
    if m < 0:
        at = "any_of" if reg.kind == "any" else reg.kind
        out.append(((*loc, at), f"{what} is not inside the region (margin {m:.4g} m), "
                    f"but the {why}"))  # fmt: skip


def _end_inside(out: list, loc: tuple, reg: Region, task: Any, why: str) -> None:
    """Refuse when no end ball the spec allows is inside the region at t_c (Γ(t_c) is the end
    ball exactly: visits need the exact ansatz): the target ball, or with ``target.any_of``
    (not chosen yet) when every member is proved outside; a free end asks nothing."""
    if not task.end_open:
        _inside(out, loc, reg, task.target, "the target ball T", why)
        return
    members = () if task.target is None else task.target.any_of
    if not members:
        return
    best = max(_upper_margin(reg, [float(x) for x in m.center], float(m.radius))
               for m in members)  # fmt: skip
    if best < 0:
        at = "any_of" if reg.kind == "any" else reg.kind
        out.append(((*loc, at), f"no member of the target's any_of is inside the region "
                    f"(best margin {best:.4g} m), but the {why}"))  # fmt: skip


def speed_conflicts(spec: Spec) -> str | None:
    """Why no tube can meet the visits at speed L_c, or None: a proof by distances.

    The centre is in the eroded region E_i at some time of window W_i (every time, for
    ``during``; with a ``hold``, at τ in [a, b] and again at τ + hold in [a + hold, b + hold]:
    two items, so a dwell that cannot begin by b is refused), at c_S at t = 0 and at c_T at
    t_c (with ``tube.boundary: penalty``, within r_S - r_d and r_T - r_d of them), and moves
    at most L_c: so for every two of these, dist(E_i, E_j) <= L_c * |t_i - t_j| at the best
    times the modes allow (:func:`best_time_gap`: the least gap for two ``during`` windows,
    the largest for two ``within``). A pair whose proved least speed (the regions rounded
    outward, their distance rounded down, the time gap up: :func:`speed_lo`) is above L_c
    proves the task infeasible.
    """
    task = spec.task
    t_c, r_d, speed = float(task.horizon), float(task.min_radius), float(spec.tube.lipschitz.center)
    items: list[tuple[str, Region, tuple[float, float], str]] = []
    ends = ((task.start, "the start S", 0.0), (task.target, "the target T", t_c))
    if task.end_open or task.end_choice == ("free", None):  # a free end asks nothing (27)
        ends = ends[:1]
    for ball, name, t in ends:
        # the exact ansatz pins the centre there; with a penalty only Γ ⊆ the ball is asked
        room = 0.0 if spec.tube.boundary == "exact" else max(sub_hi(ball.radius, r_d), 0.0)
        items.append((name, Region.ball(ball.center, room), (t, t), "during"))
    for i, v in enumerate(task.visit_list):
        er = eroded(Region.of(v), r_d)
        if er is None:
            continue
        name = f"visit {task.visit_name(i)}"
        items.append((name, er, v.window, v.mode))
        if v.hold:  # in the region on all of [τ, τ + hold], τ in [a, b] (hold: within only):
            # at τ in [a, b] (above) and at τ + hold in [a + hold, b + hold], each a condition
            # every tube meets (the window rounded outward)
            a, b = v.window
            w = (add_lo(a, v.hold_s), add_hi(b, v.hold_s))
            items.append((f"{name} at the end of its hold", er, w, "within"))
    for i in range(len(items)):
        for j in range(i + 1, len(items)):
            (ni, ri, wi, mi), (nj, rj, wj, mj) = items[i], items[j]
            dist, dt = region_gap(ri, rj), best_time_gap(wi, mi, wj, mj)
            need = speed_lo(dist, dt)
            if need > speed:
                digits = strict_digits(speed, need)
                lc, at_least = f"{speed:.{digits}g}", f"{need:.{digits}g}"
                return (
                    f"{ni} (t in [{wi[0]:g}, {wi[1]:g}]) and {nj} (t in [{wj[0]:g}, {wj[1]:g}]) "
                    f"are {dist:.{digits}g} m apart (centres of balls of radius r_d = {r_d:g} "
                    f"inside), {dt:.{digits}g} s apart at best: a speed of at least {at_least} "
                    f"m/s, above L_c = tube.lipschitz.center = {lc} m/s"
                )
    return None
