"""stlpy's seven STL planning benchmarks, translated to pinstt specs, trained and proved.

stlpy (Kurtz & Lin, L-CSS 2022; github.com/vincekurtz/stlpy, its ``benchmarks/`` and
``examples/``) solves these in discrete time (dt = 1 s for its double integrator) and checks
nothing between samples. Here every scenario is a pinstt spec with the parameters of stlpy's
own example script, and ``pinstt train`` (the whole process: import, plan, train, verify in the
loop) must prove it over continuous time, or prove it infeasible.

Translation (what is exact, what is stronger, what is not enforced):

* a rectangle (xmin, xmax, ymin, ymax) is a box; a point robot is inside the tube, so the
  tube's ball inside a region implies the robot is: pinstt proves a *stronger* condition;
* F_[0,T] goal with a final goal becomes the target ball inside the goal (the tube ends there
  at t_c = T dt: stronger); RandomMultitarget has no final goal: every group is an ``any_of``
  visit within [0, T] and the spec has no target (a free end: exactly stlpy's formula);
* NarrowPassage's F (goal 1 ∨ goal 2): ``target: {any_of: [ball in goal 1, ball in goal 2]}``,
  training chooses (ending in one at t_c: stronger than F);
* EitherOr's F_[0,T-Td] (G_[0,Td] t1 ∨ G_[0,Td] t2): one ``any_of`` visit with ``hold: Td``;
* DoorPuzzle's ¬door_i U key_i: ``until: key-i`` on the door, the key a ``within`` visit;
* SteppingStones' G (∨ stones): ``workspace.union`` (the stones from stlpy's seeded generator,
  np.random.seed(seed) then uniform(0, 9) pairs);
* the double integrator's velocity box |v_i| <= 1 becomes ``tube.lipschitz.center: 1.0``, a
  Euclidean bound inside the box (conservative: a diagonal speed up to 1.41 is given away);
  its input box |u_i| <= 0.5 becomes ``tube.lipschitz.acceleration: 0.5`` (issue 24: the
  tube's ||d2c/dt2|| <= 0.5 proved by verify, the certificate's ``acceleration`` row; a robot
  that follows c exactly has u = c'', so |u_i| <= ||u|| <= 0.5: conservative too, a diagonal
  0.71 given away); ``--accel 0`` leaves it out (the translation before that bound existed);
  NonlinearReachAvoid's unicycle (dt = 0.1 s, 0 <= v <= 10, |omega| <= 5): ``plant: unicycle``
  with ``lipschitz.center: 9`` (90 % of v's top) and ``input_limits: [10, 5]``;
* ReachAvoid's example gives no bounds; the same |v| <= 1 as the others is used;
* stlpy's x0 starts at rest (velocity 0); a spec without ``system.input_limits`` leaves the
  tube's dc/dt(0) free, and the table prints each certified tube's dc/dt(0) (the certificate's
  enclosure) beside stlpy's 0, naming the tubes that do not start at rest; ``--at-rest`` gives
  the double integrators ``input_limits: [0.5, 0.5]`` (stlpy's |u_i| <= 0.5 box), so the
  tracking law's start at rest is asked of training (dc/dt(0) = 0 within 0.01 m/s).

Run: ``.venv/bin/python benchmarks/stlpy.py`` prints one row per scenario (certified /
infeasible (proved, with the reason) / undecided (no tube, none proved impossible, with what
was tried) / failed, whole-process seconds, the certified tube's dc/dt(0)) and the median; with
``--held-out N`` it also runs variants not in the repository (other seeds of RandomMultitarget
and SteppingStones, moved regions, three key/door pairs) and checks every claim independently:
a certified tube is sampled densely against the STL formula itself (every margin, at 20 001
times), an infeasible union against a flood fill of the stones on a 0.01 m grid. Depends on
numpy and pyyaml; stlpy itself is not needed (its generators are re-run here with numpy).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
PINSTT = [sys.executable, "-m", "pinstt_cli"]
R_D = 0.05  # m: the tube's radius floor (stlpy's robot is a point)
V_MAX = 1.0  # m/s: the double integrator's |v_i| <= 1, as a Euclidean bound
A_MAX = 0.5  # m/s^2: its |u_i| <= 0.5, as a Euclidean bound on d2c/dt2 (--accel, 0: not asked)
START_AT_REST = 0.01  # m/s: a tube with ||dc/dt(0)|| above this does not start at rest
AT_REST = False  # --at-rest: system.input_limits |u_i| <= A_MAX, so training starts at rest


def _box(b: tuple[float, float, float, float]) -> dict[str, Any]:
    """stlpy's (xmin, xmax, ymin, ymax) as a pinstt box."""
    return {"box": {"lower": [float(b[0]), float(b[2])], "upper": [float(b[1]), float(b[3])]}}


