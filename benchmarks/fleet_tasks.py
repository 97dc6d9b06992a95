"""Fleet tasks (issue 17): pure, seeded generators of multi-robot T-RAS specs (``task.agents``).

Every generator is ``family(seed, **params) -> (spec_yaml_text, info)`` (numpy's seeded
Generator; the same seed and params give the same text). ``info`` holds ``name``, ``family``,
``seed``, ``feasible``, ``spec`` (the spec as plain data), ``witness`` (a :class:`Witness` or
None), ``report`` (:func:`check_witness`'s result for it), ``reason`` (why an infeasible task
is infeasible) and family details. :data:`FAMILIES` maps names to generators and
:func:`generate` calls one by name.

**Feasible by construction.** A feasible task carries a *witness*: one piecewise-linear center
path per agent with a constant radius. A generator only returns a task whose witness passes
:func:`check_witness`, a dense, independent numpy check (it redraws the random layout from the
next sub-seed otherwise, :data:`SUBSEEDS` times at most). The check proves, for every t in
[0, t_c] and not only at the samples (each sampled margin is lowered by its Lipschitz constant
times half the sample step):

* every agent's ball inside the workspace box and clear of every (static) obstacle by
  :data:`CLEARANCE`;
* every pair ``||c_i - c_j|| >= r_i + r_j + separation + CLEARANCE``;
* every segment's speed ``<= tube.lipschitz.center`` (default :data:`L_C_DEFAULT`);
* ``r_i >= min_radius`` (the agent's, else the task's); ``B(c_i(0), r_i)`` inside the start
  ball and ``B(c_i(t_c), r_i)`` inside the target ball;
* the spec's own cross-agent rules: starts pairwise disjoint, targets pairwise disjoint (with
  the separation).

Families:

* ``swap``: A agents on a circle of radius R swap to the antipodal points (issue target 1:
  A = 8, R = 8, r_S = 0.3, r_T = 1.2, t_c = 12, [-10, 10]^2, single integrators). Witness: a
  roundabout: every agent runs in along its ray to a ring, the ring turns rigidly by pi, every
  agent runs out again (all at the same radius at every instant: pair distances are
  ``2 rho(t) sin(dtheta / 2)``).
* ``quad_corners``: 8 double integrators from the corners of a cube (side ~8) to the opposite
  corners (issue target 2: r_S = 0.4, r_T = 0.6, [-1, 9]^3, r_d = 0.1, t_c = 20). Witness: the
  top layer moves in to a small ring, the bottom layer to a larger one; both rings turn by pi
  while the top ring descends and the bottom ring climbs (rigid rings, radii apart); then both
  move out to the corners.
* ``hall``: 16 robots in a 20 x 9.5 m hall with three racks (boxes) along the hall in the
  middle, leaving four aisles; 8 cross left to right, 8 right to left, start rows and target
  rows shuffled (issue target 3). Witness: each robot drives start -> its aisle's lane (lower
  lane left to right, upper lane right to left) -> target, departures delayed by a
  prioritized scheduler (:func:`schedule`).
* ``scale``: A agents (2 ... 64) in an open square sized to the fleet (about ``AREA_PER_AGENT``
  m^2 each), random starts and targets with pairwise clearance, optionally a few small static
  balls. Witness: straight lines (or a one-corner detour) with scheduled departure delays.
* ``corridor``: two agents swap ends through a corridor narrower than two balls side by side
  (``4 r_d + separation``). ``variant="lane"``: the workspace is the corridor: infeasible for
  any horizon (while both centres lie in the narrow part their x-order cannot change, and the
  swap must change it). ``variant="deadline"``: two rooms joined by the corridor of length l;
  both must traverse it, the traversals cannot overlap (the same order argument), so
  t_c >= 2 l / L_c; with ``feasible=False`` t_c is below that; with ``feasible=True`` t_c is
  long and a witness (one waits in its room while the other passes) is given.

Depends on numpy only (pyyaml for the YAML text when installed; JSON, which is YAML, if not).
Load it by path (benchmarks/ is no package); ``python benchmarks/fleet_tasks.py FAMILY SEED``
prints one spec.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

L_C_DEFAULT = 5.0  # the spec's default tube.lipschitz.center (pinstt_cli.spec.model.LipschitzSpec)
CLEARANCE = 0.02  # demanded clearance of the witness, m (the spec's default tube.margin)
DESIGN = 0.08  # extra clearance the constructions aim for on top of CLEARANCE, m
SPEED_SHARE = 0.7  # the witnesses move at most at this share of L_c
SAMPLES = 4001  # default sample count of check_witness
SUBSEEDS = 32  # layouts tried per seed before giving up
AREA_PER_AGENT = 6.0  # m^2 of the scale family's square per agent


# ----------------------------------------------------------------------------------------
# Witness and its dense check
@dataclass
class AgentPath:
    """One agent's witness: center = piecewise-linear interpolation of ``points`` (K, n) at
    ``times`` (K,), increasing, from 0 to t_c; radius constant."""

    times: np.ndarray
    points: np.ndarray
    radius: float

    def at(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        return np.stack(
            [np.interp(t, self.times, self.points[:, k]) for k in range(self.points.shape[1])],
            axis=-1,
        )

    def max_speed(self) -> float:
        dt = np.diff(self.times)
        dp = np.linalg.norm(np.diff(self.points, axis=0), axis=1)
        moving = dp > 0
        if not moving.any():
            return 0.0
        if (dt[moving] <= 0).any():
            return math.inf
        return float((dp[moving] / dt[moving]).max())


@dataclass
class Witness:
    paths: list[AgentPath]

    def positions(self, t: np.ndarray) -> np.ndarray:
        """Centers at times t (T,): (T, A, n)."""
        return np.stack([p.at(t) for p in self.paths], axis=1)

    @property
    def radii(self) -> np.ndarray:
        return np.array([p.radius for p in self.paths])

    def speeds(self) -> np.ndarray:
        return np.array([p.max_speed() for p in self.paths])


def _box_sd(x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Signed distance of points x (..., n) to the box [lo, hi]: (...)."""
    c, h = (lo + hi) / 2.0, (hi - lo) / 2.0
    q = np.abs(x - c) - h
    return np.sqrt((np.maximum(q, 0.0) ** 2).sum(axis=-1)) + np.minimum(q.max(axis=-1), 0.0)


