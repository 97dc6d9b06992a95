"""Geometry: signed distances, motion offsets and their ranges, speeds, workspace margins.

Every property is checked against an independent route: a brute-force formula (clipping for
boxes, sampled boundaries), dense sampling of the motion, or finite differences.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pinstt_cli import geometry
from pinstt_cli.geometry import (
    Obstacles,
    point_obstacle_distance,
    signed_distance_lower,
    sin_range,
    workspace_margin_names,
    workspace_margins,
)
from pinstt_cli.spec import TaskSpec, WorkspaceSpec

PROPS = settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True
)
finite = {"allow_nan": False, "allow_infinity": False}
KINDS = ("static", "oscillate", "linear", "waypoints")


def reals(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.floats(lo, hi, **finite)


def vectors(n: int, lo: float, hi: float) -> st.SearchStrategy[list[float]]:
    return st.lists(reals(lo, hi), min_size=n, max_size=n)


@st.composite
def obstacle(draw: st.DrawFn, n: int, kind: str | None = None) -> dict[str, Any]:
    center = np.array(draw(vectors(n, -10, 10)))
    ob: dict[str, Any] = {}
    if draw(st.booleans()):
        ob["ball"] = {"center": center.tolist(), "radius": draw(reals(0.01, 5))}
    else:
        half = np.array(draw(vectors(n, 0.01, 5)))
        ob["box"] = {"lower": (center - half).tolist(), "upper": (center + half).tolist()}
    kind = kind or draw(st.sampled_from(KINDS))
    if kind == "oscillate":
        ob["motion"] = {
            "oscillate": {
                "axis": draw(st.integers(0, n - 1)),
                "amplitude": draw(reals(-5, 5)),
                "period": draw(reals(0.2, 20)),
                "phase": draw(reals(-7, 7)),
            }
        }
    elif kind == "linear":
        ob["motion"] = {"linear": {"velocity": draw(vectors(n, -3, 3))}}
    elif kind == "waypoints":
        w = draw(st.integers(1, 5))
        steps = draw(st.lists(reals(0.05, 4), min_size=w, max_size=w))
        times = (np.cumsum(steps) - draw(reals(0, 3))).tolist()
        offsets = [draw(vectors(n, -4, 4)) for _ in range(w)]
        ob["motion"] = {"waypoints": {"times": times, "offsets": offsets}}
    return ob


def task_with(n: int, obstacles: list[dict[str, Any]]) -> TaskSpec:
    """A TaskSpec holding the obstacles (start/target are placeholders: geometry ignores them)."""
    return TaskSpec.model_validate(
        {
            "horizon": 10.0,
            "workspace": {"box": {"lower": [-100.0] * n, "upper": [100.0] * n}},
            "start": {"center": [0.0] * n, "radius": 1.0},
            "target": {"center": [1.0] * n, "radius": 1.0},
            "min_radius": 0.1,
            "obstacles": obstacles,
        }
    )


@st.composite
def tasks(draw: st.DrawFn, kinds: tuple[str, ...] = KINDS) -> TaskSpec:
    n = draw(st.integers(1, 3))
    obs = [draw(obstacle(n, kind)) for kind in kinds]  # one of each kind, vectorized together
    obs += draw(st.lists(obstacle(n), max_size=2))
    return task_with(n, obs)


# ----------------------------------------------------------------------------------------
# Independent references
def ref_offset(ob: Any, t: float, n: int) -> np.ndarray:
    """offset(t) of one obstacle from its spec, written out case by case."""
    out = np.zeros(n)
    m = ob.motion
    if m is None:
        return out
    if m.oscillate is not None:
        o = m.oscillate
        out[o.axis] = o.amplitude * math.sin(2 * math.pi * t / o.period + o.phase)
    elif m.linear is not None:
        out[:] = np.asarray(m.linear.velocity) * t
    else:
        times, offs = m.waypoints.times, np.asarray(m.waypoints.offsets, dtype=float)
        if t <= times[0]:
            return offs[0].copy()
        if t >= times[-1]:
            return offs[-1].copy()
        k = max(i for i in range(len(times)) if times[i] <= t)
        if k == len(times) - 1:
            return offs[-1].copy()
        s = (t - times[k]) / (times[k + 1] - times[k])
        out[:] = (1 - s) * offs[k] + s * offs[k + 1]
    return out


def ref_box_distance(x: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> float:
    """Outside: distance to the clipped point. Inside: minus the distance to the nearest face."""
    clipped = np.clip(x, lower, upper)
    if np.any(clipped != x):
        return float(np.linalg.norm(x - clipped))
    return -float(np.min(np.minimum(x - lower, upper - x)))


def ref_distance(ob: Any, x: np.ndarray, t: float) -> float:
    off = ref_offset(ob, t, len(x))
    if ob.ball is not None:
        return float(np.linalg.norm(x - np.asarray(ob.ball.center) - off) - ob.ball.radius)
    return ref_box_distance(x, np.asarray(ob.box.lower) + off, np.asarray(ob.box.upper) + off)


def ref_inflated_box(d: np.ndarray, half: np.ndarray, radius: float) -> float:
    """Signed distance of displacement d to the box [-half, half] inflated by radius."""
    return ref_box_distance(d, -half, half) - radius


def ref_inflated_boxes(d: np.ndarray, half: np.ndarray, radius: float) -> np.ndarray:
    """:func:`ref_inflated_box` of every row of d (S, n) at once, written out the same way
    (outside: the distance to the clipped point; inside: minus the nearest face's distance)."""
    clipped = np.clip(d, -half, half)
    outside = np.any(clipped != d, axis=1)
    inside = -np.min(np.minimum(d + half, half - d), axis=1)
    return np.where(outside, np.linalg.norm(d - clipped, axis=1), inside) - radius


# ----------------------------------------------------------------------------------------
# Signed distance
@PROPS
@given(st.integers(1, 3), st.data())
def test_ball_signed_distance_closed_form_and_sampled_boundary(n: int, data: Any) -> None:
    center = np.array(data.draw(vectors(n, -5, 5)))
    r = data.draw(reals(0.05, 3))
    task = task_with(n, [{"ball": {"center": center.tolist(), "radius": r}}])
    obs = Obstacles.from_task(task)
    x = np.array([data.draw(vectors(n, -9, 9)) for _ in range(8)] + [center.tolist()])
    sd = obs.signed_distance(x, np.zeros(len(x)))[:, 0]
    np.testing.assert_allclose(sd, np.linalg.norm(x - center, axis=1) - r, rtol=0, atol=1e-12)
    assert sd[-1] == pytest.approx(-r)  # the center is a radius deep inside
    if n == 2:  # brute force: the nearest of 20 000 points of the circle
        th = np.linspace(0, 2 * np.pi, 20_000, endpoint=False)
        circle = center + r * np.stack([np.cos(th), np.sin(th)], axis=1)
        nearest = np.linalg.norm(x[:, None, :] - circle[None], axis=2).min(axis=1)
        dist = np.linalg.norm(x - center, axis=1)
        # the nearest of the points is no nearer than the circle, and at most an angle
        # phi = pi / 20 000 from the circle's nearest point: nearest^2 <= sd^2 + dist r phi^2
        # (the law of cosines); a fixed tolerance failed for points close to the circle
        phi = np.pi / len(th)
        slack = 1e-9 * (1 + dist)
        assert np.all(nearest >= np.abs(sd) - slack)
        assert np.all(nearest <= np.sqrt(sd**2 + dist * r * phi**2) + slack)
        # the sign, where the point is not within rounding of the circle itself
        clear = np.abs(dist - r) > 1e-12 * (1 + r)
        assert np.all((sd[clear] <= 0) == (dist[clear] <= r))


@PROPS
@given(st.integers(1, 3), st.data())
def test_box_signed_distance_vs_clipping(n: int, data: Any) -> None:
    center = np.array(data.draw(vectors(n, -5, 5)))
    half = np.array(data.draw(vectors(n, 0.05, 3)))
    lo, hi = center - half, center + half
    task = task_with(n, [{"box": {"lower": lo.tolist(), "upper": hi.tolist()}}])
    obs = Obstacles.from_task(task)
    # points anywhere, points inside, and points on faces
    pts = [data.draw(vectors(n, -9, 9)) for _ in range(6)]
    u = np.array([data.draw(vectors(n, 0, 1)) for _ in range(4)])
    pts += (lo + u * (hi - lo)).tolist()
    face = (lo + u[0] * (hi - lo)).copy()
    face[0] = hi[0]
    pts.append(face.tolist())
    x = np.array(pts)
    sd = obs.signed_distance(x, np.zeros(len(x)))[:, 0]
    want = np.array([ref_box_distance(p, lo, hi) for p in x])
    np.testing.assert_allclose(sd, want, rtol=0, atol=1e-12)
    assert abs(sd[-1]) <= 1e-12  # on a face: distance 0


@PROPS
@given(tasks(), st.data())
def test_moving_obstacles_signed_distance_vs_reference(task: TaskSpec, data: Any) -> None:
    obs = Obstacles.from_task(task)
    n = task.dim
    t = np.array(data.draw(st.lists(reals(-2, 15), min_size=1, max_size=6)))
    x = np.array([data.draw(vectors(n, -12, 12)) for _ in t])
    sd = obs.signed_distance(x, t)
    assert sd.shape == (len(t), len(task.obstacles))
    for p in range(len(t)):
        for j, ob in enumerate(task.obstacles):
            want = ref_distance(ob, x[p], float(t[p]))
            assert sd[p, j] == pytest.approx(want, abs=1e-9), (ob, t[p])
            assert point_obstacle_distance(x[p], ob, float(t[p])) == pytest.approx(sd[p, j])
    np.testing.assert_allclose(
        obs.position(t) - obs.offset(t),
        np.broadcast_to(obs.center, obs.position(t).shape),
        rtol=0,
        atol=1e-12,
    )


def test_torch_signed_distance_matches_numpy() -> None:
    torch = pytest.importorskip("torch")
    task = task_with(
        2,
        [
            {"ball": {"center": [1.0, 2.0], "radius": 0.5}},
            {
                "box": {"lower": [3.0, -1.0], "upper": [4.0, 1.0]},
                "motion": {"oscillate": {"axis": 1, "amplitude": 2.0, "period": 3.0}},
            },
            {
                "box": {"lower": [0.0, 0.0], "upper": [1.0, 1.0]},
                "motion": {"waypoints": {"times": [0, 1, 2], "offsets": [[0, 0], [1, 0], [1, 2]]}},
            },
        ],
    )
    obs = Obstacles.from_task(task)
    rng = np.random.default_rng(0)
    x, t = rng.uniform(-2, 6, (50, 2)), rng.uniform(0, 3, 50)
    got = obs.signed_distance(torch.tensor(x, dtype=torch.float64), t)
    assert got.dtype == torch.float64 and got.shape == (50, 3)
    np.testing.assert_allclose(got.numpy(), obs.signed_distance(x, t), rtol=0, atol=1e-12)


# ----------------------------------------------------------------------------------------
# Offsets: ranges over intervals and speeds
@st.composite
def intervals(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray]:
    a = np.array(draw(st.lists(reals(-3, 14), min_size=1, max_size=4)))
    width = np.array(draw(st.lists(reals(0, 6), min_size=len(a), max_size=len(a))))
    width[0] = 0.0 if draw(st.booleans()) else width[0]  # degenerate intervals too
    return a, a + width


@PROPS
@given(tasks(), intervals())
def test_offset_range_contains_dense_samples_and_is_tight(
    task: TaskSpec, ab: tuple[np.ndarray, np.ndarray]
) -> None:
    a, b = ab
    obs = Obstacles.from_task(task)
    lo, hi = obs.offset_range(a, b)
    k, n = obs.count, obs.dim
    assert lo.shape == hi.shape == (len(a), k, n)
    assert np.all(lo <= hi)
    samples = 2001
    for p in range(len(a)):
        ts = np.linspace(a[p], b[p], samples)
        dt = (b[p] - a[p]) / (samples - 1)
        off = obs.offset(ts)  # (S, K, n)
        smin, smax = off.min(axis=0), off.max(axis=0)
        assert np.all(lo[p] <= smin + 1e-12) and np.all(smax <= hi[p] + 1e-12)
        for j, ob in enumerate(task.obstacles):
            m = ob.motion
            ends = obs.offset(np.array([a[p], b[p]]))[:, j]  # (2, n)
            if m is None:
                assert np.all(lo[p, j] == 0) and np.all(hi[p, j] == 0)
            elif m.linear is not None:  # endpoints attained exactly
                np.testing.assert_array_equal(lo[p, j], ends.min(axis=0))
                np.testing.assert_array_equal(hi[p, j], ends.max(axis=0))
            elif m.oscillate is not None:  # exact up to the sampling resolution
                amp, omega = abs(m.oscillate.amplitude), 2 * math.pi / m.oscillate.period
                slack = amp * (omega * dt) ** 2 / 8 + 1e-12
                assert np.all(smin[j] - lo[p, j] <= slack) and np.all(hi[p, j] - smax[j] <= slack)
            else:  # waypoints: extremes at the endpoints or at breakpoints inside
                times = np.asarray(m.waypoints.times)
                inner = times[(times > a[p]) & (times < b[p])]
                pts = obs.offset(np.concatenate([[a[p], b[p]], inner]))[:, j]
                np.testing.assert_allclose(lo[p, j], pts.min(axis=0), rtol=0, atol=1e-12)
                np.testing.assert_allclose(hi[p, j], pts.max(axis=0), rtol=0, atol=1e-12)


@PROPS
@given(reals(-20, 20), reals(0, 10))
def test_sin_range_is_exact(lo: float, width: float) -> None:
    hi = lo + width
    smin, smax = sin_range(np.array([lo]), np.array([hi]))
    xs = np.linspace(lo, hi, 20_001)
    s = np.sin(xs)
    slack = ((hi - lo) / 20_000) ** 2 / 8 + 1e-15
    assert smin[0] <= s.min() + 1e-15 and s.max() <= smax[0] + 1e-15
    assert s.min() - smin[0] <= slack and smax[0] - s.max() <= slack
    k_max = math.ceil((lo - math.pi / 2) / (2 * math.pi))
    if math.pi / 2 + 2 * math.pi * k_max <= hi - 1e-9:  # a peak inside: exactly 1
        assert smax[0] == 1.0
    if width >= 2 * math.pi:
        assert (smin[0], smax[0]) == (-1.0, 1.0)


@PROPS
@given(tasks())
def test_speed_bound_bounds_finite_differences_and_is_attained(task: TaskSpec) -> None:
    obs = Obstacles.from_task(task)
    v = obs.speed_bound()
    assert v.shape == (obs.count,) and np.all(v >= 0)
    t = np.linspace(-4, 16, 8001)
    h = 1e-6
    fd = np.linalg.norm(obs.offset(t + h) - obs.offset(t), axis=2) / h  # (T, K)
    assert np.all(fd <= v * (1 + 1e-6) + 1e-9)
    for j, ob in enumerate(task.obstacles):
        m = ob.motion
        if m is None:
            assert v[j] == 0
        elif m.linear is not None:
            assert v[j] == pytest.approx(np.linalg.norm(m.linear.velocity), rel=1e-12)
        elif m.oscillate is not None:
            o = m.oscillate
            assert v[j] == pytest.approx(abs(o.amplitude) * 2 * math.pi / o.period, rel=1e-12)
            assert fd[:, j].max() >= v[j] * (1 - 1e-3) - 1e-9  # the window covers a period
        else:
            times = np.asarray(m.waypoints.times)
            offs = np.asarray(m.waypoints.offsets)
            if len(times) == 1:
                assert v[j] == 0
                continue
            seg = np.linalg.norm(np.diff(offs, axis=0), axis=1) / np.diff(times)
            assert v[j] == pytest.approx(seg.max(), rel=1e-12)
            mid = (times[:-1] + times[1:]) / 2
            speed_mid = np.linalg.norm(obs.offset(mid + h) - obs.offset(mid), axis=2)[:, j] / h
            assert speed_mid.max() == pytest.approx(v[j], rel=1e-5, abs=1e-9)


# ----------------------------------------------------------------------------------------
# Interval lower bound of the signed distance
@PROPS
@given(st.integers(1, 3), st.integers(1, 3), st.data())
def test_signed_distance_lower_bounds_and_is_attained(n: int, k: int, data: Any) -> None:
    half = np.array([data.draw(vectors(n, 0, 2)) for _ in range(k)])
    is_ball = [data.draw(st.booleans()) for _ in range(k)]
    half[is_ball] = 0.0
    radius = np.array([data.draw(reals(0.01, 2)) if b else 0.0 for b in is_ball])
    dlo = np.array([data.draw(vectors(n, -4, 4)) for _ in range(k)])
    dhi = dlo + np.array([data.draw(vectors(n, 0, 3)) for _ in range(k)])
    lower = signed_distance_lower(dlo[None], dhi[None], half, radius)[0]  # (K,)
    rng = np.random.default_rng(data.draw(st.integers(0, 2**32 - 1)))
    for j in range(k):
        corners = np.array(np.meshgrid(*[[dlo[j, i], dhi[j, i]] for i in range(n)])).reshape(n, -1)
        samples = np.concatenate(
            [dlo[j] + rng.uniform(size=(300, n)) * (dhi[j] - dlo[j]), corners.T]
        )
        sds = ref_inflated_boxes(samples, half[j], radius[j])  # the 304 samples at once
        assert lower[j] <= sds.min() + 1e-12
        nearest = np.clip(0.0, dlo[j], dhi[j])  # the point of the box closest to the center
        assert lower[j] == pytest.approx(ref_inflated_box(nearest, half[j], radius[j]), abs=1e-12)


# ----------------------------------------------------------------------------------------
# Workspace margins
@st.composite
def workspaces(draw: st.DrawFn, n: int) -> WorkspaceSpec:
    if draw(st.booleans()):
        lo = np.array(draw(vectors(n, -5, 5)))
        hi = lo + np.array(draw(vectors(n, 0.5, 8)))
        return WorkspaceSpec.model_validate({"box": {"lower": lo.tolist(), "upper": hi.tolist()}})
    c = draw(vectors(n, -5, 5))
    return WorkspaceSpec.model_validate({"ball": {"center": c, "radius": draw(reals(0.5, 8))}})


def ref_point_margins(p: np.ndarray, ws: WorkspaceSpec) -> np.ndarray:
    """How far inside the workspace each point (row of p) is (negative: outside)."""
    if ws.ball is not None:
        return ws.ball.radius - np.linalg.norm(p - np.asarray(ws.ball.center), axis=1)
    lo, hi = np.asarray(ws.box.lower), np.asarray(ws.box.upper)
    return np.min(np.minimum(p - lo, hi - p), axis=1)


@PROPS
@given(st.integers(1, 3), st.data())
def test_workspace_margins_vs_sampled_ball_boundary(n: int, data: Any) -> None:
    ws = data.draw(workspaces(n))
    m = 5
    c = np.array([data.draw(vectors(n, -8, 8)) for _ in range(m)])
    r = np.array([data.draw(reals(0.01, 3)) for _ in range(m)])
    margins = workspace_margins(c, r, ws)
    names = workspace_margin_names(ws)
    assert margins.shape == (m, len(names)) == (m, 1 if ws.ball is not None else 2 * n)
    rng = np.random.default_rng(1)
    for q in range(m):
        # boundary points of B(c, r): the axis points, the farthest point from the
        # workspace's center, and random directions
        dirs = [np.eye(n)[i] * s for i in range(n) for s in (1, -1)]
        if ws.ball is not None:
            away = c[q] - np.asarray(ws.ball.center)
            if np.linalg.norm(away) > 0:
                dirs.append(away / np.linalg.norm(away))
        rand = rng.normal(size=(200, n))
        dirs += list(rand / np.linalg.norm(rand, axis=1, keepdims=True))
        pts = c[q] + r[q] * np.array(dirs)
        brute = ref_point_margins(pts, ws).min()
        assert margins[q].min() == pytest.approx(brute, abs=1e-9)
        assert geometry.ball_in_workspace_margin(c[q], float(r[q]), ws) == pytest.approx(brute)
    if ws.box is not None:  # column meaning: c_i - r - lower_i, then upper_i - c_i - r
        lo, hi = np.asarray(ws.box.lower), np.asarray(ws.box.upper)
        np.testing.assert_allclose(margins[:, :n], c - r[:, None] - lo)
        np.testing.assert_allclose(margins[:, n:], hi - c - r[:, None])
        assert names[0] == "workspace.lower[0]" and names[n] == "workspace.upper[0]"


def test_workspace_margins_torch_matches_numpy() -> None:
    torch = pytest.importorskip("torch")
    rng = np.random.default_rng(2)
    c, r = rng.uniform(-1, 6, (20, 2)), rng.uniform(0.1, 1, 20)
    for ws in (
        WorkspaceSpec.model_validate({"box": {"lower": [0, 0], "upper": [5, 4]}}),
        WorkspaceSpec.model_validate({"ball": {"center": [2, 2], "radius": 3}}),
    ):
        got = workspace_margins(torch.tensor(c), torch.tensor(r), ws)
        np.testing.assert_allclose(got.numpy(), workspace_margins(c, r, ws), atol=1e-12)
