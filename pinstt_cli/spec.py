"""The T-RAS spec, version 1: typed, validated, immutable models of the YAML a user writes.

``load_spec(path)`` is the only way a spec enters pinstt. It parses the YAML safely (no
duplicate keys, no alias bombs, bounded size), validates it with pydantic (unknown keys
rejected with a "did you mean"), runs the semantic checks of the task geometry, and raises one
:class:`~pinstt_cli.errors.SpecError` that lists every problem as ``file:line: field: message``.

The ``task`` section is a contract (docs/spec.md); the other sections may grow.
"""

from __future__ import annotations

import datetime
import difflib
import hashlib
import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from .errors import SpecError

SPEC_VERSION = 1
MAX_SPEC_BYTES = 1_000_000  # a spec is a few kB; refuse anything larger before parsing
MAX_YAML_NODES = 100_000  # after alias expansion: defeats "billion laughs" bombs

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


# ----------------------------------------------------------------------------------------
# Loading
class _Loader(yaml.SafeLoader):
    """PyYAML's safe loader (no Python objects); pinstt adds its own node checks.

    One YAML 1.2 rule is added: ``1e-3`` (an exponent without a dot) is a number, not the
    string PyYAML's YAML 1.1 rules would make of it.
    """


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


def _problem(source: str, node: yaml.Node | None, field: str, message: str) -> SpecError:
    line = node.start_mark.line + 1 if node is not None else None
    return SpecError([(source, line, field, message)])


def _check_size(node: yaml.Node, source: str) -> None:
    """Reject alias bombs ("billion laughs") and recursive aliases before constructing.

    Counts the size of the document with every alias expanded (memoized per node, so the
    count itself is cheap) and refuses more than MAX_YAML_NODES; a node that contains itself
    (``a: &x [*x]``) would expand forever and is refused too.
    """
    sizes: dict[int, int] = {}
    active: set[int] = set()  # nodes on the current depth-first path
    stack: list[tuple[yaml.Node, bool]] = [(node, False)]
    while stack:  # iterative post-order
        cur, done = stack.pop()
        if id(cur) in sizes:
            continue
        children: list[yaml.Node] = []
        if isinstance(cur, yaml.MappingNode):
            children = [n for kv in cur.value for n in kv]
        elif isinstance(cur, yaml.SequenceNode):
            children = list(cur.value)
        if not done:
            if id(cur) in active:
                raise _problem(source, cur, "", "YAML alias refers to itself (a recursive anchor)")
            active.add(id(cur))
            stack.append((cur, True))
            for c in children:
                if id(c) in active:
                    raise _problem(
                        source, c, "", "YAML alias refers to itself (a recursive anchor)"
                    )
                if id(c) not in sizes:
                    stack.append((c, False))
            continue
        active.discard(id(cur))
        size = 1 + sum(sizes.get(id(c), 1) for c in children)
        if size > MAX_YAML_NODES:
            raise _problem(
                source,
                cur,
                "",
                f"YAML expands to too many nodes (> {MAX_YAML_NODES}); anchors and aliases "
                "are nested too deeply (an alias bomb?)",
            )
        sizes[id(cur)] = size


def _key_value(loader: yaml.SafeLoader, key: yaml.Node) -> Any:
    """The Python value of a scalar mapping key, as the constructor will build it."""
    try:
        value = loader.construct_object(key, deep=True)
        hash(value)
    except Exception:  # noqa: BLE001 - fall back to the raw text; construction reports it
        return key.value
    return value


def _line_map(node: yaml.Node, source: str, loader: yaml.SafeLoader) -> dict[tuple[Any, ...], int]:
    """Map each field path (keys and list indices) to the 1-based line where it is written.

    Raises SpecError listing every duplicate key (YAML forbids them; PyYAML would silently
    keep the last one).
    """
    lines: dict[tuple[Any, ...], int] = {(): node.start_mark.line + 1}
    duplicates: list[tuple[str, int | None, str, str]] = []
    stack: list[tuple[yaml.Node, tuple[Any, ...], int]] = [(node, (), 0)]
    while stack:
        cur, path, depth = stack.pop()
        if depth > 64:
            continue
        if isinstance(cur, yaml.MappingNode):
            for key, value in cur.value:
                if isinstance(key, yaml.ScalarNode):
                    p = (*path, _path_part(_key_value(loader, key)))
                    if p in lines:
                        duplicates.append(
                            (
                                source,
                                key.start_mark.line + 1,
                                _path_str(p),
                                f"duplicate key (first defined on line {lines[p]})",
                            )
                        )
                        continue
                    lines[p] = key.start_mark.line + 1
                    stack.append((value, p, depth + 1))
        elif isinstance(cur, yaml.SequenceNode):
            for i, item in enumerate(cur.value):
                p = (*path, i)
                lines[p] = item.start_mark.line + 1
                stack.append((item, p, depth + 1))
    if duplicates:
        raise SpecError(_by_line(duplicates))
    return lines


