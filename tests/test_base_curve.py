"""The route's base curve: exact ends, enclosures that contain dense samples, round trips."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pinstt_cli.learn.base_curve import base_curve
from pinstt_cli.learn.checkpoint import load_tube, save_tube, tube_from_bytes, tube_to_dict
from pinstt_cli.proof.enclosures import TubeParams, base_bounds, tube_bounds
from pinstt_cli.proof.verification import verify
from pinstt_cli.spec import spec_from_dict
from pinstt_cli.tube import Boundary, Tube, layer_shapes


def _spec(obstacles=()):
    return spec_from_dict(
        {
            "version": 1,
            "task": {
                "horizon": 8.0,
                "workspace": {"box": {"lower": [0, 0], "upper": [6, 6]}},
                "start": {"center": [0.5, 0.5], "radius": 0.3},
                "target": {"center": [5.5, 0.5], "radius": 0.3},
                "min_radius": 0.1,
                "obstacles": list(obstacles),
            },
            "system": {"plant": "single_integrator"},
        }
    )


WALL = {"name": "wall", "box": {"lower": [2.5, 0.0], "upper": [3.5, 4.0]}}


def _detour(spec, m=40):
    """A route over the wall: up, across, down; clearance from the wall and the boundary."""
    pts = np.array([[0.5, 0.5], [1.5, 4.6], [3.0, 5.0], [4.5, 4.6], [5.5, 0.5]])
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    u = np.linspace(0.0, arc[-1], m)
    route = np.stack([np.interp(u, arc, pts[:, i]) for i in range(2)], axis=1)
    times = u / arc[-1] * spec.task.horizon
    clear = np.full(m, 0.6)
    bc = Boundary.from_spec(spec)
    return base_curve(times, route, clear, bc, 0.1, 0.02, 2.0)


def _tube(spec, base, seed=0, scale=0.0):
    rng = np.random.default_rng(seed)
    shapes = layer_shapes(spec)
    ws = tuple(rng.normal(size=s) * (scale if i == len(shapes) - 1 else 1.0)
               for i, s in enumerate(shapes))  # fmt: skip
    bs = tuple(rng.normal(size=s[0]) * (scale if i == len(shapes) - 1 else 1.0)
               for i, s in enumerate(shapes))  # fmt: skip
    return Tube(spec, ws, bs, spec.tube.activation, {}, base)


def test_the_base_curve_hits_start_and_target_exactly():
    spec = _spec([WALL])
    base = _detour(spec)
    tube = _tube(spec, base, scale=0.3)
    c, r = tube.evaluate(np.array([0.0, spec.task.horizon]))
    assert np.array_equal(c[0], spec.task.start.center) and r[0] == spec.task.start.radius
    assert np.array_equal(c[1], spec.task.target.center) and r[1] == spec.task.target.radius
    assert base.problems(Boundary.from_spec(spec)) == []
    assert np.all(np.mod(base.knots, 2.0**-24) == 0.0)


def test_the_spline_is_c1_and_matches_its_knots():
    base = _detour(_spec([WALL]))
    eps = 1e-9
    for k in range(1, base.pieces):
        s = base.knots[k]
        left = base.evaluate(np.array([s - eps]))
        right = base.evaluate(np.array([s + eps]))
        np.testing.assert_allclose(left[0], right[0], atol=1e-7)
        np.testing.assert_allclose(left[1], right[1], rtol=1e-5, atol=1e-5)
        np.testing.assert_array_equal(base.evaluate(np.array([s]))[0][0], base.values[k])


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10_000), st.floats(0.0, 1.0), st.floats(1e-6, 0.5))
def test_base_bounds_contain_dense_samples(seed, a, width):
    base = _detour(_spec([WALL]), m=int(5 + seed % 40))
    lo, hi = a, min(1.0, a + width)
    val, der = base_bounds(base, np.array([lo]), np.array([hi]))
    s = np.linspace(lo, hi, 301)
    v, d = base.evaluate(s)
    assert np.all(v >= val[0] - 0.0) and np.all(v <= val[1] + 0.0)
    assert np.all(d >= der[0]) and np.all(d <= der[1])


def test_tube_bounds_with_a_base_contain_the_tube():
    spec = _spec([WALL])
    tube = _tube(spec, _detour(spec), seed=3, scale=0.2)
    p = TubeParams.from_tube(tube)
    k = 64
    s_lo, s_hi = np.arange(k) / k, np.arange(1, k + 1) / k
    b = tube_bounds(p, s_lo, s_hi)
    for i in range(k):
        t = np.linspace(s_lo[i], s_hi[i], 50) * spec.task.horizon
        c, r = tube.evaluate(t)
        dc, dr = tube.derivative(t)
        assert np.all(c >= b.c[0][i]) and np.all(c <= b.c[1][i])
        assert np.all(r >= b.r[0][i]) and np.all(r <= b.r[1][i])
        h = spec.task.horizon
        assert np.all(dc * h >= b.dc[0][i] - 1e-12) and np.all(dc * h <= b.dc[1][i] + 1e-12)
        assert np.all(dr * h >= b.dr[0][i] - 1e-12) and np.all(dr * h <= b.dr[1][i] + 1e-12)


def test_the_verifier_certifies_a_clear_base_and_refutes_one_through_a_wall():
    spec = _spec([WALL])
    good = _tube(spec, _detour(spec))
    cert = verify(good)
    assert cert.status == "certified", cert.summary() if hasattr(cert, "summary") else cert
    straight = Boundary.from_spec(spec)
    through = base_curve(
        np.linspace(0, 8, 10),
        np.linspace([0.5, 0.5], [5.5, 0.5], 10),
        np.full(10, 0.5),
        straight,
        0.1,
        0.02,
        2.0,
    )
    assert verify(_tube(spec, through)).status == "violated"


def test_a_checkpoint_keeps_the_base_curve_bit_for_bit(tmp_path):
    spec = _spec([WALL])
    tube = _tube(spec, _detour(spec), scale=0.1)
    path = save_tube(tube, tmp_path / "tube.pt")
    back = load_tube(path)
    assert back.metadata["checkpoint"]["schema_version"] == 2
    for a, b in zip(tube.base.digest_parts(), back.base.digest_parts(), strict=True):
        assert a == b
    t = np.linspace(0, 8, 97)
    np.testing.assert_array_equal(tube.evaluate(t)[0], back.evaluate(t)[0])
    plain = _tube(spec, None)
    assert tube_to_dict(plain)["schema_version"] == 1  # straight tubes stay readable by 0.1


def test_a_tampered_base_curve_is_refused(tmp_path):
    import io

    import torch

    from pinstt_cli.errors import ArtifactError
    from pinstt_cli.learn.checkpoint import _digest

    spec = _spec([WALL])
    obj = tube_to_dict(_tube(spec, _detour(spec)))
    obj["base_curve"]["values"][-1][0] += 1e-9  # the end no longer at c_T
    obj["payload_sha256"] = _digest(obj)
    buf = io.BytesIO()
    torch.save(obj, buf)
    with pytest.raises(ArtifactError, match="end at"):
        tube_from_bytes(buf.getvalue())


def test_spline_and_pchip_slopes_match_scipy_on_random_knots():
    """The hand-solved slopes (scipy.linalg.solve_banded) against scipy.interpolate."""
    from scipy.interpolate import CubicSpline, PchipInterpolator

    from pinstt_cli.learn.base_curve import pchip_slopes, spline_slopes

    rng = np.random.default_rng(7)
    for _ in range(100):
        x = np.unique(np.concatenate([[0.0, 1.0], rng.uniform(0, 1, int(rng.integers(1, 30)))]))
        y = rng.normal(size=(len(x), 3))
        want = CubicSpline(x, y, bc_type="natural").derivative()(x)
        np.testing.assert_allclose(spline_slopes(x, y), want, rtol=1e-9, atol=1e-9)
        r = rng.normal(size=len(x))
        r[rng.uniform(size=len(x)) < 0.2] = r[0]  # flat stretches and sign changes
        want = PchipInterpolator(x, r).derivative()(x)
        np.testing.assert_allclose(pchip_slopes(x, r), want, rtol=1e-9, atol=1e-9)


def test_the_base_radius_ramps_to_the_end_balls_within_its_rate() -> None:
    """A route narrow just before a large target ball (r_T = 0.36 m after a 0.058 m floor, the
    held-out maze-ok-22 of benchmarks/batch.py): the knots' radius followed the clearance and
    jumped to r_T at the last knot, 2.1 m/s against L_r = 2, and training failed its whole
    budget. Every knot now keeps r_S - rate t and r_T - rate (t_c - t) (necessary for any
    tube, at the base's share of L_r), so no slope between knots exceeds the rate; values
    the ramps do not touch stay as before."""
    from pinstt_cli.learn.base_curve import RADIUS_RATE_SHARE, radius_profile

    t = np.array([0.0, 1.0, 4.0, 5.0, 6.0, 7.0])
    clear = np.array([0.4, 0.1, 0.1, 0.1, 0.1, 0.5])
    bc = Boundary(np.zeros(2), np.ones(2), 0.1, 0.36, 7.0)
    lip = 0.1
    rho = radius_profile(t, clear, bc, 0.05, 0.001, lip)
    rate = RADIUS_RATE_SHARE * lip
    assert (rho[0], rho[-1]) == (0.1, 0.36)
    assert np.all(np.abs(np.diff(rho)) <= rate * np.diff(t) + 1e-12)
    assert rho[-2] == pytest.approx(0.36 - rate * 1.0)  # the ramp from T
    assert rho[1] == pytest.approx(0.05 + 0.5 * (0.1 - 0.05))  # the clearance's own value
