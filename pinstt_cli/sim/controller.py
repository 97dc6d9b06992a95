"""The paper's approximation-free tube-following controller (Sec. IV), vectorized over rollouts.

Closed form and model free: it reads only the time t, the measured stage states x_1..x_N and
the tube Γ(t) = B(c(t), r(t)) (its values from :meth:`Tube.evaluate`, no derivatives); it never
uses the plant's f_i, g_i or the disturbance w. A plant may ask for the tube's velocity dc/dt as
a feedforward of r_2 (``Plant.FEEDFORWARD``: the unicycle, whose speed limit leaves no room
for the lag a pure feedback law needs); that is the tube's derivative, still no plant model.

Stage 1 (output in the tube):

    e_1 = ||x_1 - c(t)|| / r(t),   eps_1 = ln((1 + e_1) / (1 - e_1)),
    r_2 = -kappa_1 eps_1 (x_1 - c(t)).

Stages k = 2..N (x_k follows the virtual command r_k inside a shrinking funnel):

    gamma_{k,i}(t) = (p_{k,i} - q_{k,i}) exp(-mu_{k,i} t) + q_{k,i},   p > q > 0,
    e_k = diag(gamma_k)^-1 (x_k - r_k),   eps_{k,i} = ln((1 + e_{k,i}) / (1 - e_{k,i})),
    xi_k = 4 diag(gamma_k)^-1 (I - diag(e_k * e_k))^-1,   r_{k+1} = -kappa_k xi_k eps_k,

and u = r_{N+1}. ln((1+e)/(1-e)) is evaluated as 2 artanh(e).

Numerics: a normalized error that reaches 1 (or is not finite) means the rollout left its
funnel; :meth:`FunnelController.control` flags it in ``bad`` (with the stage) and returns a
zero command for that row instead of a NaN. Nothing is clipped: the caller stops the rollout
and records the violation.

Shapes: K rollouts, n output dimensions. Stage states (K, n); c (n,); r a float.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# Default gains (tuned on the example specs and on fast, narrow synthetic tubes; see
# docs/simulate.md). Stage 1: kappa_1 = 20 when N = 1, 5 otherwise. Stages k >= 2:
# kappa_k = min(30, 0.1 / dt) * q_k^2, which keeps the inner loops' linearized bandwidth
# 8 kappa_k / q_k^2 below 0.8 / dt, as a sampled-data loop with step dt needs.
DEFAULT_GAIN_SINGLE = 20.0
DEFAULT_GAIN_OUTER = 5.0
DEFAULT_GAIN_INNER = 30.0
DEFAULT_INNER_DT_FACTOR = 0.1
AUTO_P_RHO = 0.9  # automatic p = 1.001 q + |x_k(0) - r_k(0)| / rho, so |e_k(0)| < rho


def float_norm(v: list[float]) -> float:
    """||v|| of a short list of Python floats: the squares summed left to right, then the
    root (the order numpy's norm of one row of 2-3 numbers takes here: tests/test_float_step.py
    compares the float step with the array step bit for bit)."""
    s = v[0] * v[0]
    for x in v[1:]:
        s = s + x * x
    return math.sqrt(s)


def float_atanh(v: float) -> float:
    """atanh of one Python float by numpy's ``arctanh``, as :meth:`FunnelController.control`
    takes it of an array (the same bits: numpy's loop on one value), not by ``math.atanh``:
    where numpy has its own SIMD loops (AVX-512 machines) its arctanh differs from the C
    library's in the last bit of about one value in five, and the rollout on floats then
    differed from the array loop's (tests/test_float_step.py); about 0.1 us a call (0.02 us
    by math.atanh)."""
    return float(np.arctanh(v))


@dataclass(frozen=True)
class ControllerConfig:
    """Per-stage gains kappa_k (N,) and funnels (p, q, mu) of stages 2..N ((N - 1,) each)."""

    gains: tuple[float, ...]
    p: tuple[float | None, ...]
    q: tuple[float, ...]
    mu: tuple[float, ...]

    @property
    def order(self) -> int:
        return len(self.gains)

    @staticmethod
    def default_gains(order: int, q: tuple[float, ...], dt: float) -> tuple[float, ...]:
        """kappa_1..kappa_N when ``controller.gains`` is null (see DEFAULT_GAIN_*)."""
        if order == 1:
            return (DEFAULT_GAIN_SINGLE,)
        inner = min(DEFAULT_GAIN_INNER, DEFAULT_INNER_DT_FACTOR / dt)
        return (DEFAULT_GAIN_OUTER, *(inner * qk * qk for qk in q))

    @classmethod
    def from_spec(
        cls, controller, order: int, dt: float, default: tuple[float, ...] | None = None
    ) -> ControllerConfig:
        """From a :class:`~pinstt_cli.spec.ControllerSpec` for a plant with N = ``order``
        stages, simulated with control period ``dt`` (s; it only enters the default gains).
        ``default``: the plant's own default gains (``Plant.DEFAULT_GAINS``), if it has them.

        Raises ValueError when the number of gains or funnels does not match the stages.
        """
        gains = controller.gains
        if gains is not None and len(gains) != order:
            raise ValueError(
                f"controller.gains has {len(gains)} entries, but the plant has {order} "
                f"stage(s): give one gain per stage"
            )
        funnels = controller.funnel
        if not isinstance(funnels, tuple):
            funnels = (funnels,) * (order - 1)
        elif len(funnels) != order - 1:
            raise ValueError(
                f"controller.funnel lists {len(funnels)} funnel(s), but the plant has "
                f"{order - 1} stage(s) after the first: give one per stage k >= 2, or one for all"
            )
        q = tuple(float(f.q) for f in funnels)
        if gains is None:
            gains = default if default is not None else cls.default_gains(order, q, dt)
        return cls(
            tuple(float(g) for g in gains),
            tuple(None if f.p is None else float(f.p) for f in funnels),
            tuple(float(f.q) for f in funnels),
            tuple(float(f.mu) for f in funnels),
        )


@dataclass(slots=True)
class ControlStep:
    """One evaluation for K rollouts."""

    command: np.ndarray  # (K, n) r_{N+1}: the command handed to Plant.actuate
    e1: np.ndarray  # (K,) ||x_1 - c|| / r
    e_inner: np.ndarray | None  # (K,) max_{k >= 2, i} |e_{k,i}|; None when N = 1
    bad: np.ndarray | None  # (K,) bool: some normalized error >= 1 or not finite; None: none
    bad_stage: np.ndarray | None  # (K,) int: first stage (1-based) that failed, 0 if none


_max = np.maximum.reduce
_SMALL = 8  # up to this many rows, a check reads Python floats (a numpy reduction costs more)


def all_below_one(a: np.ndarray) -> bool:
    """Every entry of ``a`` (K,) below 1 (False when one is NaN): the same answer as
    ``np.maximum.reduce(a) < 1.0``, without the reduction's fixed cost on a few rows."""
    if a.size <= _SMALL:
        return all(v < 1.0 for v in a.tolist())
    return bool(_max(a) < 1.0)


