"""Route search (pinstt_cli.learn.route): generated tasks with closed-form walls and doors.

Every returned route is checked independently of the search: the piecewise-linear route
(linear in time between its points) is sampled densely in space and time and its clearance
(``Obstacles.signed_distance`` at the sample's time, and the workspace boundary) must stay
>= r_min everywhere and >= r_min + margin away from the first and last segment; the speed
between points must respect the bound; the endpoints and the end times are exact.
"""

from __future__ import annotations

import math
from types import SimpleNamespace as NS
from typing import Any

import numpy as np
import pytest
from obstacle_helpers import make_obstacles

from pinstt_cli.geometry import Obstacles
from pinstt_cli.learn.route import Route, RouteSearch, find_routes, straight_line_clear

SPEED = 5.0
MARGIN = 0.02


# ---------------------------------------------------------------------------------------------
# task builders


def box_ws(lo: tuple[float, ...], hi: tuple[float, ...]) -> Any:
    return NS(box=NS(lower=tuple(lo), upper=tuple(hi)), ball=None)


def ball_ws(c: tuple[float, ...], r: float) -> Any:
    return NS(box=None, ball=NS(center=tuple(c), radius=r))


def task(items, n, ws, cs, ct, *, r=0.25, horizon=10.0, r_min=0.1, margin=MARGIN, speed=SPEED):
    return dict(
        obs=make_obstacles(items, n), ws=ws, cs=cs, ct=ct, r=r, horizon=horizon, r_min=r_min,
        margin=margin, speed=speed,
    )  # fmt: skip


def serpentine(sealed: bool = False) -> dict[str, Any]:
    """Three 0.2 m walls across a 10 x 6 box, gaps alternating top (y > 4.5) / bottom (y < 1.5)."""
    top = 6.0 if sealed else 4.5
    items = [
        dict(box=((2.4, 0), (2.6, top))),
        dict(box=((4.9, 1.5), (5.1, 6))),
        dict(box=((7.4, 0), (7.6, 4.5))),
    ]
    return task(items, 2, box_ws((0, 0), (10, 6)), (1, 1), (9, 1))


def tunnel() -> dict[str, Any]:
    """A 0.4 m tunnel (2.6 < y < 3.0) through a 4 m long block, away from the straight line."""
    items = [dict(box=((3, 0), (7, 2.6))), dict(box=((3, 3.0), (7, 4)))]
    return task(items, 2, box_ws((0, 0), (10, 4)), (1, 1), (9, 1))


def narrow_door(offset: float = 0.013, moving: bool = False) -> dict[str, Any]:
    """A 0.4 m door with margin 0.06: a band of centers 0.08 m wide (needs a refined grid)."""
    y0 = 2.8 + offset
    items = [dict(box=((4.9, 0), (5.1, y0))), dict(box=((4.9, y0 + 0.4), (5.1, 6)))]
    if moving:  # a panel shuts the door except for 4.0 < t < 6.0
        times, offs = [0, 3.8, 4.0, 6.0, 6.2], [[0, 0], [0, 0], [0, 1.0], [0, 1.0], [0, 0]]
        items.append(dict(box=((4.9, y0 - 0.1), (5.1, y0 + 0.5)), wp=(times, offs)))
    return task(items, 2, box_ws((0, 0), (10, 6)), (2, 3), (8, 3.5), margin=0.06)


def window3d(sealed: bool = False) -> dict[str, Any]:
    """A wall x in [2.9, 3.1] with a 1 m window 2.5 < y < 3.5, 1.5 < z < 2.5."""
    x0, x1 = 2.9, 3.1
    items = [
        dict(box=((x0, 0, 0), (x1, 2.5, 4))),
        dict(box=((x0, 3.5, 0), (x1, 6, 4))),
        dict(box=((x0, 2.5, 0), (x1, 3.5, 1.5))),
        dict(box=((x0, 2.5, 2.5), (x1, 3.5, 4))),
    ]
    if sealed:
        items.append(dict(box=((x0, 2.4, 1.4), (x1, 3.6, 2.6))))
    return task(items, 3, box_ws((0, 0, 0), (6, 6, 4)), (1, 1, 1), (5, 1, 3))


