"""One rollout's closed loop on Python floats: the steps of :func:`~.simulation.batch_steps`
when it simulates a single rollout (K = 1, what a batch of specs with ``rollouts: 1`` runs).

Why: on (1, n) arrays each numpy call costs about a microsecond whatever its size, and a step
makes some fifty of them (the controller, RK4's four plant evaluations, the checks), so a
rollout of 2 000 steps spent most of its 40-60 µs a step in numpy's per-call overhead. Here
the same step is written on Python floats: the controller's
:meth:`~.controller.FunnelController.control_floats` (or the tracking law's), the plant's
``actuate_floats`` and ``rhs_floats`` (:meth:`~pinstt_cli.plants.base.Plant.float_forms`),
each the same operations in the same order as its array form on one row. IEEE-754 makes
+, -, *, / and sqrt correctly rounded in both; numpy's float64 cos and sin give the C
library's results that ``math`` gives (measured on x86-64 with AVX2 and with AVX-512); the
funnel law's decay is ``math.exp`` of the scalar time in both forms; and its atanh is
numpy's on one float (:func:`~.controller.float_atanh`), since numpy's own SIMD arctanh
differs from the C library's on AVX-512 machines (a numpy build whose other functions round
otherwise would fail the test). So a rollout is the same numbers bit for bit as the array
loop's (tests/test_float_step.py compares whole rollouts of every plant that has float
forms). Every check of the array
loop is made at every step, in the same order: the tube (stage 1) and the funnels (stages
>= 2), the input limits (saturation counted, the command clipped), the finiteness of the new
state; a rollout that fails stops at the same step with the same reason.

A plant without float forms (a plugin, the bicycle, the pure-feedback example) or K > 1
rollouts keep the array loop. The tube itself is evaluated before the loop either way, at
every control time in one batched pass (``_tube_at``): the control is a zero-order hold, so
RK4's stages read no tube value.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

_ARITH = (ValueError, ArithmeticError)  # math's domain errors, a division by zero


class FloatRollout:
    """The state of one rollout stepped on floats (see the module doc); :meth:`run` steps
    samples a..b-1 and writes them to the array loop's buffers, so the metrics that follow
    (``accumulate_chunk``) are the same code."""

    def __init__(
        self, plant: Any, forms: tuple, ctrl: Any, x0: np.ndarray, p: list, tube_rows: tuple,
        times: np.ndarray, limits: list[float] | None,
    ) -> None:  # fmt: skip
        """``forms``: the plant's (rhs_floats, actuate_floats); ``x0`` (1, D); ``p`` the
        funnels' p_k ((1, n) each); ``tube_rows``: (centers (T, n), radii (T,), dc/dt (T, n)
        or None, d²c/dt² (T, n) or None) at the control times ``times`` (T,)."""
        self.plant, self.ctrl = plant, ctrl
        self.rhs, self.actuate = forms
        self.x = [float(v) for v in x0[0]]
        self.p = [pk[0].tolist() for pk in p]
        centers, radii, vel, acc = tube_rows
        self.c, self.r = centers.tolist(), radii.tolist()
        self.v = None if vel is None else vel.tolist()
        self.a = None if acc is None else acc.tolist()
        self.t = times.tolist()
        self.steps = len(self.t) - 1
        self.lim = limits
        self.active = True
        self.stop = self.steps  # the last valid sample
        self.kind = ""
        self.saturated = 0  # applied steps whose command exceeded a limit
        self.ctime = 0.0  # s in the controller (and actuate), as the array loop measures

    def _control(self, j: int) -> tuple[list[float], float, float | None, int, list[float]]:
        """(command, e1, e_inner, failed stage, plant input) at sample j."""
        t, x = self.t[j], self.x
        v = None if self.v is None else self.v[j]
        a = None if self.a is None else self.a[j]
        try:
            cmd, e1, ei, bad = self.ctrl.control_floats(t, x, self.c[j], self.r[j], self.p, v, a)
            return cmd, e1, ei, bad, self.actuate(x, cmd)
        except _ARITH:  # not met on a finite state; the array forms then say what happens
            return self._array_control(j, v, a)

    def _array_control(self, j: int, v: Any, a: Any) -> tuple:
        n, order = self.plant.n, self.plant.order
        xx = np.asarray([self.x])
        stages = [xx[:, i * n : (i + 1) * n] for i in range(order)]
        row = None if v is None else np.asarray([v])
        arow = None if a is None else np.asarray([a])
        p = [np.asarray([pk]) for pk in self.p]
        with np.errstate(all="ignore"):
            cs = self.ctrl.control(self.t[j], stages, np.asarray([self.c[j]]), self.r[j], p,
                                   velocity=row, acceleration=arow)  # fmt: skip
            u = self.plant.actuate(xx, cs.command)
        bad = 0 if cs.bad is None else int(cs.bad_stage[0])
        ei = None if cs.e_inner is None else float(cs.e_inner[0])
        return cs.command[0].tolist(), float(cs.e1[0]), ei, bad, u[0].tolist()

    def _next(self, j: int, u: list[float], w0: list, wm: list, w1: list) -> list[float]:
        """RK4 with the input held over [t_j, t_j+1), as the array loop's sums.

        The zips take no ``strict=True``: its keyword costs about a third of each short
        comprehension here, a tenth of a step. What it checked is checked once a step instead:
        a plant's ``rhs_floats`` that gives a list of another length than the state raises
        ValueError, as the strict zips did (the first three stages' inside the ``try``: the
        rollout ends as a non-finite state, as before; the fourth's outside it)."""
        rhs, x, t = self.rhs, self.x, self.t[j]
        h = self.t[j + 1] - t
        th, hh = t + 0.5 * h, 0.5 * h
        try:
            k1 = rhs(t, x, u, w0)
            k2 = rhs(th, [xi + hh * k for xi, k in zip(x, k1)], u, wm)  # noqa: B905
            k3 = rhs(th, [xi + hh * k for xi, k in zip(x, k2)], u, wm)  # noqa: B905
            if not len(x) == len(k1) == len(k2) == len(k3):
                raise ValueError("rhs_floats gave a list of another length than the state")
            k4 = rhs(t + h, [xi + h * k for xi, k in zip(x, k3)], u, w1)  # noqa: B905
        except _ARITH:  # an infinite stage state (cos(inf)): numpy's NaN, not finite
            return [math.nan] * len(x)
        if len(k4) != len(x):
            raise ValueError("rhs_floats gave a list of another length than the state")
        h6 = h / 6.0
        return [xi + h6 * (a + d + 2.0 * (b + c))
                for xi, a, b, c, d in zip(x, k1, k2, k3, k4)]  # noqa: B905  # fmt: skip

    def run(self, a: int, b: int, w_at: np.ndarray, w_mid: np.ndarray | None,
            bufs: tuple[np.ndarray, ...]) -> None:  # fmt: skip
        """Samples a..b-1: ``w_at`` the disturbance at t_a..t_b ((., 1, D)), ``w_mid`` at the
        mid-steps (None: held); ``bufs`` the array loop's (x, u, e1, e_inner) buffers."""
        wa = w_at[:, 0].tolist()
        wmid = None if w_mid is None else w_mid[:, 0].tolist()
        lim, perf, steps = self.lim, time.perf_counter, self.steps
        xs, us, e1s, eis = [], [], [], []
        for j in range(a, b):
            c0 = perf()
            cmd, e1, ei, bad, u = self._control(j)
            self.ctime += perf() - c0
            if lim is not None and any(abs(v) > lim[i] for i, v in enumerate(u)):
                if j < steps and self.active:  # saturate; count the applied steps
                    self.saturated += 1
                u = [min(max(v, -m), m) for v, m in zip(u, lim, strict=True)]
            if bad and self.active:
                self.stop, self.active = j, False
                self.kind = "tube" if bad == 1 else f"stage-{bad} funnel"
            if not self.active:
                u = [0.0] * len(u)
            xs.append(self.x)
            us.append(u)
            e1s.append(e1)
            eis.append(0.0 if ei is None else ei)
            if j == steps:
                break
            r = j - a
            w0 = wa[r]
            wm, w1 = (w0, w0) if wmid is None else (wmid[r], wa[r + 1])
            xn = self._next(j, u, w0, wm, w1)
            if not all(map(math.isfinite, xn)) and self.active:
                self.stop, self.active = j, False
                self.kind = "non-finite state"
            if self.active:
                self.x = xn
        m = len(xs)
        bx, bu, be1, bei = bufs
        bx[:m, 0] = xs
        bu[:m, 0] = us
        be1[:m, 0] = e1s
        bei[:m, 0] = eis