def _read_text(path: Path) -> str:
    src = str(path)
    if not path.exists():
        raise SpecError([(src, None, "", "no such file")])
    if path.is_dir():
        raise SpecError([(src, None, "", "is a directory, not a spec file")])
    try:
        size = path.stat().st_size
        if size > MAX_SPEC_BYTES:
            raise SpecError(
                [(src, None, "", f"file is too large for a spec ({size} bytes > {MAX_SPEC_BYTES})")]
            )
        with path.open("rb") as fh:  # read at most the limit, even if the file grows meanwhile
            raw = fh.read(MAX_SPEC_BYTES + 1)
    except OSError as exc:
        raise SpecError([(src, None, "", f"cannot read: {exc.strerror or exc}")]) from None
    if len(raw) > MAX_SPEC_BYTES:
        raise SpecError(
            [(src, None, "", f"file is too large for a spec (> {MAX_SPEC_BYTES} bytes)")]
        )
    if b"\x00" in raw:
        line = raw[: raw.index(b"\x00")].count(b"\n") + 1
        raise SpecError([(src, line, "", "is a binary file (a NUL byte), not a YAML spec")])
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise SpecError([(src, line, "", "is not UTF-8 text")]) from None


def _yaml_problem(exc: yaml.MarkedYAMLError, text: str) -> tuple[int | None, str]:
    """The line and a readable message of a YAML syntax error."""
    mark = exc.problem_mark or exc.context_mark
    line = mark.line + 1 if mark is not None else None
    problem = str(exc.problem or exc.context or "invalid YAML")
    if problem.startswith("but found another document"):
        return line, "a spec is a single YAML document, but a second one ('---') starts here"
    if problem.startswith("could not determine a constructor for the tag"):
        tag = problem.rsplit(" ", 1)[-1].strip("'").replace("tag:yaml.org,2002:", "!!")
        return line, f"YAML tag {tag} is not allowed: a spec holds plain data only"
    rows = text.splitlines()
    row = rows[mark.line] if mark is not None and mark.line < len(rows) else ""
    if "'\\t'" in problem or "\t" in row[: len(row) - len(row.lstrip())]:
        problem += " (tabs cannot indent YAML; use spaces)"
    ctx = exc.context_mark
    if exc.context and ctx is not None and mark is not None and ctx.line != mark.line:
        problem += f" ({exc.context} that starts on line {ctx.line + 1})"
    return line, f"invalid YAML: {problem}"


def parse_yaml(text: str, source: str) -> tuple[Any, dict[tuple[Any, ...], int]]:
    """Parse one YAML document safely; return (data, line map)."""
    try:
        loader = _Loader(text)
        try:
            node = loader.get_single_node()
            if node is None:
                raise SpecError(
                    [(source, None, "", "is empty (a spec needs at least 'task' and 'system')")]
                )
            _check_size(node, source)
            lines = _line_map(node, source, loader)
            data = loader.construct_document(node)
        finally:
            loader.dispose()
    except yaml.MarkedYAMLError as exc:
        line, message = _yaml_problem(exc, text)
        raise SpecError([(source, line, "", message)]) from None
    except yaml.reader.ReaderError as exc:  # a character YAML does not allow, e.g. U+0001
        line = text[: exc.position].count("\n") + 1
        char = exc.character if isinstance(exc.character, str) else chr(exc.character)
        message = f"invalid YAML: the character U+{ord(char):04X} is not allowed in YAML text"
        raise SpecError([(source, line, "", message)]) from None
    except yaml.YAMLError as exc:
        message = " ".join(str(exc).split())
        raise SpecError([(source, None, "", f"invalid YAML: {message}")]) from None
    except RecursionError:
        raise SpecError([(source, None, "", "invalid YAML: nested too deeply")]) from None
    if not isinstance(data, dict):
        kind = type(data).__name__ if data is not None else "nothing"
        raise SpecError([(source, 1, "", f"a spec must be a YAML mapping (got {kind})")])
    return data, lines


def load_spec(path: str | Path) -> Spec:
    """Read, parse and validate a spec file. Raises SpecError listing every problem.

    The spec's ``name`` defaults to the file's stem.
    """
    p = Path(path)
    text = _read_text(p)
    data, lines = parse_yaml(text, str(p))
    if data.get("name") is None and p.stem:
        data = {**data, "name": p.stem}
    return _validate(data, str(p), lines)