def pillar3d() -> dict[str, Any]:
    """A 2 x 2 pillar over the whole height: routes on both sides (y < 2 or y > 4)."""
    items = [dict(box=((4, 2, 0), (6, 4, 4)))]
    return task(items, 3, box_ws((0, 0, 0), (10, 6, 4)), (1, 3, 2), (9, 3, 2))


def pillar2d() -> dict[str, Any]:
    return task([dict(ball=((5, 3), 1.0))], 2, box_ws((0, 0), (10, 6)), (1, 3), (9, 3))


DOOR = (4.2, 5.2)


def door(horizon: float = 10.0, opens: float = DOOR[0], shuts: float = DOOR[1], **kw):
    """A wall x in [4.9, 5.1] whose door 2.5 < y < 3.5 is open (panel slid by 1.3 m) only in
    [opens, shuts]; the panel moves in 0.2 s."""
    wall = [dict(box=((4.9, 0), (5.1, 2.5))), dict(box=((4.9, 3.5), (5.1, 6)))]
    times = [0, opens - 0.2, opens, shuts, shuts + 0.2]
    offs = [[0, 0], [0, 0], [0, 1.3], [0, 1.3], [0, 0]]
    panel = dict(box=((4.9, 2.4), (5.1, 3.6)), wp=(times, offs))
    return task(wall + [panel], 2, box_ws((0, 0), (10, 6)), (2, 3), (8, 3), horizon=horizon, **kw)


def ring(sealed: bool = False) -> dict[str, Any]:
    """24 balls (r 0.3) on a circle of radius 2.5, 0.05 m apart; the one at 90 deg is missing."""
    items = []
    for k in range(24):
        if k == 6 and not sealed:
            continue
        a = math.radians(15 * k)
        items.append(dict(ball=((2.5 * math.cos(a), 2.5 * math.sin(a)), 0.3)))
    return task(items, 2, ball_ws((0, 0), 5.0), (0, 0), (4, 0), r=0.3)


GAP_AMP, GAP_PERIOD = 2.0, 8.0


def moving_wall() -> dict[str, Any]:
    """A wall x in [4.9, 5.1] with a 1 m gap centered at y = 3 + 2 sin(2 pi t / 8)."""
    osc = (1, GAP_AMP, GAP_PERIOD, 0.0)
    items = [
        dict(box=((4.9, -10), (5.1, 2.5)), osc=osc),
        dict(box=((4.9, 3.5), (5.1, 16)), osc=osc),
    ]
    return task(items, 2, box_ws((0, 0), (10, 6)), (2, 3), (8, 3))


def lattice() -> dict[str, Any]:
    """1521 balls (r 0.1) on a 0.5 m lattice: 0.3 m gaps, centers only on a staircase."""
    items = [dict(ball=((0.5 * i, 0.5 * j), 0.1)) for i in range(1, 40) for j in range(1, 40)]
    ws = box_ws((0, 0), (20, 20))
    return task(items, 2, ws, (0.75, 0.75), (19.25, 19.25), r=0.12, horizon=20.0, r_min=0.05)


def patrol() -> dict[str, Any]:
    """specs/patrol-waypoints.yaml: a pillar and a guard on waypoints in a ball workspace."""
    guard = dict(ball=((1.8, -1.5), 0.4), wp=([0, 4, 7, 10], [[0, 0], [0, 2.5], [0, 2.5], [0, 0]]))
    items = [dict(ball=((0, 0), 0.8)), guard]
    return task(items, 2, ball_ws((0, 0), 5), (-3, -1), (3, 1), r=0.3, r_min=0.15)


