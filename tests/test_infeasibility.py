"""The infeasibility prover: sound on feasible tasks, decisive on sealed ones.

* Feasible tasks come with a witness: a piecewise-linear path of centers checked densely
  against every obstacle and the workspace, with a margin that covers the time between
  samples (clearance is Lipschitz in t with constant L_c + the obstacle's speed bound). The
  prover must never call them infeasible. Obstacles are grown until they almost touch the
  witness, and L_c is the witness's own top speed, so the passages and deadlines are tight.
* Sealed tasks (openings <= 1.9 r_d, doors that never open long enough, short deadlines) must
  be proved infeasible, each within the default budget (counted in work, not seconds).
* Grid worlds (obstacles are unions of grid cells) are compared with an independent brute
  force: a fine uniform grid of center positions and a BFS.
"""

from __future__ import annotations

import collections
import math
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
from obstacle_helpers import make_obstacles
from scipy import ndimage

from pinstt_cli.geometry import Obstacles
from pinstt_cli.proof.infeasibility import InfeasibilityResult, prove_infeasible


# ----------------------------------------------------------------------------------------
# Building tasks
def box_ws(lo, hi) -> SimpleNamespace:
    return SimpleNamespace(box=SimpleNamespace(lower=list(lo), upper=list(hi)), ball=None)


def ball_ws(c, r) -> SimpleNamespace:
    return SimpleNamespace(box=None, ball=SimpleNamespace(center=list(c), radius=float(r)))


def ws_margin(ws, x: np.ndarray, r: float) -> np.ndarray:
    """Smallest margin of B(x, r) inside the workspace, per point (T, n) -> (T,)."""
    if ws.ball is not None:
        return ws.ball.radius - np.linalg.norm(x - np.asarray(ws.ball.center), axis=1) - r
    lo, hi = np.asarray(ws.box.lower), np.asarray(ws.box.upper)
    return np.minimum((x - lo).min(axis=1), (hi - x).min(axis=1)) - r


class Witness:
    """c(t): piecewise linear through points P_i at times tau_i (tau_0 = 0, tau_m = t_c)."""

    def __init__(self, points, times):
        self.P = np.asarray(points, float)
        self.tau = np.asarray(times, float)
        seg = np.linalg.norm(np.diff(self.P, axis=0), axis=1)
        dt = np.diff(self.tau)
        self.speed = float(np.max(np.where(dt > 0, seg / np.maximum(dt, 1e-300), 0.0)))

    def __call__(self, t: np.ndarray) -> np.ndarray:
        return np.stack([np.interp(t, self.tau, self.P[:, i]) for i in range(self.P.shape[1])], 1)

    @property
    def horizon(self) -> float:
        return float(self.tau[-1])


def sample_times(w: Witness, count: int = 4001) -> tuple[np.ndarray, float]:
    t = np.linspace(0.0, w.horizon, count)
    return np.unique(np.concatenate([t, w.tau])), w.horizon / (count - 1)


def witness_slack(obs: Obstacles, ws, w: Witness, r: float, speed: float) -> float:
    """Proven lower bound of the witness's clearance minus r_d over all of [0, t_c].

    Samples at most dt apart; between samples every clearance changes at most at the rate
    L_c + v_j (sd is 1-Lipschitz in the point and in the obstacle's offset).
    """
    t, dt = sample_times(w)
    x = w(t)
    worst = float(ws_margin(ws, x, r).min()) - speed * dt / 2
    if obs.count:
        sd = obs.signed_distance(x, t) - r
        v = obs.speed_bound()
        worst = min(worst, float((sd.min(axis=0) - (speed + v) * dt / 2).min()))
    return worst


def check_feasible(obs, ws, w: Witness, r: float, speed: float, **kw) -> InfeasibilityResult:
    assert witness_slack(obs, ws, w, r, speed) >= 0.0, "test bug: the witness is not valid"
    res = prove_infeasible(obs, ws, w.P[0], w.P[-1], w.horizon, r, speed, **kw)
    assert res.status == "undecided", f"false infeasible: {res.reason}"
    return res