def fmax(a: float, b: float) -> float:
    """``np.maximum`` of two floats: NaN when either is."""
    return a if (a != a or a >= b) else b


def _row_sumsq(d: np.ndarray) -> np.ndarray:
    """sum_i d_i^2 per row, (K, n) -> (K,), column by column: the same rounding for a row
    whatever K is (so batching cannot change results), and faster than a reduction over a
    short last axis. The squares come from one product (each entry's, the same numbers)."""
    dd = d * d
    s = dd[:, 0]
    for i in range(1, d.shape[1]):
        s = s + dd[:, i]
    return s


def _row_absmax(e: np.ndarray) -> np.ndarray:
    """max_i |e_i| per row, (K, n) -> (K,), column by column (see :func:`_row_sumsq`)."""
    a = np.abs(e)
    m = a[:, 0]
    for i in range(1, a.shape[1]):
        m = np.maximum(m, a[:, i])
    return m


class FunnelController:
    """The controller for a chain of N = ``config.order`` stages of dimension n."""

    def __init__(self, config: ControllerConfig, n: int):
        self.config = config
        self.n = n
        self.order = config.order
        self._q = config.q
        self._mu = config.mu
        # ln((1+e)/(1-e)) = 2 artanh(e): fold the 2 (and xi's 4) into the gains
        self._m1 = -2.0 * config.gains[0]  # r_2 = m_1 artanh(e_1) (x_1 - c)
        self._m = tuple(-8.0 * k for k in config.gains[1:])  # r_k+1 = m_k artanh(e)/(g(1-e^2))

    def funnel_p(self, stages: list[np.ndarray], c: np.ndarray, r: float) -> list[np.ndarray]:
        """p_k (K, n) for k = 2..N at t = 0: the given p, or 1.001 q + |x_k(0) - r_k(0)| / rho.

        Runs the chain at t = 0 (gamma_k(0) = p_k) to get each r_k(0).
        """
        ps: list[np.ndarray] = []
        k_rows = stages[0].shape[0]
        for k in range(2, self.order + 1):
            j = k - 2
            partial = self.control(0.0, stages, c, r, ps, upto=k)
            delta = np.abs(stages[k - 1] - partial.command)
            if self.config.p[j] is not None:
                ps.append(np.full((k_rows, self.n), self.config.p[j]))
            else:
                ps.append(1.001 * self._q[j] + delta / AUTO_P_RHO)
        return ps

    def control(
        self,
        t: float,
        stages: list[np.ndarray],
        c: np.ndarray,
        r: float,
        p: list[np.ndarray],
        upto: int | None = None,
        velocity: np.ndarray | None = None,
        acceleration: np.ndarray | None = None,
    ) -> ControlStep:
        """The command at time t (s) from stage states x_1..x_N (each (K, n)).

        ``c`` (n,) or (1, n) and ``r`` are the tube at t. ``p`` holds p_k (K, n) for k = 2..N (from
        :meth:`funnel_p`). ``upto`` = k stops after computing r_k (to initialize funnels).
        ``velocity`` (n,), the tube's dc/dt at t, is added to r_2 as a feedforward (for the
        plants that ask for it, ``Plant.FEEDFORWARD``; first-order chains only).
        ``acceleration`` is not used (the tracking law's, :mod:`.tracking`, same interface).
        """
        last = self.order if upto is None else upto - 1
        bad = bad_stage = None
        # Stage 1: e_1 = ||x_1 - c|| / r, r_2 = -kappa_1 eps_1 (x_1 - c)
        d = stages[0] - c  # (K, n)
        e1 = np.sqrt(_row_sumsq(d)) / r if r > 0.0 else np.full(d.shape[0], np.inf)
        e1s = e1
        if not all_below_one(e1):  # also catches NaN and a tube radius r <= 0
            bad = ~(e1 < 1.0)
            bad_stage = bad.astype(np.int64)
            e1s = np.where(bad, 0.0, e1)
        cmd = (self._m1 * np.arctanh(e1s))[:, None] * d  # r_2
        if velocity is not None:
            cmd += velocity
        if bad is not None:
            cmd[bad] = 0.0
        e_inner = None
        for k in range(2, last + 1):
            # Stage k: gamma_k(t), e_k = (x_k - r_k)/gamma_k, r_k+1 = -kappa_k xi_k eps_k
            j = k - 2
            q = self._q[j]
            gamma = (p[j] - q) * math.exp(-self._mu[j] * t) + q
            e = (stages[k - 1] - cmd) / gamma
            ea = _row_absmax(e)
            if not all_below_one(ea):
                now = ~(ea < 1.0)
                if bad is None:
                    bad, bad_stage = now, np.where(now, k, 0)
                else:
                    bad_stage = np.where(bad | ~now, bad_stage, k)
                    bad = bad | now
                e = np.where(bad[:, None], 0.0, e)
            e_inner = ea if e_inner is None else np.maximum(e_inner, ea)
            cmd = (self._m[j] * np.arctanh(e)) / (gamma * (1.0 - e * e))  # r_{k+1}
        return ControlStep(cmd, e1, e_inner, bad, bad_stage)

    def control_floats(
        self,
        t: float,
        x: list[float],
        c: list[float],
        r: float,
        p: list[list[float]],
        velocity: list[float] | None = None,
        acceleration: list[float] | None = None,
    ) -> tuple[list[float], float, float | None, int]:
        """:meth:`control` for one rollout on Python floats: ``x`` its state (stages x_1..x_N
        first, n each), ``c`` (n,), ``p`` p_k (n,) per stage k >= 2. Returns (command, e1,
        e_inner or None when N = 1, the first stage that failed or 0). The same operations
        in the same order as :meth:`control` on one row (the same numbers; a test compares)."""
        n = self.n
        d = [a - b for a, b in zip(x[:n], c)]  # noqa: B905 - n each (as FloatRollout._next)
        e1 = float_norm(d) / r if r > 0.0 else math.inf
        bad = 0 if e1 < 1.0 else 1  # also NaN and a tube radius r <= 0
        g = self._m1 * float_atanh(e1 if bad == 0 else 0.0)
        cmd = [g * v for v in d]
        if velocity is not None:
            cmd = [a + b for a, b in zip(cmd, velocity)]  # noqa: B905
        if bad:
            cmd = [0.0] * n
        e_inner = None
        for k in range(2, self.order + 1):
            j = k - 2
            q = self._q[j]
            decay = math.exp(-self._mu[j] * t)
            gamma = [(pk - q) * decay + q for pk in p[j]]
            xk = x[(k - 1) * n : k * n]
            e = [(a - b) / gm for a, b, gm in zip(xk, cmd, gamma)]  # noqa: B905
            ea = abs(e[0])
            for v in e[1:]:
                ea = fmax(ea, abs(v))
            if not ea < 1.0:
                bad = bad or k
                e = [0.0] * n
            e_inner = ea if e_inner is None else fmax(e_inner, ea)
            m = self._m[j]
            cmd = [(m * float_atanh(v)) / (gm * (1.0 - v * v))
                   for v, gm in zip(e, gamma)]  # noqa: B905  # fmt: skip
        return cmd, e1, e_inner, bad
