"""Wheeled robots: the unicycle (differential drive) and the kinematic bicycle, followed at a
look-ahead point (docs/simulate.md)."""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np

from .base import Param, Plant


class Unicycle(Plant):
    """Differential drive (the kinematic unicycle) followed at a look-ahead point: state
    [p_x, p_y, theta], input [v, omega], p = axle + d h the point d = ``lookahead`` ahead of
    the axle along the heading h = (cos theta, sin theta), h_perp = (-sin theta, cos theta):

        d/dt [p, theta] = [v h + d omega h_perp, omega] + w,   output y = p.

    p is fully actuated (dp/dt = R(theta) [v, d omega]), so the paper's first-order law
    u* = dc/dt + kappa eps_1 (c - p) (the tube's velocity as feedforward, :attr:`FEEDFORWARD`)
    is realized exactly: v = u . h, omega = (u . h_perp) / d, with u = u* scaled down to the
    speed U = min(v_max, d omega_max) the limits allow in every direction when it is faster
    (so neither input ever exceeds its limit). docs/simulate.md ("Unicycle") proves that p
    stays in the tube when L_c + L_r + disturbance < U, from every start in S with any heading.

    ``lookahead: 0`` is the axle itself and the older velocity-projection law: v = u* . h and
    omega = heading_gain sin(alpha) (alpha the angle from h to u*), whose guarantee needs a
    heading condition that simulate does not check (:attr:`UNCHECKED_CONDITION`).
    """

    name = "unicycle"
    OUTPUT_DIM = 2
    INTERNAL = 1
    INPUT_NAMES = ("v", "omega")
    INPUT_UNITS = ("m/s", "rad/s")
    FEEDFORWARD = True
    # kappa_1 with the look-ahead point: the law caps its own speed, so a firm gain only
    # shrinks the tube's worst e_1 (e* of docs/simulate.md); 0.35 1/s for lookahead 0, where a
    # larger one saturated v at the start (docs/simulate.md, "Unicycle").
    DEFAULT_GAINS = (2.0,)
    PROJECTION_GAINS = (0.35,)
    U_TURN = 0.01  # m/s: below this commanded speed the projection law's turn rate fades out
    LOOKAHEAD_FREE = 0.1  # m: the look-ahead point without input limits
    CAP_SHRINK = 1.0 - 1e-9  # the cap a hair inside the limits (rounding of v, omega)
    PARAMETERS = {
        "lookahead": Param(
            None,
            minimum=0.0,
            doc="d (m): the point followed, d ahead of the axle (default: v_max / omega_max "
            "under input_limits, else 0.1 m); 0: the axle, with the velocity-projection law",
        ),
        "heading_gain": Param(
            6.0, positive=True, doc="lookahead 0 only: omega = heading_gain * sin(alpha)"
        ),
    }
    UNCHECKED_CONDITION: ClassVar[str | None] = None  # set per instance (lookahead 0)
    PROJECTION_CONDITION = "the heading condition (docs/simulate.md, Unicycle)"

    def configure(self, spec: Any) -> None:
        limits = spec.system.input_limits
        d = self.params.get("lookahead")
        if d is None:
            d = self.auto_lookahead(limits)
        self.params["lookahead"] = float(d)
        self.lookahead = float(d)
        self.cap = None if limits is None else self.cap_speed(tuple(map(float, limits)))
        if self.lookahead == 0.0:
            self.UNCHECKED_CONDITION = self.PROJECTION_CONDITION
            self.DEFAULT_GAINS = self.PROJECTION_GAINS

    def auto_lookahead(self, limits: Any) -> float:
        """d when ``lookahead`` is not given: the least with the whole top speed v_max in every
        direction (d omega_max = v_max), else LOOKAHEAD_FREE."""
        if limits is None or len(limits) < 2:
            return self.LOOKAHEAD_FREE
        return float(limits[0]) / float(limits[1])

    def cap_speed(self, limits: tuple[float, ...]) -> float | None:
        """U: the speed of p the limits allow in every direction (min(v_max, d omega_max))."""
        d = self._d()
        if d == 0.0:
            return None
        return min(limits[0], d * limits[1]) * self.CAP_SHRINK

    def _d(self) -> float:
        d = self.params.get("lookahead")
        return self.LOOKAHEAD_FREE if d is None else float(d)

    @property
    def input_dim(self) -> int:
        return 2

    def top_speed(self, limits: tuple[float, ...] | None) -> float | None:
        if limits is None:
            return None
        d = self.params.get("lookahead")
        d = self.auto_lookahead(limits) if d is None else float(d)  # configured or not
        return float(limits[0]) if d == 0.0 else min(float(limits[0]), d * float(limits[1]))

    def turn(self, x: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The projection law (lookahead 0): (u* . h, heading_gain sin(alpha)), (K,) each."""
        c, s = np.cos(x[:, 2]), np.sin(x[:, 2])
        along = v[:, 0] * c + v[:, 1] * s
        side = v[:, 1] * c - v[:, 0] * s
        speed = np.maximum(np.sqrt(along * along + side * side), self.U_TURN)
        return along, self.params["heading_gain"] * side / speed

    def body_command(self, x: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The look-ahead law: u = v capped at U, as (u . h, u . h_perp), (K,) each."""
        c, s = np.cos(x[:, 2]), np.sin(x[:, 2])
        along = v[:, 0] * c + v[:, 1] * s
        side = v[:, 1] * c - v[:, 0] * s
        cap = getattr(self, "cap", None)
        if cap is not None:
            speed = np.sqrt(along * along + side * side)
            scale = np.where(speed > cap, cap / np.maximum(speed, 1e-300), 1.0)
            along, side = along * scale, side * scale
        return along, side

    def actuate(self, x: np.ndarray, v: np.ndarray) -> np.ndarray:
        d = self._d()
        if d == 0.0:
            return np.stack(self.turn(x, v), axis=1)
        along, side = self.body_command(x, v)
        return np.stack((along, side / d), axis=1)

    def actuate_floats(self, x: list, v: list) -> list:
        d = self._d()
        c, s = math.cos(x[2]), math.sin(x[2])
        along = v[0] * c + v[1] * s
        side = v[1] * c - v[0] * s
        if d == 0.0:  # turn()
            speed = max(math.sqrt(along * along + side * side), self.U_TURN)
            return [along, self.params["heading_gain"] * side / speed]
        cap = getattr(self, "cap", None)  # body_command()
        if cap is not None:
            speed = math.sqrt(along * along + side * side)
            scale = cap / max(speed, 1e-300) if speed > cap else 1.0
            along, side = along * scale, side * scale
        return [along, side / d]

    def rhs(self, t: float, x: np.ndarray, u: np.ndarray, w: np.ndarray) -> np.ndarray:
        th, d = x[:, 2], self._d()
        c, s = np.cos(th), np.sin(th)
        v, om = u[:, 0], u[:, 1]
        side = d * om
        return np.stack((v * c - side * s, v * s + side * c, om), axis=1) + w

    def rhs_floats(self, t: float, x: list, u: list, w: list) -> list:
        th, d = x[2], self._d()
        c, s = math.cos(th), math.sin(th)
        v, om = u[0], u[1]
        side = d * om
        return [v * c - side * s + w[0], v * s + side * c + w[1], om + w[2]]


class KinematicBicycle(Unicycle):
    """Car-like (the kinematic bicycle, rear axle) followed at a look-ahead point: state
    [p_x, p_y, theta], input [v, delta], p = axle + d h (d = ``lookahead``),

        d/dt [p, theta] = [v h + d omega h_perp, omega] + w,   omega = v tan(delta) / wheelbase.

    The same law as :class:`Unicycle`: u (u* capped at v_max), v = u . h and the turn rate
    omega_d = (u . h_perp) / d, steered exactly as delta = arctan(wheelbase omega_d / v). A car
    cannot move p sideways without moving forward: when that needs |delta| above its limit
    the input saturates, which simulate counts, and the guarantee is claimed for the rollouts
    that never saturated (docs/simulate.md). ``lookahead: 0``: the axle and the older
    projection law (delta = arctan(wheelbase omega_d v / (v^2 + V_STEER^2)),
    omega_d = heading_gain sin(alpha)).
    """

    name = "kinematic_bicycle"
    INPUT_NAMES = ("v", "delta")
    INPUT_UNITS = ("m/s", "rad")
    V_STEER = 0.05  # m/s (lookahead 0)
    PARAMETERS = {
        **Unicycle.PARAMETERS,
        "lookahead": Param(
            None,
            minimum=0.0,
            doc="d (m): the point followed, d ahead of the rear axle (default: wheelbase / "
            "tan(delta_max) under input_limits, else 0.1 m); 0: the axle, projection law",
        ),
        "wheelbase": Param(0.25, positive=True, doc="distance between the axles (m)"),
    }

    def auto_lookahead(self, limits: Any) -> float:
        """d when not given: sideways speed up to the forward speed at full steering
        (d tan(delta_max) / wheelbase = 1), else LOOKAHEAD_FREE."""
        if limits is None or len(limits) < 2:
            return self.LOOKAHEAD_FREE
        return float(self.params["wheelbase"]) / math.tan(min(float(limits[1]), 1.5))

    def cap_speed(self, limits: tuple[float, ...]) -> float | None:
        return None if self._d() == 0.0 else limits[0] * self.CAP_SHRINK

    def top_speed(self, limits: tuple[float, ...] | None) -> float | None:
        return None if limits is None else float(limits[0])

    def actuate(self, x: np.ndarray, v: np.ndarray) -> np.ndarray:
        lw, d = self.params["wheelbase"], self._d()
        if d == 0.0:
            speed, rate = self.turn(x, v)
            delta = np.arctan(lw * rate * speed / (speed * speed + self.V_STEER**2))
            return np.stack((speed, delta), axis=1)
        along, side = self.body_command(x, v)
        want = lw * side / d  # = v tan(delta)
        with np.errstate(divide="ignore", invalid="ignore"):
            delta = np.where(
                along != 0.0,
                np.arctan(want / np.where(along != 0.0, along, 1.0)),
                np.sign(want) * (0.5 * math.pi),
            )
        return np.stack((along, delta), axis=1)

    def rhs(self, t: float, x: np.ndarray, u: np.ndarray, w: np.ndarray) -> np.ndarray:
        th, v, d = x[:, 2], u[:, 0], self._d()
        rate = v * np.tan(u[:, 1]) / self.params["wheelbase"]
        c, s = np.cos(th), np.sin(th)
        side = d * rate
        return np.stack((v * c - side * s, v * s + side * c, rate), axis=1) + w