def check_sealed(obs, ws, cs, ct, horizon, r, speed, **kw) -> InfeasibilityResult:
    res = prove_infeasible(obs, ws, cs, ct, horizon, r, speed, **kw)
    assert res.status == "infeasible", res.reason  # within the default budget, counted in work
    assert res.reason
    return res


# ----------------------------------------------------------------------------------------
# Random feasible tasks: random obstacles grown until they almost touch a witness
def random_motion(rng: np.random.Generator, n: int, horizon: float) -> dict[str, Any]:
    kind = rng.choice(["static", "static", "osc", "vel", "wp"])
    if kind == "osc":
        return {
            "osc": (int(rng.integers(n)), rng.uniform(-1, 1), rng.uniform(1, 6), rng.uniform(-3, 3))
        }
    if kind == "vel":
        return {"vel": rng.uniform(-0.4, 0.4, n)}
    if kind == "wp":
        k = int(rng.integers(2, 5))
        times = np.sort(rng.uniform(-0.2 * horizon, 1.2 * horizon, k))
        times = times + 1e-3 * np.arange(k)
        return {"wp": (times, rng.uniform(-0.8, 0.8, (k, n)))}
    return {}


def random_feasible(seed: int, n: int, ball: bool | None = None, kinds: set | None = None):
    """A random feasible task; ``kinds`` (when given) collects what it is made of: the
    workspace ("ball"/"box workspace"), "wait"/"no wait" and each obstacle's shape and motion
    ("ball static", "box osc", ...)."""
    rng = np.random.default_rng(seed)
    r = float(rng.uniform(0.05, 0.2))
    size = float(rng.uniform(2.0, 5.0 if n == 2 else 3.0))
    ball = bool(rng.integers(2)) if ball is None else ball
    if ball:
        ws = ball_ws(np.zeros(n), size / 2)

        def inside(k):
            d = rng.normal(size=(k, n))
            d /= np.linalg.norm(d, axis=1, keepdims=True)
            return d * (size / 2 - 2 * r) * rng.uniform(0, 1, (k, 1)) ** (1 / n)

    else:
        ws = box_ws(np.zeros(n), np.full(n, size))

        def inside(k):
            return rng.uniform(2 * r, size - 2 * r, (k, n))

    pts = inside(int(rng.integers(2, 5)))
    k = len(pts)
    durations = rng.uniform(0.3, 2.0, k - 1)
    times = np.concatenate([[0.0], np.cumsum(durations)])
    if rng.integers(3) == 0:  # a wait somewhere
        i = int(rng.integers(k))
        pts = np.insert(pts, i, pts[i], axis=0)
        times = np.insert(times, i + 1, times[i] + rng.uniform(0.2, 1.0))
        times[i + 2 :] += times[i + 1] - times[i]
    w = Witness(pts, times)
    speed = w.speed * (1 + 1e-6)
    items: list[dict[str, Any]] = []
    for j in range(int(rng.integers(3, 14))):
        c = inside(1)[0] + rng.normal(0, 0.3, n)
        it: dict[str, Any] = {"name": f"ob{j}"}
        if rng.integers(2):
            it["ball"] = (c, float(rng.uniform(0.05, 0.6)))
        else:
            h = rng.uniform(0.03, 0.6, n)
            it["box"] = (c - h, c + h)
        it.update(random_motion(rng, n, w.horizon))
        one = make_obstacles([it], n)
        slack = witness_slack(one, ws, w, r, speed)
        if slack < 0:
            continue
        # grow it until it nearly touches the witness (keep a tiny proven slack)
        grow = slack * float(rng.uniform(0.9, 0.999))
        for _ in range(30):
            trial = dict(it)
            if "ball" in it:
                trial["ball"] = (it["ball"][0], it["ball"][1] + grow)
            else:
                g = grow / math.sqrt(n)
                trial["box"] = (it["box"][0] - g, it["box"][1] + g)
            if witness_slack(make_obstacles([trial], n), ws, w, r, speed) >= 0:
                it = trial
                break
            grow /= 2
        items.append(it)
    if kinds is not None:
        kinds.add(f"{'ball' if ws.ball is not None else 'box'} workspace")
        kinds.add("wait" if len(w.P) > k else "no wait")
        for it in items:
            motion = next((m for m in ("osc", "vel", "wp") if m in it), "static")
            kinds.add(f"{'ball' if 'ball' in it else 'box'} {motion}")
    return make_obstacles(items, n), ws, w, r, speed


