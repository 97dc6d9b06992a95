"""The T-RAS spec, version 1: typed, validated, immutable models of the YAML a user writes.

The models hold what the user wrote, with defaults filled in; :mod:`.load` reads and validates a
file into them, :mod:`.checks` runs the checks across fields. The ``task`` section is a contract
(docs/spec.md); the other sections may grow.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal, NamedTuple

from pydantic import Field, PrivateAttr, field_validator, model_validator

from .fields import (  # noqa: F401  (the field types, re-exported)
    FieldErrors,
    Name,
    NonNegInt,
    NonNegReal,
    PosInt,
    PosReal,
    Real,
    Vector,
    _exactly_one,
    _Model,
)
from .motion import LinearSpec, MotionSpec, OscillateSpec, WaypointsSpec  # noqa: F401
from .plant_models import (  # noqa: F401  (the system, controller and simulation sections)
    ControllerSpec,
    DisturbanceSpec,
    FunnelSpec,
    SimulationSpec,
    SystemSpec,
)
from .surprises import ReplanSpec, SensingSpec, SurpriseSpec  # noqa: F401

SPEC_VERSION = 1


# ----------------------------------------------------------------------------------------
# Sets
class BallSpec(_Model):
    """A closed Euclidean ball {x : ||x - center|| <= radius}."""

    center: Vector
    radius: PosReal


class TargetSpec(_Model):
    """The target T: a ball (``center``, ``radius``), or ``any_of`` (an addition to spec v1):
    balls of which the tube ends exactly in one, chosen by training (issue 27). A trained
    tube's spec holds the chosen ball in ``center``/``radius`` too (:meth:`TaskSpec.with_end`);
    its canonical form, and so its hash, is the user's (``spec.load.spec_to_dict``)."""

    center: Vector | None = None
    radius: PosReal | None = None
    any_of: tuple[BallSpec, ...] | None = None  # an addition to spec v1 (None: one ball)

    @model_validator(mode="after")
    def _ball_or_any_of(self) -> TargetSpec:
        if self.any_of is None:
            missing = [((k,), "required field is missing (or give task.target.any_of: a "
                        "list of balls)") for k in ("center", "radius")
                       if getattr(self, k) is None]  # fmt: skip
            if missing:
                raise FieldErrors(missing)
            return self
        if self.center is not None or self.radius is not None:
            raise FieldErrors([(("any_of",), "give either center and radius (one ball) or "
                                "any_of (a list of balls), not both")])  # fmt: skip
        if not self.any_of:
            raise FieldErrors([(("any_of",), "must list at least one ball")])
        return self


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


class RegionSpec(_Model):
    """A ball or a box (a member of ``any_of`` or of ``workspace.union``)."""

    ball: BallSpec | None = None
    box: BoxSpec | None = None

    @model_validator(mode="after")
    def _one(self) -> RegionSpec:
        _exactly_one(self, ("ball", "box"), "region")
        return self

    @property
    def dim(self) -> int:
        return len(self.ball.center) if self.ball is not None else len(self.box.lower)


class WorkspaceSpec(_Model):
    """The workspace Y: exactly one of a ball or a box; or ``union`` (an addition to spec v1):
    boxes whose union Y is, the ``box`` then their bounding box (filled in when left out;
    given, Y is the union's part inside it). :mod:`.union` reads a union."""

    ball: BallSpec | None = None
    box: BoxSpec | None = None
    union: tuple[RegionSpec, ...] | None = None

    @model_validator(mode="after")
    def _one(self) -> WorkspaceSpec:
        if self.union is not None:
            if not self.union:
                raise ValueError("a union needs at least one member")
            if self.ball is not None:
                raise ValueError("a union workspace may give a box around it, not a ball")
            balls = [i for i, m in enumerate(self.union) if m.ball is not None]
            if balls:
                raise ValueError(f"union members must be boxes (member {balls[0]} is a ball)")
            if len({m.dim for m in self.union}) != 1:
                raise ValueError("every union member must have the same dimension")
            if self.box is None:  # the bounding box: the rest of pinstt reads Y's box
                lo = [min(m.box.lower[i] for m in self.union) for i in range(self.union[0].dim)]
                hi = [max(m.box.upper[i] for m in self.union) for i in range(self.union[0].dim)]
                object.__setattr__(self, "box", BoxSpec(lower=tuple(lo), upper=tuple(hi)))
            return self
        _exactly_one(self, ("ball", "box"), "workspace")
        return self

    @property
    def dim(self) -> int:
        return len(self.ball.center) if self.ball is not None else len(self.box.lower)


