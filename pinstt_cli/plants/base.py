"""The plant interface: :class:`Param` (a plant parameter) and :class:`Plant` (the base class
every built-in and user plant derives from; see the package's docstring)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np


@dataclass(frozen=True)
class Param:
    """One entry of ``system.parameters``: its type, default and allowed range."""

    default: float | int | None  # None: chosen by the plant (Plant.configure)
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
    # Inputs: names and units (None: one input per axis, u_x, u_y, ... in INPUT_UNIT).
    INPUT_NAMES: ClassVar[tuple[str, ...] | None] = None
    INPUT_UNITS: ClassVar[tuple[str, ...] | None] = None
    INPUT_UNIT: ClassVar[str] = "m/s"
    # The controller adds the tube's velocity dc/dt to its stage-1 command (first-order plants).
    FEEDFORWARD: ClassVar[bool] = False
    # a condition of the controller's guarantee that simulate does not check (None: none);
    # while one is named, the guarantee is never claimed for a rollout (sim/limits.py)
    UNCHECKED_CONDITION: ClassVar[str | None] = None
    DEFAULT_GAINS: ClassVar[tuple[float, ...] | None] = None  # None: the controller's defaults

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

    def configure(self, spec: Any) -> None:
        """Settle what depends on the rest of the spec (the input limits, the footprint), once,
        after the parameters are checked: nothing by default (:func:`make_plant` calls it)."""

    # -- inputs ----------------------------------------------------------------------------
    @classmethod
    def input_labels(cls, n: int, order: int | None = None) -> list[tuple[str, str]]:
        """(name, unit) of every input, e.g. [("v", "m/s"), ("omega", "rad/s")]."""
        if cls.INPUT_NAMES is not None:
            units = cls.INPUT_UNITS or (cls.INPUT_UNIT,) * len(cls.INPUT_NAMES)
            return list(zip(cls.INPUT_NAMES, units, strict=True))
        axes = "xyz" if n <= 3 else [str(i + 1) for i in range(n)]
        return [(f"u_{axes[i]}", cls.input_unit(order)) for i in range(n)]

    @classmethod
    def input_unit(cls, order: int | None = None) -> str:
        """The unit of a per-axis input (with the task's length unit m)."""
        return cls.INPUT_UNIT

    def top_speed(self, limits: tuple[float, ...] | None) -> float | None:
        """The speed of the output the plant can hold in every direction under ``limits``
        (m/s), None when its inputs do not bound the speed (an acceleration, a plugin).

        Per-axis velocity inputs give the smallest bound (the box of velocities holds that
        ball); plants that differ override this.
        """
        if limits is None or self.order != 1 or self.INPUT_UNIT != "m/s":
            return None
        if type(self).actuate is not Plant.actuate:
            return None
        return float(min(limits))

    # -- dynamics --------------------------------------------------------------------------
    def rhs(self, t: float, x: np.ndarray, u: np.ndarray, w: np.ndarray) -> np.ndarray:
        """dx/dt for states x (K, state_dim), inputs u (K, input_dim), disturbance w."""
        raise NotImplementedError

    # Optional: one rollout's forms on Python floats (lists), for a simulation of one rollout
    # where numpy's per-call cost is most of a step (sim/float_step.py). A plant that has them
    # defines ``rhs_floats(t, x, u, w) -> list`` (and ``actuate_floats(x, v) -> list`` when it
    # overrides :meth:`actuate`) next to the array forms, with the same operations in the same
    # order on one row, so the same numbers bit for bit (tests/test_float_step.py compares).
    rhs_floats: Any = None
    actuate_floats: Any = None

    def float_forms(self) -> tuple[Any, Any] | None:
        """(rhs_floats, actuate_floats) bound to this plant, or None when its class lacks them:
        each float form must come from the class that defines the array form it mirrors (a
        subclass that overrides ``rhs`` or ``actuate`` without its float form gets None)."""
        pairs = []
        for name in ("rhs", "actuate"):
            owner = next(c for c in type(self).__mro__ if name in c.__dict__)
            if owner is Plant and name == "actuate":  # the identity
                pairs.append(_identity_command)
                continue
            if f"{name}_floats" not in owner.__dict__:
                return None
            pairs.append(getattr(self, f"{name}_floats"))
        return pairs[0], pairs[1]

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


def _identity_command(x: list[float], v: list[float]) -> list[float]:
    return v
