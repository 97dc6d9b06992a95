"""The T-RAS spec, version 1: typed, validated, immutable models of the YAML a user writes.

``load_spec(path)`` is the only way a spec enters pinstt. It parses the YAML safely
(:mod:`pinstt_cli.spec_yaml`: no duplicate keys, no alias bombs, bounded size), validates it
with pydantic (:mod:`pinstt_cli.spec_messages` words the errors: unknown keys get a "did you
mean"), runs the semantic checks of the task geometry, and raises one
:class:`~pinstt_cli.errors.SpecError` that lists every problem as ``file:line: field: message``.

The ``task`` section is a contract (docs/spec.md); the other sections may grow.
"""

from __future__ import annotations

import difflib
import hashlib
import json
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from .errors import SpecError
from .spec_messages import line_for, pydantic_problems
from .spec_yaml import (  # noqa: F401  (MAX_*: the limits, documented with the loader)
    MAX_SPEC_BYTES,
    MAX_YAML_NODES,
    by_line,
    parse_yaml,
    path_str,
    read_spec_text,
)

SPEC_VERSION = 1

# ----------------------------------------------------------------------------------------
# Field types. Numbers are strict (no "1.0" strings, no booleans) and finite.
Real = Annotated[float, Field(strict=True, allow_inf_nan=False)]
PosReal = Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0)]
NonNegReal = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0)]
PosInt = Annotated[int, Field(strict=True, gt=0)]
NonNegInt = Annotated[int, Field(strict=True, ge=0)]
Vector = Annotated[tuple[Real, ...], Field(min_length=1)]
Name = Annotated[str, Field(strict=True, min_length=1, max_length=200)]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


def _exactly_one(obj: Any, names: tuple[str, ...], what: str) -> None:
    given = [n for n in names if getattr(obj, n) is not None]
    if len(given) != 1:
        raise ValueError(f"{what} needs exactly one of {', '.join(names)} (got {len(given)})")


# ----------------------------------------------------------------------------------------
# Sets
class BallSpec(_Model):
    """A closed Euclidean ball {x : ||x - center|| <= radius}."""

    center: Vector
    radius: PosReal


class BoxSpec(_Model):
    """An axis-aligned box {x : lower <= x <= upper} (per axis)."""

    lower: Vector
    upper: Vector

    @model_validator(mode="after")
    def _ordered(self) -> BoxSpec:
        if len(self.lower) != len(self.upper):
            raise ValueError(
                f"lower and upper differ in dimension ({len(self.lower)} vs {len(self.upper)})"
            )
        bad = [i for i, (lo, hi) in enumerate(zip(self.lower, self.upper, strict=True)) if lo >= hi]
        if bad:
            raise ValueError(f"lower must be < upper on every axis (not on axis {bad[0]})")
        return self


class WorkspaceSpec(_Model):
    """The workspace Y: exactly one of a ball or a box."""

    ball: BallSpec | None = None
    box: BoxSpec | None = None

    @model_validator(mode="after")
    def _one(self) -> WorkspaceSpec:
        _exactly_one(self, ("ball", "box"), "workspace")
        return self

    @property
    def dim(self) -> int:
        return len(self.ball.center) if self.ball is not None else len(self.box.lower)


# ----------------------------------------------------------------------------------------
# Obstacle motion: the obstacle's shape translated by offset(t)
class OscillateSpec(_Model):
    """offset_axis(t) = amplitude * sin(2*pi*t/period + phase); the other axes are 0."""

    axis: NonNegInt
    amplitude: Real
    period: PosReal
    phase: Real = 0.0


class LinearSpec(_Model):
    """offset(t) = velocity * t."""

    velocity: Vector