def search(t: dict[str, Any], **kw: Any) -> RouteSearch:
    kw.setdefault("margin", t["margin"])
    return find_routes(
        t["obs"], t["ws"], t["cs"], t["ct"], t["r"], t["r"], t["horizon"], t["r_min"],
        kw.pop("speed", t["speed"]), **kw,
    )  # fmt: skip


# ---------------------------------------------------------------------------------------------
# independent checks


def ws_margin(x: np.ndarray, ws: Any) -> np.ndarray:
    if ws.ball is not None:
        return ws.ball.radius - np.linalg.norm(x - np.asarray(ws.ball.center), axis=1)
    lo, hi = np.asarray(ws.box.lower), np.asarray(ws.box.upper)
    return np.minimum((x - lo).min(axis=1), (hi - x).min(axis=1))


def nearby(obs: Obstacles, x: np.ndarray, reach: float = 1.0) -> Obstacles:
    """The obstacles within ``reach`` of the points' bounding box, when all are static balls
    (any other set is returned whole)."""
    if obs.count < 100 or obs.wp_index or obs.speed_bound().any() or obs.is_box.any():
        return obs
    lo, hi = x.min(axis=0) - reach, x.max(axis=0) + reach
    keep = np.all(
        (obs.center + obs.radius[:, None] >= lo) & (obs.center - obs.radius[:, None] <= hi), axis=1
    )
    k, n = int(keep.sum()), obs.dim
    return Obstacles(
        tuple(np.asarray(obs.names)[keep]), obs.is_box[keep], obs.center[keep], obs.half[keep],
        obs.radius[keep], np.zeros((k, n)), np.zeros(k), np.zeros(k), np.zeros((k, n)), (), (), (),
    )  # fmt: skip


def clearance(t: dict[str, Any], x: np.ndarray, times: np.ndarray) -> np.ndarray:
    out = ws_margin(x, t["ws"])
    obs = nearby(t["obs"], x)
    if obs.count:
        out = np.minimum(out, obs.signed_distance(x, times).min(axis=1))
    return out


def dense_segment(route: Route, i: int, step: float = 0.004, dt: float = 0.01):
    p, q = route.points[i], route.points[i + 1]
    ta, tb = route.times[i], route.times[i + 1]
    count = int(min(max(np.linalg.norm(q - p) / step, (tb - ta) / dt, 8), 40000)) + 1
    f = np.linspace(0.0, 1.0, count)
    return p + f[:, None] * (q - p), ta + f * (tb - ta)


def check_route(t: dict[str, Any], route: Route) -> None:
    times, pts = route.times, route.points
    n = len(t["cs"])
    assert pts.shape == (len(times), n) and route.clearance.shape == times.shape
    assert 2 <= len(times) <= 200
    assert times[0] == 0.0 and times[-1] == t["horizon"]
    assert np.all(np.diff(times) > 0)
    assert np.array_equal(pts[0], np.asarray(t["cs"], float))
    assert np.array_equal(pts[-1], np.asarray(t["ct"], float))
    speed = np.linalg.norm(np.diff(pts, axis=0), axis=1) / np.diff(times)
    assert speed.max() <= t["speed"] * (1 + 1e-9)
    np.testing.assert_allclose(route.clearance, clearance(t, pts, times), atol=1e-12)
    last = len(times) - 2
    for i in range(len(times) - 1):
        x, s = dense_segment(route, i)
        c = clearance(t, x, s)
        assert c.min() >= t["r_min"], (route.label, i, c.min())
        if 0 < i < last:  # off the joins to the exact start and target centers
            assert c.min() >= t["r_min"] + t["margin"] - 1e-9, (route.label, i, c.min())


def center_at(route: Route, time: float) -> np.ndarray:
    return np.array([np.interp(time, route.times, route.points[:, k]) for k in range(2)])