# The kinds a random task is made of (random_feasible's ``kinds``): every one of them is in
# each sweep below, so a smaller sweep still tries every combination the generator makes.
KINDS = {f"{s} {m}" for s in ("ball", "box") for m in ("static", "osc", "vel", "wp")} | {
    "ball workspace", "box workspace", "wait", "no wait"
}  # fmt: skip


# The random sweep's seeds (task 1000 n + seed). The first 19 2-D and 10 3-D seeds hold each
# kind of KINDS at least 4 times in each dimension and run every line-to-line step (arc) of
# the prover that 24 and 12 seeds ran (834 and 819 arcs in proof/infeasibility, traced): what
# 110 and 45 seeds tried, at under a fifth of the work. Of the 19 2-D ones, these 13 still do
# both (all 858 arcs the 19 run, tools/prover_trace.py), and hold tasks that a prover with
# r_d 15 % too large fails (seeds 6, 16), or L_c 20 % (6, 13, 16) or 40 % too small (0, 6,
# 10, 13, 16; issue 23's sixth pass), at 0.6 of the 19's CPU; no 3-D seed can go.
SWEEP_SEEDS = {2: (0, 2, 3, 4, 6, 8, 9, 10, 11, 13, 16, 17, 18), 3: tuple(range(10))}


@pytest.mark.parametrize("n", [2, 3])
def test_random_feasible_tasks_never_fire(n: int) -> None:
    # Every task is a boundary case (its obstacles grown to almost touch the witness); the
    # seeds hold each kind of KINDS at least 4 times in each dimension (asserted; see
    # SWEEP_SEEDS for what else they were chosen for)
    seen: collections.Counter[str] = collections.Counter()
    for seed in SWEEP_SEEDS[n]:
        kinds: set[str] = set()
        obs, ws, w, r, speed = random_feasible(1000 * n + seed, n, kinds=kinds)
        seen.update(kinds)
        check_feasible(obs, ws, w, r, speed, time_budget_s=0.1, max_depth=6)
    assert set(seen) == KINDS and min(seen.values()) >= 4, seen


FULL_DEPTH_SEEDS = (7000, 7002, 7021, 7023)  # n = 2 + seed % 2: two tasks per dimension


def test_random_feasible_tasks_full_depth() -> None:
    # The finest cells (r_d / 32) within a larger budget: two tasks per dimension, together
    # holding every kind of KINDS (asserted); the sweep above repeats each kind many times.
    # Each of these four splits leaves down to the finest lattice level within its 0.6 s of
    # work (the 3-D tasks before, 7001 and 7003, took four times the CPU of these two, and
    # 7001 never got there); chosen among seeds 7000-7029, and a prover with L_c 20 % or 40 %
    # too small still fails the test (on 7002, as it did on the tasks before).
    seen: set[str] = set()
    for seed in FULL_DEPTH_SEEDS:
        n = 2 + seed % 2
        obs, ws, w, r, speed = random_feasible(seed, n, kinds=seen)
        check_feasible(obs, ws, w, r, speed, time_budget_s=0.6)
    assert seen == KINDS, KINDS - seen


