"""Hard T-RAS tasks: pure, seeded generators of difficult task families.

Every feasible task carries a *witness tube* (a smooth center path and radius, see
:class:`Witness`) that proves it feasible: ``c(0)`` and ``r(0)`` are the start ball, ``c(t_c)``
and ``r(t_c)`` the target ball, ``r >= r_d``, the tube clears every obstacle and the workspace
boundary by at least :data:`CLEARANCE` at every instant, ``|dc/dt| <= MAX_SPEED`` and
``|dr/dt| <= MAX_RADIUS_RATE`` (below the spec defaults L_c = 5, L_r = 2). The generator only
returns a task whose witness passes :func:`check_witness` (a dense, independent numpy check);
otherwise it draws the layout again from the next sub-seed.

Infeasible tasks (``infeasible=True``) are one change away from a feasible layout that passed
that check, and say why in ``task.reason``:

* geometric (maze, tunnel, window3d, ring): the only opening is at most ``NARROW * r_d`` wide,
  so no ball of radius r_d passes;
* deadline (detour): ``tube.lipschitz.center`` is below (path length lower bound) / t_c, the
  bound computed as the shortest polyline through cross sections every path must cross in order;
* door (door): the door opens after the deadline ("late"), closes before the center can reach
  it at L_c ("early"), or leaves a gap >= 2 r_d for less time than crossing the wall takes at
  L_c ("brief").

Families (``FAMILIES``; each ``family(seed, *, infeasible=False, variant=None, **size)``):

* ``maze``: 2-D serpentine, 3-5 walls with alternating open ends;
* ``tunnel``: 3-4 thick walls, each pierced by one narrow tunnel at its own height;
* ``window3d``: 3-D, 2-3 walls of four boxes each leaving a rectangular window;
* ``door``: walls whose doorway is blocked by a sliding door (waypoint motion) that is fully
  open for about 1 s: variants "late", "early", "double" (two doors in sequence);
* ``detour``: t_c = 120-200 s; variants "uturn" (one long wall) and "spiral" (nested square rings
  with one gap each and a barrier in every corridor: the path winds around every ring);
* ``ring``: ball workspace; variant "ring" (a closed ring of balls with one gap on the far side)
  and "spiral" (balls along an Archimedean spiral);
* ``moving_gap``: a wall of several boxes moving together (oscillating or linear) with one gap;
* ``traffic``: 6-10 moving balls crossing the straight segment S-T;
* ``warehouse``: hundreds to ~1000 small boxes (shelf blocks) on an aisle grid, some aisles
  closed by barriers.

Depends on numpy only (pyyaml is used by :func:`write_spec` when installed). Load it by path::

    spec = importlib.util.spec_from_file_location("hard_tasks", "benchmarks/hard_tasks.py")

Witness construction: a polyline along the centre lines of the passages (corners at passage
crossings), corners rounded by circular fillets of radius min(half-widths of the two passages)
(which keeps the inside corner at least that far), parametrised by arc length; the arc position
follows a smooth trapezoidal speed profile (smootherstep ramps, C2 velocity) between pins (times
at which the path stands at a vertex: start, end, doors); the radius shrinks from r_S to the
witness radius while the center stands at the start, and grows to r_T at the target. Moving gaps
are followed by adding the wall's own offset, blended in with a smootherstep window.
"""

from __future__ import annotations

import heapq
import math
import zlib
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

CLEARANCE = 0.0375  # demanded clearance of the witness (obstacles and workspace boundary), m
DESIGN = 0.06  # designed clearance: witness radius = narrowest half-width - DESIGN
MAX_SPEED = 2.9  # bound on |dc/dt| of the witness, m/s
MAX_RADIUS_RATE = 1.5  # bound on |dr/dt| of the witness, m/s
RAMP = 0.25  # fraction of each stretch spent accelerating (and decelerating)
NARROW = 1.9  # sealed openings are at most NARROW * r_d wide
SAMPLES = 20000  # default sample count of check_witness
SUBSEEDS = 64  # layouts tried per seed before giving up

FEASIBLE_VARIANTS: dict[str, tuple[str, ...]] = {
    "maze": ("serpentine",),
    "tunnel": ("tunnels",),
    "window3d": ("windows",),
    "door": ("late", "early", "double"),
    "detour": ("uturn", "spiral"),
    "ring": ("ring", "spiral"),
    "moving_gap": ("oscillate", "linear"),
    "traffic": ("crossing",),
    "warehouse": ("aisles",),
}
# the sealed variants are the feasible ones but for door ("brief" for "double") and ring (no spiral)
SEALED_VARIANTS: dict[str, tuple[str, ...]] = {
    **{f: FEASIBLE_VARIANTS[f] for f in ("maze", "tunnel", "window3d")},
    "door": ("late", "early", "brief"),
    "detour": FEASIBLE_VARIANTS["detour"],
    "ring": ("ring",),
}


# ----------------------------------------------------------------------------------------
# Task
@dataclass
class Task:
    """One generated task: ``spec`` is plain data ready for ``yaml.safe_dump``."""

    name: str
    family: str
    seed: int
    spec: dict[str, Any]
    feasible: bool
    witness: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]] | None = None
    reason: str | None = None
    opening: float | None = None  # narrowest opening (passage width) the task turns on, m
    variant: str = ""
    info: dict[str, Any] = field(default_factory=dict)


@dataclass
class _Draft:
    spec: dict[str, Any]
    witness: Witness
    opening: float | None
    variant: str
    sealed: tuple[dict[str, Any], str, float | None] | None = None  # spec, reason, opening
    info: dict[str, Any] = field(default_factory=dict)


def _q(x: float, digits: int = 4) -> float:
    return round(float(x), digits)


def _qv(v: Iterable[float], digits: int = 4) -> list[float]:
    return [_q(x, digits) for x in v]


def _floor(x: float, digits: int = 4) -> float:
    f = 10.0**digits
    return math.floor(float(x) * f) / f


# ----------------------------------------------------------------------------------------
# Independent geometry: obstacle motion, signed distances, workspace margins
def motion_offset(motion: dict[str, Any] | None, t: np.ndarray, n: int) -> np.ndarray:
    """offset(t) of one obstacle motion (spec form): times (T,) -> (T, n)."""
    t = np.asarray(t, dtype=float).reshape(-1)
    out = np.zeros((t.size, n))
    if not motion:
        return out
    if "oscillate" in motion:
        o = motion["oscillate"]
        arg = 2.0 * math.pi * t / float(o["period"]) + float(o.get("phase", 0.0))
        out[:, int(o["axis"])] = float(o["amplitude"]) * np.sin(arg)
    elif "linear" in motion:
        out += t[:, None] * np.asarray(motion["linear"]["velocity"], dtype=float)[None]
    elif "waypoints" in motion:
        w = motion["waypoints"]
        times = np.asarray(w["times"], dtype=float)
        offs = np.asarray(w["offsets"], dtype=float).reshape(len(times), n)
        for i in range(n):
            out[:, i] = np.interp(t, times, offs[:, i])
    else:
        raise ValueError(f"unknown motion {sorted(motion)}")
    return out


