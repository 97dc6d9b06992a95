"""Surprises (an addition to spec v1, read by ``simulate`` and ``run``, unknown to ``train``):
the world does not do what the task declared, and the robot replans (docs/replan.md).

``simulation.surprises`` lists what happens: a declared obstacle that switches to another
motion at ``from`` (it continues from where it is then, no jump), or a new obstacle that
``appears`` with a shape (and optionally a motion, applied to t - appears). ``simulation.sensing``
says when the robot learns of one (within ``range`` of it; default: at once) and
``simulation.replan`` how long a replan may take (``budget`` seconds of simulated time before
the new tube takes over). :func:`surprise_problems` checks them across fields.
"""

from __future__ import annotations

from typing import Any

from pydantic import ConfigDict, Field, model_validator

from .fields import Name, NonNegReal, PosReal, Vector, _Model
from .motion import MotionSpec

DEFAULT_BUDGET = 0.1  # s: a replan's budget when simulation.replan is not given
UNSUPPORTED = "is not supported yet: surprises need one robot without visits"


class ShapeBall(_Model):
    """A new obstacle's ball (model.BallSpec's fields; model.py imports this module)."""

    center: Vector
    radius: PosReal


class ShapeBox(_Model):
    """A new obstacle's box, lower < upper on every axis (model.BoxSpec's fields)."""

    lower: Vector
    upper: Vector

    @model_validator(mode="after")
    def _ordered(self) -> ShapeBox:
        if len(self.lower) != len(self.upper):
            raise ValueError(
                f"lower and upper differ in dimension ({len(self.lower)} vs {len(self.upper)})"
            )
        if any(lo >= hi for lo, hi in zip(self.lower, self.upper, strict=True)):
            raise ValueError("lower must be < upper on every axis")
        return self


class SurpriseSpec(_Model):
    """One surprise: ``obstacle`` + ``from`` + ``motion`` (a declared obstacle switches
    motion), or ``name`` + ``appears`` + ``ball``/``box`` (+ optional ``motion``, a new one)."""

    model_config = ConfigDict(extra="forbid", frozen=True, defer_build=True, populate_by_name=True,
                              serialize_by_alias=True)  # fmt: skip

    obstacle: Name | None = None
    from_: NonNegReal | None = Field(default=None, alias="from")
    name: Name | None = None
    appears: NonNegReal | None = None
    ball: ShapeBall | None = None
    box: ShapeBox | None = None
    motion: MotionSpec | None = None

    @model_validator(mode="after")
    def _kind(self) -> SurpriseSpec:
        switch = self.obstacle is not None or self.from_ is not None
        new = self.name is not None or self.appears is not None
        if switch == new:
            raise ValueError(
                "a surprise is either a switch (obstacle, from, motion) or a new obstacle "
                "(name, appears, ball or box, optional motion)"
            )
        if switch:
            missing = [k for k, v in (("obstacle", self.obstacle), ("from", self.from_),
                                      ("motion", self.motion)) if v is None]  # fmt: skip
            if missing:
                raise ValueError(f"a switch needs {', '.join(missing)}")
            if self.ball is not None or self.box is not None:
                raise ValueError("a switch keeps its obstacle's shape (no ball or box)")
        else:
            missing = [k for k, v in (("name", self.name), ("appears", self.appears))
                       if v is None]  # fmt: skip
            if missing:
                raise ValueError(f"a new obstacle needs {', '.join(missing)}")
            if (self.ball is None) == (self.box is None):
                raise ValueError("a new obstacle needs exactly one of ball, box")
        return self

    @property
    def is_switch(self) -> bool:
        return self.obstacle is not None

    @property
    def time(self) -> float:
        """When it happens (s): ``from`` of a switch, ``appears`` of a new obstacle."""
        return float(self.from_ if self.is_switch else self.appears)

    @property
    def label(self) -> str:
        return str(self.obstacle if self.is_switch else self.name)

    @property
    def dim(self) -> int | None:
        if self.ball is not None:
            return len(self.ball.center)
        return len(self.box.lower) if self.box is not None else None


class SensingSpec(_Model):
    """The robot learns of a surprise within ``range`` metres of it (null: at once)."""

    range: PosReal | None = None


class ReplanSpec(_Model):
    """A replan's budget (s of simulated time between sensing and the switch)."""

    budget: PosReal = DEFAULT_BUDGET


def surprise_problems(spec: Any) -> list[tuple[tuple[Any, ...], str]]:
    """The checks across fields of ``simulation.surprises``: a switch names a declared
    obstacle, times lie in [0, t_c), new names are unique and not the task's, shapes and
    motions have the task's dimension; no visits (replanning a mission is not supported yet;
    nor a fleet's, refused with the fleet's checks: :func:`.agents.fleet_problems`). Returns
    (field path, message) pairs."""
    sim = spec.simulation
    out: list[tuple[tuple[Any, ...], str]] = []
    if not sim.surprises:
        return out
    task = spec.task
    base = ("simulation", "surprises")
    if task.visits:
        return [(base, f"replanning a mission (task.visits) {UNSUPPORTED}")]
    tracked = spec.system.plant in ("double_integrator", "chain_integrator")
    if tracked and spec.system.parameters.get("bandwidth"):  # the tracking law's (issue 24)
        out.append((("system", "parameters", "bandwidth"),
                    "the tracking law follows one tube, and its guarantee does not cover a "
                    "replan's switch: leave bandwidth out (the funnel law follows) with "
                    "simulation.surprises"))  # fmt: skip
    declared = [task.obstacle_name(j) for j in range(len(task.obstacles))]
    n, t_c = task.dim, float(task.horizon)
    seen: list[str] = []
    for i, s in enumerate(sim.surprises):
        at = (*base, i)
        if s.is_switch and s.obstacle not in declared:
            valid = ", ".join(f"'{d}'" for d in declared) or "none"
            out.append(((*at, "obstacle"), f"names no declared obstacle '{s.obstacle}' "
                                           f"(declared: {valid})"))  # fmt: skip
        if not s.time < t_c:
            key = "from" if s.is_switch else "appears"
            out.append(((*at, key), f"must be in [0, t_c) = [0, {t_c:g}) (got {s.time:g})"))
        if not s.is_switch:
            if s.name in declared:
                out.append(((*at, "name"), f"'{s.name}' is already a task obstacle's name"))
            elif s.name in seen:
                out.append(((*at, "name"), f"duplicate new obstacle name '{s.name}'"))
            seen.append(str(s.name))
            if s.dim != n:
                shape = "ball" if s.ball is not None else "box"
                out.append(((*at, shape), f"has dimension {s.dim}, but the task has {n}"))
        out.extend(_motion_problems(s.motion, (*at, "motion"), n))
    return out


def _motion_problems(m: Any, at: tuple[Any, ...], n: int) -> list[tuple[tuple[Any, ...], str]]:
    if m is None:
        return []
    if m.oscillate is not None and m.oscillate.axis >= n:
        return [((*at, "oscillate", "axis"), f"must be < {n}, the task's dimension")]
    if m.linear is not None and len(m.linear.velocity) != n:
        return [((*at, "linear", "velocity"), f"has dimension {len(m.linear.velocity)}, "
                                               f"but the task has {n}")]  # fmt: skip
    if m.waypoints is not None and len(m.waypoints.offsets[0]) != n:
        return [((*at, "waypoints", "offsets"), f"have dimension {len(m.waypoints.offsets[0])}, "
                                                 f"but the task has {n}")]  # fmt: skip
    return []