def _ball_in(b: tuple[float, float, float, float], radius: float = 0.35) -> dict[str, Any]:
    """A ball inside the rectangle b (at its centre, at most a bit less than half its side)."""
    r = min(radius, 0.45 * (b[1] - b[0]), 0.45 * (b[3] - b[2]))
    return {"center": [float((b[0] + b[1]) / 2), float((b[2] + b[3]) / 2)], "radius": float(r)}


def _di(task: dict[str, Any], name: str) -> dict[str, Any]:
    """A double-integrator spec around ``task`` (stlpy's DoubleIntegrator(2))."""
    return {
        "name": name,
        "task": {"min_radius": R_D, **task},
        "tube": {"lipschitz": {"center": V_MAX, **({"acceleration": A_MAX} if A_MAX else {})}},
        "system": {"plant": "double_integrator",
                   **({"input_limits": [A_MAX, A_MAX]} if AT_REST and A_MAX else {})},
    }  # fmt: skip


def _named(boxes: list) -> list[dict[str, Any]]:
    return [{"name": f"obstacle-{k}", **_box(o)} for k, o in enumerate(boxes)]


def _start(x0: tuple[float, float]) -> dict[str, Any]:
    return {"center": [float(x0[0]), float(x0[1])], "radius": 0.1}


def _ws(x: float, y: float) -> dict[str, Any]:
    return {"box": {"lower": [0.0, 0.0], "upper": [float(x), float(y)]}}


# ----------------------------------------------------------------------------------------
# The seven scenarios, with the parameters of stlpy's examples/
def reach_avoid(goal=(7, 8, 8, 9), obstacle=(3, 5, 4, 6), x0=(1.0, 2.0), T=10) -> dict:
    task = {"horizon": float(T), "workspace": _ws(10, 10), "start": _start(x0),
            "target": _ball_in(goal),
            "obstacles": [{"name": "obstacle", **_box(obstacle)}]}  # fmt: skip
    return _di(task, "ReachAvoid")


def nonlinear_reach_avoid(goal=(7.5, 8.5), goal_r=0.75, obs=(3.5, 5.0), obs_r=1.5,
                          x0=(1.0, 2.0, 0.0), T=15, dt=0.1) -> dict:  # fmt: skip
    return {
        "name": "NonlinearReachAvoid",
        "task": {
            "horizon": float(T * dt), "workspace": {"box": {"lower": [-10.0, -10.0],
                                                            "upper": [10.0, 10.0]}},
            "start": _start(x0[:2]), "min_radius": R_D,
            "target": {"center": [float(goal[0]), float(goal[1])], "radius": 0.6 * goal_r},
            "obstacles": [{"name": "obstacle", "ball": {"center": [float(obs[0]), float(obs[1])],
                                                        "radius": float(obs_r)}}],
        },
        "tube": {"lipschitz": {"center": 9.0}},
        "system": {"plant": "unicycle", "initial_state": [float(v) for v in x0],
                   "input_limits": [10.0, 5.0]},
    }  # fmt: skip


def either_or(goal=(7, 8, 8, 9), t1=(1, 2, 6, 7), t2=(7, 8, 4.5, 5.5), obstacle=(3, 5, 4, 6),
              T=20, dwell=5, x0=(2.0, 2.0)) -> dict:  # fmt: skip
    task = {"horizon": float(T), "workspace": _ws(10, 10), "start": _start(x0),
            "target": _ball_in(goal), "obstacles": [{"name": "obstacle", **_box(obstacle)}],
            "visits": [{"name": "t1-or-t2", "any_of": [_box(t1), _box(t2)],
                        "within": [0.0, float(T - dwell)], "hold": float(dwell)}]}  # fmt: skip
    return _di(task, "EitherOr")