# ----------------------------------------------------------------------------------------
# The prover's work on the hand-built feasible tasks below (walls with 2.2 r_d openings, doors
# open long enough, the moving gap, the example specs), as a factor of the budgets they had
# (1.0, 1.5, 1.5 and 1.0 s). Traced line to line (`tools/prover_arcs.py --scale 1 0.5 --tests
# ... --keep ...`, the command in docs/architecture.md), those four tests at half their
# budgets with the rest of this file run all 1024 arcs of proof/infeasibility that the file
# ran at full budgets; at a quarter they miss the finer bucket grid (prover.py 312-315).
HALF = 0.5
# The moving gap and the example specs at half of that again (issue 23's sixth pass,
# docs/architecture.md): with it, and the generated families' feasible tasks at half theirs,
# the two files still run all 1026 arcs they ran before (`tools/prover_trace.py`),
# every answer is the same, and a prover that inflates r_d by 15 % or shrinks L_c by 20 % or
# 40 % fails each test it failed before (the finer bucket grid, prover.py 312-315, which
# these two no longer reach, is reached by the doors and the sealed families). Kept: the
# doors (at a quarter the door open in [8, 20] s no longer fails with L_c 20 % too small),
# the walls and the grid worlds (they refine to the end within less: the same work) and the
# random sweep (as much work at half).
QUARTER = 0.5 * HALF


# ----------------------------------------------------------------------------------------
# Walls with openings
def wall_task(rng: np.random.Generator, n: int, width: float, height: float | None = None):
    """A wall across axis a of a box workspace with one opening (2-D) or window (3-D)."""
    r = float(rng.uniform(0.05, 0.15))
    size = float(rng.uniform(2.0, 4.0))
    a = int(rng.integers(n))
    others = [i for i in range(n) if i != a]
    xw = size * float(rng.uniform(0.35, 0.65))
    th = float(rng.uniform(0.02, 0.4))
    gc = rng.uniform(0.5, size - 0.5, n)  # opening center (other axes)
    dims = [width * r] + ([height * r] if n == 3 else [])
    dims = dims if n == 2 or rng.integers(2) else dims[::-1]
    items = []
    for k, ax in enumerate(others):
        for side in (0, 1):
            lo, hi = np.zeros(n), np.full(n, size)
            lo[a], hi[a] = xw - th / 2, xw + th / 2
            if side == 0:
                hi[ax] = gc[ax] - dims[k] / 2
            else:
                lo[ax] = gc[ax] + dims[k] / 2
            items.append({"name": f"wall-{'ab'[side]}{k}", "box": (lo, hi)})
    ws = box_ws(np.zeros(n), np.full(n, size))
    cs, ct = gc.copy(), gc.copy()
    cs[a], ct[a] = (
        rng.uniform(2 * r, xw - th / 2 - 2 * r),
        rng.uniform(xw + th / 2 + 2 * r, size - 2 * r),
    )
    jitter = rng.uniform(-0.3, 0.3, n)
    jitter[a] = 0
    s0 = np.clip(cs + jitter, 2 * r, size - 2 * r)
    t0 = np.clip(ct - jitter, 2 * r, size - 2 * r)
    pts = [s0, cs, ct, t0]
    return make_obstacles(items, n), ws, r, pts


@pytest.mark.parametrize("n", [2, 3])
def test_walls_with_openings_of_2_2_rd_never_fire(n: int) -> None:
    # 12 2-D and 6 3-D walls, the first opening exactly 2.2 r_d (the narrowest that must pass),
    # the others up to 3 r_d, each wall across a random axis with the opening anywhere on it
    rng = np.random.default_rng(5 + n)
    for i in range(12 if n == 2 else 6):
        width = 2.2 if i == 0 else float(rng.uniform(2.2, 3.0))
        obs, ws, r, pts = wall_task(rng, n, width, float(rng.uniform(2.2, 3.0)))
        times = np.cumsum([0.0, *rng.uniform(0.5, 2.0, 3)])
        w = Witness(pts, times)
        check_feasible(obs, ws, w, r, w.speed * (1 + 1e-6), time_budget_s=1.0 * HALF)


@pytest.mark.parametrize("n", [2, 3])
def test_walls_with_openings_of_1_9_rd_are_sealed(n: int) -> None:
    rng = np.random.default_rng(50 + n)
    for i in range(12 if n == 2 else 6):
        width = 1.9 if i == 0 else float(rng.uniform(1.2, 1.9))
        height = float(rng.uniform(1.0, 4.0))  # a 3-D window: only one side need be narrow
        obs, ws, r, pts = wall_task(rng, n, width, height)
        res = check_sealed(obs, ws, pts[0], pts[-1], 100.0, r, 10.0)
        assert set(res.blocking) & set(obs.names)