def _box_sd(x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Signed distance of points x (..., n) to boxes [lo, hi] (broadcast): (...)."""
    c, h = (lo + hi) / 2.0, (hi - lo) / 2.0
    q = np.abs(x - c) - h
    return np.sqrt((np.maximum(q, 0.0) ** 2).sum(axis=-1)) + np.minimum(q.max(axis=-1), 0.0)


def obstacle_distance(ob: dict[str, Any], x: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Signed distance of points x (T, n) to one obstacle (spec form) at times t (T,): (T,)."""
    x = np.asarray(x, dtype=float)
    off = motion_offset(ob.get("motion"), t, x.shape[1])
    if "ball" in ob:
        c = np.asarray(ob["ball"]["center"], dtype=float)
        return np.linalg.norm(x - off - c, axis=1) - float(ob["ball"]["radius"])
    lo = np.asarray(ob["box"]["lower"], dtype=float)
    hi = np.asarray(ob["box"]["upper"], dtype=float)
    return _box_sd(x - off, lo, hi)


def workspace_margin(ws: dict[str, Any], x: np.ndarray) -> np.ndarray:
    """Distance of points x (T, n) to the workspace's complement (negative outside): (T,)."""
    x = np.asarray(x, dtype=float)
    if "ball" in ws:
        c = np.asarray(ws["ball"]["center"], dtype=float)
        return float(ws["ball"]["radius"]) - np.linalg.norm(x - c, axis=1)
    lo = np.asarray(ws["box"]["lower"], dtype=float)
    hi = np.asarray(ws["box"]["upper"], dtype=float)
    return np.minimum(x - lo, hi - x).min(axis=1)


def clearance(
    task_spec: dict[str, Any], c: np.ndarray, r: np.ndarray, t: np.ndarray
) -> tuple[float, str, float]:
    """Smallest clearance of the balls B(c_i, r_i) at times t_i from the obstacles and the
    workspace boundary: (value, what, time). Static boxes are pruned per block of times by a
    bounding-box lower bound that never drops the minimum."""
    c, r, t = np.asarray(c, float), np.asarray(r, float), np.asarray(t, float)
    ws_clear = workspace_margin(task_spec["workspace"], c) - r
    i = int(np.argmin(ws_clear))
    best, what, when = float(ws_clear[i]), "workspace", float(t[i])
    static_lo, static_hi, static_names = [], [], []
    for j, ob in enumerate(task_spec.get("obstacles", [])):
        name = ob.get("name") or f"obstacle-{j}"
        if "box" in ob and not ob.get("motion"):
            static_lo.append(ob["box"]["lower"])
            static_hi.append(ob["box"]["upper"])
            static_names.append(name)
            continue
        d = obstacle_distance(ob, c, t) - r
        i = int(np.argmin(d))
        if d[i] < best:
            best, what, when = float(d[i]), name, float(t[i])
    if static_lo:
        lo, hi = np.asarray(static_lo, float), np.asarray(static_hi, float)
        block = 512
        for a in range(0, len(t), block):
            cb, rb = c[a : a + block], r[a : a + block]
            blo, bhi = cb.min(axis=0), cb.max(axis=0)
            gap = np.maximum(np.maximum(lo - bhi, blo - hi), 0.0)
            lower = np.sqrt((gap**2).sum(axis=1)) - rb.max()
            keep = np.flatnonzero(lower < best)
            for k0 in range(0, keep.size, 64):
                ks = keep[k0 : k0 + 64]
                d = _box_sd(cb[:, None, :], lo[ks][None], hi[ks][None]) - rb[:, None]
                flat = int(np.argmin(d))
                ti, kj = divmod(flat, len(ks))
                if d[ti, kj] < best:
                    best, what, when = float(d[ti, kj]), static_names[ks[kj]], float(t[a + ti])
    return best, what, when


def check_witness(task: Task, samples: int = SAMPLES) -> dict[str, Any]:
    """Check a task's witness densely (``samples`` evenly spaced times over [0, t_c]).

    Returns min_clearance (smallest clearance from obstacles and workspace boundary), max_speed
    and max_radius_rate (finite differences), min_radius, boundary_error (largest deviation from
    the start / target ball at t = 0 / t_c), closest (what the minimum is against, and when) and
    ok (clearance >= CLEARANCE, speed <= MAX_SPEED, rate <= MAX_RADIUS_RATE, r >= r_d, boundary
    conditions to 1e-9).
    """
    if task.witness is None:
        raise ValueError(f"{task.name}: no witness (infeasible task)")
    ts = task.spec["task"]
    tc = float(ts["horizon"])
    t = np.linspace(0.0, tc, int(samples))
    c, r = task.witness(t)
    c, r = np.asarray(c, float), np.asarray(r, float)
    best, what, when = clearance(ts, c, r, t)
    dt = np.diff(t)
    speed = np.linalg.norm(np.diff(c, axis=0), axis=1) / dt
    rate = np.abs(np.diff(r)) / dt
    s, g = ts["start"], ts["target"]
    boundary = max(
        float(np.abs(c[0] - np.asarray(s["center"])).max()),
        abs(float(r[0]) - float(s["radius"])),
        float(np.abs(c[-1] - np.asarray(g["center"])).max()),
        abs(float(r[-1]) - float(g["radius"])),
    )
    r_d = float(ts["min_radius"])
    out = {
        "min_clearance": best,
        "max_speed": float(speed.max()),
        "max_radius_rate": float(rate.max()),
        "min_radius": float(r.min()),
        "boundary_error": boundary,
        "closest": f"{what} at t={when:.3f}",
    }
    out["ok"] = bool(
        best >= CLEARANCE
        and out["max_speed"] <= MAX_SPEED
        and out["max_radius_rate"] <= MAX_RADIUS_RATE
        and out["min_radius"] >= r_d - 1e-12
        and boundary <= 1e-9
        and np.isfinite(c).all()
    )
    return out


# ----------------------------------------------------------------------------------------
# Witness: a filleted polyline, a speed profile between pins, a radius profile, shifts
def _smootherstep(u: np.ndarray) -> np.ndarray:
    u = np.clip(u, 0.0, 1.0)
    return u**3 * (u * (6.0 * u - 15.0) + 10.0)


def _cruise(u: np.ndarray, a: float = RAMP) -> np.ndarray:
    """Normalised arc position over a stretch: speed ramps up with a smootherstep over the
    first ``a`` of the time, cruises, and ramps down; F(0) = 0, F(1) = 1, peak F' = 1/(1-a)."""
    u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)

    def ramp(x: np.ndarray) -> np.ndarray:  # integral of smootherstep: x^6 - 3x^5 + 2.5x^4
        return x**4 * (x * (x - 3.0) + 2.5)

    g = np.where(
        u <= a,
        a * ramp(u / a),
        np.where(u >= 1.0 - a, (1.0 - a) - a * ramp((1.0 - u) / a), a / 2.0 + (u - a)),
    )
    return g / (1.0 - a)


def stretch_time(length: float, vmax: float) -> float:
    """Duration of a stretch of ``length`` whose peak speed is ``vmax``."""
    return float(length) / ((1.0 - RAMP) * float(vmax))


def radius_time(r_a: float, r_b: float) -> float:
    """Duration of a radius change r_a -> r_b (smootherstep, peak rate 0.7 MAX_RADIUS_RATE)."""
    return max(0.25, 1.875 * abs(r_a - r_b) / (0.7 * MAX_RADIUS_RATE))


class _Path:
    """A polyline with circular fillets at its corners, parametrised by arc length."""

    def __init__(self, vertices: Sequence[Sequence[float]], fillets: Sequence[float]):
        v = np.asarray(vertices, dtype=float)
        m = len(v) - 1
        d = np.diff(v, axis=0)
        seg = np.linalg.norm(d, axis=1)
        if m < 1 or (seg < 1e-9).any():
            raise ValueError("path: vertices must be distinct, at least two")
        u = d / seg[:, None]
        rho, tl, theta = np.zeros(m + 1), np.zeros(m + 1), np.zeros(m + 1)
        nrm = np.zeros_like(v)
        for i in range(1, m):
            if fillets[i] <= 0:
                continue
            cos = float(np.clip(u[i - 1] @ u[i], -1.0, 1.0))
            th = math.acos(cos)
            if th < 1e-9:
                continue
            if th > math.pi - 1e-3:
                raise ValueError("path: a reversal must be a pinned (sharp) vertex")
            tan = math.tan(th / 2.0)
            rho[i] = min(float(fillets[i]), 0.45 * min(seg[i - 1], seg[i]) / tan)
            tl[i], theta[i] = rho[i] * tan, th
            p = u[i] - cos * u[i - 1]
            nrm[i] = p / np.linalg.norm(p)
        kind, p0, dirs, nv, ctr, rad, length = [], [], [], [], [], [], []
        vertex_s = np.zeros(m + 1)
        s = 0.0
        for i in range(m):
            a = v[i] + u[i] * tl[i]
            kind.append(0)
            p0.append(a)
            dirs.append(u[i])
            nv.append(np.zeros_like(a))
            ctr.append(a)
            rad.append(1.0)
            ln = seg[i] - tl[i] - tl[i + 1]
            length.append(ln)
            if i == 0:
                vertex_s[0] = 0.0
            s += ln
            if i + 1 < m and rho[i + 1] > 0:
                j = i + 1
                t1 = v[j] - u[i] * tl[j]
                kind.append(1)
                p0.append(t1)
                dirs.append(u[i])
                nv.append(nrm[j])
                ctr.append(t1 + rho[j] * nrm[j])
                rad.append(rho[j])
                length.append(rho[j] * theta[j])
                vertex_s[j] = s + rho[j] * theta[j] / 2.0
                s += rho[j] * theta[j]
            elif i + 1 <= m:
                vertex_s[i + 1] = s
        self.vertices = v
        self.fillet = rho
        self.kind = np.asarray(kind)
        self.p0, self.dirs = np.asarray(p0), np.asarray(dirs)
        self.nrm, self.ctr = np.asarray(nv), np.asarray(ctr)
        self.rad = np.asarray(rad)
        self.start = np.concatenate([[0.0], np.cumsum(length)[:-1]])
        self.length = float(np.sum(length))
        self.vertex_s = vertex_s
        self.vertex_s[-1] = self.length

    def __call__(self, s: np.ndarray) -> np.ndarray:
        s = np.clip(np.asarray(s, dtype=float).reshape(-1), 0.0, self.length)
        k = np.clip(np.searchsorted(self.start, s, side="right") - 1, 0, len(self.start) - 1)
        sig = s - self.start[k]
        out = self.p0[k] + sig[:, None] * self.dirs[k]
        arc = self.kind[k] == 1
        if arc.any():
            ka, rho = k[arc], self.rad[k[arc]]
            phi = sig[arc] / rho
            out[arc] = (
                self.ctr[ka]
                - (rho * np.cos(phi))[:, None] * self.nrm[ka]
                + (rho * np.sin(phi))[:, None] * self.dirs[ka]
            )
        out[s <= 0.0] = self.vertices[0]
        out[s >= self.length] = self.vertices[-1]
        return out


@dataclass
class _Shift:
    """Adds w(t) (offset(t) - ref(t)) to the center: follows an obstacle motion during
    [t_a, t_b] (the straight crossing stretch), blended in over [t_a - blend, t_a] and out over
    [t_b, t_b + blend]; ref(t) is the offset's change over the crossing timed like the path."""

    motion: dict[str, Any]
    n: int
    t_a: float
    t_b: float
    blend: float

    def __call__(self, t: np.ndarray) -> np.ndarray:
        off = motion_offset(self.motion, t, self.n)
        ends = motion_offset(self.motion, np.array([self.t_a, self.t_b]), self.n)
        f = _cruise((t - self.t_a) / (self.t_b - self.t_a))
        ref = ends[0] + (ends[1] - ends[0]) * f[:, None]
        w = _smootherstep((t - self.t_a + self.blend) / self.blend) * (
            1.0 - _smootherstep((t - self.t_b) / self.blend)
        )
        return w[:, None] * (off - ref)


@dataclass
class Witness:
    """Witness tube: ``witness(t) -> (centers (T, n), radii (T,))`` at arbitrary times.

    The arc position along ``path`` moves between consecutive pins (pin_t[k], pin_s[k]) with the
    :func:`_cruise` profile (standing still where pin_s repeats); the radius moves between the
    keyframes (rad_t, rad_r) with a smootherstep; ``shifts`` are added to the center."""

    path: _Path
    pin_t: np.ndarray
    pin_s: np.ndarray
    rad_t: np.ndarray
    rad_r: np.ndarray
    shifts: tuple[_Shift, ...] = ()

    def arc_position(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float).reshape(-1)
        k = np.clip(np.searchsorted(self.pin_t, t, side="right") - 1, 0, len(self.pin_t) - 2)
        u = (t - self.pin_t[k]) / (self.pin_t[k + 1] - self.pin_t[k])
        return self.pin_s[k] + (self.pin_s[k + 1] - self.pin_s[k]) * _cruise(u)

    def __call__(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=float).reshape(-1)
        c = self.path(self.arc_position(t))
        for sh in self.shifts:
            c = c + sh(t)
        j = np.clip(np.searchsorted(self.rad_t, t, side="right") - 1, 0, len(self.rad_t) - 2)
        u = (t - self.rad_t[j]) / (self.rad_t[j + 1] - self.rad_t[j])
        r = self.rad_r[j] + (self.rad_r[j + 1] - self.rad_r[j]) * _smootherstep(u)
        return c, r


def _fillets(halfw: Sequence[float], pinned: Iterable[int], count: int) -> list[float]:
    """Fillet radius per vertex: min of the half-widths of the two passages meeting there (that
    keeps an inside corner of the two passages at least that far); 0 at pinned vertices."""
    pins = set(pinned) | {0, count - 1}
    return [0.0 if i in pins else min(halfw[i - 1], halfw[i]) for i in range(count)]