def load_spec_text(text: str, source: str = "<string>") -> Spec:
    data, lines = parse_yaml(text, source)
    return _validate(data, source, lines)


# ----------------------------------------------------------------------------------------
# Validation and error messages
@dataclass(frozen=True)
class _Key:
    """A mapping key that is not a string (``1: x``), kept apart from list indices in paths."""

    value: Any

    def __str__(self) -> str:
        return str(self.value)


def _path_part(key: Any) -> Any:
    return key if isinstance(key, str) else _Key(key)


def _path_str(loc: tuple[Any, ...]) -> str:
    """``("task", "obstacles", 2, "ball")`` -> ``task.obstacles[2].ball``."""
    out = ""
    for part in loc:
        if isinstance(part, int) and not isinstance(part, bool):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


def _line_for(lines: dict[tuple[Any, ...], int], loc: tuple[Any, ...]) -> int | None:
    """The line of the field at ``loc``, or of its nearest written ancestor."""
    for k in range(len(loc), -1, -1):
        if tuple(loc[:k]) in lines:
            return lines[tuple(loc[:k])]
    return None


def _clean_loc(data: Any, loc: tuple[Any, ...]) -> tuple[tuple[Any, ...], bool]:
    """The field path of a pydantic error location, and whether union branch tags were cut.

    Pydantic puts the names of union branches into locations (``constrained-int``,
    ``literal['auto']``, ``[key]``); they are not fields a user wrote. A part is kept when it
    is a key or index present in the data, or a field of the model there (a missing field).
    """
    out: list[Any] = []
    cur: Any = data
    present = True
    cut = False
    for part in loc:
        if present and isinstance(cur, dict):
            try:
                found = part in cur
            except TypeError:
                found = False
            if found:
                out.append(_path_part(part))
                cur = cur[part]
                continue
        if present and isinstance(cur, list | tuple) and type(part) is int and 0 <= part < len(cur):
            out.append(part)
            cur = cur[part]
            continue
        owner = _model_at(tuple(out))
        if isinstance(part, str) and owner is not None and part in owner.model_fields:
            out.append(part)
            present = False
            continue
        cut = True
    return tuple(out), cut


def _model_at(loc: tuple[Any, ...]) -> type[BaseModel] | None:
    """The pydantic model that owns the field at ``loc`` (for "did you mean" suggestions)."""
    model: Any = Spec
    for part in loc:
        if isinstance(part, int) or model is None:
            continue
        field = model.model_fields.get(part)
        if field is None:
            return None
        model = _inner_model(field.annotation)
    return model if isinstance(model, type) and issubclass(model, BaseModel) else None


def _inner_model(annotation: Any) -> Any:
    import typing

    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in typing.get_args(annotation):
        found = _inner_model(arg)
        if found is not None:
            return found
    return None


def _got(value: Any) -> str:
    """The offending value as the user wrote it in YAML (null, true, [1, 2]), shortened."""
    if value is None or isinstance(value, bool):
        text = json.dumps(value)
    elif isinstance(value, dict | list | tuple):
        text = json.dumps(value, default=str, ensure_ascii=False)
    elif isinstance(value, datetime.date):
        text = f"the date {value.isoformat()}"
    else:
        text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _bound(value: Any) -> str:
    if isinstance(value, int | float) and not isinstance(value, bool):
        return f"{value:g}"
    return repr(value)