def test_opening_reason_names_the_two_walls() -> None:
    r, gap = 0.1, 0.19
    items = [
        {"name": "wall-a", "box": ([4.9, 0.0], [5.1, 5 - gap / 2])},
        {"name": "wall-b", "box": ([4.9, 5 + gap / 2], [5.1, 10.0])},
    ]
    res = check_sealed(make_obstacles(items, 2), box_ws([0, 0], [10, 10]), [1, 5], [9, 5], 20, r, 2)
    assert "opening between wall-a and wall-b is 0.19 m < 2 r_d = 0.2 m" in res.reason
    assert set(res.blocking) == {"wall-a", "wall-b"}
    assert res.blocked_boxes.ndim == 3 and res.blocked_boxes.shape[1:] == (2, 2)
    assert len(res.blocked_boxes) and len(res.reachable_boxes) <= 2000
    # the reachable set stays on S's side of the wall
    assert res.reachable_boxes[:, 0, 0].max() < 5.0


@pytest.mark.parametrize("width", [1.9, 2.1])
def test_gap_between_two_balls(width: float) -> None:
    r, big = 0.1, 1.0
    d = 2 * big + width * r
    items = [
        {"name": "b1", "ball": ([5, 5 - d / 2], big)},
        {"name": "b2", "ball": ([5, 5 + d / 2], big)},
        {"name": "wa", "box": ([4.95, 0], [5.05, 5 - d / 2])},
        {"name": "wb", "box": ([4.95, 5 + d / 2], [5.05, 10])},
    ]
    obs, ws = make_obstacles(items, 2), box_ws([0, 0], [10, 10])
    if width < 2:
        res = check_sealed(obs, ws, [1, 5], [9, 5], 20, r, 2)
        assert "opening between b1 and b2 is 0.19 m" in res.reason
    else:
        w = Witness([[1, 5], [5, 5], [9, 5]], [0, 5, 10])
        check_feasible(obs, ws, w, r, w.speed * 1.000001)


@pytest.mark.parametrize("width", [1.9, 2.3])
def test_gap_to_a_ball_workspace(width: float) -> None:
    """A wall leaves a gap of width * r_d to the boundary of a ball workspace."""
    r = 0.1
    obs = make_obstacles([{"name": "w", "box": ([-0.1, -5 + width * r], [0.1, 10])}], 2)
    ws = ball_ws([0, 0], 5.0)
    if width < 2:
        res = check_sealed(obs, ws, [-3, 0], [3, 0], 20, r, 2)
        assert "w" in res.blocking
    else:
        y = -5 + r + (width - 2) * r / 2  # the middle of the band of centers under the wall
        pts = [[-3, 0], [-0.3, y + 0.015], [0, y], [0.3, y + 0.015], [3, 0]]
        w = Witness(pts, [0, 5, 5.3, 5.6, 10.6])
        check_feasible(obs, ws, w, r, w.speed * 1.000001)


# ----------------------------------------------------------------------------------------
# Doors
def door_task(t_open: float, t_close: float, ramp: float = 0.1, partial: float = 1.0):
    """A 2 m thick wall at x in [4, 6] with a 0.6 m slot; a door fills the slot and slides out
    of it (lifted by ``partial`` times its height + 1 m) during [t_open - ramp, t_close +
    ramp]."""
    y0, y1 = 4.7, 5.3
    lift = partial * (y1 - y0) + (1.0 if partial >= 1 else 0.0)
    times = [t_open - ramp, t_open, t_close, t_close + ramp]
    items = [
        {"name": "wall-south", "box": ([4, 0], [6, y0])},
        {"name": "wall-north", "box": ([4, y1], [6, 10])},
        {
            "name": "door",
            "box": ([4, y0], [6, y1]),
            "wp": (times, [[0, 0], [0, lift], [0, lift], [0, 0]]),
        },
    ]
    return make_obstacles(items, 2), box_ws([0, 0], [10, 10])