class WaypointsSpec(_Model):
    """Piecewise-linear offset through (times[k], offsets[k]); held outside the time range."""

    times: Annotated[tuple[Real, ...], Field(min_length=1)]
    offsets: Annotated[tuple[Vector, ...], Field(min_length=1)]

    @model_validator(mode="after")
    def _consistent(self) -> WaypointsSpec:
        if len(self.times) != len(self.offsets):
            raise ValueError(
                f"times and offsets differ in length ({len(self.times)} vs {len(self.offsets)})"
            )
        for k in range(1, len(self.times)):
            if not self.times[k] > self.times[k - 1]:
                raise ValueError(
                    f"times must be strictly increasing (times[{k}] = {self.times[k]} "
                    f"after {self.times[k - 1]})"
                )
        dims = {len(o) for o in self.offsets}
        if len(dims) != 1:
            raise ValueError("every offset must have the same dimension")
        return self


class MotionSpec(_Model):
    """Exactly one motion model; an omitted ``motion`` means a static obstacle."""

    oscillate: OscillateSpec | None = None
    linear: LinearSpec | None = None
    waypoints: WaypointsSpec | None = None

    @model_validator(mode="after")
    def _one(self) -> MotionSpec:
        _exactly_one(self, ("oscillate", "linear", "waypoints"), "motion")
        return self

    @property
    def kind(self) -> str:
        return next(n for n in ("oscillate", "linear", "waypoints") if getattr(self, n) is not None)

    @property
    def model(self) -> OscillateSpec | LinearSpec | WaypointsSpec:
        return getattr(self, self.kind)


class ObstacleSpec(_Model):
    """One obstacle U_j(t): a ball or a box, translated by its motion's offset(t)."""

    name: Name | None = None
    ball: BallSpec | None = None
    box: BoxSpec | None = None
    motion: MotionSpec | None = None

    @model_validator(mode="after")
    def _one(self) -> ObstacleSpec:
        _exactly_one(self, ("ball", "box"), "obstacle")
        return self

    @property
    def shape(self) -> Literal["ball", "box"]:
        return "ball" if self.ball is not None else "box"

    @property
    def dim(self) -> int:
        return len(self.ball.center) if self.ball is not None else len(self.box.lower)


class TaskSpec(_Model):
    """The T-RAS task: reach T by t_c from S, stay in Y, avoid U(t), keep r(t) >= r_d."""

    horizon: PosReal
    workspace: WorkspaceSpec
    start: BallSpec
    target: BallSpec
    min_radius: PosReal
    obstacles: tuple[ObstacleSpec, ...] = ()

    @property
    def dim(self) -> int:
        return len(self.start.center)

    def obstacle_name(self, j: int) -> str:
        return self.obstacles[j].name or f"obstacle-{j}"


# ----------------------------------------------------------------------------------------
# Tube network and training
class LipschitzSpec(_Model):
    """Bounds demanded of ||dc/dt|| (center) and |dr/dt| (radius), in units per second."""

    center: PosReal = 5.0
    radius: PosReal = 2.0


class LossWeights(_Model):
    """Weights w_p of the physics loss terms and w_b of the penalty boundary loss."""

    workspace: PosReal = 1.0
    radius: PosReal = 1.0
    obstacle: PosReal = 1.0
    lipschitz: PosReal = 1.0
    boundary: PosReal = 10.0


class TubeConfig(_Model):
    """The PINN Γ(t) = B(c(t), r(t)) and how it is trained."""

    hidden: Annotated[tuple[PosInt, ...], Field(min_length=1, max_length=16)] = (32, 32)
    activation: Literal["tanh", "softplus", "sin"] = "tanh"
    collocation_points: Annotated[int, Field(strict=True, ge=2)] | Literal["auto"] = "auto"
    margin: NonNegReal = 0.02
    lipschitz: LipschitzSpec = LipschitzSpec()
    epochs: PosInt = 5000
    learning_rate: PosReal = 0.05
    seed: NonNegInt = 0
    device: Literal["cpu", "cuda"] = "cpu"
    dtype: Literal["float64", "float32"] = "float64"
    boundary: Literal["exact", "penalty"] = "exact"
    weights: LossWeights = LossWeights()
    lbfgs: Annotated[bool, Field(strict=True)] = False
    refinement_rounds: NonNegInt = 10
    escalate: Annotated[bool, Field(strict=True)] = True  # restart escalated on a stall