NARROW_OBSTACLES = [(2, 5, 4, 6), (5.5, 9, 3.8, 5.7), (4.6, 8, 0.5, 3.5), (2.2, 4.4, 6.4, 11)]
NARROW_GOALS = [(7, 8, 8, 9), (9.5, 10.5, 1.5, 2.5)]


def narrow_passage(x0=(3.0, 3.6), T=25, obstacles=NARROW_OBSTACLES, goals=NARROW_GOALS) -> dict:
    inside = [(g[0], min(g[1], 10), g[2], min(g[3], 10)) for g in goals]  # x_max = 10
    task = {"horizon": float(T), "workspace": _ws(10, 10), "start": _start(x0),
            "target": {"any_of": [_ball_in(g) for g in inside]},  # goal 1 ∨ goal 2
            "obstacles": _named(obstacles)}  # fmt: skip
    return _di(task, "NarrowPassage")


def multitarget_regions(seed: int, num_obstacles=1, num_groups=5, per_group=2) -> tuple:
    """stlpy's RandomMultitarget generator (np.random.seed, then uniform(0, 9) pairs)."""
    rs = np.random.RandomState(seed)
    obstacles = []
    for _ in range(num_obstacles):
        x, y = rs.uniform(0, 9), rs.uniform(0, 9)
        obstacles.append((x, x + 2, y, y + 2))
    groups = []
    for _ in range(num_groups):
        g = []
        for _ in range(per_group):
            x, y = rs.uniform(0, 9), rs.uniform(0, 9)
            g.append((x, x + 1, y, y + 1))
        groups.append(g)
    return obstacles, groups


def random_multitarget(seed=0, x0=(5.0, 2.0), T=25) -> dict:
    """Every group an ``any_of`` visit within [0, T] and no target (a free end): stlpy's
    formula exactly (it has no final goal)."""
    obstacles, groups = multitarget_regions(seed)
    visits = [{"name": f"group-{k}", "any_of": [_box(b) for b in g], "within": [0.0, float(T)]}
              for k, g in enumerate(groups)]  # fmt: skip
    task = {"horizon": float(T), "workspace": _ws(10, 10), "start": _start(x0),
            "visits": visits, "obstacles": _named(obstacles)}  # fmt: skip
    return _di(task, f"RandomMultitarget-{seed}")


DOOR_OBSTACLES = [(8, 15.01, -0.01, 4), (8, 15.01, 6, 10.01), (3.5, 5, -0.01, 2.5),
                  (-0.01, 2.5, 4, 6), (3.5, 5, 7.5, 10.01)]  # fmt: skip
DOORS = [(12.8, 14, 3.99, 6.01), (11.5, 12.7, 3.99, 6.01), (10.2, 11.4, 3.99, 6.01),
         (8.9, 10.1, 3.99, 6.01)]  # fmt: skip
KEYS = [(1, 2, 1, 2), (1, 2, 8, 9), (6, 7, 8, 9), (6, 7, 1, 2)]
# the goal (14.1, 14.9, 4.1, 5.9) is entered from x = 14.1: the target ball just inside its near
# side (any ball inside the goal is a stronger condition); the way through both keys is about
# 24.4 m long at 0.1 m from the walls, so at |v| <= 1 the 25 s leave under 3 % to spare, and
# with ||a|| <= 0.5 too a relaxation of every curve needs more than 26.16 s (docs/performance.md)
DOOR_TARGET = {"center": [14.22, 5.0], "radius": 0.1}


def door_puzzle(pairs=2, T=25, x0=(6.0, 1.0)) -> dict:
    obstacles = [{"name": f"wall-{k}", **_box(o)} for k, o in enumerate(DOOR_OBSTACLES)]
    obstacles += [{"name": f"door-{k + 1}", **_box(DOORS[k]), "until": f"key-{k + 1}"}
                  for k in range(pairs)]  # fmt: skip
    visits = [{"name": f"key-{k + 1}", **_box(KEYS[k]), "within": [0.0, float(T)]}
              for k in range(pairs)]  # fmt: skip
    task = {"horizon": float(T), "workspace": _ws(15, 10), "start": _start(x0),
            "target": DOOR_TARGET, "obstacles": obstacles,
            "visits": visits}  # fmt: skip
    return _di(task, f"DoorPuzzle-{pairs}")