def _message(err: dict[str, Any], loc: tuple[Any, ...]) -> str:
    """A short message for one pydantic error at the (cleaned) field path ``loc``."""
    kind, ctx, value = err["type"], err.get("ctx") or {}, err.get("input")
    if kind == "extra_forbidden":
        key = str(loc[-1]) if loc else "?"
        owner = _model_at(loc[:-1])
        valid = sorted(owner.model_fields) if owner is not None else []
        close = difflib.get_close_matches(key, valid, n=1, cutoff=0.6)
        hint = (
            f" (did you mean '{close[0]}'?)"
            if close
            else (f" (valid: {', '.join(valid)})" if valid else "")
        )
        return f"unknown key '{key}'{hint}"
    if kind == "missing":
        return "required field is missing"
    if kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        op = {
            "greater_than": ">",
            "greater_than_equal": ">=",
            "less_than": "<",
            "less_than_equal": "<=",
        }[kind]
        bound = _bound(next(iter(ctx.values()))) if ctx else "?"
        return f"must be {op} {bound} (got {_got(value)})"
    if kind == "finite_number":
        return f"must be a finite number (got {_got(value)})"
    if kind in ("float_type", "int_type", "float_parsing", "int_parsing", "int_from_float"):
        want = "a number" if kind.startswith("float") else "an integer"
        hint = ""
        if isinstance(value, str):
            try:
                float(value)
                hint = "; write it without quotes"
            except ValueError:
                pass
        return f"must be {want} (got {_got(value)}{hint})"
    if kind in ("tuple_type", "list_type"):
        return f"must be a list (got {_got(value)})"
    if kind in ("model_type", "model_attributes_type", "dict_type"):
        return f"must be a mapping (got {_got(value)})"
    if kind in ("string_type",):
        return f"must be a string (got {_got(value)})"
    if kind in ("bool_type", "bool_parsing"):
        return f"must be true or false (got {_got(value)})"
    if kind == "literal_error" and loc == ("version",):
        return f"unsupported spec version {_got(value)} (this pinstt reads version {SPEC_VERSION})"
    if kind == "literal_error":
        return f"must be one of {ctx.get('expected', '?')} (got {_got(value)})"
    if kind == "too_short":
        return f"needs at least {ctx.get('min_length')} item(s) (got {ctx.get('actual_length')})"
    if kind == "too_long":
        return f"allows at most {ctx.get('max_length')} item(s) (got {ctx.get('actual_length')})"
    if kind == "value_error":
        return str(ctx.get("error", err["msg"]))
    msg = str(err["msg"]) or kind
    return f"{msg[0].lower()}{msg[1:]} (got {_got(value)})"


def _merge(messages: list[str]) -> str:
    """One message for the alternatives of a union: 'must be > 0, or one of 'auto' (got -1)'."""
    if len(messages) == 1:
        return messages[0]
    got = ""
    parts = []
    for k, m in enumerate(messages):
        if " (got " in m and m.endswith(")"):
            m, tail = m.rsplit(" (got ", 1)
            got = got or f" (got {tail}"
        parts.append(m.removeprefix("must be ") if k and messages[0].startswith("must be ") else m)
    return ", or ".join(parts) + got


_STRUCTURAL = {"tuple_type", "list_type", "model_type", "model_attributes_type", "dict_type"}


def _validate(data: Any, source: str, lines: dict[tuple[Any, ...], int]) -> Spec:
    try:
        spec = Spec.model_validate(data)
    except ValidationError as exc:
        raise SpecError(_by_line(_pydantic_problems(exc, data, source, lines))) from None
    problems = [
        (source, _line_for(lines, loc), _path_str(loc), msg) for loc, msg in semantic_problems(spec)
    ]
    if problems:
        raise SpecError(_by_line(problems))
    return spec


def _pydantic_problems(
    exc: ValidationError, data: Any, source: str, lines: dict[tuple[Any, ...], int]
) -> list[tuple[str, int | None, str, str]]:
    """One problem per field; the alternatives of a union field merged into one message.

    For a union (``FunnelSpec | list of FunnelSpec``) pydantic reports every branch. A branch
    whose *shape* does not fit ("must be a list") is dropped when another branch fits the
    shape and fails on a value, here or deeper: that failure is the real problem.
    """
    grouped: dict[tuple[Any, ...], list[tuple[str, str]]] = {}
    union: set[tuple[Any, ...]] = set()
    for err in exc.errors(include_url=False):
        loc, cut = _clean_loc(data, tuple(err["loc"]))
        entry = (_message(err, loc), err["type"])
        if cut:
            union.add(loc)
        if entry not in grouped.setdefault(loc, []):
            grouped[loc].append(entry)
    problems = []
    for loc, entries in grouped.items():
        if any(o != loc and o[: len(loc)] == loc for o in grouped):
            # pydantic counts only the items that validated: "at least 1 item (got 0)" next
            # to the items' own errors is noise
            entries = [e for e in entries if e[1] != "too_short"]
        if loc in union:
            fits = [e for e in entries if e[1] not in _STRUCTURAL]
            deeper = any(o != loc and o[: len(loc)] == loc for o in union)
            if not fits and deeper:
                continue
            entries = [(_merge([m for m, _ in (fits or entries)]), "")]
        for msg, _ in entries:  # (an emptied list of entries reports nothing here)
            problems.append((source, _line_for(lines, loc), _path_str(loc), msg))
    return problems


def _printable(text: str) -> str:
    """Escape control characters (a key named '\\x1e' must not break the output's lines)."""
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else ascii(c)[1:-1] for c in text)


def _by_line(
    problems: list[tuple[str, int | None, str, str]],
) -> list[tuple[str, int | None, str, str]]:
    """Problems in the order of their lines (stable), each on one printable line."""
    tidy = [(f, line, _printable(field), _printable(msg)) for f, line, field, msg in problems]
    return sorted(tidy, key=lambda p: p[1] or 0)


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