def _witness(
    path: _Path,
    r_s: float,
    r_t: float,
    r_w: float,
    horizon: float,
    pins: Sequence[tuple[float, int]] = (),
    shifts: Sequence[_Shift] = (),
) -> Witness:
    """Pins (time, vertex) between the standard ones: the center stands at the start while the
    radius shrinks r_S -> r_w, and at the target while it grows r_w -> r_T."""
    ta, tb = radius_time(r_s, r_w), radius_time(r_w, r_t)
    ts = [(0.0, 0), (ta, 0), *pins, (horizon - tb, len(path.vertices) - 1)]
    ts.append((horizon, len(path.vertices) - 1))
    pin_t = np.array([p[0] for p in ts])
    pin_s = np.array([path.vertex_s[p[1]] for p in ts])
    if (np.diff(pin_t) <= 0).any() or (np.diff(pin_s) < 0).any():
        raise ValueError(f"witness: pins out of order {ts}")
    rad_t = np.array([0.0, ta, horizon - tb, horizon])
    rad_r = np.array([r_s, r_w, r_w, r_t])
    return Witness(path, pin_t, pin_s, rad_t, rad_r, tuple(shifts))


def _simple_witness(
    path: _Path, r_s: float, r_t: float, r_w: float, u: float, cap: float = 20.0
) -> tuple[float, Witness]:
    """Horizon (rounded up to 0.5 s) at which one stretch over the path peaks at u MAX_SPEED,
    and the witness over it; u is raised (up to 0.92) where that keeps the horizon within
    ``cap``."""
    fixed = radius_time(r_s, r_w) + radius_time(r_w, r_t)
    u = min(max(u, stretch_time(path.length, MAX_SPEED) / max(cap - fixed - 0.5, 1e-9)), 0.92)
    horizon = math.ceil((fixed + stretch_time(path.length, u * MAX_SPEED)) * 2.0) / 2.0
    return horizon, _witness(path, r_s, r_t, r_w, horizon)


def _filleted(verts: Sequence[Sequence[float]], halfw: Sequence[float]) -> _Path:
    """The path through ``verts`` with every corner filleted by :func:`_fillets`."""
    return _Path(verts, _fillets(halfw, (), len(verts)))


# ----------------------------------------------------------------------------------------
# Spec helpers
def _box(name: str, lo: Sequence[float], hi: Sequence[float], motion: dict | None = None) -> dict:
    out: dict[str, Any] = {"name": name, "box": {"lower": _qv(lo), "upper": _qv(hi)}}
    if motion:
        out["motion"] = motion
    return out


def _ball(name: str, c: Sequence[float], r: float, motion: dict | None = None) -> dict:
    out: dict[str, Any] = {"name": name, "ball": {"center": _qv(c), "radius": _q(r)}}
    if motion:
        out["motion"] = motion
    return out


def _box_ws(lo: Sequence[float], hi: Sequence[float]) -> dict:
    return {"box": {"lower": _qv(lo), "upper": _qv(hi)}}


@dataclass
class _Frame:
    """What a family's spec and its sealed twin share: the family's name, the workspace, the
    start and target balls, r_d and the plant."""

    name: str
    workspace: dict
    start: Sequence[float]
    r_s: float
    target: Sequence[float]
    r_t: float
    r_d: float
    plant: str

    def spec(
        self,
        description: str,
        obstacles: list[dict],
        horizon: float,
        lipschitz_center: float | None = None,
    ) -> dict[str, Any]:
        """The spec (plain data) with these obstacles and this horizon."""
        spec: dict[str, Any] = {
            "version": 1,
            "name": self.name,
            "description": description,
            "task": {
                "horizon": _q(horizon, 3),
                "workspace": self.workspace,
                "start": {"center": _qv(self.start), "radius": _q(self.r_s)},
                "target": {"center": _qv(self.target), "radius": _q(self.r_t)},
                "min_radius": _q(self.r_d),
                "obstacles": obstacles,
            },
            "system": {"plant": self.plant},
        }
        if lipschitz_center is not None:
            spec["tube"] = {"lipschitz": {"center": _q(lipschitz_center, 4)}}
        return spec

    def narrowed(
        self, description: str, obstacles: list[dict], horizon: float, what: str, width: float
    ) -> tuple[dict[str, Any], str, float]:
        """The sealed twin (spec, reason, opening) whose only opening, ``what``, is ``width``
        wide."""
        spec = self.spec(description, obstacles, horizon)
        return spec, _narrow_reason(what, width, self.r_d), width


def _common(rng: np.random.Generator) -> tuple[float, float, float]:
    """r_d (0.1 mostly, else 0.05-0.15), start and target radii (0.2-0.4)."""
    r_d = 0.1 if rng.random() < 0.6 else _q(rng.uniform(0.05, 0.15), 3)
    return r_d, _q(rng.uniform(0.2, 0.4), 2), _q(rng.uniform(0.2, 0.4), 2)


def _opening(rng: np.random.Generator, r_d: float, extra: tuple[float, float]) -> float:
    """A passable opening: 2 (r_d + DESIGN) plus a little rounding slack plus ``extra``."""
    return _q(2.0 * (r_d + DESIGN) + 0.004 + rng.uniform(*extra), 3)


def _narrow(rng: np.random.Generator, r_d: float) -> float:
    """A sealing opening: 1.2-1.9 r_d, rounded down (never above NARROW r_d)."""
    return _floor(rng.uniform(1.2, NARROW) * r_d, 4)


def _plant2(rng: np.random.Generator) -> str:
    return "omnidirectional_robot" if rng.random() < 0.4 else "single_integrator"


def _narrow_reason(what: str, width: float, r_d: float) -> str:
    return (
        f"{what} is the only opening and is {width:.4g} m wide <= {NARROW} r_d = "
        f"{NARROW * r_d:.4g} m: no ball of radius r_d = {r_d:g} m passes"
    )


def _bays(
    rng: np.random.Generator, th: Sequence[float], r_s: float, r_t: float, span: tuple[float, float]
) -> tuple[list[float], list[float], float, list[float]]:
    """Bays between walls of thicknesses ``th``, left to right: the bays' widths (drawn from
    ``span``; the first and last hold the start and target balls), the walls' left faces, the
    total width and the bays' mid-lines."""
    k = len(th)
    c = [_q(rng.uniform(*span), 3) for _ in range(k + 1)]
    c[0] = max(c[0], _q(2 * (r_s + 0.15), 3))
    c[k] = max(c[k], _q(2 * (r_t + 0.15), 3))
    xs, width = [], 0.0
    for i in range(k):
        width += c[i]
        xs.append(_q(width))
        width += th[i]
    width = _q(width + c[k])
    mids = [xs[i] - c[i] / 2 for i in range(k)] + [width - c[k] / 2]
    return c, xs, width, mids


def _spaced(rng: np.random.Generator, bounds: Iterable[tuple[Any, Any]]) -> list:
    """One point (a number, or a list where lo and hi are arrays) per (lo, hi): uniform in
    [lo, hi] and rounded to mm, drawn again (100 tries) until it is 1 m from the one before."""
    out: list = []
    for lo, hi in bounds:
        for _ in range(100):
            p = rng.uniform(lo, hi)
            p = _qv(p, 3) if np.ndim(p) else _q(p, 3)
            if not out or np.linalg.norm(np.subtract(p, out[-1])) >= 1.0:
                break
        out.append(p)
    return out


def _through_walls(
    start: list[float],
    target: list[float],
    mids: Sequence[float],
    bays: Sequence[float],
    holes: Sequence[Sequence[float]],
    halves: Sequence[float],
) -> tuple[list[list[float]], list[float]]:
    """Vertices and passage half-widths of the polyline that crosses each bay (at its mid-line
    ``mids``, half-width bays/2) to the next wall's opening (cross coordinates ``holes``,
    half-width ``halves``) and goes straight through it, from the start to the target."""
    k = len(holes)
    verts, halfw = [start, [mids[0], *holes[0]]], [bays[0] / 2]
    for i in range(k):
        verts.append([mids[i + 1], *holes[i]])
        halfw.append(halves[i])
        verts.append([mids[i + 1], *(holes[i + 1] if i + 1 < k else target[1:])])
        halfw.append(bays[i + 1] / 2)
    verts[-1] = target
    return verts, halfw


# ----------------------------------------------------------------------------------------
# Lower bound on path length through ordered cross sections (deadline-infeasible tasks)
def path_lower_bound(
    start: np.ndarray, target: np.ndarray, sections: Sequence[tuple[np.ndarray, np.ndarray]]
) -> float:
    """Length lower bound of any path start -> target that crosses the segments ``sections``
    (each (a, b)) in this order: the shortest polyline through sampled points (dynamic
    programming) minus the sampling error (sum of the sample spacings)."""
    prev = np.asarray(start, float)[None]
    dist = np.zeros(1)
    err = 0.0
    for a, b in sections:
        a, b = np.asarray(a, float), np.asarray(b, float)
        k = 257
        pts = a + np.linspace(0.0, 1.0, k)[:, None] * (b - a)
        step = float(np.linalg.norm(b - a)) / (k - 1)
        err += step
        d = np.linalg.norm(pts[:, None, :] - prev[None, :, :], axis=2) + dist[None, :]
        dist, prev = d.min(axis=1), pts
    total = float((np.linalg.norm(prev - np.asarray(target, float), axis=1) + dist).min())
    return total - err


# ----------------------------------------------------------------------------------------
# Families
def _wall_draft(
    frame: _Frame,
    variant: str,
    desc: str,
    u: float,
    route: tuple[Sequence[float], Sequence[float], Sequence[Sequence[float]], Sequence[float]],
    walls_for: Callable[[Any], list[dict]],
    openings: Any,
    seal: tuple[Any, str, str, float],
) -> _Draft:
    """The draft of a row of walls, each with one opening. ``route`` (the bays' mid-lines and
    widths, the openings' cross coordinates and half-widths) gives the witness, paced at
    ``u``; the spec's walls are ``walls_for(openings)``; ``seal`` (the openings with one narrowed,
    its name in the description and in the reason, its width) gives the sealed twin."""
    mids, bays, holes, halves = route
    r_s, r_t = frame.r_s, frame.r_t
    verts, halfw = _through_walls(frame.start, frame.target, mids, bays, holes, halves)
    r_w = min(r_s, r_t, min(halves) - DESIGN)
    horizon, witness = _simple_witness(_filleted(verts, halfw), r_s, r_t, r_w, u)
    narrowed, label, what, width = seal
    sealed_desc = desc + f" ({label} narrowed to {width} m)"
    sealed = frame.narrowed(sealed_desc, walls_for(narrowed), horizon, what, width)
    spec = frame.spec(desc, walls_for(openings), horizon)
    return _Draft(spec, witness, 2 * min(halves), variant, sealed)