@pytest.mark.parametrize(
    ("t_open", "t_close", "horizon"), [(5, 8, 12), (2, 4.5, 9), (8, 20, 11.5), (0.3, 30, 5)]
)
def test_door_open_long_enough_never_fires(t_open: float, t_close: float, horizon: float) -> None:
    r, speed = 0.1, 1.0
    obs, ws = door_task(t_open, t_close)
    # wait before the slot, cross while the door is up, go on to T
    a = max(t_open + 0.05, 0.9)
    pts = [[3, 5], [3.85, 5], [3.85, 5], [6.15, 5], [7, 5], [7, 5]]
    times = [0, 0.85, a, a + 2.3, a + 2.3 + 0.85, horizon]
    w = Witness(pts, times)
    check_feasible(obs, ws, w, r, max(speed, w.speed * 1.000001), time_budget_s=1.5 * HALF)


def test_doors_that_never_open_long_enough_are_sealed() -> None:
    r, speed = 0.1, 1.0
    cases = {
        "opens for 0.7 s, crossing takes 2.2 s": door_task(5, 5.5),
        "opens too late for t_c": door_task(9, 20),
        "opens to 1.8 r_d only": door_task(5, 20, partial=1.8 * r / 0.6),
        "never opens before t_c": door_task(50, 60),
    }
    for obs, ws in cases.values():
        res = check_sealed(obs, ws, [3, 5], [7, 5], 11, r, speed)
        assert "wall-south" in res.blocking or "wall-north" in res.blocking


def test_moving_wall_with_a_moving_gap() -> None:
    """An oscillating wall whose gap sweeps across: feasible with timing, sealed if narrow."""
    r = 0.1
    for width, feasible in [(3.0, True), (1.2, False)]:
        gap = width * r
        # fast and wide when feasible; slow when sealed (a fast narrow gap is out of reach:
        # the obstacle's motion within one time slab blurs the gap)
        osc = (1, 1.5, 8.0, 0.0) if feasible else (1, 0.5, 20.0, 0.0)
        items = [
            {"name": "wall-low", "box": ([4.9, -2], [5.1, 5 - gap / 2]), "osc": osc},
            {"name": "wall-high", "box": ([4.9, 5 + gap / 2], [5.1, 12]), "osc": osc},
        ]
        obs, ws = make_obstacles(items, 2), box_ws([0, 0], [10, 10])
        if feasible:
            # the gap center is 5 + 1.5 sin(2 pi t / 8); cross the wall following it
            y1, y2 = (5 + 1.5 * math.sin(2 * math.pi * t / 8) for t in (3.9, 4.1))
            w = Witness([[1, 5], [4.7, y1], [5.3, y2], [9, 5]], [0, 3.9, 4.1, 7.8])
            check_feasible(obs, ws, w, r, w.speed * 1.000001, time_budget_s=1.5 * QUARTER)
        else:
            check_sealed(obs, ws, [1, 5], [9, 5], 10, r, 2.0)


# ----------------------------------------------------------------------------------------
# Deadlines
def test_deadlines_too_short() -> None:
    r = 0.1
    ws = box_ws([0, 0], [10, 10])
    res = check_sealed(make_obstacles([], 2), ws, [1, 5], [9, 5], 2.0, r, 2.0)
    assert res.reason.startswith("reaching T by t_c needs a speed above L_c = 2 m/s")
    # around a wall: the straight line is 2 m, every way around at least 9 m
    wall = make_obstacles([{"name": "wall", "box": ([4.9, 1], [5.1, 10])}], 2)
    res = check_sealed(wall, ws, [4, 5], [6, 5], 2.5, r, 2.0)
    assert "needs a speed above L_c = 2 m/s" in res.reason and "wall" in res.blocking
    w = Witness([[4, 5], [4.7, 0.8], [5.3, 0.8], [6, 5]], [0, 3, 3.5, 6.5])
    check_feasible(wall, ws, w, r, w.speed * 1.000001)
    # 3-D, with a ball workspace
    ws3 = ball_ws([0, 0, 0], 3.0)
    res = check_sealed(make_obstacles([], 3), ws3, [-2, 0, 0], [2, 0, 0], 1.0, r, 3.9)
    assert "speed" in res.reason