def crossing_time(route: Route, x: float) -> float:
    """First time the route's x coordinate reaches x (linear interpolation)."""
    px = route.points[:, 0]
    i = int(np.argmax(px >= x))
    f = (x - px[i - 1]) / (px[i] - px[i - 1])
    return float(route.times[i - 1] + f * (route.times[i] - route.times[i - 1]))


# ---------------------------------------------------------------------------------------------
# tasks with a route

CASES = {
    "serpentine": (serpentine, "static grid"),
    "tunnel": (tunnel, "static grid"),
    "narrow door": (narrow_door, "static grid"),
    "3-D window": (window3d, "static grid"),
    "3-D pillar": (pillar3d, "static grid"),
    "2-D pillar": (pillar2d, "static grid"),
    "ring in a ball": (ring, "static grid"),
    "many obstacles": (lattice, "static grid"),
    "timed door": (door, "space-time grid"),
    "timed door, 200 s": (lambda: door(200.0, 100.2, 101.2), "space-time grid"),
    "narrow timed door": (lambda: narrow_door(moving=True), "space-time grid"),
    "moving wall with gap": (moving_wall, "space-time grid"),
    "patrol": (patrol, "space-time grid"),
}


@pytest.fixture(scope="module")
def results() -> dict[str, tuple[dict[str, Any], RouteSearch]]:
    out = {}
    for name, (build, _) in CASES.items():
        t = build()
        out[name] = (t, search(t))
    return out


@pytest.mark.parametrize("name", list(CASES))
def test_route_found_clear_and_within_the_speed_bound(results, name):
    t, res = results[name]
    assert res.method == CASES[name][1]
    assert res.routes, res.message
    assert res.message == ""
    assert res.cells > 0 and res.resolution > 0 and res.elapsed_s >= 0
    for route in res.routes:
        check_route(t, route)


def test_candidates_pass_on_both_sides_of_a_pillar(results):
    t, res = results["2-D pillar"]
    assert len(res.routes) == 2
    assert [r.label.split(",")[0] for r in res.routes] == ["homotopy 1 of 2", "homotopy 2 of 2"]
    ys = sorted(center_at(r, crossing_time(r, 5.0))[1] for r in res.routes)
    assert ys[0] < 3 - 1.0 - t["r_min"] and ys[1] > 3 + 1.0 + t["r_min"]


def test_3d_candidates_pass_on_both_sides_of_a_pillar(results):
    _, res = results["3-D pillar"]
    assert len(res.routes) == 2
    sides = set()
    for r in res.routes:
        mid = r.points[np.argmin(np.abs(r.points[:, 0] - 5.0))]
        sides.add("low" if mid[1] < 2 else "high" if mid[1] > 4 else "through")
    assert sides == {"low", "high"}


def test_one_homotopy_where_walls_leave_one(results):
    for name in ("serpentine", "ring in a ball", "3-D window"):
        assert len(results[name][1].routes) == 1, name


def test_routes_use_the_openings(results):
    _, res = results["ring in a ball"]  # the ring's only gap is at 90 deg
    r = res.routes[0]
    on_ring = r.points[np.argmin(np.abs(np.linalg.norm(r.points, axis=1) - 2.5))]
    assert abs(math.degrees(math.atan2(on_ring[1], on_ring[0])) - 90) < 15
    _, res = results["3-D window"]
    r = res.routes[0]
    f = np.linspace(0, 1, 2001)
    for i in range(len(r.times) - 1):
        x = r.points[i] + f[:, None] * (r.points[i + 1] - r.points[i])
        inside = x[(x[:, 0] >= 2.9) & (x[:, 0] <= 3.1)]
        assert np.all((inside[:, 1] > 2.6) & (inside[:, 1] < 3.4))
        assert np.all((inside[:, 2] > 1.6) & (inside[:, 2] < 2.4))
    _, res = results["serpentine"]
    r = res.routes[0]
    assert center_at(r, crossing_time(r, 2.5))[1] > 4.5
    assert center_at(r, crossing_time(r, 5.0))[1] < 1.5
    assert center_at(r, crossing_time(r, 7.5))[1] > 4.5