def stones(seed: int, count: int = 15) -> list[tuple[float, float, float, float]]:
    """stlpy's SteppingStones generator: np.random.seed(seed), uniform(0, 9) pairs."""
    rs = np.random.RandomState(seed)
    out = []
    for _ in range(count):
        x, y = rs.uniform(0, 9), rs.uniform(0, 9)
        out.append((x, x + 1, y, y + 1))
    return out


def stepping_stones(seed=1, count=15, T=15, x0=(2.0, 1.3)) -> dict:
    st = stones(seed, count)
    if x0 is None:  # held-out seeds: start on the first stone (stlpy's x0 fits seed 1)
        x0 = ((st[0][0] + st[0][1]) / 2, (st[0][2] + st[0][3]) / 2)
    task = {"horizon": float(T), "workspace": {"union": [_box(s) for s in st]},
            "start": _start(x0), "target": _ball_in(st[-1])}  # fmt: skip
    return _di(task, f"SteppingStones-{seed}")


SCENARIOS = [reach_avoid, nonlinear_reach_avoid, either_or, narrow_passage, random_multitarget,
             door_puzzle, stepping_stones]  # fmt: skip


def held_out(count: int, seed: int = 7) -> list[dict]:
    """Variants not in the repository: RandomMultitarget (a free end) and SteppingStones (30
    stones) at other seeds, EitherOr / ReachAvoid / NarrowPassage (a target any_of) with their
    regions moved, DoorPuzzle with three key/door pairs, ReachAvoid with a target any_of of its
    goal and a moved one, EitherOr with a free end."""
    rng = np.random.default_rng(seed)
    out = [door_puzzle(pairs=3)]
    for k in range(count):
        out.append(random_multitarget(seed=100 + k))
        out.append(stepping_stones(seed=200 + 2 * k, count=30, x0=None))
        out.append(stepping_stones(seed=201 + 2 * k, count=30, x0=None))
        d = rng.uniform(-1.0, 1.0, 2)
        mv = lambda b, d=d: (b[0] + d[0], b[1] + d[0], b[2] + d[1], b[3] + d[1])  # noqa: E731
        e = either_or(t1=mv((1, 2, 6, 7)), t2=mv((7, 8, 4.5, 5.5)))
        e["name"] = f"EitherOr-moved-{k}"
        r = reach_avoid(obstacle=mv((3, 5, 4, 6)))
        r["name"] = f"ReachAvoid-moved-{k}"
        n = narrow_passage(x0=(3.0 + 0.3 * d[0], 3.6 + 0.1 * d[1]))
        n["name"] = f"NarrowPassage-moved-{k}"
        a = reach_avoid(obstacle=mv((3, 5, 4, 6)))  # a target any_of: the goal or a moved one
        a["task"]["target"] = {"any_of": [_ball_in(mv((7, 8, 1, 2))), a["task"]["target"]]}
        a["name"] = f"ReachAvoid-any_of-{k}"
        f = either_or(t1=mv((1, 2, 6, 7)), t2=mv((7, 8, 4.5, 5.5)))  # a free end after the dwell
        f["task"].pop("target")
        f["name"] = f"EitherOr-free-end-{k}"
        out += [e, r, n, a, f]
    return out


# ----------------------------------------------------------------------------------------
def run_one(spec: dict, folder: Path) -> dict[str, Any]:
    """``pinstt train`` on the spec, whole process: status, reason, seconds."""
    import yaml

    path = folder / f"{spec['name']}.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False), encoding="utf-8")
    tube = folder / f"{spec['name']}.pt"
    t0, cpu0 = time.perf_counter(), _children_cpu()
    proc = subprocess.run([*PINSTT, "train", str(path), "-o", str(tube)], capture_output=True,
                          text=True, cwd=ROOT, env={**os.environ, "NO_COLOR": "1"})  # fmt: skip
    took, cpu = time.perf_counter() - t0, _children_cpu() - cpu0
    text = (proc.stdout + proc.stderr).strip()
    if proc.returncode == 0 and "verifier: certified" in text:
        status, reason = "certified", ""
    elif "infeasible (proved)" in text:
        status = "infeasible (proved)"
        reason = text[text.index("infeasible (proved)") + 21 :].split("; no tube")[0]
    elif "undecided:" in text:  # no tube, none proved impossible (learn/visit_orders.py)
        status, reason = "undecided", text[text.index("undecided:") + 11 :][:400]
    else:
        status, reason = (
            "failed",
            text.splitlines()[-1][:200] if text else f"exit {proc.returncode}",
        )
    return {"name": spec["name"], "status": status, "reason": reason, "seconds": took,
            "cpu": cpu, "spec": path, "tube": tube}  # fmt: skip