# ----------------------------------------------------------------------------------------
# Grid worlds against a brute force
def grid_world(rng: np.random.Generator, n: int, cells: int, density: float):
    h = 1.0 / cells
    occ = rng.random((cells,) * n) < density
    free = np.argwhere(~occ)
    if len(free) < 2:
        return None
    i, j = rng.choice(len(free), 2, replace=False)
    s_cell, t_cell = free[i], free[j]
    items = []
    for k, c in enumerate(np.argwhere(occ)):
        items.append({"name": f"cell{k}", "box": (c * h, (c + 1) * h)})
    obs = make_obstacles(items, n) if items else make_obstacles([], n)
    return obs, occ, (s_cell + 0.5) * h, (t_cell + 0.5) * h


def grid_connected(ok: np.ndarray, start: tuple[int, ...], goal: tuple[int, ...]) -> bool:
    """Whether start and goal are joined by True entries of ``ok`` across faces: scipy's
    connected-component labelling (its default structure joins the 2 n face neighbours), in
    C and independent of pinstt (the breadth-first search in numpy it replaces gave the same
    answers on every world of the test, at several times the CPU)."""
    if not ok[start] or not ok[goal]:
        return False
    labels, _ = ndimage.label(ok)
    return bool(labels[start] == labels[goal])


def clearance_grid(obs: Obstacles, n: int, step: float, reach: float) -> np.ndarray:
    """A uniform grid of centers in [0, 1]^n: the clearance of each from the workspace's
    complement and every obstacle box, exact wherever it is <= ``reach`` (above that only
    known to be > ``reach``: a box is measured on the grid points within ``reach`` of it)."""
    m = int(round(1.0 / step))
    axis = np.arange(m + 1) * step
    grid = np.stack(np.meshgrid(*[axis] * n, indexing="ij"), -1)
    clear = np.minimum(grid.min(-1), (1 - grid).min(-1))  # to the workspace's boundary
    for lo, hi in zip(obs.center - obs.half, obs.center + obs.half, strict=True):
        a = np.clip(np.floor((lo - reach) / step).astype(int), 0, m)
        b = np.clip(np.ceil((hi + reach) / step).astype(int) + 1, 0, m + 1)
        box = tuple(slice(i, j) for i, j in zip(a, b, strict=True))
        pts = grid[box]
        q = np.maximum(np.maximum(lo - pts, 0), pts - hi)
        clear[box] = np.minimum(clear[box], np.sqrt((q**2).sum(-1)))
    return clear


def brute_force_connected(clear: np.ndarray, cs, ct, r: float, step: float, margin: float):
    """BFS over the grid of centers of :func:`clearance_grid` with clearance >= r + margin.

    With margin = +step, neighbouring centers (step apart) are joined by a segment of clearance
    >= r: a path exists. With margin = -step, no sampled path means none at this resolution.
    (``clear`` must be exact up to r + margin.)
    """
    start = tuple(int(v) for v in np.round(np.asarray(cs) / step))
    goal = tuple(int(v) for v in np.round(np.asarray(ct) / step))
    return grid_connected(clear >= r + margin, start, goal)


def cell_connected(occ: np.ndarray, cs, ct) -> bool:
    """Free cells joined across faces (what the geometry gives for r_d < half a cell)."""
    cells = occ.shape[0]
    s = tuple(int(v) for v in np.asarray(cs) * cells)
    t = tuple(int(v) for v in np.asarray(ct) * cells)
    return grid_connected(~occ, s, t)