def _row_draft(
    frame: _Frame,
    variant: str,
    desc: str,
    u: float,
    bays: tuple[Sequence[float], Sequence[float]],
    walls_for: Callable[[list[float]], list[dict]],
    y: list[float],
    w: list[float],
    seal: tuple[int, float, str, str],
) -> _Draft:
    """:func:`_wall_draft` of a 2-D row whose wall i has its opening at height y[i], w[i] wide;
    ``seal`` is (the wall narrowed, its width then, its name in the description and in the
    reason)."""
    j, width, label, what = seal
    narrowed = [width if i == j else v for i, v in enumerate(w)]
    route = (*bays, [[v] for v in y], [v / 2 for v in w])
    return _wall_draft(frame, variant, desc, u, route, walls_for, w, (narrowed, label, what, width))


def _build_maze(rng: np.random.Generator, variant: str, walls: int | None = None) -> _Draft:
    r_d, r_s, r_t = _common(rng)
    k = int(walls) if walls else int(rng.integers(3, 6))
    height = _q(rng.uniform(3.5, 5.5) if k >= 5 else rng.uniform(4.0, 6.5), 2)
    th = [_q(rng.uniform(0.1, 0.3), 3)] * k
    c, xs, width, mids = _bays(rng, th, r_s, r_t, (0.8, 1.3))
    w = [_opening(rng, r_d, (0.0, 0.35)) for _ in range(k)]
    top0 = bool(rng.random() < 0.5)
    top = [top0 if i % 2 == 0 else not top0 for i in range(k)]
    y = [height - w[i] / 2 if top[i] else w[i] / 2 for i in range(k)]
    ys = r_s + 0.15 + rng.uniform(0.0, 0.4)
    yt = r_t + 0.15 + rng.uniform(0.0, 0.4)
    start = _qv([mids[0], ys if top[0] else height - ys])
    target = _qv([mids[k], yt if top[k - 1] else height - yt])
    u, plant = rng.uniform(0.55, 0.9), _plant2(rng)
    j_seal, w_seal = int(rng.integers(k)), _narrow(rng, r_d)

    def walls_for(widths: list[float]) -> list[dict]:
        out = []
        for i in range(k):
            if top[i]:
                out.append(_box(f"wall-{i + 1}", [xs[i], 0.0], [xs[i] + th[i], height - widths[i]]))
            else:
                out.append(_box(f"wall-{i + 1}", [xs[i], widths[i]], [xs[i] + th[i], height]))
        return out

    frame = _Frame("maze", _box_ws([0, 0], [width, height]), start, r_s, target, r_t, r_d, plant)
    desc = f"serpentine maze: {k} walls with alternating open ends, openings {w} m"
    seal = (j_seal, w_seal, f"wall-{j_seal + 1}", f"the open end of wall-{j_seal + 1}")
    return _row_draft(frame, variant, desc, u, (mids, c), walls_for, y, w, seal)


def _build_tunnel(rng: np.random.Generator, variant: str, walls: int | None = None) -> _Draft:
    r_d, r_s, r_t = _common(rng)
    k = int(walls) if walls else int(rng.integers(3, 5))
    height = _q(rng.uniform(4.0, 6.5), 2)
    th = [_q(rng.uniform(0.4, 1.4), 3) for _ in range(k)]
    c, xs, width, mids = _bays(rng, th, r_s, r_t, (0.8, 1.3))
    w = [_opening(rng, r_d, (0.0, 0.3)) for _ in range(k)]
    y = _spaced(rng, [(w[i] / 2 + 0.45, height - w[i] / 2 - 0.45) for i in range(k)])
    desc = f"{k} walls pierced by tunnels (lengths {th} m) of widths {w} m at heights {y} m"

    def far(y0: float, r: float) -> float:
        lo, hi = r + 0.15, height - r - 0.15
        cand = rng.uniform(lo, hi)
        return cand if abs(cand - y0) >= 1.0 else (lo if y0 - lo > hi - y0 else hi)

    start = _qv([mids[0], far(y[0], r_s)])
    target = _qv([mids[k], far(y[-1], r_t)])
    u, plant = rng.uniform(0.55, 0.9), _plant2(rng)
    j_seal, w_seal = int(rng.integers(k)), _narrow(rng, r_d)

    def walls_for(widths: list[float]) -> list[dict]:
        out = []
        for i in range(k):
            x0, x1 = xs[i], xs[i] + th[i]
            out.append(_box(f"wall-{i + 1}-low", [x0, 0.0], [x1, y[i] - widths[i] / 2]))
            out.append(_box(f"wall-{i + 1}-high", [x0, y[i] + widths[i] / 2], [x1, height]))
        return out

    frame = _Frame("tunnel", _box_ws([0, 0], [width, height]), start, r_s, target, r_t, r_d, plant)
    seal = (j_seal, w_seal, f"tunnel {j_seal + 1}", f"the tunnel of wall-{j_seal + 1}")
    return _row_draft(frame, variant, desc, u, (mids, c), walls_for, y, w, seal)


def _build_window3d(rng: np.random.Generator, variant: str, walls: int | None = None) -> _Draft:
    r_d, r_s, r_t = _common(rng)
    k = int(walls) if walls else int(rng.integers(2, 4))
    depth, height = _q(rng.uniform(3.0, 5.0), 2), _q(rng.uniform(3.0, 5.0), 2)
    th = [_q(rng.uniform(0.1, 0.35), 3) for _ in range(k)]
    c, xs, width, mids = _bays(rng, th, r_s, r_t, (0.9, 1.4))
    size = [[_opening(rng, r_d, (0.0, 0.4)), _opening(rng, r_d, (0.0, 0.4))] for _ in range(k)]
    lows = [np.array([0.35 + sy / 2, 0.35 + sz / 2]) for sy, sz in size]
    ctr = _spaced(rng, [(lo, np.array([depth, height]) - lo) for lo in lows])

    def far(p0: list[float], r: float) -> list[float]:
        lo, hi = np.array([r + 0.15] * 2), np.array([depth - r - 0.15, height - r - 0.15])
        best = None
        for _ in range(50):
            cand = rng.uniform(lo, hi)
            if np.linalg.norm(cand - p0) >= 1.2:
                return list(cand)
            if best is None or np.linalg.norm(cand - p0) > np.linalg.norm(best - p0):
                best = cand
        return list(best)

    start = _qv([mids[0], *far(ctr[0], r_s)])
    target = _qv([mids[k], *far(ctr[-1], r_t)])
    u = rng.uniform(0.55, 0.9)
    j_seal, w_seal, axis_seal = int(rng.integers(k)), _narrow(rng, r_d), int(rng.integers(2))

    def walls_for(sizes: list[list[float]]) -> list[dict]:
        out = []
        for i in range(k):
            x0, x1 = xs[i], xs[i] + th[i]
            (wy, wz), (sy, sz) = ctr[i], sizes[i]
            y0, y1, z0, z1 = wy - sy / 2, wy + sy / 2, wz - sz / 2, wz + sz / 2
            out += [
                _box(f"wall-{i + 1}-a", [x0, 0.0, 0.0], [x1, y0, height]),
                _box(f"wall-{i + 1}-b", [x0, y1, 0.0], [x1, depth, height]),
                _box(f"wall-{i + 1}-c", [x0, y0, 0.0], [x1, y1, z0]),
                _box(f"wall-{i + 1}-d", [x0, y0, z1], [x1, y1, height]),
            ]
        return out

    ws = _box_ws([0, 0, 0], [width, depth, height])
    frame = _Frame("window3d", ws, start, r_s, target, r_t, r_d, "single_integrator")
    desc = f"3-D: {k} walls with rectangular windows {size} m centred at {ctr}"
    sealed_sizes = [list(s) for s in size]
    sealed_sizes[j_seal][axis_seal] = w_seal
    seal = (sealed_sizes, f"window {j_seal + 1}", f"the window of wall-{j_seal + 1}", w_seal)
    route = (mids, c, ctr, [min(s) / 2 for s in size])
    return _wall_draft(frame, variant, desc, u, route, walls_for, size, seal)


def _door_motion(t_o: float, t_cl: float, slide: float, lift: float, axis: int = 1) -> dict:
    zero, up = [0.0, 0.0], [0.0, 0.0]
    up[axis] = _q(lift)
    return {
        "waypoints": {
            "times": _qv([t_o - slide, t_o, t_cl, t_cl + slide]),
            "offsets": [zero, up, up, zero],
        }
    }