def test_doors_are_passed_while_open(results):
    for name, (opens, shuts) in (("timed door", DOOR), ("timed door, 200 s", (100.2, 101.2))):
        _, res = results[name]
        for r in res.routes:
            # in the wall only while the panel is not shut (it slides for 0.2 s)
            assert opens - 0.2 < crossing_time(r, 4.9) and crossing_time(r, 5.1) < shuts + 0.2


def test_moving_gap_is_met_where_it_is(results):
    t, res = results["moving wall with gap"]
    for r in res.routes:
        when = crossing_time(r, 5.0)
        gap = 3 + GAP_AMP * math.sin(2 * math.pi * when / GAP_PERIOD)
        assert abs(center_at(r, when)[1] - gap) <= 0.5 - t["r_min"]


def test_narrow_door_needs_a_refined_grid(results):
    _, res = results["narrow door"]
    assert res.resolution <= 0.08 / 2.5
    assert res.routes[0].clearance[1:-1].min() >= 0.16


def test_search_is_deterministic(results):
    for name in ("2-D pillar", "timed door", "3-D pillar", "patrol"):
        t, first = results[name]
        again = search(t, seed=0)
        assert len(again.routes) == len(first.routes)
        for a, b in zip(first.routes, again.routes, strict=True):
            assert a.label == b.label
            assert np.array_equal(a.times, b.times) and np.array_equal(a.points, b.points)
            assert np.array_equal(a.clearance, b.clearance)


def test_a_single_candidate_when_asked(results):
    t, _ = results["2-D pillar"]
    assert len(search(t, candidates=1).routes) == 1


# ---------------------------------------------------------------------------------------------
# tasks without a route


@pytest.mark.parametrize(
    "build",
    [
        lambda: serpentine(sealed=True),
        lambda: ring(sealed=True),
        lambda: window3d(sealed=True),
        lambda: door(opens=12.0, shuts=13.0),  # opens after the horizon
    ],
    ids=["sealed serpentine", "sealed ring", "sealed 3-D window", "door opens too late"],
)
def test_sealed_tasks_have_no_route(build):
    t = build()
    res = search(t, time_budget_s=1.0)
    assert res.routes == ()
    assert res.method in ("static grid", "space-time grid")
    assert "no route found" in res.message and "not a proof" in res.message


def test_routes_too_fast_for_the_speed_bound_are_rejected():
    t = serpentine()  # about 25 m of corridors in 10 s
    res = search(t, speed=1.0)
    assert res.routes == () and "speed" in res.message
    t = door(speed=0.4)  # 6 m in 10 s, so 0.6 m/s at least
    assert search(t).routes == ()


# ---------------------------------------------------------------------------------------------
# the easy case, other dimensions


def test_straight_line_clear_skips_the_search():
    t = task([dict(ball=((5, 5), 0.5))], 2, box_ws((0, 0), (10, 10)), (1, 1), (9, 2))
    res = search(t)
    assert res.method == "none: straight line clear" and res.cells == 0
    (route,) = res.routes
    check_route(t, route)
    assert len(route.times) == 2


def test_straight_line_clear_sees_moving_obstacles_at_their_time():
    ws = box_ws((0, 0), (10, 6))
    args = ((1, 3), (9, 3), 0.25, 0.25, 10.0, 0.1, MARGIN)  # the center is at x = 5 at t = 5
    crossing_late = make_obstacles([dict(ball=((8, -2), 0.3), vel=(0, 1))], 2)  # y=3 at t=5
    assert straight_line_clear(crossing_late, ws, *args)
    crossing_there = make_obstacles([dict(ball=((5, -2), 0.3), vel=(0, 1))], 2)
    assert not straight_line_clear(crossing_there, ws, *args)
    static = make_obstacles([dict(box=((4, 2.7), (6, 2.85)))], 2)  # 0.15 below the line
    assert straight_line_clear(static, ws, *args)  # 0.15 >= r_min + margin = 0.12
    assert not straight_line_clear(static, ws, *args[:-1], 0.06)


