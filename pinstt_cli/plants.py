"""Plants: the systems the tube controller drives, keyed by the ``system.plant`` name (numpy only).

Every plant has the paper's pure-feedback form (Sec. II, eq. (1)): the state is a chain of
stages x_1, ..., x_N in R^n (x_1 is the output y) plus, for some plants, internal states, and

    dx_i/dt = f_i(z_i) + g_i(z_i) x_{i+1} + w_i    (i < N),     z_i = (x_1, ..., x_i)
    dx_N/dt = f_N(z_N) + g_N(z_N) u + w_N,

with the symmetric part of every g_i positive definite. The controller never sees f, g or w; it
reads the stage states (:meth:`Plant.stage`) and produces a command per stage chain, which
:meth:`Plant.actuate` maps to the plant's input (the identity except for the omnidirectional
robot, whose input is a body-frame velocity).

Shapes: K rollouts at once. ``x`` (K, state_dim), ``u`` (K, input_dim), ``w`` (K, state_dim),
``t`` a float in seconds. State layout: ``[x_1, ..., x_N, internal]``, each x_i of length n.

A user plant is one small subclass of :class:`Plant` published through the entry-point group
``pinstt.plants`` (docs/simulate.md)::

    [project.entry-points."pinstt.plants"]
    my_plant = "my_package.plants:MyPlant"
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

ENTRY_POINT_GROUP = "pinstt.plants"


@dataclass(frozen=True)
class Param:
    """One entry of ``system.parameters``: its type, default and allowed range."""

    default: float | int
    integer: bool = False
    minimum: float | None = None  # inclusive
    positive: bool = False  # strictly > 0
    maximum: float | None = None  # inclusive
    doc: str = ""

    def problem(self, value: Any) -> str | None:
        """A message when ``value`` is not allowed, else None."""
        if isinstance(value, bool) or not isinstance(value, int | float):
            want = "an integer" if self.integer else "a number"
            return f"must be {want} (got {value!r})"
        if self.integer and not isinstance(value, int):
            return f"must be an integer (got {value!r})"
        if not math.isfinite(value):
            return f"must be a finite number (got {value!r})"
        what = "an integer" if self.integer else "a number"
        if self.positive and not value > 0:
            return f"must be {what} > 0 (got {value!r})"
        if self.minimum is not None and value < self.minimum:
            return f"must be {what} >= {self.minimum:g} (got {value!r})"
        if self.maximum is not None and value > self.maximum:
            return f"must be {what} <= {self.maximum:g} (got {value!r})"
        return None


class Plant:
    """Base class: a chain of N stages in R^n; subclasses implement :meth:`rhs` and what differs.

    Class attributes: ``name`` (the registry key), ``PARAMETERS`` (name -> :class:`Param`),
    ``ORDER`` (N, or None when it comes from the parameters), ``OUTPUT_DIM`` (None: any n),
    ``INTERNAL`` (number of internal states after the chain).
    """

    name: ClassVar[str] = ""
    PARAMETERS: ClassVar[dict[str, Param]] = {}
    ORDER: ClassVar[int | None] = 1
    OUTPUT_DIM: ClassVar[int | None] = None
    INTERNAL: ClassVar[int] = 0

    def __init__(self, n: int, parameters: Mapping[str, Any] | None = None):
        params = dict(parameters or {})
        problems = self.check_parameters(n, params)
        if problems:
            loc, msg = problems[0]
            raise ValueError(f"{self.name}: {'.'.join(map(str, loc))}: {msg}")
        self.n = int(n)
        self.params = {k: params.get(k, p.default) for k, p in self.PARAMETERS.items()}
        self.order = int(self.ORDER if self.ORDER is not None else self.params["order"])

    # -- layout ----------------------------------------------------------------------------
    @property
    def state_dim(self) -> int:
        return self.n * self.order + self.INTERNAL

    @property
    def input_dim(self) -> int:
        return self.n

    def output(self, x: np.ndarray) -> np.ndarray:
        """y = x_1: (K, state_dim) -> (K, n)."""
        return x[:, : self.n]

    def stage(self, x: np.ndarray, k: int) -> np.ndarray:
        """x_k for k = 1..N: (K, state_dim) -> (K, n)."""
        return x[:, (k - 1) * self.n : k * self.n]

    def initial_state(self, y0: np.ndarray, rest: np.ndarray | None = None) -> np.ndarray:
        """Full states from outputs y0 (K, n): the other entries from ``rest`` or zeros."""
        k = y0.shape[0]
        x = np.zeros((k, self.state_dim))
        x[:, : self.n] = y0
        if rest is not None:
            x[:, self.n :] = rest
        return x

    def actuate(self, x: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The plant input for the controller's command v (K, n): the identity by default."""
        return v

    # -- dynamics --------------------------------------------------------------------------
    def rhs(self, t: float, x: np.ndarray, u: np.ndarray, w: np.ndarray) -> np.ndarray:
        """dx/dt for states x (K, state_dim), inputs u (K, input_dim), disturbance w."""
        raise NotImplementedError

    # -- validation ------------------------------------------------------------------------
    @classmethod
    def check_parameters(
        cls, n: int, parameters: Mapping[str, Any]
    ) -> list[tuple[tuple[Any, ...], str]]:
        """Problems as (path under ``system``, message): unknown or ill-typed parameters."""
        out: list[tuple[tuple[Any, ...], str]] = []
        valid = sorted(cls.PARAMETERS)
        for key, value in parameters.items():
            if key not in cls.PARAMETERS:
                hint = f"valid: {', '.join(valid)}" if valid else "this plant takes none"
                out.append((("parameters", key), f"unknown parameter for {cls.name} ({hint})"))
                continue
            msg = cls.PARAMETERS[key].problem(value)
            if msg:
                out.append((("parameters", key), msg))
        if cls.OUTPUT_DIM is not None and n != cls.OUTPUT_DIM:
            out.append(
                (
                    ("plant",),
                    f"{cls.name} has a {cls.OUTPUT_DIM}-D output, but the task has dimension {n}",
                )
            )
        return out

    @classmethod
    def state_dim_for(cls, n: int, parameters: Mapping[str, Any]) -> int:
        order = cls.ORDER
        if order is None:
            order = parameters.get("order", cls.PARAMETERS["order"].default)
        return n * int(order) + cls.INTERNAL


