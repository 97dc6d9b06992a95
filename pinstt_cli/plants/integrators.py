"""The integrator plants: single, omnidirectional, double, chain and the nonlinear
pure-feedback example (the paper's forms)."""

from __future__ import annotations

import math

import numpy as np

from .base import Param, Plant


class SingleIntegrator(Plant):
    """dx/dt = u + w, x in R^n (N = 1, f = 0, g = I)."""

    name = "single_integrator"

    def rhs(self, t: float, x: np.ndarray, u: np.ndarray, w: np.ndarray) -> np.ndarray:
        return u + w

    def rhs_floats(self, t: float, x: list, u: list, w: list) -> list:
        return [a + b for a, b in zip(u, w, strict=True)]


class OmnidirectionalRobot(Plant):
    """The paper's omnidirectional robot: state [p_x, p_y, theta], input [v_1, v_2, omega] (body).

        d/dt [p_x, p_y, theta] = R(theta) [v_1, v_2, omega] + w,
        R(theta) = [[cos, -sin, 0], [sin, cos, 0], [0, 0, 1]].

    N = 1 with output y = (p_x, p_y) and one internal state theta. The tube controller gives a
    world-frame velocity command v in R^2; :meth:`actuate` turns it into body velocities
    (v_1, v_2) = R_2(theta)^T v from the measured heading, and chooses the turn rate
    omega = -heading_gain * theta, which drives theta to 0 (under |w_theta| <= b the heading
    stays within b / heading_gain). Even without the rotation the xy loop would keep its
    pure-feedback form: sym(R_2(theta)) = cos(theta) I is positive definite for |theta| < pi/2.
    """

    name = "omnidirectional_robot"
    OUTPUT_DIM = 2
    INTERNAL = 1
    PARAMETERS = {
        "heading_gain": Param(2.0, positive=True, doc="omega = -heading_gain * theta (1/s)"),
    }

    INPUT_NAMES = ("v_1", "v_2", "omega")
    INPUT_UNITS = ("m/s", "m/s", "rad/s")

    @property
    def input_dim(self) -> int:
        return 3

    def top_speed(self, limits: tuple[float, ...] | None) -> float | None:
        return None if limits is None else float(min(limits[0], limits[1]))

    _FLIP = np.array([1.0, -1.0])

    def actuate(self, x: np.ndarray, v: np.ndarray) -> np.ndarray:
        th = x[:, 2:3]
        # (v_1, v_2) = R_2(theta)^T v = v cos(theta) + (v_y, -v_x) sin(theta)
        body = v * np.cos(th) + v[:, ::-1] * (np.sin(th) * self._FLIP)
        return np.concatenate((body, (-self.params["heading_gain"]) * th), axis=1)

    def actuate_floats(self, x: list, v: list) -> list:
        th = x[2]
        c, s = math.cos(th), math.sin(th)
        f0, f1 = s * 1.0, s * -1.0  # sin(theta) * _FLIP
        return [v[0] * c + v[1] * f0, v[1] * c + v[0] * f1, (-self.params["heading_gain"]) * th]

    def rhs(self, t: float, x: np.ndarray, u: np.ndarray, w: np.ndarray) -> np.ndarray:
        th = x[:, 2:3]
        v = u[:, :2]
        # R_2(theta) (v_1, v_2) = v cos(theta) + (-v_2, v_1) sin(theta)
        world = v * np.cos(th) - v[:, ::-1] * (np.sin(th) * self._FLIP)
        return np.concatenate((world, u[:, 2:]), axis=1) + w

    def rhs_floats(self, t: float, x: list, u: list, w: list) -> list:
        th = x[2]
        c, s = math.cos(th), math.sin(th)
        f0, f1 = s * 1.0, s * -1.0
        return [u[0] * c - u[1] * f0 + w[0], u[1] * c - u[0] * f1 + w[1], u[2] + w[2]]


class DoubleIntegrator(Plant):
    """The paper's quadrotor model: dp/dt = v + w_1, dv/dt = u + w_2, p, v in R^n (N = 2).

    Followed by the paper's funnel law, or (``bandwidth`` ω > 0, or unset with
    ``system.input_limits``) by the tracking law u = d²c/dt² - 2 ω (v - dc/dt) - ω² (p - c),
    whose guarantee holds within the input limits (:mod:`pinstt_cli.sim.tracking`)."""

    name = "double_integrator"
    ORDER = 2
    INPUT_UNIT = "m/s²"
    PARAMETERS = {
        "bandwidth": Param(
            None,
            minimum=0.0,
            doc="ω (1/s) of the tracking law u = d²c/dt² - 2ω(v - dc/dt) - ω²(p - c); 0: the "
            "paper's funnel law; unset: the tracking law with ω chosen from the certificate "
            "when system.input_limits are set, else the funnel law",
        ),
    }

    def rhs(self, t: float, x: np.ndarray, u: np.ndarray, w: np.ndarray) -> np.ndarray:
        return np.concatenate((x[:, self.n :], u), axis=1) + w

    def rhs_floats(self, t: float, x: list, u: list, w: list) -> list:
        return [a + b for a, b in zip(x[self.n :] + u, w, strict=True)]


