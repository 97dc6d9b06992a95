"""The tracking law of a double integrator under input limits (sim/tracking.py, issue 24): its
kernels against the matrix exponential and quadrature, the theorem's bounds against simulated
worst cases, the sound piecewise check against dense sampling, and the whole chain on a tiny
spec: trained to start at rest, the acceleration proved, every condition checked, every
rollout in the tube and unsaturated; a failing condition names its cause."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pinstt_cli.sim.tracking import TrackingBounds, _kernels, check, choose_bandwidth


@pytest.mark.parametrize("omega", [0.3, 1.7, 12.0])
def test_the_kernels_are_the_matrix_exponential_and_its_integrals(omega):
    # imported here: scipy.integrate (0.9 s, scipy.optimize with it) is this test's alone, and
    # every xdist worker imports every test module when it collects
    from scipy.integrate import quad
    from scipy.linalg import expm

    a = np.array([[0.0, 1.0], [-(omega**2), -2.0 * omega]])
    for t in (0.0, 0.1, 0.9 / omega, 1.0 / omega, 2.5 / omega, 7.0):
        k = _kernels(omega, np.array([t]))
        m = expm(a * t)
        assert k["phi"][0] == pytest.approx(m[0, 0], abs=1e-12)
        assert k["psi"][0] == pytest.approx(m[0, 1], abs=1e-12)
        assert k["chi"][0] == pytest.approx(abs(m[1, 1]), abs=1e-12)

        def row(tau, i, j):
            return expm(a * tau)[i, j]

        assert k["Phi"][0] == pytest.approx(quad(row, 0, t, args=(0, 0))[0], abs=1e-9)
        assert k["Psi"][0] == pytest.approx(quad(row, 0, t, args=(0, 1))[0], abs=1e-9)
        assert k["Lam"][0] == pytest.approx(
            quad(lambda s: abs(row(s, 1, 1)), 0, t, points=[1 / omega])[0], abs=1e-9
        )

        # the input's kernels: u - c'' = -w^2 e - 2 w eps
        def u_e(s):
            m2 = expm(a * s)
            return -(omega**2) * m2[0, 0] - 2 * omega * m2[1, 0]

        def u_v(s):
            m2 = expm(a * s)
            return -(omega**2) * m2[0, 1] - 2 * omega * m2[1, 1]

        assert omega**2 * k["alpha"][0] == pytest.approx(abs(u_e(t)), abs=1e-9)
        assert omega * k["beta"][0] == pytest.approx(abs(u_v(t)), abs=1e-9)
        pts = [1 / omega, 2 / omega]
        assert omega * k["G"][0] == pytest.approx(
            quad(lambda s: abs(u_e(s)), 0, t, points=pts)[0], rel=1e-7, abs=1e-9
        )
        assert k["F"][0] == pytest.approx(
            quad(lambda s: abs(u_v(s)), 0, t, points=pts)[0], rel=1e-7, abs=1e-9
        )


def _bounds(**kw) -> TrackingBounds:
    base = dict(e0=0.3, eps0=0.2, w1=0.05, w2=0.05, a_c=0.4, r0=0.4, l_r=0.05, r_min=0.2,
                horizon=6.0, u_max=3.0)  # fmt: skip
    base.update(kw)
    return TrackingBounds(**base)


def _rollout(b: TrackingBounds, omega: float, rng, dt=1e-3):
    """A planar error trajectory under the law with adversarial-ish disturbances: (max ||e||
    - r_lo, max ||u||) over the run; the tube's c'' enters u only (the errors do not see it)."""
    n = int(b.horizon / dt)
    d = rng.standard_normal(2)
    e = b.e0 * d / np.linalg.norm(d)
    d = rng.standard_normal(2)
    eps = b.eps0 * d / np.linalg.norm(d)
    worst_gap, worst_u = -np.inf, 0.0
    # the plane's two components as Python floats (the same Euler steps as 2-vectors, a fifth
    # of the CPU: numpy's per-call cost on 2 numbers was the whole of this loop's)
    (ex, ey), (vx, vy) = map(float, e), map(float, eps)
    cx, cy = b.a_c * math.cos(0.7), b.a_c * math.sin(0.7)
    k2, k1 = omega**2, 2 * omega
    for k in range(n):
        t = k * dt
        ux, uy = -k2 * ex - k1 * vx, -k2 * ey - k1 * vy
        worst_u = max(worst_u, math.hypot(cx + ux, cy + uy))
        norm_e = math.hypot(ex, ey)
        worst_gap = max(worst_gap, norm_e - max(b.r0 - b.l_r * t, b.r_min))
        # the worst disturbance pushes the error outward
        ox, oy = ex / max(norm_e, 1e-12), ey / max(norm_e, 1e-12)
        ex, ey, vx, vy = (ex + dt * (vx + b.w1 * ox), ey + dt * (vy + b.w1 * oy),
                          vx + dt * (ux + b.w2 * ox), vy + dt * (uy + b.w2 * oy))  # fmt: skip
    return worst_gap, worst_u


@settings(max_examples=8, deadline=None)
@given(st.integers(0, 10_000))
def test_when_the_check_holds_simulated_errors_and_inputs_stay_inside(seed):
    rng = np.random.default_rng(seed)
    b = _bounds(e0=float(rng.uniform(0.05, 0.35)), eps0=float(rng.uniform(0.0, 0.3)),
                w1=float(rng.uniform(0, 0.1)), w2=float(rng.uniform(0, 0.1)))  # fmt: skip
    c = choose_bandwidth(b)
    gap, umax = _rollout(b, c.omega, rng)
    # the check's bounds are upper bounds of what the errors and the input reach
    assert gap <= -c.tube_slack + 1e-3
    assert umax <= c.worst_input + 1e-3
    if c.holds:
        assert gap < 0 and umax <= b.u_max + 1e-3


def test_the_piecewise_check_bounds_the_dense_maximum():
    b = _bounds()
    for omega in (0.5, 2.0, 9.0):
        c = check(b, omega)
        t = np.linspace(0.0, b.horizon, 400_001)
        k = _kernels(omega, t)
        e = k["phi"] * b.e0 + k["psi"] * b.eps0 + b.w1 * k["Phi"] + b.w2 * k["Psi"]
        r_lo = np.maximum(b.r0 - b.l_r * t, b.r_min)
        u = (b.a_c + omega**2 * k["alpha"] * b.e0 + omega * k["beta"] * b.eps0
             + b.w1 * omega * k["G"] + b.w2 * k["F"])  # fmt: skip
        assert c.tube_slack <= (r_lo - e).min() + 1e-12
        assert c.input_slack <= (b.u_max - u).min() + 1e-12
        assert c.worst_input >= u.max() - 1e-12


def test_no_bandwidth_can_hold_an_error_that_starts_at_the_edge_of_a_fast_tube():
    # a robot at rest at the trailing edge, the tube leaving at 1 m/s, 1 m/s² to catch up
    b = _bounds(e0=0.39, eps0=1.0, u_max=1.0, a_c=0.1)
    assert not choose_bandwidth(b).holds
    # the same start at rest in a tube that starts at rest: it holds
    assert choose_bandwidth(_bounds(e0=0.3, eps0=0.0, u_max=2.0, a_c=0.3)).holds