def obstacle_distance(ob: dict[str, Any], x: np.ndarray) -> np.ndarray:
    """Signed distance of points x (..., n) to one static obstacle (spec form)."""
    if "motion" in ob:
        raise ValueError("fleet witnesses handle static obstacles only")
    if "ball" in ob:
        c = np.asarray(ob["ball"]["center"], float)
        return np.linalg.norm(x - c, axis=-1) - float(ob["ball"]["radius"])
    return _box_sd(x, np.asarray(ob["box"]["lower"], float), np.asarray(ob["box"]["upper"], float))


def _workspace_margin(ws: dict[str, Any], x: np.ndarray) -> np.ndarray:
    if "ball" in ws:
        c = np.asarray(ws["ball"]["center"], float)
        return float(ws["ball"]["radius"]) - np.linalg.norm(x - c, axis=-1)
    lo, hi = np.asarray(ws["box"]["lower"], float), np.asarray(ws["box"]["upper"], float)
    return np.minimum(x - lo, hi - x).min(axis=-1)


def lipschitz_center(spec: dict[str, Any]) -> float:
    return float(
        spec.get("tube", {}).get("lipschitz", {}).get("center", L_C_DEFAULT)
    )  # fmt: skip


def check_witness(
    spec: dict[str, Any],
    witness: Witness,
    samples: int = SAMPLES,
    clearance: float = CLEARANCE,
) -> dict[str, Any]:
    """Check ``witness`` against the fleet ``spec`` (plain data) densely; see the module
    docstring. Returns {"ok", "problems" (list of str), "pair" (smallest pair margin, the
    agents, the time), "obstacle", "workspace", "speed"}; margins are lower bounds valid
    between the samples."""
    task = spec["task"]
    agents = task["agents"]
    tc = float(task["horizon"])
    sep = float(task.get("separation", 0.0) or 0.0)
    lc = lipschitz_center(spec)
    problems: list[str] = []
    A = len(agents)
    if len(witness.paths) != A:
        return {"ok": False, "problems": [f"{len(witness.paths)} paths for {A} agents"]}
    names = [a["name"] for a in agents]
    r = witness.radii
    v = witness.speeds()
    for i, (a, p) in enumerate(zip(agents, witness.paths, strict=True)):
        rd = float(a.get("min_radius", task["min_radius"]))
        if p.radius < rd - 1e-12:
            problems.append(f"{names[i]}: radius {p.radius:g} below min_radius {rd:g}")
        if abs(p.times[0]) > 1e-12 or abs(p.times[-1] - tc) > 1e-9 or (np.diff(p.times) < 0).any():
            problems.append(f"{names[i]}: path times do not run from 0 to t_c")
        if v[i] > lc + 1e-9:
            problems.append(f"{names[i]}: speed {v[i]:.4g} above L_c = {lc:g}")
        for key, at in (("start", p.points[0]), ("target", p.points[-1])):
            ball = a[key]
            off = float(np.linalg.norm(at - np.asarray(ball["center"], float)))
            if off + p.radius > float(ball["radius"]) + 1e-9:
                problems.append(f"{names[i]}: the witness ball is not inside its {key} ball")
    for key in ("start", "target"):
        c = np.array([a[key]["center"] for a in agents], float)
        rr = np.array([a[key]["radius"] for a in agents], float)
        d = np.linalg.norm(c[:, None] - c[None], axis=-1) - rr[:, None] - rr[None] - sep
        iu = np.triu_indices(A, 1)
        if (d[iu] <= 0).any():
            k = int(np.argmin(d[iu]))
            problems.append(f"{key} balls of {names[iu[0][k]]} and {names[iu[1][k]]} overlap")
    t = np.linspace(0.0, tc, samples)
    half = 0.5 * tc / (samples - 1)
    x = witness.positions(t)  # (T, A, n)
    wsm = _workspace_margin(task["workspace"], x) - r[None] - v[None] * half
    k = np.unravel_index(int(np.argmin(wsm)), wsm.shape)
    out: dict[str, Any] = {"workspace": (float(wsm[k]), names[k[1]], float(t[k[0]]))}
    if wsm[k] < clearance:
        problems.append(f"{names[k[1]]} leaves the workspace at t = {t[k[0]]:.3f}")
    best_ob = (math.inf, "", "", 0.0)
    for j, ob in enumerate(task.get("obstacles", []) or []):
        m = obstacle_distance(ob, x) - r[None] - v[None] * half
        k = np.unravel_index(int(np.argmin(m)), m.shape)
        if m[k] < best_ob[0]:
            best_ob = (float(m[k]), ob.get("name", f"obstacle-{j}"), names[k[1]], float(t[k[0]]))
    out["obstacle"] = best_ob
    if best_ob[0] < clearance:
        problems.append(f"{best_ob[2]} hits {best_ob[1]} at t = {best_ob[3]:.3f}")
    best_pair = (math.inf, "", "", 0.0)
    for i in range(A - 1):
        d = np.linalg.norm(x[:, i + 1 :] - x[:, i : i + 1], axis=-1)
        m = d - r[i] - r[None, i + 1 :] - sep - (v[i] + v[None, i + 1 :]) * half
        k = np.unravel_index(int(np.argmin(m)), m.shape)
        if m[k] < best_pair[0]:
            best_pair = (float(m[k]), names[i], names[i + 1 + k[1]], float(t[k[0]]))
    out["pair"] = best_pair
    if best_pair[0] < clearance:
        problems.append(
            f"{best_pair[1]} and {best_pair[2]} closer than separation at t = {best_pair[3]:.3f}"
        )
    out["speed"] = float(v.max()) if A else 0.0
    out["problems"] = problems
    out["ok"] = not problems
    return out