class ChainIntegrator(Plant):
    """dx_i/dt = x_{i+1} + w_i (i < N), dx_N/dt = u + w_N, each x_i in R^n; N = ``order``.

    With ``order: 2`` it is the double integrator, followed by its tracking law the same way
    (``bandwidth``; :mod:`pinstt_cli.sim.tracking`)."""

    name = "chain_integrator"
    ORDER = None
    PARAMETERS = {
        "order": Param(3, integer=True, minimum=1, maximum=16, doc="number of stages N"),
        "bandwidth": Param(
            None,
            minimum=0.0,
            doc="order 2 only: as double_integrator's (the tracking law's ω, 1/s; 0: the "
            "paper's funnel law; unset: the tracking law when system.input_limits are set)",
        ),
    }

    @classmethod
    def check_parameters(cls, n, parameters):
        out = super().check_parameters(n, parameters)
        order = parameters.get("order", cls.PARAMETERS["order"].default)
        if parameters.get("bandwidth") and order != 2:
            out.append((("parameters", "bandwidth"), "the tracking law needs order 2"))
        return out

    @classmethod
    def input_unit(cls, order: int | None = None) -> str:
        n = cls.PARAMETERS["order"].default if order is None else int(order)
        return {1: "m/s", 2: "m/s²", 3: "m/s³"}.get(n, f"m/s^{n}")

    def top_speed(self, limits: tuple[float, ...] | None) -> float | None:
        return None if limits is None or self.order != 1 else float(min(limits))

    def rhs(self, t: float, x: np.ndarray, u: np.ndarray, w: np.ndarray) -> np.ndarray:
        return np.concatenate((x[:, self.n :], u), axis=1) + w

    def rhs_floats(self, t: float, x: list, u: list, w: list) -> list:
        return [a + b for a, b in zip(x[self.n :] + u, w, strict=True)]


class NonlinearPureFeedback(Plant):
    """A nonlinear pure-feedback plant with N = 2 (elementwise on each of the n axes):

        dx_1/dt = a sin(x_1) + (1 + b cos^2(x_1)) x_2 + w_1
        dx_2/dt = -damping x_2 - cubic x_2^3 + gain (1 + b sin^2(x_1)) u + w_2

    g_1 = diag(1 + b cos^2 x_1) and g_2 = gain diag(1 + b sin^2 x_1) are positive definite
    because b >= 0 and gain > 0 (the paper's assumption on g_i).
    """

    name = "nonlinear_pure_feedback"
    ORDER = 2
    INPUT_UNIT = "m/s²"  # with gain, a and b dimensionless
    PARAMETERS = {
        "a": Param(0.5, doc="drift amplitude of f_1 = a sin(x_1)"),
        "b": Param(0.5, minimum=0.0, doc="state dependence of g_1 and g_2"),
        "damping": Param(0.5, minimum=0.0, doc="linear damping in f_2"),
        "cubic": Param(0.1, minimum=0.0, doc="cubic damping in f_2"),
        "gain": Param(1.0, positive=True, doc="input gain of g_2"),
    }

    def rhs(self, t: float, x: np.ndarray, u: np.ndarray, w: np.ndarray) -> np.ndarray:
        p = self.params
        x1, x2 = x[:, : self.n], x[:, self.n :]
        c2 = np.cos(x1) ** 2
        g1 = 1.0 + p["b"] * c2
        g2 = p["gain"] * (1.0 + p["b"]) - (p["gain"] * p["b"]) * c2  # gain (1 + b sin^2 x_1)
        dx1 = p["a"] * np.sin(x1) + g1 * x2
        dx2 = g2 * u - x2 * (p["damping"] + p["cubic"] * (x2 * x2))
        return np.concatenate((dx1, dx2), axis=1) + w

    def rhs_floats(self, t: float, x: list, u: list, w: list) -> list:
        p, n = self.params, self.n
        a, b, gain, damp, cubic = p["a"], p["b"], p["gain"], p["damping"], p["cubic"]
        g2a, g2b = gain * (1.0 + b), gain * b
        dx1, dx2 = [], []
        for x1, x2, ui in zip(x[:n], x[n:], u, strict=True):
            c = math.cos(x1)
            c2 = c * c
            dx1.append(a * math.sin(x1) + (1.0 + b * c2) * x2)
            dx2.append((g2a - g2b * c2) * ui - x2 * (damp + cubic * (x2 * x2)))
        return [v + wi for v, wi in zip(dx1 + dx2, w, strict=True)]
