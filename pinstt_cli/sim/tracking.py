"""The tracking law of a double integrator under input limits, and its guarantee (numpy).

Plant dp/dt = v + w_1, dv/dt = u + w_2 in R^n, ||w_1|| <= W_1, ||w_2|| <= W_2. The law

    u = d²c/dt² - 2 ω (v - dc/dt) - ω² (p - c)

(feedforward of the tube's acceleration, critically damped feedback at bandwidth ω) gives the
errors e = p - c, ε = v - dc/dt the linear dynamics de/dt = ε + w_1, dε/dt = -ω² e - 2 ω ε + w_2,
the same on every axis, with the transition matrix

    exp(A t) = e^{-ω t} [[1 + ω t, t], [-ω² t, 1 - ω t]].

Its kernels φ(t) = (1 + ω t) e^{-ω t}, ψ(t) = t e^{-ω t} are >= 0, so by variation of constants

    ||e(t)|| <= E(t) = φ(t) e_0 + ψ(t) ε_0 + W_1 Φ(t) + W_2 Ψ(t),
    ||ε(t)|| <= V(t) = ω² ψ(t) e_0 + χ(t) ε_0 + W_1 ω² Ψ(t) + W_2 Λ(t),

with e_0 >= ||e(0)||, ε_0 >= ||ε(0)||, χ(t) = |1 - ω t| e^{-ω t}, Φ = ∫φ, Ψ = ∫ψ, Λ = ∫χ (closed
forms below). The input u = d²c/dt² - ω² e - 2 ω ε has kernels of its own (the two feedback
terms partly cancel; see :func:`_kernels`):

    ||u(t)|| <= Ū(t) = A_c + ω² α(t) e_0 + ω β(t) ε_0 + W_1 ω G(t) + W_2 F(t)

(A_c >= sup ||d²c/dt²||). **Theorem** (docs/simulate.md): if E(t) < r_lo(t) = max(r_S - L_r t,
r_d) and Ū(t) <= U for all t in [0, t_c] (U the least per-axis input limit: ||u||_inf <=
||u||_2 <= U), the input never saturates and the output never leaves the tube; with a
certified tube the task holds.

:func:`check` evaluates both conditions soundly on a partition of [0, t_c]: on each piece
[a, b] every kernel's maximum is bounded from its monotonicity (φ decreases; Φ, Ψ, Λ increase;
ψ peaks at 1/ω, χ has its interior maximum at 2/ω) and r_lo from its value at b.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..spec.robot_speed import initial_velocity, uses_tracking
from .controller import float_norm
from .limits import disturbance_speed, up_one

# the sampling: the theorem is about the continuous law, simulate holds u for dt. No proof
# bounds the held loop; measured (review of issue 24), every line holding: omega dt = 1.1
# saturated, 1.4 left the tube, none at <= 1. The law keeps omega dt <= SAMPLING_MAX (ten
# times below) and a `sampling` line says so, as a check, not a proof (docs/simulate.md)
SAMPLING_MAX = 0.1
SLACK_REL = 1e-9  # relative slack on the float evaluation of the kernels (exp: a few ulp)
GRID = 4096  # pieces of [0, t_c] (uniform), and as many again geometric near t = 0
BANDWIDTHS = np.geomspace(0.1, 100.0, 121)  # the candidates of choose_bandwidth (1/s)


@dataclass(frozen=True)
class TrackingBounds:
    """What the theorem reads: errors at t = 0, disturbances, the tube's proved bounds."""

    e0: float  # m: sup ||p(0) - c(0)|| over the start states covered
    eps0: float  # m/s: sup ||v(0) - dc/dt(0)||
    w1: float  # m/s: bound of ||w_1||
    w2: float  # m/s²: bound of ||w_2||
    a_c: float  # m/s²: proved sup ||d²c/dt²||
    r0: float  # m: r(0) = r_S
    l_r: float  # m/s: proved sup |dr/dt|
    r_min: float  # m: r(t) >= r_min on [0, t_c] (proved by the certificate's radius row)
    horizon: float  # s
    u_max: float  # the least input limit (m/s²); inf without limits