class ObstacleSpec(_Model):
    """One obstacle U_j(t): a ball or a box, translated by its motion's offset(t)."""

    name: Name | None = None
    ball: BallSpec | None = None
    box: BoxSpec | None = None
    motion: MotionSpec | None = None
    until: Name | None = None  # an addition to spec v1: present on [0, τ of that visit] only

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


class MapSpec(_Model):
    """An occupancy-grid map (a ROS map_server YAML file and its image) as static obstacles.

    Its occupied cells become box obstacles ``map-<k>`` (exactly: merged cell-aligned
    rectangles); :mod:`.occupancy` reads it. ``file`` is relative to the spec file.
    """

    file: Annotated[str, Field(strict=True, min_length=1, max_length=4096)]
    unknown: Literal["occupied", "free"] = "occupied"
    inflate: NonNegReal = 0.0
    # additions to spec v1 for a MovingAI .map grid (a map_server YAML gives its own)
    resolution: PosReal | None = None
    origin: tuple[Real, Real] | None = None
    # an addition to spec v1: the default workspace (when task.workspace is not given) is the
    # whole image (null, "image": what it always was) or the bounding box of its known cells
    bounds: Literal["image", "known"] | None = None

    @model_validator(mode="after")
    def _placement(self) -> MapSpec:
        if self.file.lower().endswith(".map"):
            if self.resolution is None:
                raise ValueError(
                    "a MovingAI .map file has no scale: give task.map.resolution "
                    "(m per cell) and optionally task.map.origin ([x, y] of the lower-left "
                    "corner, default [0, 0])"
                )
        elif self.resolution is not None or self.origin is not None:
            raise ValueError(
                "resolution and origin are for a MovingAI .map file only; a map_server "
                "YAML file gives its own"
            )
        return self


Window = Annotated[tuple[Real, Real], Field()]


class VisitSpec(_Model):
    """One visit of a mission (an addition to spec v1): a region (a ball or a box) and a window.

    ``during: [a, b]``: Γ(t) ⊆ region for every t in [a, b] (a = b: one instant);
    ``within: [a, b]``: Γ(τ) ⊆ region for some τ in [a, b], τ chosen by training and recorded
    in the checkpoint and the certificate. :mod:`.visits` checks visits across fields.
    """

    name: Name | None = None
    ball: BallSpec | None = None
    box: BoxSpec | None = None
    during: Window | None = None
    within: Window | None = None
    # additions to spec v1: several regions, any one of which serves (∨), and a dwell (F G)
    any_of: tuple[RegionSpec, ...] | None = None
    hold: PosReal | None = None

    @model_validator(mode="after")
    def _one(self) -> VisitSpec:
        if self.any_of is not None and not self.any_of:
            raise ValueError("any_of needs at least one region")
        _exactly_one(self, ("ball", "box", "any_of"), "visit")
        _exactly_one(self, ("during", "within"), "visit")
        a, b = self.window
        if not a <= b:
            raise ValueError(f"a window [a, b] needs a <= b (got [{a}, {b}])")
        if self.hold is not None and self.during is not None:
            raise ValueError("hold goes with within (during already holds over its window)")
        if self.any_of is not None and len({m.dim for m in self.any_of}) != 1:
            raise ValueError("every any_of member must have the same dimension")
        return self

    @property
    def regions(self) -> tuple[RegionSpec, ...]:
        """The visit's regions: its ball or box alone, or its ``any_of`` members."""
        if self.any_of is not None:
            return self.any_of
        return (RegionSpec(ball=self.ball, box=self.box),)

    @property
    def hold_s(self) -> float:
        """The dwell in seconds (0 without ``hold``)."""
        return 0.0 if self.hold is None else float(self.hold)

    @property
    def mode(self) -> Literal["during", "within"]:
        return "during" if self.during is not None else "within"

    @property
    def window(self) -> tuple[float, float]:
        w = self.during if self.during is not None else self.within
        return float(w[0]), float(w[1])

    @property
    def dim(self) -> int:
        return self.regions[0].dim