@pytest.mark.parametrize(("n", "cells", "step"), [(2, 10, 0.005), (3, 5, 0.025)])
def test_grid_worlds_agree_with_brute_force(n: int, cells: int, step: float) -> None:
    """Random unions of grid cells, r_d = 0.3 cell: the answer is clear-cut (a one-cell
    corridor leaves a 0.4-cell band of centers; cells meeting at an edge or corner only leave
    none), and the brute force must agree with itself at +-step margins."""
    rng = np.random.default_rng(17 + n)
    r = 0.3 / cells
    want = {True: 12 if n == 2 else 6, False: 12 if n == 2 else 6}
    decided = {True: 0, False: 0}
    for _ in range(200):
        if all(decided[k] >= want[k] for k in want):
            break
        world = grid_world(rng, n, cells, float(rng.uniform(0.25, 0.5 if n == 2 else 0.6)))
        if world is None:
            continue
        obs, occ, cs, ct = world
        # a world whose kind is already counted is skipped before its brute force (the cell
        # BFS is cheap; the two brute forces take 20-30 ms a world): the worlds checked are
        # those the brute force would have picked, as every world asserts the three agree
        cells_joined = cell_connected(occ, cs, ct)
        if decided[cells_joined] >= want[cells_joined]:
            continue
        clear = clearance_grid(obs, n, step, reach=r + step)  # one map for both margins
        strict = brute_force_connected(clear, cs, ct, r, step, margin=step)
        loose = brute_force_connected(clear, cs, ct, r, step, margin=-step)
        assert strict == loose == cells_joined  # a clear-cut case
        budget = 0.15 if strict else 2.5  # an unprovable case runs until its budget
        res = prove_infeasible(
            obs, box_ws(np.zeros(n), np.ones(n)), cs, ct, 100.0, r, 10.0, time_budget_s=budget
        )
        if strict:
            assert res.status == "undecided", res.reason  # soundness
        else:
            assert res.status == "infeasible"  # decisiveness on a clear-cut case
        decided[strict] += 1
    assert decided == want, decided


# ----------------------------------------------------------------------------------------
# Interface
def test_result_fields_and_undecided_cases() -> None:
    obs = make_obstacles([{"name": "rock", "ball": ([5, 5], 1.0)}], 2)
    ws = box_ws([0, 0], [10, 10])
    res = prove_infeasible(obs, ws, [1, 5], [9, 5], 10.0, 0.1, 2.0)
    assert res.status == "undecided" and res.blocking == ()
    assert res.cells > 0 and res.elapsed_s >= 0 and res.reachable_boxes.shape[1:] == (2, 2)
    obs4 = make_obstacles([], 4)
    res = prove_infeasible(obs4, box_ws(np.zeros(4), np.ones(4)), [0.2] * 4, [0.8] * 4, 1, 0.1, 5)
    assert res.status == "undecided" and "n = 4" in res.reason


def test_many_obstacles_stay_fast() -> None:
    """3000 small static balls and a sealing wall: still proved quickly."""
    rng = np.random.default_rng(3)
    pts = rng.uniform(0, 10, (6000, 2))
    pts = pts[(np.abs(pts[:, 1] - 5) > 2) & (np.abs(pts[:, 0] - 5) > 0.3)][:3000]
    items: list[dict[str, Any]] = [{"ball": (c, 0.02)} for c in pts]
    items += [
        {"name": "wall-a", "box": ([4.9, 0], [5.1, 4.905])},
        {"name": "wall-b", "box": ([4.9, 5.095], [5.1, 10])},
    ]
    obs = make_obstacles(items, 2)
    ws = box_ws([0, 0], [10, 10])
    cs, ct = np.array([1.0, 5.0]), np.array([9.0, 5.0])
    res = check_sealed(obs, ws, cs, ct, 50, 0.1, 2.0)
    assert {"wall-a", "wall-b"} <= set(res.blocking)


SPEC_FILES = sorted((Path(__file__).parent.parent / "specs").glob("*.yaml"))


@pytest.mark.parametrize("path", SPEC_FILES, ids=[p.stem for p in SPEC_FILES])
def test_spec_files_are_not_called_infeasible(path: Path) -> None:
    from pinstt_cli import load_spec
    from pinstt_cli.spec import agent_specs

    for one in agent_specs(load_spec(path)):  # a fleet's agents each as one robot
        task = one.task
        speed = one.tube.lipschitz.center
        res = prove_infeasible(
            Obstacles.from_task(task),
            task.workspace,
            task.start.center,
            task.target.center,
            task.horizon,
            task.min_radius,
            speed,
            time_budget_s=1.0 * QUARTER,
        )
        assert res.status == "undecided", (path.name, res.reason)