# ----------------------------------------------------------------------------------------
# Prioritized scheduling of geometric paths (departure delays)
def timed_path(route: np.ndarray, radius: float, depart: float, speed: float, tc: float):
    """AgentPath that waits at route[0] until ``depart``, follows the polyline ``route`` at
    ``speed``, then waits at route[-1] until t_c; None when it does not arrive by t_c."""
    seg = np.linalg.norm(np.diff(route, axis=0), axis=1)
    keep = np.concatenate([[True], seg > 1e-12])
    route, seg = route[keep], seg[seg > 1e-12]
    arrive = depart + float(seg.sum()) / speed
    if arrive > tc + 1e-12:
        return None
    times = depart + np.concatenate([[0.0], np.cumsum(seg)]) / speed
    pts = route
    if depart > 0:
        times, pts = np.concatenate([[0.0], times]), np.vstack([route[:1], pts])
    if arrive < tc - 1e-12:
        times, pts = np.concatenate([times, [tc]]), np.vstack([pts, route[-1:]])
    else:
        times[-1] = tc
    return AgentPath(times, pts, float(radius))


def schedule(
    routes: Sequence[Sequence[np.ndarray]],
    radii: Sequence[float],
    tc: float,
    speed: float,
    sep: float,
    static_ok: Callable[[np.ndarray, float], bool] | None = None,
    order: Sequence[int] | None = None,
    step: float = 0.25,
    samples: int = 1201,
) -> Witness | None:
    """Prioritized planning: agents in ``order`` each take the first (route, delay) pair, the
    routes (a list of polyline options per agent) tried in turn and delays 0, step, 2 step, ...,
    whose timed path keeps ``CLEARANCE + DESIGN`` (plus the sampling slack) from every agent
    placed before (their whole timed paths) and from every agent not yet placed (standing at
    its start all the time); ``static_ok(points, radius)`` vets a route against the map. None
    when some agent finds no pair."""
    A = len(routes)
    order = list(range(A)) if order is None else list(order)
    t = np.linspace(0.0, tc, samples)
    slack = 2 * speed * 0.5 * tc / (samples - 1)
    need = CLEARANCE + DESIGN + slack
    r = np.asarray(radii, float)
    pos = np.stack([np.repeat(np.asarray(rt[0][0], float)[None], samples, 0) for rt in routes], 1)
    placed: list[AgentPath | None] = [None] * A
    for i in order:
        others = np.array([j for j in range(A) if j != i])
        lim = r[others] + r[i] + sep + need
        found = None
        for route in routes[i]:
            route = np.asarray(route, float)
            if static_ok is not None and not static_ok(route, r[i]):
                continue
            for depart in np.arange(0.0, tc, step):
                p = timed_path(route, r[i], float(depart), speed, tc)
                if p is None:
                    break
                x = p.at(t)
                d = np.linalg.norm(pos[:, others] - x[:, None], axis=-1)
                if (d >= lim[None]).all():
                    found = p
                    break
            if found is not None:
                break
        if found is None:
            return None
        placed[i] = found
        pos[:, i] = found.at(t)
    return Witness([p for p in placed if p is not None])