class AgentSpec(_Model):
    """One robot of a fleet (an addition to spec v1): its own start and target balls, and
    optionally its own radius floor (overriding ``task.min_radius``) and initial state
    (overriding ``system.initial_state``). :mod:`.fleet` checks agents across fields."""

    name: Name
    start: BallSpec
    target: BallSpec
    min_radius: PosReal | None = None
    initial_state: Vector | None = None


# a one-robot task's agent (TaskSpec.agent_list), with AgentSpec's fields (cheap in loops)
_OwnAgent = NamedTuple("_OwnAgent", [(k, Any) for k in AgentSpec.model_fields])


class TaskSpec(_Model):
    """The T-RAS task: reach T by t_c from S, stay in Y, avoid U(t), keep r(t) >= r_d.

    ``workspace`` may be left out when ``map`` is given (the map's extent); a loaded spec has
    it filled in. The resolved map (its boxes) is :attr:`grid_map`, set by the loader.
    A fleet (an addition to spec v1) gives ``agents`` instead of ``start`` and ``target``,
    and ``separation``, the extra distance kept between any two tubes (null: 0).
    """

    horizon: PosReal
    workspace: WorkspaceSpec | None = None
    start: BallSpec | None = None  # required without agents (the check is _start_or_agents)
    target: TargetSpec | None = None  # None: a fleet, or a free end (visits; issue 27)
    min_radius: PosReal
    obstacles: tuple[ObstacleSpec, ...] = ()
    map: MapSpec | None = None
    visits: tuple[VisitSpec, ...] | None = None  # an addition to spec v1 (None: no visits)
    agents: tuple[AgentSpec, ...] | None = None  # an addition to spec v1 (None: one robot)
    separation: NonNegReal | None = None  # an addition to spec v1 (None: 0)
    _grid: Any = PrivateAttr(default=None)  # the resolved map (spec.occupancy.GridMap)
    _gaps: Any = PrivateAttr(default=None)  # a union workspace's gap boxes (spec.union)
    _footprint: float = PrivateAttr(default=0.0)  # system.footprint_radius (Spec sets it)
    # the end chosen by training (with_end): None, ("any_of", member index) or ("free", None)
    _end: Any = PrivateAttr(default=None)

    @model_validator(mode="after")
    def _start_or_agents(self) -> TaskSpec:
        if self.agents is None:  # fleet boundary: the spec's two forms, each checked
            problems = [
                ((k,), "required field is missing (a fleet gives task.agents instead)")
                for k in ("start",)
                if getattr(self, k) is None
            ]
            if self.target is None and not self.visits:  # with visits: a free end
                problems.append((("target",), "required field is missing (it may be left "
                                 "out only with task.visits: a free end; a fleet gives "
                                 "task.agents instead)"))  # fmt: skip
            if self.separation is not None:
                problems.append(
                    (
                        ("separation",),
                        "is the distance between the tubes of a fleet: it needs task.agents",
                    )
                )
        else:
            problems = [
                (
                    (k,),
                    "give either task.start and task.target (one robot) or task.agents "
                    "(a fleet), not both",
                )
                for k in ("start", "target")
                if getattr(self, k) is not None
            ]
            if self.separation == 0:  # 0 is the default: one hash
                object.__setattr__(self, "separation", None)
        if problems:
            raise FieldErrors(problems)
        return self

    @property
    def is_fleet(self) -> bool:
        return self.agents is not None

    @property
    def end_open(self) -> bool:
        """True when the end ball is training's choice and not chosen yet: ``target.any_of``
        or a free end (no target, with visits; one robot), before :meth:`with_end`. A fleet's
        agents each have their own target ball: never open."""
        if self._end is not None:
            return False
        return any(a.target is None or getattr(a.target, "any_of", None) is not None
                   for a in self.agent_list)  # fmt: skip

    @property
    def end_choice(self) -> tuple[str, int | None] | None:
        """The end training chose: ("any_of", member index), ("free", None), or None (the
        spec's own target ball, or not chosen yet)."""
        return self._end

    @property
    def target_members(self) -> tuple[tuple[tuple[Any, ...], BallSpec], ...]:
        """The balls the tube may end in, each with its field path: the target alone, each
        ``any_of`` member, or none (a free end, a fleet)."""
        tg = self.target
        if tg is None or self._end == ("free", None):  # (a fleet's task has no target)
            return ()
        if getattr(tg, "any_of", None) is not None:  # (an agent's target is a BallSpec)
            return tuple((("task", "target", "any_of", k), b) for k, b in enumerate(tg.any_of))
        return ((("task", "target"), tg),)  # type: ignore[return-value]

    def with_end(self, center: Any, radius: float, member: int | None) -> TaskSpec:
        """A copy whose target holds the end ball training chose: ``any_of`` member
        ``member``, or (member None, no target: a free end) the ball (center, radius). The
        canonical form (and hash) stays the user's: :func:`.load.spec_to_dict` leaves the
        chosen ball out. Refused when the end is not open (the spec's own target ball, or
        already chosen): a choice may only be recorded where the spec leaves one."""
        if not self.end_open:
            raise ValueError("the end ball is not training's choice in this spec")
        tg = self.target
        if member is not None:
            ball = tg.any_of[member]
            center, radius, choice = ball.center, ball.radius, ("any_of", int(member))
        else:
            choice = ("free", None)
        resolved = TargetSpec.model_construct(
            center=tuple(float(x) for x in center), radius=float(radius),
            any_of=None if tg is None else tg.any_of,
        )  # fmt: skip
        out = self.model_copy(update={"target": resolved})
        out._end = choice
        return out

    @property
    def agent_list(self) -> tuple[AgentSpec | _OwnAgent, ...]:
        """The task's agents, A >= 1: ``task.agents``, or for a one-robot spec its one agent
        (unnamed: its start, its target, the task's radius floor and the system's initial
        state). The one place that reads the spec's two forms as agents."""
        if self.agents is None:  # fleet boundary: a robot is a fleet of one
            return (_OwnAgent(None, self.start, self.target, None, None),)
        return self.agents

    @property
    def agent_names(self) -> tuple[str, ...] | None:
        return None if self.agents is None else tuple(a.name for a in self.agents)

    @property
    def agent_count(self) -> int:
        """A >= 1: the number of robots (1 for a spec with ``start`` and ``target``)."""
        return len(self.agent_list)

    @property
    def separation_m(self) -> float:
        """The separation between tubes in metres (0 when null), plus twice the robots'
        footprint (``system.footprint_radius``): two discs of radius rho around reference
        points farther apart than separation + 2 rho keep ``separation`` between them."""
        from ..geometry import add_up  # rounded up: the pairs' proof subtracts it

        sep = 0.0 if self.separation is None else float(self.separation)
        return float(add_up(sep, 2.0 * self.footprint))

    @property
    def footprint(self) -> float:
        """rho (m): the robot is the disc of this radius around its reference point (the
        spec's ``system.footprint_radius``, set by :class:`Spec`; 0: a point)."""
        return float(self._footprint or 0.0)

    @property
    def dim(self) -> int:
        return next((len(a.start.center) for a in self.agent_list), 0)  # (0: no agents)

    @model_validator(mode="after")
    def _no_empty_visits(self) -> TaskSpec:
        if self.visits is not None and not self.visits:  # `visits: []` means no visits
            object.__setattr__(self, "visits", None)
        return self

    @property
    def visit_list(self) -> tuple[VisitSpec, ...]:
        return self.visits or ()

    def visit_name(self, i: int) -> str:
        return self.visit_list[i].name or f"visit-{i}"

    @property
    def grid_map(self) -> Any:
        """The resolved map (:class:`~pinstt_cli.spec.occupancy.GridMap`), None without one."""
        return self._grid

    @property
    def map_boxes(self) -> tuple[Any, Any] | None:
        """The map's boxes as (lower (K, 2), upper (K, 2)) arrays, obstacles ``map-<k>`` after
        the user's; None without a map. Geometry reads them (``Obstacles.from_task``).
        A union workspace's gaps (:mod:`.union`) are boxes ``gap-<k>`` the same way."""
        if self._grid is None:
            return self.union_gaps
        return self._grid.box_bounds

    @property
    def union_gaps(self) -> tuple[Any, Any] | None:
        """The boxes tiling the workspace's box outside its union (None without a union)."""
        ws = self.workspace
        if ws is None or ws.union is None:
            return None
        if self._gaps is None:
            from .union import gap_boxes

            try:
                object.__setattr__(self, "_gaps", gap_boxes(ws))
            except ValueError:  # refused by the checks (spec/union.py): no gaps to give
                return None
        return self._gaps

    @property
    def obstacle_count(self) -> int:
        """All obstacles: the user's and the map's boxes (``len(obstacles)`` counts the user's)."""
        if self._grid is None:
            gaps = self.union_gaps
            return len(self.obstacles) + (0 if gaps is None else len(gaps[0]))
        return len(self.obstacles) + self._grid.count

    def obstacle_name(self, j: int) -> str:
        k = len(self.obstacles)
        if j >= k:
            gaps = self._grid is None and self.union_gaps is not None
            return f"{'gap-' if gaps else 'map-'}{j - k}"
        return self.obstacles[j].name or f"obstacle-{j}"

    def with_grid(self, grid: Any, workspace: WorkspaceSpec | None = None) -> TaskSpec:
        """A copy holding the resolved map ``grid`` (and ``workspace`` when given)."""
        out = self.model_copy(update={"workspace": workspace} if workspace is not None else {})
        out._grid = grid
        return out