def start_velocity(row: dict[str, Any]) -> tuple | None:
    """The certificate's enclosure ([lo], [hi]) of dc/dt(0) (its acceleration row's
    start_velocity; ``verify`` run again on the certified tube, outside the timed process),
    or None without an acceleration row (the unicycle)."""
    from pinstt_cli import verify
    from pinstt_cli.learn.checkpoint import load_tube

    acc = verify(load_tube(row["tube"])).acceleration
    return None if acc is None else acc.start_velocity


def _v0_text(v0: tuple | None) -> str:
    """'(0.41, -0.12)' (the enclosure's midpoint when it is that tight) or its intervals."""
    if v0 is None:
        return "—"
    lo, hi = (np.asarray(v, float) for v in v0)
    if np.all(hi - lo < 5e-4):
        return "(" + ", ".join(f"{x:.3f}" for x in (lo + hi) / 2) + ")"
    return " × ".join(f"[{a:.3f}, {b:.3f}]" for a, b in zip(lo, hi, strict=True))


def _v0_norm(v0: tuple | None) -> float:
    """An upper bound of ||dc/dt(0)|| from the enclosure (0 without one)."""
    if v0 is None:
        return 0.0
    lo, hi = (np.asarray(v, float) for v in v0)
    return float(np.linalg.norm(np.maximum(np.abs(lo), np.abs(hi))))


def _children_cpu() -> float:
    """CPU seconds (user + system) of the finished child processes so far."""
    import resource

    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def check_claim(row: dict[str, Any]) -> str:
    """An independent check of a claim: '' when it holds or is not refuted, else what is
    false. ``row["unconfirmed"]`` says why when the claim is neither confirmed nor refuted
    ('' otherwise): an "infeasible (proved)" whose union the lenient flood fill connects and
    the exact one does not, or one outside a union workspace (no check here; a sweep's sealed
    variant is confirmed by its construction)."""
    from pinstt_cli.spec import load_spec

    row["unconfirmed"] = ""
    spec = load_spec(row["spec"])
    if row["status"] == "certified":
        from pinstt_cli.learn.checkpoint import load_tube

        return _dense_check(load_tube(row["tube"]), spec)
    if row["status"] != "infeasible (proved)":
        return ""
    if spec.task.workspace.union is None:
        row["unconfirmed"] = "no independent check of an infeasibility outside a union"
        return ""
    if not _flood(spec):  # not even the lenient fill connects them: the claim holds
        return ""
    # the lenient fill (room r_d - 2h) connects them: a true way of centres refutes the
    # claim only when the strict fill, exact room >= r_d + h / 2, connects them too
    if _flood_exact(spec):
        return "the flood fill with exact room >= r_d + h/2 connects start and target"
    row["unconfirmed"] = ("the lenient flood fill connects start and target, the exact one "
                          "does not: neither confirmed nor refuted")  # fmt: skip
    return ""


def unconfirmed(rows: list[dict[str, Any]]) -> list[str]:
    """The names of the rows whose claim no check confirms or refutes (:func:`check_claim`)."""
    return [r["name"] for r in rows if not r.get("check") and r.get("unconfirmed")]