def test_unsupported_dimension():
    n = 4
    items = [dict(ball=((5.0,) * n, 1.0))]
    t = task(items, n, box_ws((0,) * n, (10,) * n), (1.0,) * n, (9.0,) * n)
    res = search(t)
    assert res.method == "unsupported dimension" and res.routes == ()


def test_a_spec_task_from_the_spec_loader():
    pytest.importorskip("pinstt_cli.spec")
    from pathlib import Path

    from pinstt_cli import load_spec

    path = Path(__file__).resolve().parents[1] / "specs" / "patrol-waypoints.yaml"
    if not path.exists():
        pytest.skip("specs/patrol-waypoints.yaml is not there")
    tk = load_spec(path).task
    obs = Obstacles.from_task(tk)
    res = find_routes(
        obs, tk.workspace, tk.start.center, tk.target.center, tk.start.radius, tk.target.radius,
        tk.horizon, tk.min_radius, SPEED,
    )  # fmt: skip
    assert res.method == "space-time grid" and res.routes
    t = dict(obs=obs, ws=tk.workspace, cs=tk.start.center, ct=tk.target.center,
             horizon=tk.horizon, r_min=tk.min_radius, margin=MARGIN, speed=SPEED)  # fmt: skip
    for route in res.routes:
        check_route(t, route)


@pytest.mark.parametrize("n", [2, 3])
def test_culled_clearance_is_the_clearance_of_every_obstacle(n, monkeypatch):
    """true_clearance leaves out, per block of points, the static obstacles that cannot be the
    nearest (route/grid.py): the same numbers, bit for bit, as every obstacle's distance
    (``cull=False``), on random maps of boxes and balls with moving, waypoint and
    oscillating obstacles, along random walks (blocks that cull most obstacles) and scattered
    points (blocks that cull none), inside obstacles and outside the workspace too."""
    from pinstt_cli.learn.route import true_clearance

    kept: list[int] = []
    real_take = Obstacles.take
    monkeypatch.setattr(Obstacles, "take", lambda self, idx: kept.append(len(idx))
                        or real_take(self, idx))  # fmt: skip
    rng = np.random.default_rng(n)
    for trial in range(4):
        items: list[dict[str, Any]] = []
        for j in range(int(rng.integers(20, 120))):
            c = rng.uniform(0, 10, n)
            item = (dict(box=(tuple(c), tuple(c + rng.uniform(0.05, 1.0, n)))) if j % 3
                    else dict(ball=(tuple(c), float(rng.uniform(0.05, 0.6)))))  # fmt: skip
            if j % 11 == 0:
                item["vel"] = tuple(rng.uniform(-0.5, 0.5, n))
            elif j % 13 == 0:
                item["osc"] = (int(rng.integers(n)), 0.5, 3.0, 0.2)
            elif j % 17 == 0:
                item["wp"] = ([0.0, 5.0], [[0.0] * n, list(rng.uniform(-1, 1, n))])
            items.append(item)
        obs = make_obstacles(items, n)
        ws = box_ws((0,) * n, (10,) * n) if trial % 2 else ball_ws((5,) * n, 6.0)
        walk = np.cumsum(rng.normal(0, 0.01, (3000, n)), axis=0) + rng.uniform(0, 10, n)
        scatter = rng.uniform(-1, 11, (700, n))
        for x in (walk, scatter):
            t = np.sort(rng.uniform(0, 10, len(x)))
            got = true_clearance(obs, ws, x, t)
            want = true_clearance(obs, ws, x, t, cull=False)
            assert np.array_equal(got, want), float(np.abs(got - want).max())
    assert min(kept) < 20 and max(kept) >= 20  # blocks that culled, blocks that kept all