@dataclass(frozen=True)
class TrackingCheck:
    """The two conditions at one ω: their least slacks (m and m/s²) and where."""

    omega: float
    tube_slack: float  # min over t of r_lo(t) - E(t) (> 0: holds)
    tube_time: float
    input_slack: float  # min over t of U - (A_c + ω² E + 2 ω V) (>= 0: holds)
    input_time: float
    worst_error: float  # sup E (m)
    worst_input: float  # sup of the input bound (m/s²)

    @property
    def holds(self) -> bool:
        return self.tube_slack > 0.0 and self.input_slack >= 0.0


def _kernels(omega: float, t: np.ndarray) -> dict[str, np.ndarray]:
    x = omega * t
    ex = np.exp(-x)
    out = {
        "phi": (1.0 + x) * ex,
        "psi": t * ex,
        "chi": np.abs(1.0 - x) * ex,
        "Phi": (2.0 - (2.0 + x) * ex) / omega,
        "Psi": (1.0 - (1.0 + x) * ex) / (omega * omega),
    }
    # Λ(t) = ∫_0^t |1 - ω τ| e^{-ω τ} dτ = ψ(t) up to 1/ω, then 2 ψ(1/ω) - ψ(t)
    peak = 1.0 / (omega * math.e)
    out["Lam"] = np.where(x <= 1.0, out["psi"], 2.0 * peak - out["psi"])
    # the input's own kernels: u = d²c/dt² - ω² e - 2 ω ε responds to e_0 and w_1 with
    # -ω² (1 - x) e^{-x}, to ε_0 and w_2 with -ω (2 - x) e^{-x} (x = ω t), so
    # ||u - d²c/dt²|| <= ω² α(t) e_0 + ω β(t) ε_0 + W_1 ω G(t) + W_2 F(t), α = |1 - x| e^{-x},
    # β = |2 - x| e^{-x}, G = ∫_0^x |1 - y| e^{-y} dy, F = ∫_0^x |2 - y| e^{-y} dy
    out["alpha"] = out["chi"]
    out["beta"] = np.abs(2.0 - x) * ex
    out["G"] = omega * out["Lam"]
    out["F"] = np.where(x <= 2.0, (x - 1.0) * ex + 1.0, 1.0 + 2.0 * math.exp(-2.0) - (x - 1.0) * ex)
    return out


def check(b: TrackingBounds, omega: float) -> TrackingCheck:
    """Both conditions of the theorem at bandwidth ``omega``, soundly on a partition."""
    h = b.horizon
    grid = np.unique(np.concatenate([np.linspace(0.0, h, GRID + 1),
                                     h * np.geomspace(1e-7, 1.0, GRID)]))  # fmt: skip
    a, z = grid[:-1], grid[1:]
    ka, kz = _kernels(omega, a), _kernels(omega, z)
    # ψ: increasing up to 1/ω; χ: decreasing to 0 at 1/ω, increasing to 2/ω, then decreasing
    peak_psi = _kernels(omega, np.clip(1.0 / omega, a, z))["psi"]
    in2 = (a < 2.0 / omega) & (z > 2.0 / omega)
    chi = np.maximum(np.maximum(ka["chi"], kz["chi"]), np.where(in2, math.exp(-2.0), 0.0))
    up = 1.0 + SLACK_REL
    e_up = (ka["phi"] * b.e0 + peak_psi * b.eps0 + b.w1 * kz["Phi"] + b.w2 * kz["Psi"]) * up
    w2 = omega * omega
    r_lo = np.maximum(b.r0 - b.l_r * z, b.r_min) * (1.0 - SLACK_REL)
    tube = r_lo - e_up
    # α = χ: its interior maximum e^{-2} at x = 2; β: decreasing to 0 at x = 2, its interior
    # maximum e^{-3} at x = 3; G and F increase
    in3 = (a < 3.0 / omega) & (z > 3.0 / omega)
    beta = np.maximum(np.maximum(ka["beta"], kz["beta"]), np.where(in3, math.exp(-3.0), 0.0))
    u_up = (b.a_c + w2 * chi * b.e0 + omega * beta * b.eps0 + b.w1 * omega * kz["G"]
            + b.w2 * kz["F"]) * up  # fmt: skip
    inp = b.u_max - u_up
    i, j = int(np.argmin(tube)), int(np.argmin(inp))
    return TrackingCheck(
        float(omega), float(tube[i]), float(a[i]), float(inp[j]), float(a[j]),
        float(e_up.max()), float(u_up.max()),
    )  # fmt: skip