def _dense_check(tube: Any, spec: Any, k: int = 20001) -> str:
    """Sample the tube densely and test every part of the STL formula at each time."""
    from pinstt_cli.geometry import Obstacles
    from pinstt_cli.spec.visits import Region, until_times

    task = spec.task
    t = np.linspace(0.0, float(task.horizon), k)
    c, r = tube.evaluate(t)
    tol = 1e-9
    ws = task.workspace
    lo, hi = np.asarray(ws.box.lower), np.asarray(ws.box.upper)
    if np.any(c - r[:, None] < lo - tol) or np.any(c + r[:, None] > hi + tol):
        return "leaves the workspace box"
    if ws.union is not None:  # every ball's boundary points inside some member
        ang = np.linspace(0, 2 * np.pi, 64, endpoint=False)
        pts = c[:, None, :] + r[:, None, None] * np.stack([np.cos(ang), np.sin(ang)], -1)
        mlo = np.array([m.box.lower for m in ws.union])
        mhi = np.array([m.box.upper for m in ws.union])
        ok = np.any(np.all((pts[..., None, :] >= mlo - tol) & (pts[..., None, :] <= mhi + tol),
                           axis=-1), axis=-1)  # fmt: skip
        if not ok.all():
            return "leaves the union"
    user = Obstacles._from_obstacles(task)  # the user's obstacles (a union's gaps: above)
    if user.count:
        d = user.signed_distance(c, t) - r[:, None]
        vt = None if tube.base is None else tube.base.visit_times
        gone = t[:, None] > until_times(task, vt)[: user.count][None, :]
        if np.any((d < -tol) & ~gone):
            return "touches an obstacle while it is there"
    for i, v in enumerate(task.visit_list):
        reg = Region.of(v, tube.base.branch(i) if v.any_of is not None else None)
        if v.mode == "during":
            m = t[(t >= v.window[0]) & (t <= v.window[1])]
        else:
            tau = tube.base.visit_times[i]
            if not v.window[0] <= tau <= v.window[1]:
                return f"visit {i}: τ outside its window"
            m = np.linspace(tau, tau + v.hold_s, 201) if v.hold else np.array([tau])
        cc, rr = tube.evaluate(m)
        if np.any(reg.margin(cc, rr) < -tol):
            return f"visit {i} not met"
    end = task.target  # the tube ends inside the target, or inside one any_of member
    if end is not None:
        balls = end.any_of if end.any_of is not None else (end,)
        if not any(np.linalg.norm(c[-1] - np.asarray(b.center)) + r[-1] <= b.radius + tol
                   for b in balls):  # fmt: skip
            return "does not end in the target (nor in any member of its any_of)"
    dc = np.linalg.norm(np.diff(c, axis=0), axis=1) / np.diff(t)
    if np.any(dc > float(spec.tube.lipschitz.center) * (1 + 1e-6)):
        return "faster than L_c"
    acc = spec.tube.lipschitz.acceleration
    if acc is not None:  # second differences of the samples (the input u = c'' of the plant)
        h = float(t[1] - t[0])
        ddc = np.linalg.norm(c[2:] - 2 * c[1:-1] + c[:-2], axis=1) / h**2
        if np.any(ddc > float(acc) * (1 + 1e-3)):
            return f"accelerates at {ddc.max():.4g} m/s^2, above A = {float(acc):g}"
    return ""


def _flood(spec: Any, h: float = 0.01) -> bool:
    """Are the start and target centres in one 4-connected piece of the union's grid points
    whose disc of radius r_d - 2h lies in the union (grid distances to the nearest point
    outside it; the 2h allowance keeps every true centre of a ball of radius r_d in it)?"""
    from scipy.ndimage import distance_transform_edt, label

    ws = spec.task.workspace
    lo = np.array([m.box.lower for m in ws.union])
    hi = np.array([m.box.upper for m in ws.union])
    x0 = np.asarray(ws.box.lower, float)
    n = np.ceil((np.asarray(ws.box.upper) - x0) / h).astype(int) + 1
    X, Y = np.meshgrid(x0[0] + h * np.arange(n[0]), x0[1] + h * np.arange(n[1]), indexing="ij")
    inside = np.zeros(X.shape, bool)
    for a, b in zip(lo, hi, strict=True):
        inside |= (a[0] <= X) & (b[0] >= X) & (a[1] <= Y) & (b[1] >= Y)
    room = distance_transform_edt(np.pad(inside, 1))[1:-1, 1:-1] * h
    lab, _ = label(inside & (room >= float(spec.task.min_radius) - 2 * h))

    def at(p: Any) -> int:
        i = np.round((np.asarray(p, float) - x0) / h).astype(int)
        return int(lab[i[0], i[1]])

    a, b = at(spec.task.start.center), at(spec.task.target.center)
    return bool(a and a == b)