class SingleIntegrator(Plant):
    """dx/dt = u + w, x in R^n (N = 1, f = 0, g = I)."""

    name = "single_integrator"

    def rhs(self, t: float, x: np.ndarray, u: np.ndarray, w: np.ndarray) -> np.ndarray:
        return u + w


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

    @property
    def input_dim(self) -> int:
        return 3

    _FLIP = np.array([1.0, -1.0])

    def actuate(self, x: np.ndarray, v: np.ndarray) -> np.ndarray:
        th = x[:, 2:3]
        # (v_1, v_2) = R_2(theta)^T v = v cos(theta) + (v_y, -v_x) sin(theta)
        body = v * np.cos(th) + v[:, ::-1] * (np.sin(th) * self._FLIP)
        return np.concatenate((body, (-self.params["heading_gain"]) * th), axis=1)

    def rhs(self, t: float, x: np.ndarray, u: np.ndarray, w: np.ndarray) -> np.ndarray:
        th = x[:, 2:3]
        v = u[:, :2]
        # R_2(theta) (v_1, v_2) = v cos(theta) + (-v_2, v_1) sin(theta)
        world = v * np.cos(th) - v[:, ::-1] * (np.sin(th) * self._FLIP)
        return np.concatenate((world, u[:, 2:]), axis=1) + w


class DoubleIntegrator(Plant):
    """The paper's quadrotor model: dp/dt = v + w_1, dv/dt = u + w_2, p, v in R^n (N = 2)."""

    name = "double_integrator"
    ORDER = 2

    def rhs(self, t: float, x: np.ndarray, u: np.ndarray, w: np.ndarray) -> np.ndarray:
        return np.concatenate((x[:, self.n :], u), axis=1) + w