def choose_bandwidth(b: TrackingBounds, dt: float | None = None) -> TrackingCheck:
    """The candidate ω (:data:`BANDWIDTHS`, those with ω dt <= SAMPLING_MAX when the control
    period ``dt`` is given) with the largest least relative slack of the two conditions (tube
    slack / r_min, input slack / U): one that holds when any does."""
    best, score = None, -math.inf
    cands = BANDWIDTHS if dt is None else BANDWIDTHS[BANDWIDTHS * dt <= SAMPLING_MAX]
    for omega in cands if len(cands) else BANDWIDTHS[:1]:
        c = check(b, float(omega))
        s = min(c.tube_slack / max(b.r_min, 1e-12), c.input_slack / max(b.u_max, 1e-12))
        if s > score:
            best, score = c, s
    assert best is not None
    return best


class TrackingController:
    """u = d²c/dt² - 2 ω (v - dc/dt) - ω² (p - c), vectorized over K rollouts.

    The same interface as :class:`~pinstt_cli.sim.controller.FunnelController`: e1 = ||p - c|| / r
    (>= 1 stops the rollout: it left the tube); ``e_inner`` is ||v - dc/dt|| / V̄, with V̄ the
    theorem's bound sup V (< 1 whenever the theorem's conditions hold)."""

    order = 2

    def __init__(self, omega: float, n: int, velocity_bound: float = math.inf):
        self.omega = float(omega)
        self.n = n
        self._vbar = float(velocity_bound)

    def funnel_p(self, stages, c, r):  # no funnels
        return []

    def control(self, t, stages, c, r, p, upto=None, velocity=None, acceleration=None):
        from .controller import ControlStep, _row_sumsq

        x, v = stages[0], stages[1]
        d = x - c
        e1 = np.sqrt(_row_sumsq(d)) / r if r > 0.0 else np.full(d.shape[0], np.inf)
        dv = v - velocity
        cmd = acceleration - (2.0 * self.omega) * dv - (self.omega * self.omega) * d
        e_inner = np.sqrt(_row_sumsq(dv)) / self._vbar
        bad = bad_stage = None
        if not np.max(e1) < 1.0:
            bad = ~(e1 < 1.0)
            bad_stage = bad.astype(np.int64)
            cmd = np.where(bad[:, None], 0.0, cmd)
        return ControlStep(cmd, e1, e_inner, bad, bad_stage)

    def control_floats(self, t, x, c, r, p, velocity=None, acceleration=None):
        """:meth:`control` for one rollout on Python floats (the interface of
        :meth:`~pinstt_cli.sim.controller.FunnelController.control_floats`; the same
        operations in the same order, so the same numbers)."""
        n = self.n
        d = [a - b for a, b in zip(x[:n], c, strict=True)]
        e1 = float_norm(d) / r if r > 0.0 else math.inf
        dv = [a - b for a, b in zip(x[n : 2 * n], velocity, strict=True)]
        two, sq = 2.0 * self.omega, self.omega * self.omega
        cmd = [a - two * b - sq * e for a, b, e in zip(acceleration, dv, d, strict=True)]
        e_inner = float_norm(dv) / self._vbar
        if e1 < 1.0:
            return cmd, e1, e_inner, 0
        return [0.0] * n, e1, e_inner, 1


