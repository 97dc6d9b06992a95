"""The spec's ``system``, ``controller`` and ``simulation`` sections: the plant the tube-following
controller drives, its gains and funnels, and how rollouts are simulated (typed, validated,
immutable models; :mod:`.model` re-exports them beside the task and the tube)."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import Field, model_validator

from .fields import Name, NonNegInt, NonNegReal, PosInt, PosReal, Vector, _Model
from .surprises import ReplanSpec, SensingSpec, SurpriseSpec


class DisturbanceSpec(_Model):
    """w(t), bounded by ``bound`` in the infinity norm on every state equation.

    none: w = 0; constant: w_i = bound * s_i with signs s_i (all +1 for rollout 0, seeded
    for the others); sinusoid: w_i = bound * sin(2 pi frequency t + phi_i) (phi = 0 for rollout
    0, seeded for the others); uniform: w_i uniform in [-bound, bound], drawn anew every
    simulation step and held over it (seeded per rollout and step). See docs/simulate.md.
    """

    kind: Literal["none", "constant", "sinusoid", "uniform"] = "sinusoid"
    bound: NonNegReal = 0.1
    frequency: PosReal = 1.0  # Hz, for sinusoid


class SystemSpec(_Model):
    """The plant driven by the tube-following controller (it never sees f, g or w).

    ``input_limits`` (an addition to spec v1; absent from the canonical form when null):
    one bound per plant input, |u_i| <= input_limits[i]; simulate saturates the inputs.
    """

    plant: Name
    initial_state: Vector | None = None
    disturbance: DisturbanceSpec = DisturbanceSpec.model_construct()
    parameters: dict[str, Any] = Field(default_factory=dict)
    input_limits: Annotated[tuple[PosReal, ...], Field(min_length=1)] | None = None
    # an addition to spec v1 (absent from the canonical form when null; 0 is null): the robot
    # is the disc of this radius (m) around its reference point, and every clearance is
    # proved for the disc (obstacles inflated by it, the workspace shrunk by it, agents
    # 2 rho farther apart: geometry.disc_workspace, Obstacles.from_task, task.separation_m)
    footprint_radius: NonNegReal | None = None

    @model_validator(mode="after")
    def _no_zero_footprint(self) -> SystemSpec:
        if self.footprint_radius == 0:  # 0 is the default: one hash
            object.__setattr__(self, "footprint_radius", None)
        return self


class FunnelSpec(_Model):
    """gamma_k(t) = (p - q) exp(-mu t) + q for stages k >= 2; p chosen from x(0) when null.

    An automatic p is 1.5 q + 2 |x_k(0) - r_k(0)| per component (so e_k(0) < 1/2). A given p
    must exceed q; a rollout whose |x_k(0) - r_k(0)| >= p starts outside its funnel and is
    reported as violating at t = 0.
    """

    p: PosReal | None = None
    q: PosReal = 1.0
    mu: PosReal = 1.0

    @model_validator(mode="after")
    def _p_above_q(self) -> FunnelSpec:
        if self.p is not None and not self.p > self.q:
            raise ValueError(f"p must be > q (got p = {self.p}, q = {self.q})")
        return self


class ControllerSpec(_Model):
    """Gains kappa_k, one per stage (null: a default per stage), and the funnel of stages >= 2.

    ``funnel`` is one FunnelSpec for every stage k >= 2, or a list with one per stage (N - 1).
    """

    gains: Annotated[tuple[PosReal, ...], Field(min_length=1)] | None = None
    funnel: FunnelSpec | Annotated[tuple[FunnelSpec, ...], Field(min_length=1)] = (
        FunnelSpec.model_construct()  # not built at import (fields._Model)
    )


class SimulationSpec(_Model):
    """Fixed-step RK4 with step ``dt`` (s); ``rollouts`` runs over ``workers`` processes.

    Rollouts i > 0 start uniformly in the ball of radius ``start_fraction`` * r_S around the
    start center (1: the whole open start ball; docs/simulate.md says why the default is 0.9).
    """

    dt: PosReal = 0.001
    rollouts: PosInt = 1
    seed: NonNegInt = 0
    workers: PosInt = 1
    start_fraction: Annotated[float, Field(strict=True, gt=0, le=1)] = 0.9
    # additions to spec v1 (absent from the canonical form when null): what the world does
    # that the task did not declare, when the robot learns of it, a replan's budget
    # (spec/surprises.py, docs/replan.md)
    surprises: tuple[SurpriseSpec, ...] | None = None
    sensing: SensingSpec | None = None
    replan: ReplanSpec | None = None