def _flood_exact(spec: Any, h: float = 0.005) -> bool:
    """Is there a 4-connected chain of grid points from the start's centre to the target's
    whose exact room (the distance to the nearest point of the bounding box outside every
    member) is >= r_d + h / 2 at each? Room is 1-Lipschitz and a grid step is h, so every point
    of the chain's segments then has room >= r_d: a true way of centres (the claim false). The
    outside is tiled exactly by the cells between the members' own coordinates (each cell in
    some member or in none), written here without pinstt's tiling (spec/union.py)."""
    from scipy.ndimage import label

    ws = spec.task.workspace
    lo = np.array([m.box.lower for m in ws.union], float)
    hi = np.array([m.box.upper for m in ws.union], float)
    h_lo, h_hi = np.asarray(ws.box.lower, float), np.asarray(ws.box.upper, float)
    xs = np.unique(
        np.clip(np.concatenate([lo[:, 0], hi[:, 0], [h_lo[0], h_hi[0]]]), h_lo[0], h_hi[0])
    )
    ys = np.unique(
        np.clip(np.concatenate([lo[:, 1], hi[:, 1], [h_lo[1], h_hi[1]]]), h_lo[1], h_hi[1])
    )
    cx, cy = (xs[:-1] + xs[1:]) / 2, (ys[:-1] + ys[1:]) / 2
    mid = np.stack(np.meshgrid(cx, cy, indexing="ij"), -1).reshape(-1, 2)
    held = np.any(np.all((mid[:, None] >= lo[None]) & (mid[:, None] <= hi[None]), axis=2), axis=1)
    ix, iy = np.meshgrid(np.arange(len(cx)), np.arange(len(cy)), indexing="ij")
    out = ~held  # the cells in no member: closed boxes of the outside
    g_lo = np.stack([xs[ix.ravel()[out]], ys[iy.ravel()[out]]], 1)
    g_hi = np.stack([xs[ix.ravel()[out] + 1], ys[iy.ravel()[out] + 1]], 1)
    need = float(spec.task.min_radius) + h / 2
    n = np.ceil((h_hi - h_lo) / h).astype(int) + 1
    gx, gy = h_lo[0] + h * np.arange(n[0]), h_lo[1] + h * np.arange(n[1])
    free = np.ones((n[0], n[1]), bool)  # room >= need: the hull's walls, then each cell
    free &= ((gx - h_lo[0] >= need) & (h_hi[0] - gx >= need))[:, None]
    free &= ((gy - h_lo[1] >= need) & (h_hi[1] - gy >= need))[None, :]
    for a, b in zip(g_lo, g_hi, strict=True):  # the points nearer than need to the cell
        i = slice(max(int(np.floor((a[0] - need - h_lo[0]) / h)), 0),
                  max(int(np.ceil((b[0] + need - h_lo[0]) / h)) + 1, 0))  # fmt: skip
        j = slice(max(int(np.floor((a[1] - need - h_lo[1]) / h)), 0),
                  max(int(np.ceil((b[1] + need - h_lo[1]) / h)) + 1, 0))  # fmt: skip
        dx = np.maximum(np.maximum(a[0] - gx[i], gx[i] - b[0]), 0.0)
        dy = np.maximum(np.maximum(a[1] - gy[j], gy[j] - b[1]), 0.0)
        free[i, j] &= dx[:, None] ** 2 + dy[None, :] ** 2 >= need**2
    lab, _ = label(free)

    def at(p: Any) -> int:
        i = np.round((np.asarray(p, float) - h_lo) / h).astype(int)
        return int(lab[i[0], i[1]])

    a, b = at(spec.task.start.center), at(spec.task.target.center)
    return bool(a and a == b)