def _build_door(rng: np.random.Generator, variant: str, sealed_variant: str | None) -> _Draft:
    r_d, r_s, r_t = _common(rng)
    double = variant == "double"
    width = _q(rng.uniform(8.0, 11.0) if double else rng.uniform(6.0, 10.0), 2)
    height = _q(rng.uniform(4.0, 6.5), 2)
    nd = 2 if double else 1
    fracs = [rng.uniform(0.3, 0.4), rng.uniform(0.6, 0.7)] if double else [rng.uniform(0.45, 0.6)]
    xs = [_q(f * width, 3) for f in fracs]
    th = [_q(rng.uniform(0.15, 0.35), 3) for _ in range(nd)]
    w = [_opening(rng, r_d, (0.05, 0.4)) for _ in range(nd)]
    yg: list[float] = []
    for i in range(nd):
        lo, hi = 0.8 + w[i] / 2, height - 1.5 * w[i] - 0.3
        for _ in range(100):
            y = _q(rng.uniform(lo, hi), 3)
            if not yg or abs(y - yg[-1]) >= 1.0:
                break
        yg.append(y)
    r_w = min(r_s, r_t, min(w) / 2 - DESIGN)
    e = r_w + DESIGN + 0.08
    start = _qv(
        [
            rng.uniform(r_s + 0.3, max(r_s + 0.35, 0.3 * xs[0])),
            rng.uniform(r_s + 0.3, height - r_s - 0.3),
        ]
    )
    x_last = xs[-1] + th[-1]
    target = _qv(
        [
            rng.uniform(x_last + 0.7 * (width - x_last), width - r_t - 0.3),
            rng.uniform(r_t + 0.3, height - r_t - 0.3),
        ]
    )
    verts = [start]
    for i in range(nd):
        verts += [[xs[i] - e, yg[i]], [xs[i] + th[i] + e, yg[i]]]
    verts.append(target)
    path = _Path(verts, [0.0] * len(verts))
    vs = path.vertex_s
    v_run = rng.uniform(0.5, 0.8) * MAX_SPEED
    if variant == "early":
        v_run = rng.uniform(0.75, 0.9) * MAX_SPEED
    v_cross = rng.uniform(2.2, 2.7)
    ta = radius_time(r_s, r_w)
    tb = radius_time(r_w, r_t)
    legs = [stretch_time(vs[2 * i + 1] - (vs[2 * i - 1] if i else 0.0), v_run) for i in range(nd)]
    tx = [stretch_time(vs[2 * i + 2] - vs[2 * i + 1], v_cross) for i in range(nd)]
    post = stretch_time(path.length - vs[2 * nd], v_run)
    waits = [rng.uniform(0.3, 2.0), rng.uniform(0.5, 3.0)]
    ratio = rng.uniform(0.55, 0.75)
    pins: list[tuple[float, int]] = []
    crossings: list[tuple[float, float]] = []
    t = ta
    for i in range(nd):
        arrive = t + legs[i]
        if variant == "late":
            rest = tx[i] + post + tb
            t_a = max(arrive + 0.3, ratio * rest / (1.0 - ratio))
        elif variant == "early":
            t_a = arrive
        else:
            t_a = arrive + waits[i]
        if t_a > arrive + 1e-9:
            pins.append((arrive, 2 * i + 1))
        pins += [(t_a, 2 * i + 1), (t_a + tx[i], 2 * i + 2)]
        crossings.append((t_a, t_a + tx[i]))
        t = t_a + tx[i]
    horizon = t + post + tb
    if variant == "early":
        horizon = max(horizon, rng.uniform(8.0, 14.0))
    horizon = math.ceil(horizon * 2.0) / 2.0
    witness = _witness(path, r_s, r_t, r_w, horizon, pins)
    open_extra = [rng.uniform(0.35, 0.6) for _ in range(nd)]
    slide = [_q(rng.uniform(0.3, 0.6), 3) for _ in range(nd)]

    def obstacles(times: list[tuple[float, float]] | None, motions: list[dict] | None = None):
        out = []
        for i in range(nd):
            x0, x1 = xs[i], xs[i] + th[i]
            lo, hi = yg[i] - w[i] / 2, yg[i] + w[i] / 2
            out.append(_box(f"wall-{i + 1}-low", [x0, 0.0], [x1, lo]))
            out.append(_box(f"wall-{i + 1}-high", [x0, hi], [x1, height]))
            m = motions[i] if motions else _door_motion(*times[i], slide[i], w[i] + 0.04)
            out.append(_box(f"door-{i + 1}", [x0, lo - 0.02], [x1, hi + 0.02], m))
        return out

    windows = []
    for i, (a, b) in enumerate(crossings):
        mid, span = (a + b) / 2, (b - a) + open_extra[i]
        windows.append((_q(mid - span / 2), _q(mid + span / 2)))
    frame = _Frame(
        "door", _box_ws([0, 0], [width, height]), start, r_s, target, r_t, r_d, _plant2(rng)
    )
    desc = (
        f"timed doors ({variant}): door(s) fully open during {windows} s, sliding "
        f"{slide} s; doorway widths {w} m"
    )
    spec = frame.spec(desc, obstacles(windows), horizon)
    info = {"open": windows, "crossings": [(_q(a), _q(b)) for a, b in crossings]}
    sealed = None
    if sealed_variant and not double:
        gap_x = xs[0] - start[0]
        if sealed_variant == "late":
            t_o = _q(horizon + slide[0] + rng.uniform(0.5, 2.0), 3)
            t_cl = _q(t_o + windows[0][1] - windows[0][0], 3)
            late = desc.split(":")[0] + f": door-1 opens at {t_o} s, after t_c"
            s_spec = frame.spec(late, obstacles([(t_o, t_cl)]), horizon)
            reason = (
                f"door-1 starts to open at t = {t_o - slide[0]:.4g} s, after the deadline "
                f"t_c = {horizon:g} s; wall-1 with the door is sealed until then"
            )
        elif sealed_variant == "early":
            t_end = windows[0][1] + slide[0]
            l_c = _floor(gap_x / (rng.uniform(1.3, 1.8) * t_end), 3)
            s_spec = frame.spec(desc, obstacles(windows), horizon, lipschitz_center=l_c)
            reason = (
                f"door-1 is open only during ({windows[0][0] - slide[0]:.4g}, {t_end:.4g}) s, but "
                f"the center starts {gap_x:.4g} m from wall-1 and at L_c = {l_c:g} m/s reaches it "
                f"no earlier than {gap_x / l_c:.4g} s"
            )
        else:  # brief: a triangular opening leaving >= 2 r_d for D s < wall thickness / L_c
            lift = w[0] + 0.04
            sl = _q(rng.uniform(0.15, 0.3), 3)
            need = 2 * r_d + 0.02  # free width = lift - 0.02 (the door overlaps the wall)
            dur = 2 * sl * (1 - need / lift)
            l_c = _floor(th[0] / (rng.uniform(1.3, 1.8) * dur), 3)
            straight = float(np.linalg.norm(np.subtract(target, start)))
            t_o = _q(max(windows[0][0], 1.5 * gap_x / l_c + 0.5), 3)
            hz = math.ceil(max(horizon, t_o + 1.5 * straight / l_c + 1.0) * 2.0) / 2.0
            offsets = [[0.0, 0.0], [0.0, _q(lift)], [0.0, 0.0]]
            motion = {"waypoints": {"times": _qv([t_o - sl, t_o, t_o + sl]), "offsets": offsets}}
            brief = f"timed door (brief): door-1 opens for an instant at {t_o} s"
            s_spec = frame.spec(brief, obstacles(None, [motion]), hz, lipschitz_center=l_c)
            reason = (
                f"door-1 leaves a gap >= 2 r_d only for {dur:.4g} s (around t = {t_o:g} s), but "
                f"crossing the {th[0]:g} m thick wall at L_c = {l_c:g} m/s takes "
                f">= {th[0] / l_c:.4g} s"
            )
        sealed = (s_spec, reason, w[0])
    return _Draft(spec, witness, min(w), variant, sealed, info)


def _ring_sections(
    ctr: np.ndarray, a: list[float], th: float, gaps: list[tuple[float, float]], outward: bool
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Cross sections of the square spiral, in the order a path from the inside crosses them:
    gap k (the east side of ring k), then corridor k's NE, NW, SW, SE corner diagonals."""
    out = []
    for k, (yk, gk) in enumerate(gaps):
        x = ctr[0] + a[k]
        out.append((np.array([x, yk - gk / 2]), np.array([x, yk + gk / 2])))
        if k + 1 < len(gaps):
            for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1)):
                d = np.array([sx, sy], float)
                out.append((ctr + (a[k] + th / 2) * d, ctr + (a[k + 1] - th / 2) * d))
    return out if outward else [(b, a_) for a_, b in reversed(out)]