# ----------------------------------------------------------------------------------------
# Plant, controller, simulation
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
    """The plant driven by the tube-following controller (it never sees f, g or w)."""

    plant: Name
    initial_state: Vector | None = None
    disturbance: DisturbanceSpec = DisturbanceSpec()
    parameters: dict[str, Any] = Field(default_factory=dict)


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
    funnel: FunnelSpec | Annotated[tuple[FunnelSpec, ...], Field(min_length=1)] = FunnelSpec()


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


class Spec(_Model):
    """A whole pinstt spec (version 1)."""

    version: Literal[1] = 1
    name: Name | None = None
    description: str = ""
    task: TaskSpec
    tube: TubeConfig = TubeConfig()
    system: SystemSpec
    controller: ControllerSpec = ControllerSpec()
    simulation: SimulationSpec = SimulationSpec()

    @property
    def dim(self) -> int:
        return self.task.dim


# ----------------------------------------------------------------------------------------
# Canonical form, hashing, YAML round trip
def spec_to_dict(spec: Spec) -> dict[str, Any]:
    """The spec as plain JSON data (tuples become lists), every default filled in."""
    return spec.model_dump(mode="json")


def spec_sha256(spec: Spec) -> str:
    """sha256 of the canonical JSON of the spec: formatting and comments do not change it."""
    text = json.dumps(spec_to_dict(spec), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def spec_to_yaml(spec: Spec) -> str:
    return yaml.safe_dump(spec_to_dict(spec), sort_keys=False)


def spec_from_dict(data: Any, source: str = "<spec>") -> Spec:
    """Validate plain data (e.g. the spec embedded in a checkpoint) into a Spec."""
    return _validate(data, source, lines={})


def spec_json_schema() -> dict[str, Any]:
    schema = Spec.model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "pinstt T-RAS spec (version 1)"
    return schema


def load_spec(path: str | Path) -> Spec:
    """Read, parse and validate a spec file. Raises SpecError listing every problem.

    The spec's ``name`` defaults to the file's stem.
    """
    p = Path(path)
    text = read_spec_text(p)
    data, lines = parse_yaml(text, str(p))
    if data.get("name") is None and p.stem:
        data = {**data, "name": p.stem}
    return _validate(data, str(p), lines)


def load_spec_text(text: str, source: str = "<string>") -> Spec:
    data, lines = parse_yaml(text, source)
    return _validate(data, source, lines)


def _validate(data: Any, source: str, lines: dict[tuple[Any, ...], int]) -> Spec:
    try:
        spec = Spec.model_validate(data)
    except ValidationError as exc:
        raise SpecError(by_line(pydantic_problems(exc, data, source, lines))) from None
    problems = [
        (source, line_for(lines, loc), path_str(loc), msg) for loc, msg in semantic_problems(spec)
    ]
    if problems:
        raise SpecError(by_line(problems))
    return spec


def semantic_problems(spec: Spec) -> list[tuple[tuple[Any, ...], str]]:
    """Checks across fields: dimensions agree, sets nest, start and target are clear.

    Returns a list of (field path, message); empty when the spec is consistent.
    """
    from . import geometry  # numpy only

    task = spec.task
    n = task.dim
    out: list[tuple[tuple[Any, ...], str]] = []

    def dim_check(loc: tuple[Any, ...], got: int) -> bool:
        if got != n:
            out.append(
                (
                    loc,
                    f"has dimension {got}, but the task has dimension {n} (from task.start.center)",
                )
            )
            return False
        return True

    ok = dim_check(("task", "target", "center"), len(task.target.center))
    ws = task.workspace
    if ws.ball is not None:
        ok &= dim_check(("task", "workspace", "ball", "center"), len(ws.ball.center))
    else:
        ok &= dim_check(("task", "workspace", "box", "lower"), len(ws.box.lower))
    for j, ob in enumerate(task.obstacles):
        base = ("task", "obstacles", j)
        if ob.ball is not None:
            ok &= dim_check((*base, "ball", "center"), len(ob.ball.center))
        else:
            ok &= dim_check((*base, "box", "lower"), len(ob.box.lower))
        m = ob.motion
        if m is not None and m.oscillate is not None and m.oscillate.axis >= n:
            out.append(
                (
                    (*base, "motion", "oscillate", "axis"),
                    f"must be < {n}, the task's dimension (got {m.oscillate.axis})",
                )
            )
            ok = False
        if m is not None and m.linear is not None:
            ok &= dim_check((*base, "motion", "linear", "velocity"), len(m.linear.velocity))
        if m is not None and m.waypoints is not None:
            ok &= dim_check((*base, "motion", "waypoints", "offsets"), len(m.waypoints.offsets[0]))
    names = [task.obstacle_name(j) for j in range(len(task.obstacles))]
    for j, nm in enumerate(names):
        if names.index(nm) != j:
            out.append((("task", "obstacles", j, "name"), f"duplicate obstacle name '{nm}'"))
    for key, ball in (("start", task.start), ("target", task.target)):
        if task.min_radius > ball.radius:
            out.append(
                (
                    ("task", "min_radius"),
                    f"must be <= the {key} radius {ball.radius} (got {task.min_radius})",
                )
            )
    if spec.system.initial_state is not None and len(spec.system.initial_state) < n:
        out.append(
            (
                ("system", "initial_state"),
                f"has {len(spec.system.initial_state)} entr"
                f"{'y' if len(spec.system.initial_state) == 1 else 'ies'}, fewer than the output "
                f"dimension {n} (the first {n} entries are the output y = x_1)",
            )
        )
    if spec.controller.gains is not None and len(spec.controller.gains) > 16:
        out.append((("controller", "gains"), "allows at most 16 stages"))
    out.extend(_plant_problems(spec))
    if not ok:
        return out  # geometry below needs consistent dimensions

    for key, ball, t in (("start", task.start, 0.0), ("target", task.target, task.horizon)):
        c = geometry.np.asarray(ball.center, dtype=float)
        slack = geometry.ball_in_workspace_margin(c, ball.radius, ws)
        if slack < 0:
            out.append(
                (("task", key), f"ball is not inside the workspace (sticks out by {-slack:.4g})")
            )
        for j, ob in enumerate(task.obstacles):
            clear = geometry.point_obstacle_distance(c, ob, t) - ball.radius
            if clear <= 0:
                when = "t=0" if key == "start" else f"t={t:g} (the horizon)"
                out.append(
                    (
                        ("task", key),
                        f"ball touches obstacle '{names[j]}' at {when} (clearance {clear:.4g})",
                    )
                )
    return out


def _plant_problems(spec: Spec) -> list[tuple[tuple[Any, ...], str]]:
    from . import plants  # numpy only

    name = spec.system.plant
    known = plants.plant_names()
    if name not in known:
        close = difflib.get_close_matches(name, known, n=1, cutoff=0.6)
        hint = f"did you mean '{close[0]}'? " if close else ""
        return [(("system", "plant"), f"unknown plant '{name}' ({hint}valid: {', '.join(known)})")]
    out = [(("system", *loc), msg) for loc, msg in plants.parameter_problems(spec)]
    if out:
        return out
    try:
        order = plants.plant_class(name)(spec.dim, spec.system.parameters).order
    except (KeyError, ValueError, TypeError):
        return out  # the plant could not be built; parameter_problems is the place to say why
    gains, funnel = spec.controller.gains, spec.controller.funnel
    if gains is not None and len(gains) != order:
        out.append(
            (
                ("controller", "gains"),
                f"has {len(gains)} entr{'y' if len(gains) == 1 else 'ies'}, but plant {name} "
                f"has {order} stage(s): give one gain per stage, or null for the defaults",
            )
        )
    if isinstance(funnel, tuple) and len(funnel) != order - 1:
        out.append(
            (
                ("controller", "funnel"),
                f"lists {len(funnel)} funnel(s), but plant {name} has {order - 1} stage(s) "
                "after the first: give one per stage k >= 2, or a single mapping for all",
            )
        )
    return out