class ChainIntegrator(Plant):
    """dx_i/dt = x_{i+1} + w_i (i < N), dx_N/dt = u + w_N, each x_i in R^n; N = ``order``."""

    name = "chain_integrator"
    ORDER = None
    PARAMETERS = {
        "order": Param(3, integer=True, minimum=1, maximum=16, doc="number of stages N"),
    }

    def rhs(self, t: float, x: np.ndarray, u: np.ndarray, w: np.ndarray) -> np.ndarray:
        return np.concatenate((x[:, self.n :], u), axis=1) + w


class NonlinearPureFeedback(Plant):
    """A nonlinear pure-feedback plant with N = 2 (elementwise on each of the n axes):

        dx_1/dt = a sin(x_1) + (1 + b cos^2(x_1)) x_2 + w_1
        dx_2/dt = -damping x_2 - cubic x_2^3 + gain (1 + b sin^2(x_1)) u + w_2

    g_1 = diag(1 + b cos^2 x_1) and g_2 = gain diag(1 + b sin^2 x_1) are positive definite
    because b >= 0 and gain > 0 (the paper's assumption on g_i).
    """

    name = "nonlinear_pure_feedback"
    ORDER = 2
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


BUILTIN: dict[str, type[Plant]] = {
    cls.name: cls
    for cls in (
        SingleIntegrator,
        OmnidirectionalRobot,
        DoubleIntegrator,
        ChainIntegrator,
        NonlinearPureFeedback,
    )
}
BUILTIN_PLANTS = tuple(BUILTIN)


def _entry_points() -> dict[str, Any]:
    from importlib.metadata import entry_points

    return {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP)}


def plant_names() -> list[str]:
    """Names valid in ``system.plant``: the built-ins and the ``pinstt.plants`` entry points."""
    return sorted(set(BUILTIN) | set(_entry_points()))


def plant_class(name: str) -> type[Plant]:
    """The class registered under ``name``; raises KeyError listing the valid names."""
    if name in BUILTIN:
        return BUILTIN[name]
    eps = _entry_points()
    if name not in eps:
        raise KeyError(f"unknown plant '{name}' (valid: {', '.join(plant_names())})")
    try:
        cls = eps[name].load()
    except Exception as exc:  # noqa: BLE001 - a broken third-party plugin
        raise KeyError(f"plant '{name}': its entry point cannot be loaded ({exc})") from None
    if not (isinstance(cls, type) and issubclass(cls, Plant)):
        raise KeyError(f"plant '{name}': entry point is not a pinstt_cli.plants.Plant subclass")
    return cls


def make_plant(spec: Any) -> Plant:
    """The plant of ``spec.system`` for the task's output dimension."""
    return plant_class(spec.system.plant)(spec.task.dim, spec.system.parameters)


def parameter_problems(spec: Any) -> list[tuple[tuple[Any, ...], str]]:
    """Problems with ``system.parameters`` / ``initial_state`` for the chosen plant.

    Returns (path under ``system``, message) pairs, e.g.
    ``(("parameters", "order"), "must be an integer >= 1 (got 0)")``.
    """
    system, n = spec.system, spec.task.dim
    try:
        cls = plant_class(system.plant)
    except KeyError as exc:
        return [(("plant",), str(exc.args[0]))]
    out = cls.check_parameters(n, system.parameters)
    if out or system.initial_state is None or len(system.initial_state) < n:
        return out  # the spec itself reports an initial_state shorter than n
    dim = cls.state_dim_for(n, system.parameters)
    x0 = np.asarray(system.initial_state, dtype=float)
    if len(x0) != dim:
        out.append(
            (
                ("initial_state",),
                f"has {len(x0)} entries, but {system.plant} with n={n} has {dim} states",
            )
        )
        return out
    if len(spec.task.start.center) == n:
        dist = float(np.linalg.norm(x0[:n] - np.asarray(spec.task.start.center, dtype=float)))
        if not dist < spec.task.start.radius:
            out.append(
                (
                    ("initial_state",),
                    f"output {list(x0[:n])} is not strictly inside the start ball "
                    f"(distance {dist:.4g} from its center, radius {spec.task.start.radius:g})",
                )
            )
    return out