def _build_detour(rng: np.random.Generator, variant: str) -> _Draft:
    r_d, r_s, r_t = _common(rng)
    horizon = float(rng.integers(12, 21) * 10)
    plant = _plant2(rng)
    f_deadline = rng.uniform(0.55, 0.8)
    if variant == "uturn":
        width, height = _q(rng.uniform(10.0, 12.0), 2), _q(rng.uniform(5.0, 8.0), 2)
        th = _q(rng.uniform(0.15, 0.3), 3)
        g = _opening(rng, r_d, (0.1, 0.5))
        yw = _q(height / 2 + rng.uniform(-0.5, 0.5), 3)
        lo_mid, hi_mid = (yw - th / 2) / 2, (yw + th / 2 + height) / 2
        start = _qv([rng.uniform(r_s + 0.4, 2.0), lo_mid])
        target = _qv([rng.uniform(r_t + 0.4, 2.0), hi_mid])
        if rng.random() < 0.5:
            start, target, r_s, r_t = target, start, r_t, r_s
        verts = [start, [width - g / 2, start[1]], [width - g / 2, target[1]], target]
        halfw = [min(yw - th / 2, height - yw - th / 2) / 2, g / 2, g / 2]
        halfw[0] = min(halfw[0], start[1] if start[1] < yw else height - start[1])
        obstacles = [_box("wall-1", [0.0, yw - th / 2], [width - g, yw + th / 2])]
        ws = _box_ws([0, 0], [width, height])
        opening = g
        sections = [
            (np.array([width - g, yw - th / 2]), np.array([width, yw - th / 2])),
            (np.array([width - g, yw + th / 2]), np.array([width, yw + th / 2])),
        ]
        if start[1] > yw:
            sections.reverse()
        desc = f"long wall with a {g} m gap at its far end: a U-turn around it"
        r_w = min(r_s, r_t, g / 2 - DESIGN)
    else:
        rings = int(rng.integers(3, 5))
        th = _q(rng.uniform(0.1, 0.2), 3)
        cw = _q(rng.uniform(0.8, 1.2), 3)
        p = cw + th
        a0 = _q(rng.uniform(1.0, 1.3), 3)
        c_out = _q(rng.uniform(1.0, 1.4), 3)
        a = [a0 + k * p for k in range(rings)]
        side = _q(2 * (a[-1] + th / 2 + c_out), 2)
        ctr = np.array([side / 2, side / 2])
        gw = [_opening(rng, r_d, (0.05, 0.35)) for _ in range(rings)]
        y = [ctr[1] + rng.uniform(-0.3, 0.3) * a0]
        for k in range(1, rings):
            y.append(y[-1] - (gw[k - 1] / 2 + gw[k] / 2 + th + 0.3 + rng.uniform(0.0, 0.3)))
        y = [_q(v, 3) for v in y]
        obstacles = []
        for k in range(rings):
            lo, hi = ctr - a[k] - th / 2, ctr + a[k] + th / 2
            x0, x1 = ctr[0] + a[k] - th / 2, ctr[0] + a[k] + th / 2
            obstacles += [
                _box(f"ring-{k + 1}-n", [lo[0], hi[1] - th], hi),
                _box(f"ring-{k + 1}-s", lo, [hi[0], lo[1] + th]),
                _box(f"ring-{k + 1}-w", lo, [lo[0] + th, hi[1]]),
                _box(f"ring-{k + 1}-e1", [x0, lo[1]], [x1, y[k] - gw[k] / 2]),
                _box(f"ring-{k + 1}-e2", [x0, y[k] + gw[k] / 2], [x1, hi[1]]),
            ]
            if k + 1 < rings:
                yb = (y[k] + y[k + 1]) / 2
                obstacles.append(
                    _box(
                        f"barrier-{k + 1}",
                        [ctr[0] + a[k], yb - th / 2],
                        [ctr[0] + a[k + 1], yb + th / 2],
                    )
                )
        start = _qv([ctr[0] + rng.uniform(-0.2, 0.2) * a0, y[0]])
        m = [a[k] + p / 2 for k in range(rings - 1)] + [a[-1] + th / 2 + c_out / 2]
        verts: list[list[float]] = [start]
        halfw = []
        for k in range(rings):
            ek = ctr[0] + m[k]
            verts.append([ek, y[k]])
            halfw.append(gw[k] / 2)
            if k + 1 < rings:
                verts += [
                    [ek, ctr[1] + m[k]],
                    [ctr[0] - m[k], ctr[1] + m[k]],
                    [ctr[0] - m[k], ctr[1] - m[k]],
                    [ek, ctr[1] - m[k]],
                    [ek, y[k + 1]],
                ]
                halfw += [cw / 2] * 5
        tx = ctr[0] + rng.uniform(-0.6, 0.3) * m[-1]
        target = _qv([tx, ctr[1] + m[-1]])
        verts += [[ctr[0] + m[-1], ctr[1] + m[-1]], target]
        halfw += [c_out / 2, c_out / 2]
        halfw[0] = min(gw[0] / 2, a0 - th / 2 - 0.2 * a0)
        outward = bool(rng.random() < 0.5)
        if not outward:
            verts, halfw = verts[::-1], halfw[::-1]
            start, target, r_s, r_t = verts[0], verts[-1], r_t, r_s
        sections = _ring_sections(ctr, a, th, list(zip(y, gw, strict=True)), outward)
        ws = _box_ws([0, 0], [side, side])
        opening = min(min(gw), cw)
        desc = f"square spiral: {rings} nested rings with one gap each and a barrier per corridor"
        r_w = min(r_s, r_t, min(gw) / 2 - DESIGN)
    path = _filleted(verts, halfw)
    witness = _witness(path, r_s, r_t, r_w, horizon)
    frame = _Frame("detour", ws, start, r_s, target, r_t, r_d, plant)
    spec = frame.spec(desc, obstacles, horizon)
    lb = path_lower_bound(np.asarray(start), np.asarray(target), sections)
    l_c = _floor(f_deadline * lb / horizon, 4)
    deadline = desc + f"; tube.lipschitz.center = {l_c} m/s"
    sealed = frame.spec(deadline, obstacles, horizon, lipschitz_center=l_c)
    reason = (
        f"every path from S to T is >= {lb:.4g} m long (shortest polyline through the "
        f"{len(sections)} cross sections it must cross in order), but at L_c = {l_c:g} m/s "
        f"the center covers at most {l_c * horizon:.4g} m in t_c = {horizon:g} s"
    )
    info = {"path_lower_bound": lb, "witness_length": path.length}
    return _Draft(spec, witness, opening, variant, (sealed, reason, opening), info)


def _build_ring(rng: np.random.Generator, variant: str) -> _Draft:
    r_d, r_s, r_t = _common(rng)
    plant = _plant2(rng)
    o = np.array(_qv(rng.uniform(-1.0, 1.0, 2), 3))
    phi0 = rng.uniform(0.0, 2 * math.pi)
    u = rng.uniform(0.55, 0.9)
    seal_w = _narrow(rng, r_d)

    def unit(a: float) -> np.ndarray:
        return np.array([math.cos(a), math.sin(a)])

    if variant == "ring":
        radius = _q(rng.uniform(3.5, 6.0), 2)
        b = _q(rng.uniform(0.2, 0.4), 3)
        q_lo = max(0.4 * radius, b + r_s + 0.6)
        q_hi = min(0.55 * radius, radius - b - 2 * (r_t + 0.2))
        q = _q(rng.uniform(q_lo, max(q_lo, q_hi)), 3)
        w = _opening(rng, r_d, (0.0, 0.3))
        t_ang = phi0 + math.pi + rng.uniform(-0.3, 0.3)
        s_ang = t_ang + rng.uniform(-0.5, 0.5)
        rho_s = rng.uniform(0.0, max(0.0, q - b - r_s - 0.25))

        def balls(width: float) -> list[dict]:
            beta = math.asin((2 * b + width) / (2 * q))
            step = 2 * math.asin(0.75 * b / q)
            n = math.ceil((2 * math.pi - 2 * beta) / step)
            dth = (2 * math.pi - 2 * beta) / n
            return [
                _ball(f"ring-{j + 1}", o + q * unit(phi0 + beta + j * dth), b) for j in range(n + 1)
            ]

        q_mid = (q + b + radius) / 2
        ann = (radius - q - b) / 2
        r_w = min(r_s, r_t, w / 2 - DESIGN)
        start = _qv(o + rho_s * unit(s_ang))
        p_in = o + (q - b - r_w - DESIGN - 0.15) * unit(phi0)
        d = (t_ang - phi0 + math.pi) % (2 * math.pi) - math.pi
        steps = max(2, math.ceil(abs(d) / math.radians(10)))
        arc = [o + q_mid * unit(phi0 + d * j / steps) for j in range(steps + 1)]
        target = _qv(arc[-1])
        verts = [start, p_in, *arc[:-1], target]
        halfw = [q - b, w / 2] + [ann] * steps
        fil = _fillets(halfw, (), len(verts))
        fil[2] = min(w / 2, max(0.05, ann - r_w - DESIGN - 0.05))
        for j in range(3, len(verts) - 1):
            fil[j] = math.inf
        obstacles = balls(w)
        ws = {"ball": {"center": _qv(o), "radius": radius}}
        desc = f"ring of {len(obstacles)} balls (radius {b} m) with one {w} m gap on the far side"
        seal = (desc.replace(f"{w} m gap", f"{seal_w} m gap"), balls(seal_w))
        opening = w
    else:  # Archimedean spiral of balls
        b = _q(rng.uniform(0.15, 0.3), 3)
        cw = _opening(rng, r_d, (0.1, 0.4))
        p = cw + 2 * b
        k = p / (2 * math.pi)
        r0 = r_s + b + rng.uniform(0.3, 0.6)
        turns = rng.uniform(1.25, 2.0)
        big = 2 * math.pi * turns
        c_out = max(rng.uniform(1.0, 1.4), 2 * (r_t + 0.2) - p / 2 + 0.05)
        radius = _q(r0 + k * big + b + c_out, 2)
        th = np.linspace(0.0, big, 20001)
        ds = np.sqrt((r0 + k * th) ** 2 + k**2)
        s = np.concatenate([[0.0], np.cumsum((ds[1:] + ds[:-1]) / 2 * np.diff(th))])
        n = math.ceil(s[-1] / (1.4 * b))
        th_b = np.interp(np.linspace(0.0, s[-1], n + 1), s, th)
        obstacles = [
            _ball(f"spiral-{j + 1}", o + (r0 + k * a) * unit(phi0 + a), b)
            for j, a in enumerate(th_b)
        ]

        def centre(a: float) -> np.ndarray:
            return o + (r0 + k * a + p / 2) * unit(phi0 + a)

        end = big - math.pi
        steps = math.ceil((end + math.pi) / math.radians(8))
        spiral = [centre(-math.pi + (end + math.pi) * j / steps) for j in range(steps + 1)]
        r_end = r0 + k * end
        t_rad = r_end + b + (k * math.pi + c_out) / 2
        start = _qv(o)
        target = _qv(o + t_rad * unit(phi0 + end))
        verts = [start, *spiral, target]
        halfw = [cw / 2] * (len(verts) - 1)
        fil = _fillets(halfw, (), len(verts))
        for j in range(2, len(verts) - 2):
            fil[j] = math.inf
        r_w = min(r_s, r_t, cw / 2 - DESIGN - 0.015)
        ws = {"ball": {"center": _qv(o), "radius": radius}}
        desc = f"Archimedean spiral of {len(obstacles)} balls, {turns:.2f} turns, corridor {cw} m"
        seal, opening = None, cw
    horizon, witness = _simple_witness(_Path(verts, fil), r_s, r_t, r_w, u)
    frame = _Frame("ring", ws, start, r_s, target, r_t, r_d, plant)
    sealed = None
    if seal is not None:
        sealed = frame.narrowed(*seal, horizon, "the gap between ring balls", seal_w)
    return _Draft(frame.spec(desc, obstacles, horizon), witness, opening, variant, sealed)