# --- the law from a spec ------------------------------------------------------------------
def tracking_bounds(spec, a_c: float, start_velocity, l_r: float) -> TrackingBounds:
    """The theorem's inputs for one agent: ``a_c`` the proved sup ||d²c/dt²||,
    ``start_velocity`` the enclosure ([lo], [hi]) of dc/dt(0), ``l_r`` the proved sup |dr/dt|
    (the certificate's, or the same functions run on the tube)."""
    task, n = spec.task, spec.task.dim
    cs = np.asarray(task.start.center, float)
    e0 = float(spec.simulation.start_fraction) * float(task.start.radius)
    x0 = spec.system.initial_state
    if x0 is not None:
        e0 = max(e0, float(np.linalg.norm(np.asarray(x0[:n], float) - cs)))
    v_init = np.asarray(initial_velocity(spec), float)  # a position-only x0: at rest
    lo, hi = (np.asarray(v, float) for v in start_velocity)
    far = np.maximum(np.abs(v_init - lo), np.abs(v_init - hi))  # per axis, the farther end
    w = disturbance_speed(spec)  # the guarantee's W, rounded up
    limits = spec.system.input_limits
    return TrackingBounds(
        e0=up_one(e0),
        eps0=up_one(up_one(float(np.linalg.norm(far))) * (1 + 1e-15)),
        w1=w,
        w2=w,
        a_c=float(a_c),
        r0=float(task.start.radius),
        l_r=float(l_r),
        r_min=float(task.min_radius),
        horizon=float(task.horizon),
        u_max=math.inf if limits is None else float(min(limits)),
    )


def bandwidth_check(spec, b: TrackingBounds) -> TrackingCheck:
    """The theorem's check at the spec's ``bandwidth``, or at the one chosen for it (within
    ω dt <= SAMPLING_MAX at the spec's ``simulation.dt``)."""
    bw = spec.system.parameters.get("bandwidth")
    return check(b, float(bw)) if bw else choose_bandwidth(b, float(spec.simulation.dt))


def tube_bounds(spec, tube) -> TrackingBounds:
    """:func:`tracking_bounds` from the tube itself (the same proofs as its certificate's)."""
    from ..proof.acceleration import acceleration_row
    from ..proof.blas import single_threaded_blas
    from ..proof.enclosures import TubeParams
    from ..proof.speed import tight_speed_bounds

    with np.errstate(all="ignore"), single_threaded_blas():  # as verify: the same numbers
        # the row whatever the tube's own spec wants: simulate --spec may add the input
        # limits that turn the tracking law on to a tube trained for the funnel law
        row = acceleration_row(tube)
        l_r = tight_speed_bounds(TubeParams.from_tube(tube), tube.derivative)[1]
    return tracking_bounds(spec, row.center_bound, row.start_velocity, l_r)


def with_start_fraction(spec, frac: float | None, dt: float | None = None):
    """``spec`` with ``simulation.start_fraction`` = ``frac`` and ``simulation.dt`` = ``dt``
    (None or the same: unchanged): the starts the rollouts draw and their control period,
    which the law's ω and the printed conditions both read."""
    upd = {}
    if frac is not None and float(frac) != float(spec.simulation.start_fraction):
        upd["start_fraction"] = float(frac)
    if dt is not None and float(dt) != float(spec.simulation.dt):
        upd["dt"] = float(dt)
    if not upd:
        return spec
    return spec.model_copy(update={"simulation": spec.simulation.model_copy(update=upd)})


def tracking_law(
    spec, tube, times: np.ndarray, start_fraction: float | None = None, dt: float | None = None
) -> TrackingController | None:
    """The tracking controller for one agent (None: the paper's funnel law instead), its ω
    chosen for the starts within ``start_fraction`` r_S and the control period ``dt`` (None:
    the spec's)."""
    if not uses_tracking(spec):
        return None
    spec = with_start_fraction(spec, start_fraction, dt)
    b = tube_bounds(spec, tube)
    c = bandwidth_check(spec, b)
    vbar = max(check_velocity_bound(b, c.omega), 1e-12)
    return TrackingController(c.omega, spec.task.dim, vbar)


def check_velocity_bound(b: TrackingBounds, omega: float) -> float:
    """sup over [0, t_c] of the theorem's V(t) (m/s): what ``e_inner`` is divided by."""
    t = np.linspace(0.0, b.horizon, 2049)
    k = _kernels(omega, t)
    w2 = omega * omega
    v = w2 * k["psi"] * b.e0 + k["chi"] * b.eps0 + b.w1 * w2 * k["Psi"] + b.w2 * k["Lam"]
    return float(max(v.max(), b.eps0, 1e-12))


def tracking_acceleration(tube, times: np.ndarray) -> np.ndarray:
    """d²c/dt² at every control time (T, n), in chunks like the tube's values."""
    from ..tube_acceleration import tube_acceleration

    parts = np.array_split(times, -(-times.size // 4096))
    return np.concatenate([tube_acceleration(tube, t)[0] for t in parts])