def _print(rows: list[dict[str, Any]], title: str) -> None:
    print(f"\n{title}\n| scenario | result | wall s | CPU s | dc/dt(0) (m/s; stlpy's x0: 0) "
          "| reason / check |\n|---|---|---|---|---|---|")  # fmt: skip
    for r in rows:
        note = r["reason"] if r["status"] != "certified" else ""
        if r.get("check"):
            note = f"FALSE CLAIM: {r['check']}"
        elif r.get("unconfirmed"):
            note = f"{note} (UNCONFIRMED: {r['unconfirmed']})"
        v0 = _v0_text(r.get("v0")) if r["status"] == "certified" else ""
        print(f"| {r['name']} | {r['status']} | {r['seconds']:.2f} | {r['cpu']:.2f} | {v0} "
              f"| {note} |")  # fmt: skip
    moving = [r["name"] for r in rows if r["status"] == "certified" and _v0_norm(r.get("v0"))
              > START_AT_REST]  # fmt: skip
    if moving:
        print(f"\nnot at rest at t = 0 (||dc/dt(0)|| > {START_AT_REST} m/s): "
              f"{', '.join(moving)}: stlpy's robot starts at rest (x0 velocity 0), and a robot "
              "from rest would not follow these tubes exactly (the spec leaves dc/dt(0) free: "
              "it has no initial velocity to ask for)")  # fmt: skip
    secs, cpus = [r["seconds"] for r in rows], [r["cpu"] for r in rows]
    print(f"\nwhole pinstt train: median {statistics.median(secs):.2f} s, worst {max(secs):.2f} s "
          f"wall; median {statistics.median(cpus):.2f} s, worst {max(cpus):.2f} s CPU; "
          f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    global A_MAX, AT_REST
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--held-out", type=int, default=0, metavar="N",
                    help="also N rounds of held-out variants, every claim checked")  # fmt: skip
    ap.add_argument("--only", default="", help="run the scenarios whose name holds this text")
    ap.add_argument("--keep", type=Path, default=None, help="write the specs and tubes here")
    ap.add_argument("--skip", default="", help="leave out the scenarios whose name holds this")
    ap.add_argument("--held-out-only", action="store_true", help="only the held-out variants")
    ap.add_argument("--accel", type=float, default=A_MAX, metavar="A",
                    help="the tube's acceleration bound for |u| <= 0.5 (0: not asked)")  # fmt: skip
    rest = ("give the double integrators system.input_limits (stlpy's |u_i| <= 0.5): the "
            "tracking law's start at rest, dc/dt(0) = 0, is asked")  # fmt: skip
    ap.add_argument("--at-rest", action="store_true", help=rest)
    args = ap.parse_args(argv)
    A_MAX, AT_REST = args.accel, args.at_rest
    with tempfile.TemporaryDirectory() as tmp:
        folder = args.keep or Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        specs = [make() for make in SCENARIOS]
        specs = [s for s in specs if args.only in s["name"]]
        specs = [] if args.held_out_only else specs
        if args.skip:
            specs = [s for s in specs if args.skip not in s["name"]]
        limit = (
            f"|u| <= 0.5 as tube.lipschitz.acceleration = {A_MAX:g}, a Euclidean bound "
            "inside stlpy's box too"
            if A_MAX
            else "|u| <= 0.5 not enforced (--accel 0)"
        )
        print("stlpy's scenarios as pinstt specs (|v| <= 1 as L_c = 1.0, a Euclidean bound "
              f"inside stlpy's box; {limit})")  # fmt: skip
        rows = [run_one(s, folder) for s in specs]
        for r in rows:
            r["check"] = check_claim(r)
            r["v0"] = start_velocity(r) if r["status"] == "certified" else None
        if rows:
            _print(rows, "stlpy scenarios")
        false = sum(bool(r["check"]) for r in rows)
        open_claims = unconfirmed(rows)
        if args.held_out:
            variants = [s for s in held_out(args.held_out)
                        if not args.skip or args.skip not in s["name"]]  # fmt: skip
            more = [run_one(s, folder) for s in variants]
            for r in more:
                r["check"] = check_claim(r)
                r["v0"] = start_velocity(r) if r["status"] == "certified" else None
            _print(more, "held-out variants")
            kinds = ("certified", "infeasible (proved)", "undecided", "failed")
            counts = {k: sum(r["status"] == k for r in more) for k in kinds}
            false += sum(bool(r["check"]) for r in more)
            open_claims += unconfirmed(more)
            print(f"held-out: {counts}")
        print(f"unconfirmed claims (neither confirmed nor refuted): {len(open_claims)} "
              f"{', '.join(open_claims)}")  # fmt: skip
        print(f"false claims: {false}")
    return 0 if false == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