def _seg_dist(route: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Distance of points pts (m, n) to the polyline ``route`` (K, n): (m,)."""
    best = np.full(len(pts), np.inf)
    for a, b in zip(route[:-1], route[1:], strict=True):
        ab = b - a
        u = np.clip(((pts - a) @ ab) / max(float(ab @ ab), 1e-12), 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(pts - (a + u[:, None] * ab), axis=1))
    return best


def _priority(
    routes: Sequence[np.ndarray], starts: np.ndarray, targets: np.ndarray, near: float
) -> list[int] | None:
    """An order for :func:`schedule`: i before j when j's route passes i's start (i must leave
    first), j before i when j's route passes i's target (j must pass before i arrives); a
    topological order of these edges, None when they form a cycle."""
    A = len(routes)
    after: list[set[int]] = [set() for _ in range(A)]  # after[i]: agents placed after i
    for j, rt in enumerate(routes):
        for i in np.nonzero(_seg_dist(rt, starts) < near)[0]:
            if i != j:
                after[int(i)].add(j)
        for i in np.nonzero(_seg_dist(rt, targets) < near)[0]:
            if i != j:
                after[j].add(int(i))
    indeg = [0] * A
    for i in range(A):
        for j in after[i]:
            indeg[j] += 1
    ready = [i for i in range(A) if indeg[i] == 0]
    out: list[int] = []
    while ready:
        i = ready.pop(0)
        out.append(i)
        for j in sorted(after[i]):
            indeg[j] -= 1
            if indeg[j] == 0:
                ready.append(j)
    return out if len(out) == A else None


def polyline_clear(task: dict[str, Any], route: np.ndarray, radius: float, h: float = 0.02):
    """Whether the polyline ``route`` (swept by a ball of ``radius``) keeps CLEARANCE + DESIGN
    from the task's static obstacles and inside its workspace (sampled every h metres)."""
    pts = [route[:1]]
    for a, b in zip(route[:-1], route[1:], strict=True):
        k = max(2, int(math.ceil(np.linalg.norm(b - a) / h)) + 1)
        pts.append(a + np.linspace(0, 1, k)[:, None] * (b - a))
    x = np.vstack(pts)
    need = radius + CLEARANCE + DESIGN
    if (_workspace_margin(task["workspace"], x) < need).any():
        return False
    return all((obstacle_distance(ob, x) >= need).all() for ob in task.get("obstacles", []) or [])


# ----------------------------------------------------------------------------------------
# Output
def _q(x: float, d: int = 4) -> float:
    return round(float(x), d)


def _qv(v: Any, d: int = 4) -> list[float]:
    return [_q(x, d) for x in np.asarray(v, float).reshape(-1)]


def to_yaml(spec: dict[str, Any], header: str = "") -> str:
    head = "".join(f"# {line}\n" for line in header.splitlines())
    try:
        import yaml

        body = yaml.safe_dump(spec, sort_keys=False, default_flow_style=None, width=100)
    except ImportError:  # JSON is YAML
        body = json.dumps(spec, indent=1) + "\n"
    return head + body


def _spec(name: str, task: dict[str, Any], plant: str, description: str) -> dict[str, Any]:
    return {
        "version": 1,
        "name": name,
        "description": description,
        "task": task,
        "system": {"plant": plant},
    }


def _finish(
    family: str,
    seed: int,
    spec: dict[str, Any],
    witness: Witness | None,
    feasible: bool,
    reason: str | None = None,
    **extra: Any,
) -> tuple[str, dict[str, Any]]:
    report = check_witness(spec, witness) if witness is not None else None
    if feasible and (report is None or not report["ok"]):
        raise AssertionError(f"{spec['name']}: the witness fails: {report}")
    head = f"{spec['name']}: generated by benchmarks/fleet_tasks.py (family {family}, seed {seed}, "
    head += f"{'feasible' if feasible else 'infeasible'})"
    if reason:
        head += f"\ninfeasible: {reason}"
    info = {
        "name": spec["name"], "family": family, "seed": seed, "feasible": feasible,
        "spec": spec, "witness": witness, "report": report, "reason": reason, **extra,
    }  # fmt: skip
    return to_yaml(spec, head), info


def _rng(family: str, seed: int, sub: int, *ints: int) -> np.random.Generator:
    return np.random.default_rng([sum(map(ord, family)), int(seed), sub, *map(int, ints)])


def _agent(name: str, s: Any, rs: float, g: Any, rt: float) -> dict[str, Any]:
    return {
        "name": name,
        "start": {"center": _qv(s), "radius": _q(rs)},
        "target": {"center": _qv(g), "radius": _q(rt)},
    }


# ----------------------------------------------------------------------------------------
# a. swap: antipodal swap on a circle, roundabout witness
def swap(
    seed: int,
    agents: int = 8,
    circle: float = 8.0,
    start_radius: float = 0.3,
    target_radius: float = 1.2,
    horizon: float = 12.0,
    half_width: float = 10.0,
    min_radius: float = 0.1,
    separation: float = 0.0,
    jitter: float = 0.05,
) -> tuple[str, dict[str, Any]]:
    """A agents on a circle (radius ``circle`` x U(0.98, 1.02), a random rotation, each start
    moved radially by U(-jitter, jitter)) swap to the antipodal points, single integrators,
    workspace [-half_width, half_width]^2. The target radius shrinks when neighbours would
    overlap. Witness: the roundabout (module docstring)."""
    A = int(agents)
    if A < 2:
        raise ValueError("a fleet needs at least 2 agents")
    for sub in range(SUBSEEDS):
        rng = _rng("swap", seed, sub, A)
        R = circle * rng.uniform(0.98, 1.02)
        phi = rng.uniform(0, 2 * math.pi / A)
        theta = phi + 2 * math.pi * np.arange(A) / A
        rad = R + rng.uniform(-jitter, jitter, A)
        chord = 2 * (R - jitter) * math.sin(math.pi / A)
        rt = min(target_radius, 0.5 * (chord - separation) - 0.05)
        rs = min(start_radius, rt)
        if rs < min_radius:
            raise ValueError(f"{A} agents do not fit on a circle of radius {circle}")
        if R + jitter + max(rt, rs) > half_width:
            raise ValueError("the circle does not fit in the workspace")
        u = np.stack([np.cos(theta), np.sin(theta)], 1)
        starts, targets = rad[:, None] * u, -rad[:, None] * u
        # the ring: all agents at one radius rho(t), angles 2 pi / A apart
        need = (2 * rs + separation + CLEARANCE + DESIGN) / (2 * math.sin(math.pi / A))
        rho = max(need * 1.15, min(2.0, 0.3 * R))
        if A == 2:
            rho = max(need * 1.15, 1.0)
        if rho >= R - 0.5:
            raise ValueError(f"{A} agents: no room for the roundabout inside the circle")
        lc = L_C_DEFAULT * SPEED_SHARE
        radial = float(np.max(np.abs(rad - rho)))
        length = 2 * radial + math.pi * rho
        if length / horizon > lc:
            raise ValueError("the horizon is too short for the roundabout")
        t1 = horizon * radial / length
        t2 = horizon - t1
        paths = []
        for i in range(A):
            arc = np.linspace(0, math.pi, 33)
            ring = rho * np.stack([np.cos(theta[i] + arc), np.sin(theta[i] + arc)], 1)
            times = np.concatenate([[0.0], t1 + (t2 - t1) * arc / math.pi, [horizon]])
            pts = np.vstack([starts[i], ring, targets[i]])
            paths.append(AgentPath(times, pts, rs))
        w = Witness(paths)
        task = {
            "horizon": _q(horizon),
            "workspace": {"box": {"lower": [-half_width] * 2, "upper": [half_width] * 2}},
            "min_radius": _q(min_radius),
            "agents": [_agent(f"a{i}", starts[i], rs, targets[i], rt) for i in range(A)],
        }
        if separation:
            task["separation"] = _q(separation)
        # the witness from the rounded spec
        for i, a in enumerate(task["agents"]):
            w.paths[i].points[0] = a["start"]["center"]
            w.paths[i].points[-1] = a["target"]["center"]
        name = f"fleet-swap-A{A}-s{seed}"
        desc = f"{A} agents swap to antipodal points of a circle of radius {R:.3f}"
        spec = _spec(name, task, "single_integrator", desc)
        if check_witness(spec, w)["ok"]:
            return _finish("swap", seed, spec, w, True, ring=rho, circle=R)
    raise RuntimeError(f"swap seed {seed}: no layout passed the witness check")


# ----------------------------------------------------------------------------------------
# b. quad_corners: cube corners to opposite corners, two-ring witness
def quad_corners(
    seed: int,
    side: float = 8.0,
    start_radius: float = 0.4,
    target_radius: float = 0.6,
    horizon: float = 20.0,
    min_radius: float = 0.1,
    separation: float = 0.0,
    plant: str = "double_integrator",
) -> tuple[str, dict[str, Any]]:
    """8 agents from the corners of the cube ``o + [0, s]^3`` (s = side x U(0.98, 1.02), o a
    small random offset) to the opposite corners, workspace [-1, side + 1]^3."""
    lo_ws, hi_ws = -1.0, side + 1.0
    for sub in range(SUBSEEDS):
        rng = _rng("quad_corners", seed, sub)
        s = side * rng.uniform(0.98, 1.02)
        o = rng.uniform(-0.15, 0.15, 3)
        h = s / 2
        C = o + h
        sig = np.array([[x, y, z] for z in (1, -1) for y in (-1, 1) for x in (-1, 1)], float)
        starts, targets = C + h * sig, C - h * sig
        rw = min(start_radius, target_radius)
        # the rings' radii: inner (top layer) and outer (bottom layer) about the vertical axis
        xy_room = min(C[0] - lo_ws, hi_ws - C[0], C[1] - lo_ws, hi_ws - C[1])
        outer = xy_room - rw - CLEARANCE - DESIGN - 0.3
        inner = max(1.2, (2 * rw + separation + CLEARANCE + DESIGN) / math.sqrt(2) * 1.3)
        if outer - inner < 2 * rw + separation + CLEARANCE + DESIGN + 0.2:
            raise ValueError("no room for two rings")
        corner = h * math.sqrt(2)
        psi = np.arctan2(sig[:, 1], sig[:, 0])
        ring = np.where(sig[:, 2] > 0, inner, outer)
        # phase lengths: in (radial), turn + vertical (helix), out (radial)
        radial = float(np.max(np.abs(corner - ring)))
        helix = float(np.max(np.hypot(math.pi * ring, 2 * h)))
        lc = L_C_DEFAULT * SPEED_SHARE
        if (2 * radial + helix) / horizon > lc:
            raise ValueError("the horizon is too short")
        t1 = horizon * radial / (2 * radial + helix)
        t2 = horizon - t1
        paths = []
        for i in range(8):
            a = psi[i] + np.linspace(0, math.pi, 33)
            zs = C[2] + h * sig[i, 2] * np.linspace(1, -1, 33)
            mid = np.stack([C[0] + ring[i] * np.cos(a), C[1] + ring[i] * np.sin(a), zs], 1)
            times = np.concatenate([[0.0], np.linspace(t1, t2, 33), [horizon]])
            paths.append(AgentPath(times, np.vstack([starts[i], mid, targets[i]]), rw))
        task = {
            "horizon": _q(horizon),
            "workspace": {"box": {"lower": [lo_ws] * 3, "upper": [hi_ws] * 3}},
            "min_radius": _q(min_radius),
            "agents": [
                _agent(f"q{i}", starts[i], start_radius, targets[i], target_radius)
                for i in range(8)
            ],
        }
        if separation:
            task["separation"] = _q(separation)
        for i, ag in enumerate(task["agents"]):
            paths[i].points[0] = ag["start"]["center"]
            paths[i].points[-1] = ag["target"]["center"]
        w = Witness(paths)
        name = f"fleet-quad-corners-s{seed}"
        spec = _spec(name, task, plant,
                     f"8 quadrotors from the corners of a cube of side {s:.3f} to the opposite "
                     "corners")  # fmt: skip
        if check_witness(spec, w)["ok"]:
            return _finish("quad_corners", seed, spec, w, True, side=s, rings=(inner, outer))
    raise RuntimeError(f"quad_corners seed {seed}: no layout passed the witness check")


# ----------------------------------------------------------------------------------------
# c. hall: 16 robots, three racks, four aisles
def hall(
    seed: int,
    per_side: int = 8,
    length: float = 20.0,
    width: float = 9.5,
    racks: int = 3,
    radius: float = 0.3,
    horizon: float = 20.0,
    min_radius: float = 0.1,
    separation: float = 0.0,
) -> tuple[str, dict[str, Any]]:
    """``2 per_side`` robots in a ``length x width`` hall (box [0, length] x [0, width]) with
    ``racks`` racks along the hall in its middle third (random depths, x-extents and aisle
    widths); ``per_side`` start at the left wall (column x = 0.9) and go to the right (column
    x = length - 2.3), as many the other way (start x = length - 0.9, target x = 2.3), each
    column's rows shuffled. Single integrators."""
    n_aisles = racks + 1
    for sub in range(SUBSEEDS):
        rng = _rng("hall", seed, sub, per_side, racks)
        depth = rng.uniform(0.6, 0.9, racks)
        free = width - depth.sum()
        share = rng.dirichlet(np.full(n_aisles, 20.0))
        aisle = free * share
        m = radius + CLEARANCE + DESIGN + 0.01  # lane to rack (or wall)
        lane_need = 2 * m + 2 * radius + separation + CLEARANCE + DESIGN + 0.05
        if aisle.min() < lane_need:
            continue
        y = 0.0
        rack_boxes, aisles = [], []
        for k in range(n_aisles):
            aisles.append((y, y + aisle[k]))
            y += aisle[k]
            if k < racks:
                x0 = rng.uniform(0.3, 0.36) * length
                x1 = rng.uniform(0.64, 0.7) * length
                rack_boxes.append(((x0, y), (x1, y + depth[k])))
                y += depth[k]
        x_in = min(b[0][0] for b in rack_boxes) - 0.6
        x_out = max(b[1][0] for b in rack_boxes) + 0.6
        rows = (np.arange(per_side) + 0.5) * width / per_side
        pad = radius + 0.15
        rows = np.clip(rows + rng.uniform(-0.1, 0.1, per_side), pad, width - pad)
        cols = {"L0": 0.9, "L1": 2.3, "R0": length - 0.9, "R1": length - 2.3}
        starts, targets, routes, names = [], [], [], []
        lanes_lr = [a[0] + m for a in aisles]  # lower lane: left to right
        lanes_rl = [a[1] - m for a in aisles]  # upper lane: right to left
        for direction in ("lr", "rl"):
            s_rows = rng.permutation(rows)
            t_rows = rng.permutation(rows)
            for k in range(per_side):
                ys, yt = s_rows[k], t_rows[k]
                if direction == "lr":
                    s, g, xa, xb, lanes = (cols["L0"], ys), (cols["R1"], yt), x_in, x_out, lanes_lr
                    s2 = (cols["L1"] + 0.9, ys)
                else:
                    s, g, xa, xb, lanes = (cols["R0"], ys), (cols["L1"], yt), x_out, x_in, lanes_rl
                    s2 = (cols["R1"] - 0.9, ys)
                pref = np.argsort([abs(ln - 0.5 * (ys + yt)) for ln in lanes])
                opts = [
                    np.array([s, *head, (xa, lanes[j]), (xb, lanes[j]), g])
                    for j in pref
                    for head in ([], [s2])
                ]
                starts.append(s)
                targets.append(g)
                routes.append(opts)
                names.append(f"{direction}{k}")
        obstacles = [
            {"name": f"rack{k}", "box": {"lower": _qv(lo), "upper": _qv(hi)}}
            for k, (lo, hi) in enumerate(rack_boxes)
        ]
        task = {
            "horizon": _q(horizon),
            "workspace": {"box": {"lower": [0.0, 0.0], "upper": [_q(length), _q(width)]}},
            "min_radius": _q(min_radius),
            "agents": [
                _agent(nm, s, radius, g, radius)
                for nm, s, g in zip(names, starts, targets, strict=True)
            ],
            "obstacles": obstacles,
        }
        if separation:
            task["separation"] = _q(separation)
        for ag, opts in zip(task["agents"], routes, strict=True):
            for o in opts:
                o[0], o[-1] = ag["start"]["center"], ag["target"]["center"]
        order = [
            i
            for pair in zip(range(per_side), range(per_side, 2 * per_side), strict=True)
            for i in pair
        ]
        w = schedule(
            routes, [radius] * len(routes), horizon, L_C_DEFAULT * SPEED_SHARE * 0.6, separation,
            static_ok=lambda rt, rr, task=task: polyline_clear(task, rt, rr), order=order,
        )  # fmt: skip
        if w is None:
            continue
        name = f"fleet-hall-{2 * per_side}-s{seed}"
        spec = _spec(name, task, "single_integrator",
                     f"{2 * per_side} robots cross a {length:g} x {width:g} m hall with "
                     f"{racks} racks, {per_side} each way")  # fmt: skip
        if check_witness(spec, w)["ok"]:
            return _finish("hall", seed, spec, w, True, aisles=aisles, subseed=sub)
    raise RuntimeError(f"hall seed {seed}: no layout passed the witness check")


# ----------------------------------------------------------------------------------------
# d. scale: A agents in an open square
def scale(
    seed: int,
    agents: int = 8,
    radius: float = 0.3,
    horizon: float = 15.0,
    min_radius: float = 0.1,
    separation: float = 0.0,
    obstacles: int = 0,
    area_per_agent: float = AREA_PER_AGENT,
) -> tuple[str, dict[str, Any]]:
    """A agents in the square [0, S]^2, S = max(8, sqrt(area_per_agent * A)), starts and targets
    uniform with pairwise gaps >= 1 m between balls, ``obstacles`` small static balls kept off
    the witness routes. Single integrators."""
    A = int(agents)
    S = max(8.0, math.sqrt(area_per_agent * A))
    gap = 2 * radius + separation + 1.0
    speed = L_C_DEFAULT * SPEED_SHARE
    for sub in range(SUBSEEDS):
        rng = _rng("scale", seed, sub, A, obstacles)

        def draw(k: int, rng: np.random.Generator = rng) -> np.ndarray | None:
            pts: list[np.ndarray] = []
            for _ in range(200 * k):
                p = rng.uniform(radius + 0.3, S - radius - 0.3, 2)
                if all(np.linalg.norm(p - q) >= gap for q in pts):
                    pts.append(p)
                    if len(pts) == k:
                        return np.array(pts)
            return None

        starts, targets = draw(A), draw(A)
        if starts is None or targets is None:
            continue
        # targets assigned by least total distance: the straight routes do not cross
        from scipy.optimize import linear_sum_assignment

        cost = np.linalg.norm(starts[:, None] - targets[None], axis=-1)
        targets = targets[linear_sum_assignment(cost)[1]]
        task: dict[str, Any] = {
            "horizon": _q(horizon),
            "workspace": {"box": {"lower": [0.0, 0.0], "upper": [_q(S), _q(S)]}},
            "min_radius": _q(min_radius),
            "agents": [_agent(f"a{i}", starts[i], radius, targets[i], radius) for i in range(A)],
        }
        if separation:
            task["separation"] = _q(separation)
        starts = np.array([a["start"]["center"] for a in task["agents"]])
        targets = np.array([a["target"]["center"] for a in task["agents"]])
        near = 2 * radius + separation + CLEARANCE + DESIGN + 0.1
        lo_b, hi_b = radius + 0.3, S - radius - 0.3
        routes = []
        for i, (s, g) in enumerate(zip(starts, targets, strict=True)):
            d = g - s
            nrm = np.array([-d[1], d[0]]) / max(np.linalg.norm(d), 1e-9)
            opts = [np.array([s, g])]
            for off in (0.8, -0.8, 1.6, -1.6, 2.4, -2.4):
                for at in (0.5, 0.3, 0.7):
                    mid = np.clip(s + at * d + off * nrm, lo_b, hi_b)
                    opts.append(np.array([s, mid, g]))
            others = np.array([j for j in range(A) if j != i])
            # fewest other start / target balls passed (then the shortest)
            cost = [
                (int((_seg_dist(o, starts[others]) < near).sum())
                 + int((_seg_dist(o, targets[others]) < near).sum()),
                 float(np.linalg.norm(np.diff(o, axis=0), axis=1).sum()))
                for o in opts
            ]  # fmt: skip
            routes.append([opts[k] for k in sorted(range(len(opts)), key=cost.__getitem__)])
        obs: list[dict[str, Any]] = []
        tries = 0
        while len(obs) < obstacles and tries < 200 * max(1, obstacles):
            tries += 1
            c = rng.uniform(1.0, S - 1.0, 2)
            rb = float(rng.uniform(0.2, 0.5))
            if all(_seg_dist(o[0], c[None])[0] >= radius + rb + CLEARANCE + DESIGN + 0.2
                   for o in routes) and all(
                       np.linalg.norm(c - np.asarray(b["ball"]["center"])) > rb + 1.5 for b in obs
                   ):  # fmt: skip
                obs.append({"name": f"ob{len(obs)}",
                            "ball": {"center": _qv(c), "radius": _q(rb)}})  # fmt: skip
        if obs:
            task["obstacles"] = obs
        order = _priority([r[0] for r in routes], starts, targets, near)
        if order is None:
            continue
        w = schedule(
            routes, [radius] * A, horizon, speed, separation, order=order,
            static_ok=lambda rt, rr, task=task: polyline_clear(task, rt, rr),
        )  # fmt: skip
        if w is None:
            continue
        name = f"fleet-scale-A{A}-s{seed}"
        desc = f"{A} agents with random starts and targets in a {S:.2f} m square"
        spec = _spec(name, task, "single_integrator", desc)
        if check_witness(spec, w)["ok"]:
            return _finish("scale", seed, spec, w, True, side=S, subseed=sub)
    raise RuntimeError(f"scale A={A} seed {seed}: no layout passed the witness check")


# ----------------------------------------------------------------------------------------
# e. corridor: two agents swap through a one-lane corridor
def corridor(
    seed: int,
    variant: str = "deadline",
    feasible: bool = False,
    min_radius: float = 0.1,
    separation: float = 0.0,
) -> tuple[str, dict[str, Any]]:
    """Two agents swap ends through a corridor of width w < 4 r_d + separation (two balls of
    radius >= r_d cannot lie side by side in it, so while both centres are in its x-range their
    x-order is fixed). ``lane``: the workspace is the corridor (infeasible for any t_c; no
    feasible variant). ``deadline``: rooms at both ends; the traversals cannot overlap, each
    takes >= l / L_c, so t_c < 2 l / L_c is infeasible (``feasible=False``: t_c = U(0.6, 0.9)
    x 2 l / L_c); ``feasible=True``: t_c generous, one agent waits aside in its room."""
    rng = _rng("corridor", seed, 0, int(feasible), ["lane", "deadline"].index(variant))
    rd = min_radius
    w = (4 * rd + separation) * rng.uniform(0.75, 0.92)
    ag_r = min(0.5 * w - 0.01, 1.3 * rd)  # start/target radius: a ball that fits the corridor
    lc = L_C_DEFAULT
    if variant == "lane":
        if feasible:
            raise ValueError("the lane variant has no feasible form")
        L = float(rng.uniform(6.0, 10.0))
        task = {
            "horizon": _q(rng.uniform(10.0, 20.0)),
            "workspace": {"box": {"lower": [0.0, 0.0], "upper": [_q(L), _q(w)]}},
            "min_radius": _q(rd),
            "agents": [
                _agent("east", (0.6, w / 2), ag_r, (L - 0.6, w / 2), ag_r),
                _agent("west", (L - 0.6, w / 2), ag_r, (0.6, w / 2), ag_r),
            ],
        }
        reason = (
            f"the workspace is {w:.4g} m wide, less than 4 r_d + separation = "
            f"{4 * rd + separation:.4g}: the agents' x-order cannot change, and the swap changes it"
        )
        if separation:
            task["separation"] = _q(separation)
        spec = _spec(f"fleet-corridor-lane-s{seed}", task, "single_integrator", reason)
        return _finish("corridor", seed, spec, None, False, reason, variant=variant, width=w)
    if variant != "deadline":
        raise ValueError(f"unknown corridor variant {variant!r}")
    room = 2.5
    ell = float(rng.uniform(8.0, 10.0))
    L = 2 * room + ell
    H = 4.0
    yc = H / 2
    lower_wall = {
        "name": "wall-low",
        "box": {"lower": [room, 0.0], "upper": [room + ell, yc - w / 2]},
    }
    upper_wall = {
        "name": "wall-high",
        "box": {"lower": [room, yc + w / 2], "upper": [room + ell, H]},
    }
    for wall in (lower_wall, upper_wall):
        wall["box"] = {k: _qv(v) for k, v in wall["box"].items()}
    bound = 2 * ell / lc
    solo = 1.15 * (2 * room + ell - 2 + 0.5) / lc  # about what one agent alone needs
    if feasible:
        tc = _q(float(rng.uniform(3.0, 4.0)) * bound + 4.0)
    else:  # each agent alone could make it (solo), the two cannot (bound)
        tc = _q(solo + float(rng.uniform(0.2, 0.8)) * (0.95 * bound - solo))
    east_s, east_t = (1.0, yc), (L - 1.0, yc)
    west_s, west_t = (L - 1.0, yc + 1.2), (1.0, yc + 1.2)
    task = {
        "horizon": _q(tc),
        "workspace": {"box": {"lower": [0.0, 0.0], "upper": [_q(L), _q(H)]}},
        "min_radius": _q(rd),
        "agents": [
            _agent("east", east_s, ag_r, east_t, ag_r),
            _agent("west", west_s, ag_r, west_t, ag_r),
        ],
        "obstacles": [lower_wall, upper_wall],
    }
    if separation:
        task["separation"] = _q(separation)
    kind = "feasible" if feasible else "infeasible"
    name = f"fleet-corridor-deadline-{kind}-s{seed}"
    if not feasible:
        reason = (
            f"both agents traverse the {ell:.4g} m one-lane corridor (width {w:.4g} < 4 r_d + "
            f"separation), the traversals cannot overlap and each takes >= l / L_c, so t_c >= "
            f"{bound:.4g} s, but t_c = {tc:.4g} s"
        )
        spec = _spec(name, task, "single_integrator", reason)
        return _finish("corridor", seed, spec, None, False, reason, variant=variant, width=w,
                       bound=bound, solo_ok=_solo_ok(spec, room, ell))  # fmt: skip
    yl = float(task["agents"][0]["start"]["center"][1])
    r_w = min(rd, 0.5 * w - CLEARANCE - 0.005)
    e = [np.array(task["agents"][0][k]["center"]) for k in ("start", "target")]
    ws_ = [np.array(task["agents"][1][k]["center"]) for k in ("start", "target")]
    routes = [
        [np.array([e[0], (room - 0.3, yl), (room + ell + 0.3, yl), e[1]])],
        [np.array([ws_[0], (room + ell + 0.3, yl), (room - 0.3, yl), ws_[1]])],
    ]
    wit = schedule(routes, [r_w, r_w], tc, 0.6 * lc * SPEED_SHARE, separation, step=0.1)
    if wit is None:
        raise RuntimeError("corridor: the scheduler found no witness")
    spec = _spec(name, task, "single_integrator",
                 "two agents swap rooms through a one-lane corridor, one at a time")  # fmt: skip
    return _finish("corridor", seed, spec, wit, True, variant=variant, width=w)


def _solo_ok(spec: dict[str, Any], room: float, ell: float) -> bool:
    """Whether each corridor agent alone has a witness (the deadline binds only the pair)."""
    task = spec["task"]
    tc, yl = float(task["horizon"]), float(task["agents"][0]["start"]["center"][1])
    rd = float(task["min_radius"])
    for a in task["agents"]:
        s, g = np.array(a["start"]["center"]), np.array(a["target"]["center"])
        xa, xb = (room - 0.3, room + ell + 0.3) if s[0] < g[0] else (room + ell + 0.3, room - 0.3)
        route = np.array([s, (xa, yl), (xb, yl), g])
        speed = float(np.linalg.norm(np.diff(route, axis=0), axis=1).sum()) / tc
        p = timed_path(route, rd, 0.0, speed * (1 + 1e-9), tc)
        one = {**spec, "task": {**task, "agents": [a]}}
        if p is None or not check_witness(one, Witness([p]))["ok"]:
            return False
    return True


FAMILIES: dict[str, Callable[..., tuple[str, dict[str, Any]]]] = {
    "swap": swap,
    "quad_corners": quad_corners,
    "hall": hall,
    "scale": scale,
    "corridor": corridor,
}


def generate(family: str, seed: int, **params: Any) -> tuple[str, dict[str, Any]]:
    """The task of ``family`` for ``seed`` (see :data:`FAMILIES`)."""
    return FAMILIES[family](seed, **params)


if __name__ == "__main__":
    fam = sys.argv[1] if len(sys.argv) > 1 else "swap"
    text, _info = generate(fam, int(sys.argv[2]) if len(sys.argv) > 2 else 0)
    sys.stdout.write(text)