def _build_moving_gap(rng: np.random.Generator, variant: str) -> _Draft:
    r_d, r_s, r_t = _common(rng)
    width, height = _q(rng.uniform(6.0, 9.0), 2), _q(rng.uniform(4.5, 7.0), 2)
    x0 = _q(rng.uniform(0.4, 0.6) * width, 3)
    th = _q(rng.uniform(0.2, 0.5), 3)
    w = _opening(rng, r_d, (0.05, 0.35))
    nb = int(rng.integers(3, 7))
    r_w = min(r_s, r_t, w / 2 - DESIGN)
    e = r_w + DESIGN + 0.1
    start = _qv([rng.uniform(r_s + 0.3, 0.35 * x0), rng.uniform(r_s + 0.3, height - r_s - 0.3)])
    xt = x0 + th
    target = _qv(
        [
            rng.uniform(xt + 0.65 * (width - xt), width - r_t - 0.3),
            rng.uniform(r_t + 0.3, height - r_t - 0.3),
        ]
    )
    v_run = rng.uniform(0.5, 0.8) * MAX_SPEED
    v_cross = rng.uniform(1.4, 1.8)
    blend = rng.uniform(0.8, 1.2)
    wait = rng.uniform(0.0, 2.0)
    ta, tb = radius_time(r_s, r_w), radius_time(r_w, r_t)
    far_y = max(start[1], height - start[1])
    d1 = stretch_time(math.hypot(x0 - e - start[0], far_y), v_run)
    t_arr = ta + d1
    t_a = t_arr + blend + wait
    lx = th + 2 * e
    # the crossing's length grows with the gap's drift; time it for the x part only
    tau = stretch_time(lx, v_cross)
    t_b = t_a + tau
    if variant == "oscillate":
        amp = _q(rng.uniform(0.4, max(0.45, min(1.3, (height - 2.4 - w) / 2))), 3)
        period = _q(rng.uniform(max(3.0, 2 * math.pi * amp / 1.1), 8.0), 3)
        phase = _q(rng.uniform(0.0, 2 * math.pi), 4)
        y0 = _q(rng.uniform(1.1 + amp + w / 2, height - 1.1 - amp - w / 2), 3)
        motion = {"oscillate": {"axis": 1, "amplitude": amp, "period": period, "phase": phase}}
    else:
        vel = _q(rng.choice([-1, 1]) * rng.uniform(0.1, 0.45), 4)
        y_mid = rng.uniform(1.8, height - 1.8)
        y0 = _q(y_mid - vel * (t_a + t_b) / 2, 3)
        motion = {"linear": {"velocity": [0.0, vel]}}
    y_gap = y0 + motion_offset(motion, np.array([t_a, t_b]), 2)[:, 1]
    a_pt, b_pt = [x0 - e, y_gap[0]], [x0 + th + e, y_gap[1]]
    verts = [start, a_pt, b_pt, target]
    path = _Path(verts, [0.0] * 4)
    post = stretch_time(path.length - path.vertex_s[2], v_run)
    horizon = math.ceil((t_b + blend + post + tb) * 2.0) / 2.0
    pins = [(t_arr, 1), (t_a, 1), (t_b, 2), (t_b + blend, 2)]
    shift = _Shift(motion, 2, t_a, t_b, blend)
    witness = _witness(path, r_s, r_t, r_w, horizon, pins, [shift])
    # the wall covers [0, height] at every time in [0, horizon]
    offs = motion_offset(motion, np.linspace(0.0, horizon, 4001), 2)[:, 1]
    lo_end, hi_end = -offs.max() - 0.3, height - offs.min() + 0.3
    cuts_lo = np.linspace(lo_end, y0 - w / 2, max(1, nb // 2) + 1)
    cuts_hi = np.linspace(y0 + w / 2, hi_end, max(1, nb - nb // 2) + 1)
    obstacles = []
    for part, cuts in (("low", cuts_lo), ("high", cuts_hi)):
        for j in range(len(cuts) - 1):
            obstacles.append(
                _box(f"wall-{part}-{j + 1}", [x0, cuts[j]], [x0 + th, cuts[j + 1]], motion)
            )
    ws = _box_ws([0, 0], [width, height])
    desc = f"moving wall of {len(obstacles)} boxes ({variant}) with a {w} m gap"
    frame = _Frame("moving_gap", ws, start, r_s, target, r_t, r_d, _plant2(rng))
    spec = frame.spec(desc, obstacles, horizon)
    return _Draft(spec, witness, w, variant, None, {"crossing": (_q(t_a), _q(t_b))})


def _build_traffic(rng: np.random.Generator, variant: str, movers: int | None = None) -> _Draft:
    r_d, r_s, r_t = _common(rng)
    width, height = _q(rng.uniform(6.0, 10.0), 2), _q(rng.uniform(4.0, 7.0), 2)
    start = _qv([rng.uniform(r_s + 0.4, r_s + 0.9), rng.uniform(1.0, height - 1.0)])
    target = _qv(
        [rng.uniform(width - r_t - 0.9, width - r_t - 0.4), rng.uniform(1.0, height - 1.0)]
    )
    npins = int(rng.integers(1, 3))
    lam = np.sort(rng.uniform(0.25, 0.75, npins))
    if npins == 2 and lam[1] - lam[0] < 0.15:
        lam[1] = min(0.85, lam[0] + 0.15)
    st, tg = np.asarray(start), np.asarray(target)
    verts = [start, *[list(st + a * (tg - st)) for a in lam], target]
    path = _Path(verts, [0.0] * len(verts))
    r_w = min(r_s, r_t)
    ta, tb = radius_time(r_s, r_w), radius_time(r_w, r_t)
    pins: list[tuple[float, int]] = []
    t = ta
    for i in range(1, npins + 1):
        v = rng.uniform(0.35, 0.85) * MAX_SPEED
        t += stretch_time(path.vertex_s[i] - path.vertex_s[i - 1], v)
        pins.append((t, i))
        t += rng.uniform(0.5, 2.0)
        pins.append((t, i))
    v = rng.uniform(0.35, 0.85) * MAX_SPEED
    horizon = math.ceil((t + stretch_time(path.length - path.vertex_s[npins], v) + tb) * 2) / 2
    witness = _witness(path, r_s, r_t, r_w, horizon, pins)
    times = np.linspace(0.0, horizon, 4001)
    wc, wr = witness(times)
    s_of_t = witness.arc_position(times)
    line = tg - st
    normal = np.array([-line[1], line[0]]) / np.linalg.norm(line)
    count = int(movers) if movers else int(rng.integers(6, 11))
    obstacles: list[dict] = []
    for j in range(count):
        for _ in range(400):
            lam_j = rng.uniform(0.12, 0.88)
            b = rng.uniform(0.2, 0.45)
            vm = rng.uniform(0.4, 1.4)
            t_w = float(times[min(np.searchsorted(s_of_t, lam_j * path.length), len(times) - 1)])
            if rng.random() < 0.5:
                t_j = lam_j * horizon  # where the straight constant-speed tube would be
            else:
                t_j = t_w + rng.choice([-1, 1]) * rng.uniform(0.6, 2.5)
            t_j = float(np.clip(t_j, 0.3, horizon - 0.3))
            pt = st + lam_j * line
            if rng.random() < 0.6:
                ang = rng.uniform(-0.7, 0.7) + (math.pi if rng.random() < 0.5 else 0.0)
                dirn = math.cos(ang) * normal + math.sin(ang) * line / np.linalg.norm(line)
                vel = _qv(vm * dirn)
                c0 = _qv(pt - np.asarray(vel) * t_j)
                motion: dict[str, Any] = {"linear": {"velocity": vel}}
                cand = _ball(f"mover-{j + 1}", c0, _q(b, 3), motion)
            else:
                axis = int(np.argmax(np.abs(normal)))
                amp = _q(rng.uniform(1.0, 2.5), 3)
                period = _q(2 * math.pi * amp / vm, 3)
                phase = (-2 * math.pi * t_j / period + (math.pi if rng.random() < 0.5 else 0.0)) % (
                    2 * math.pi
                )
                motion = {
                    "oscillate": {
                        "axis": axis,
                        "amplitude": amp,
                        "period": period,
                        "phase": _q(phase, 5),
                    }
                }
                cand = _ball(f"mover-{j + 1}", _qv(pt), _q(b, 3), motion)
            if (obstacle_distance(cand, wc, times) - wr).min() >= CLEARANCE + 0.05:
                obstacles.append(cand)
                break
        else:
            raise _Retry(f"traffic: could not place mover {j + 1}")
    ws = _box_ws([0, 0], [width, height])
    desc = f"{count} movers crossing the straight segment S-T; the witness waits {npins}x"
    frame = _Frame("traffic", ws, start, r_s, target, r_t, r_d, _plant2(rng))
    return _Draft(frame.spec(desc, obstacles, horizon), witness, None, variant)


def _grid_path(
    xs: Sequence[float],
    ys: Sequence[float],
    closed: set,
    src: tuple[int, int],
    dst: tuple[int, int],
) -> list[tuple[int, int]] | None:
    """Shortest path on the aisle grid (Dijkstra), avoiding closed edges; None if cut off."""
    best = {src: 0.0}
    prev: dict[tuple[int, int], tuple[int, int]] = {}
    heap = [(0.0, src)]
    while heap:
        d, node = heapq.heappop(heap)
        if node == dst:
            out = [node]
            while out[-1] in prev:
                out.append(prev[out[-1]])
            return out[::-1]
        if d > best.get(node, math.inf):
            continue
        j, i = node
        for nb in ((j + 1, i), (j - 1, i), (j, i + 1), (j, i - 1)):
            if not (0 <= nb[0] < len(xs) and 0 <= nb[1] < len(ys)):
                continue
            if frozenset((node, nb)) in closed:
                continue
            nd = d + abs(xs[nb[0]] - xs[j]) + abs(ys[nb[1]] - ys[i])
            if nd < best.get(nb, math.inf):
                best[nb], prev[nb] = nd, node
                heapq.heappush(heap, (nd, nb))
    return None


def _build_warehouse(
    rng: np.random.Generator,
    variant: str,
    columns: int | None = None,
    rows: int | None = None,
    cell: float | None = None,
) -> _Draft:
    r_d, r_s, r_t = _common(rng)
    nc = int(columns) if columns else int(rng.integers(5, 9))
    nr = int(rows) if rows else int(rng.integers(2, 5))
    dock = [_q(max(2 * (r + 0.12), rng.uniform(1.0, 1.3)), 3) for r in (r_s, r_t)]
    av = [dock[0]] + [_opening(rng, r_d, (0.04, 0.5)) for _ in range(nc - 1)] + [dock[1]]
    ah = [_opening(rng, r_d, (0.04, 0.5)) for _ in range(nr + 1)]
    bw = [_q(rng.uniform(0.6, 1.0), 3) for _ in range(nc)]
    bh = [_q(rng.uniform(1.2, 2.4), 3) for _ in range(nr)]
    gap = _q(min(0.03, 0.3 * r_d), 3)
    boxes = rng.uniform(250, 1000)  # about this many shelf boxes unless ``cell`` is given
    cell = float(cell) if cell else math.sqrt(sum(bw) * sum(bh) / boxes)
    xs, x = [], 0.0
    for j in range(nc + 1):
        xs.append(x + av[j] / 2)
        x += av[j] + (bw[j] if j < nc else 0.0)
    width = _q(x, 3)
    ys, y = [], 0.0
    for i in range(nr + 1):
        ys.append(y + ah[i] / 2)
        y += ah[i] + (bh[i] if i < nr else 0.0)
    height = _q(y, 3)
    obstacles = []
    for j in range(nc):
        x0 = xs[j] + av[j] / 2
        nx = max(1, round(bw[j] / cell))
        px = (bw[j] + gap) / nx
        for i in range(nr):
            y0 = ys[i] + ah[i] / 2
            ny = max(1, round(bh[i] / cell))
            py = (bh[i] + gap) / ny
            for ix in range(nx):
                for iy in range(ny):
                    lo = [x0 + ix * px, y0 + iy * py]
                    obstacles.append(
                        _box(
                            f"shelf-{len(obstacles) + 1}", lo, [lo[0] + px - gap, lo[1] + py - gap]
                        )
                    )
    src, dst = (0, int(rng.integers(0, nr // 2 + 1))), (nc, int(rng.integers(nr - nr // 2, nr + 1)))
    closed: set = set()
    frozen: set = set()
    for _ in range(int(rng.integers(6, 15))):
        route = _grid_path(xs, ys, closed, src, dst)
        edges = [frozenset(e) for e in zip(route[:-1], route[1:], strict=True)]
        edges = [e for e in edges if e not in frozen]
        if not edges:
            break
        e = edges[int(rng.integers(len(edges)))]
        if _grid_path(xs, ys, closed | {e}, src, dst) is None:
            frozen.add(e)
        else:
            closed.add(e)
    tb = 0.15
    for e in sorted(closed, key=lambda s: sorted(s)):
        (j0, i0), (j1, i1) = sorted(e)
        if j0 == j1:  # along vertical aisle j0, across block row i0
            ym = ys[i0] + ah[i0] / 2 + bh[i0] / 2
            lo = [max(0.0, xs[j0] - av[j0] / 2 - 0.02), ym - tb / 2]
            hi = [min(width, xs[j0] + av[j0] / 2 + 0.02), ym + tb / 2]
        else:  # along horizontal aisle i0, across block column j0
            xm = xs[j0] + av[j0] / 2 + bw[j0] / 2
            lo = [xm - tb / 2, max(0.0, ys[i0] - ah[i0] / 2 - 0.02)]
            hi = [xm + tb / 2, min(height, ys[i0] + ah[i0] / 2 + 0.02)]
        obstacles.append(_box(f"barrier-{len(obstacles) + 1}", lo, hi))
    route = _grid_path(xs, ys, closed, src, dst)
    nodes = [route[0]]
    for a_, b_, c_ in zip(route[:-2], route[1:-1], route[2:], strict=True):
        if (b_[0] - a_[0], b_[1] - a_[1]) != (c_[0] - b_[0], c_[1] - b_[1]):
            nodes.append(b_)
    nodes.append(route[-1])
    verts = [_qv([xs[j], ys[i]]) for j, i in nodes]
    halfw = [
        (av[a_[0]] if a_[0] == b_[0] else ah[a_[1]]) / 2
        for a_, b_ in zip(nodes[:-1], nodes[1:], strict=True)
    ]
    # start and target stand in the docks, clear of the top and bottom boundary
    for end, r, dock_half in ((0, r_s, av[0] / 2), (-1, r_t, av[-1] / 2)):
        x_e, y_e = verts[end]
        y_in = _q(min(max(y_e, r + 0.15), height - r - 0.15))
        if y_in == y_e:
            continue
        nxt = verts[1] if end == 0 else verts[-2]
        if nxt[0] == x_e and (nxt[1] - y_e) * (y_in - y_e) > 0:  # on the first leg: move it
            verts[end] = [x_e, y_in]
        elif end == 0:
            verts.insert(0, [x_e, y_in])
            halfw.insert(0, dock_half)
        else:
            verts.append([x_e, y_in])
            halfw.append(dock_half)
    start, target = verts[0], verts[-1]
    r_w = min(r_s, r_t, min(halfw) - DESIGN)
    path = _filleted(verts, halfw)
    horizon, witness = _simple_witness(path, r_s, r_t, r_w, rng.uniform(0.6, 0.9))
    ws = _box_ws([0, 0], [width, height])
    desc = (
        f"warehouse: {nc}x{nr} shelf blocks of {len(obstacles) - len(closed)} boxes, "
        f"{len(closed)} aisle barriers; aisles {min(av + ah):.3g}-{max(av + ah):.3g} m"
    )
    frame = _Frame("warehouse", ws, start, r_s, target, r_t, r_d, _plant2(rng))
    spec = frame.spec(desc, obstacles, horizon)
    return _Draft(spec, witness, 2 * min(halfw), variant, None, {"route": len(route)})


# ----------------------------------------------------------------------------------------
# Driver: sub-seeds until the witness passes
class _Retry(Exception):
    pass


def _rng(family: str, seed: int, sub: int) -> np.random.Generator:
    return np.random.default_rng([int(seed), int(sub), zlib.crc32(family.encode())])


def _make(
    family: str, seed: int, infeasible: bool, variant: str | None, build: Callable, **size: Any
) -> Task:
    choices = SEALED_VARIANTS.get(family, ()) if infeasible else FEASIBLE_VARIANTS[family]
    if infeasible and not choices:
        raise ValueError(f"{family}: no infeasible variant (have: {sorted(SEALED_VARIANTS)})")
    variant = variant or choices[int(seed) % len(choices)]
    if variant not in choices:
        raise ValueError(f"{family}: unknown variant {variant!r} (valid: {', '.join(choices)})")
    last = None
    for sub in range(SUBSEEDS):
        rng = _rng(family, seed, sub)
        try:
            if family == "door":
                base = "late" if infeasible and variant == "late" else variant
                if infeasible and variant != "late":
                    base = "early"
                draft = build(rng, base, variant if infeasible else None, **size)
            else:
                draft = build(rng, variant, **size)
        except (_Retry, ValueError) as exc:
            last = str(exc)
            continue
        tag = f"{family}-{variant}" + ("-sealed" if infeasible else "") + f"-s{seed}"
        feasible = Task(
            tag,
            family,
            int(seed),
            draft.spec,
            True,
            draft.witness,
            None,
            draft.opening,
            variant,
            {**draft.info, "subseed": sub},
        )
        feasible.spec["name"] = tag
        check = check_witness(feasible)
        if not check["ok"]:
            last = f"witness check failed: {check}"
            continue
        feasible.info["check"] = check
        if not infeasible:
            return feasible
        spec, reason, opening = draft.sealed
        spec["name"] = tag
        info = {**draft.info, "subseed": sub, "base_check": check}
        return Task(tag, family, int(seed), spec, False, None, reason, opening, variant, info)
    raise RuntimeError(f"{family} seed {seed}: no valid layout in {SUBSEEDS} sub-seeds ({last})")


def _family(name: str, build: Callable[..., _Draft], doc: str) -> Callable[..., Task]:
    """The public generator of one family: ``family(seed, *, infeasible, variant, **size)``."""

    def family(
        seed: int, *, infeasible: bool = False, variant: str | None = None, **size: Any
    ) -> Task:
        return _make(name, seed, infeasible, variant, build, **size)

    family.__name__ = family.__qualname__ = name
    family.__doc__ = doc
    return family


_BUILDERS: dict[str, tuple[Callable[..., _Draft], str]] = {
    "maze": (_build_maze, "Serpentine maze (size: walls=3..5)."),
    "tunnel": (_build_tunnel, "Walls with narrow tunnels at different heights (size: walls=3..4)."),
    "window3d": (_build_window3d, "3-D walls with rectangular windows (size: walls=2..3)."),
    "door": (
        _build_door,
        "Timed doors: feasible variants late / early / double; infeasible late / early / brief.",
    ),
    "detour": (
        _build_detour,
        "Long horizon, long detour: uturn / spiral; infeasible: deadline (small L_c).",
    ),
    "ring": (_build_ring, "Ball workspace, a ring of balls with a far gap (or a spiral of balls)."),
    "moving_gap": (
        _build_moving_gap,
        "A wall of boxes moving together (oscillate / linear) with one gap.",
    ),
    "traffic": (
        _build_traffic,
        "6-10 moving balls crossing the straight segment S-T (size: movers=N).",
    ),
    "warehouse": (
        _build_warehouse,
        "Shelf blocks of many small boxes on an aisle grid (size: columns, rows, cell).",
    ),
}
FAMILIES: dict[str, Callable[..., Task]] = {
    name: _family(name, build, doc) for name, (build, doc) in _BUILDERS.items()
}
maze, tunnel, window3d, door, detour, ring, moving_gap, traffic, warehouse = FAMILIES.values()


def generate(family: str, seed: int, feasible: bool = True, **kwargs: Any) -> Task:
    """One task of a family (``variant=`` and size keywords are passed on)."""
    if family not in FAMILIES:
        raise ValueError(f"unknown family {family!r} (valid: {', '.join(FAMILIES)})")
    return FAMILIES[family](seed, infeasible=not feasible, **kwargs)


def suite(seeds: Iterable[int] = range(3)) -> list[Task]:
    """Every family feasible for every seed, then every infeasible variant family."""
    seeds = list(seeds)
    out = [generate(f, s) for f in FAMILIES for s in seeds]
    out += [generate(f, s, feasible=False) for f in SEALED_VARIANTS for s in seeds]
    return out


def write_spec(task: Task, path: str | Path) -> Path:
    """Write the task's spec as YAML (JSON, which is YAML too, when pyyaml is missing)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    head = f"# {task.name}: generated by benchmarks/hard_tasks.py (family {task.family}, "
    head += f"seed {task.seed}, {'feasible' if task.feasible else 'infeasible'})\n"
    if task.reason:
        head += f"# infeasible: {task.reason}\n"
    try:
        import yaml

        # libyaml's emitter where pyyaml has it (the same text as safe_dump's pure-Python
        # emitter on every task of seeds 0-6, at a third of its CPU: 0.19 s a warehouse with it)
        dumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)
        body = yaml.dump(
            task.spec, Dumper=dumper, sort_keys=False, default_flow_style=None, width=100
        )
    except ImportError:
        import json

        body = json.dumps(task.spec, indent=1)
    path.write_text(head + body, encoding="utf-8")
    return path


if __name__ == "__main__":
    import sys

    out_dir = Path(sys.argv[1]) if len(sys.argv) > 1 else None
    for task in suite():
        line = f"{task.name:36s} {'feasible' if task.feasible else 'SEALED  '}"
        line += f" K={len(task.spec['task']['obstacles']):4d} t_c={task.spec['task']['horizon']:g}"
        if task.feasible:
            c = task.info["check"]
            line += (
                f" clear={c['min_clearance']:.4f} v={c['max_speed']:.2f}"
                f" dr={c['max_radius_rate']:.2f}"
            )
        else:
            line += f" {task.reason}"
        print(line)
        if out_dir:
            write_spec(task, out_dir / f"{task.name}.yaml")