# ----------------------------------------------------------------------------------------
# Tube network and training
class LipschitzSpec(_Model):
    """Bounds demanded of ||dc/dt|| (center) and |dr/dt| (radius), in units per second, and
    (optional, an addition to v1) of ||d²c/dt²|| (``acceleration``, m/s²; null: none)."""

    center: PosReal = 5.0
    radius: PosReal = 2.0
    acceleration: PosReal | None = None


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
    lipschitz: LipschitzSpec = LipschitzSpec.model_construct()
    epochs: PosInt = 5000
    learning_rate: PosReal = 0.05
    seed: NonNegInt = 0
    device: Literal["cpu", "cuda"] = "cpu"
    dtype: Literal["float64", "float32"] = "float64"
    boundary: Literal["exact", "penalty"] = "exact"
    weights: LossWeights = LossWeights.model_construct()
    lbfgs: Annotated[bool, Field(strict=True)] = False
    refinement_rounds: NonNegInt = 10
    escalate: Annotated[bool, Field(strict=True)] = True  # restart escalated on a stall


class Spec(_Model):
    """A whole pinstt spec (version 1)."""

    version: Literal[1] = 1
    name: Name | None = None
    description: str = ""
    task: TaskSpec
    tube: TubeConfig = TubeConfig.model_construct()
    system: SystemSpec
    controller: ControllerSpec = ControllerSpec.model_construct()
    simulation: SimulationSpec = SimulationSpec.model_construct()

    @model_validator(mode="after")
    def _footprint_to_task(self) -> Spec:
        # the task's geometry (obstacles, workspace, separation) is read for the disc
        self.task._footprint = float(self.system.footprint_radius or 0.0)
        return self

    @field_validator("version", mode="before")
    @classmethod
    def _version_not_a_boolean(cls, v: Any) -> Any:
        # Literal[1] takes true as 1 (True == 1); YAML's true is not a version
        if isinstance(v, bool):
            raise ValueError(f"must be 1 (got {str(v).lower()})")
        return v

    @property
    def dim(self) -> int:
        return self.task.dim

    def with_end(self, center: Any, radius: float, member: int | None) -> Spec:
        """The spec with the end ball training chose (:meth:`TaskSpec.with_end`): the same
        canonical form and hash."""
        return self.model_copy(update={"task": self.task.with_end(center, radius, member)})

    def with_end_of(self, trained: Spec) -> Spec:
        """This spec with the end ball chosen in ``trained`` (a tube's spec) when this one
        leaves it open and that one chose it; else this spec as it is."""
        end = trained.task.end_choice
        if end is None or not self.task.end_open:
            return self
        tg = trained.task.target
        return self.with_end(tg.center, float(tg.radius), end[1])
