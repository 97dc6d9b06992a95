"""The verification certificate (schema_version 5): frozen results, JSON round trip, schema.

A certificate records what ``pinstt verify`` proved about one tube of one spec: the overall
``status`` ("certified" only when the interval proof covers all of [0, t_c] and the start and
target inclusions hold), a proved lower bound of every constraint margin, a counterexample when
one was found, the pieces left unproved, and the paper's Lipschitz condition (route 2, reported
beside the proof, never used for "certified"). docs/verify.md describes every field.

It vouches for one tube and one spec only: ``tube_sha256`` is the tube's content hash
(:func:`pinstt_cli.tube.tube_sha256`: architecture, weights, base curve and the spec's hash; the
same for an in-memory tube and its file) and ``spec_sha256`` the spec's. Whoever reads a
certificate checks both against the tube it is about (:func:`certificate_mismatch`) before it
calls that tube certified.

JSON: margins are numbers, or ``null`` for a lower bound of -inf (no finite bound was found);
in Python those are ``-inf``. ``payload_sha256`` is the sha256 of the canonical JSON of every
other field, so a damaged number or hash (a bit flip that still parses) is refused rather than
read as another certificate; every file carries it. ``load_certificate`` refuses truncated or
invalid JSON, a missing or mismatched payload_sha256, an older or unknown ``schema_version``
(schema_version 1 did not name its tube by content: re-verify) and malformed fields with
:class:`~pinstt_cli.errors.ArtifactError`.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..atomic import atomic_write_text
from ..errors import ArtifactError
from ..spec import spec_sha256
from ..tube import tube_sha256
from .certificate_fields import (  # noqa: F401  (re-exported: the readers' helpers)
    _REQUIRED,
    _Bad,
    _choice,
    _get,
    _no_extra,
    _num_in,
    _num_out,
    _sha,
    check_payload,
    payload_sha256,
)
from .certificate_schema import (
    _LIPSCHITZ_SCHEMA,
    CERTIFICATE_SCHEMA,
    CONSTRAINT_STATUSES,
    KINDS,
    READ_VERSIONS,
    SCHEMA_VERSION,
    SPEED_LIMIT_NAMES,
    SPEED_SCHEMA_VERSION,
    STATUSES,
    VISITS_SCHEMA_VERSION,
)
from .consistency import contradiction

OLDER_VERSIONS = (1,)  # refused: their tube_sha256 was a file hash, or null
REVERIFY = "verify the tube again to make a new one: pinstt verify TUBE"
MAX_CERTIFICATE_BYTES = 200_000_000


@dataclass(frozen=True)
class Counterexample:
    """A time where a constraint margin evaluates negative (the tube really violates it)."""

    time: float  # s
    constraint: str  # a ConstraintResult name
    margin: float  # m, < 0
    obstacle: str | None = None

    def to_dict(self) -> dict[str, Any]:
        return {
            "time": float(self.time),
            "constraint": self.constraint,
            "margin": _num_out(self.margin),
            "obstacle": self.obstacle,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Counterexample:
        _no_extra(d, {"time", "constraint", "margin", "obstacle"}, "counterexample")
        return cls(
            _num_in(d, "time"),
            _get(d, "constraint", str),
            _num_in(d, "margin", none=-math.inf),
            _get(d, "obstacle", str, nullable=True),
        )


@dataclass(frozen=True)
class ConstraintResult:
    """One constraint over the whole horizon.

    min_margin: a proved lower bound (m) of the margin over [0, t_c] (-inf: none found);
    worst_time: where that bound is smallest (the midpoint of the weakest piece), or the
    counterexample time for a violated constraint; sampled_margin: the smallest margin at the
    collocation points (an upper bound of the true minimum, for reference).
    """

    name: str
    kind: str
    obstacle: str | None
    min_margin: float
    worst_time: float
    status: str
    sampled_margin: float | None = None

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "kind": self.kind,
            "obstacle": self.obstacle,
            "min_margin": _num_out(self.min_margin),
            "worst_time": float(self.worst_time),
            "status": self.status,
            "sampled_margin": _num_out(self.sampled_margin),
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> ConstraintResult:
        keys = {"name", "kind", "obstacle", "min_margin", "worst_time", "status", "sampled_margin"}
        _no_extra(d, keys, "constraint")
        return cls(
            _get(d, "name", str),
            _choice(d, "kind", KINDS),
            _get(d, "obstacle", str, nullable=True),
            _num_in(d, "min_margin", none=-math.inf),
            _num_in(d, "worst_time"),
            _choice(d, "status", CONSTRAINT_STATUSES),
            _num_in(d, "sampled_margin", none=None) if "sampled_margin" in d else None,
        )


@dataclass(frozen=True)
class SpeedResult:
    """One speed limit of the tube over the whole horizon (m/s; :mod:`.speed`).

    name: "center" (||dc/dt|| <= limit = L_c) or "radius" (|dr/dt| <= limit = L_r);
    max_speed: a proved upper bound of the speed over [0, t_c] (inf: none found; only as tight
    as the proof needed), or for a violated limit the speed at the counterexample;
    worst_time: where the bound is largest (the weakest piece), or the counterexample's time;
    sampled_max: the largest speed at the collocation points (a lower bound, for reference).
    """

    name: str
    limit: float
    max_speed: float
    worst_time: float
    status: str
    sampled_max: float | None = None

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "limit": float(self.limit),
            "max_speed": _num_out(self.max_speed),
            "worst_time": float(self.worst_time),
            "status": self.status,
            "sampled_max": _num_out(self.sampled_max),
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> SpeedResult:
        keys = {"name", "limit", "max_speed", "worst_time", "status", "sampled_max"}
        _no_extra(d, keys, "speed_limits")
        return cls(
            _choice(d, "name", SPEED_LIMIT_NAMES),
            _num_in(d, "limit"),
            _num_in(d, "max_speed", none=math.inf),
            _num_in(d, "worst_time"),
            _choice(d, "status", CONSTRAINT_STATUSES),
            _num_in(d, "sampled_max", none=None) if "sampled_max" in d else None,
        )


@dataclass(frozen=True)
class LipschitzCheck:
    """Route 2 for one constraint: sampled_margin - lipschitz * epsilon >= 0 ?"""

    name: str
    sampled_margin: float  # proved lower bound of the margin at the collocation points
    lipschitz: float  # proved Lipschitz constant of the margin in time (m/s)
    slack: float  # sampled_margin - lipschitz * epsilon (rounded down)
    holds: bool

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "sampled_margin": _num_out(self.sampled_margin),
            "lipschitz": _num_out(self.lipschitz),
            "slack": _num_out(self.slack),
            "holds": bool(self.holds),
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> LipschitzCheck:
        _no_extra(d, {"name", "sampled_margin", "lipschitz", "slack", "holds"}, "lipschitz.checks")
        return cls(
            _get(d, "name", str),
            _num_in(d, "sampled_margin", none=-math.inf),
            _num_in(d, "lipschitz", none=math.inf),
            _num_in(d, "slack", none=-math.inf),
            _get(d, "holds", bool),
        )


@dataclass(frozen=True)
class LipschitzReport:
    """The paper's sufficient condition (Theorem on the SOP), made sound.

    center_bound L_c >= sup ||dc/dt|| and radius_bound L_r >= sup |dr/dt| over [0, t_c] are
    proved by interval bounds of the forward-mode derivative over ``derivative_pieces`` pieces;
    epsilon: every t in [0, t_c] is within epsilon of a collocation point; eta_hat = -(smallest
    proved margin lower bound at the collocation points); a constraint holds when its sampled
    margin >= L * epsilon, with L = L_c + L_r (workspace), L_r (radius), L_c + L_r + v_U
    (obstacle, v_U its speed bound: the term the paper's proof misses for moving obstacles).
    """

    center_bound: float
    radius_bound: float
    epsilon: float
    eta_hat: float
    obstacle_speed_bounds: dict[str, float]
    condition_holds: bool
    collocation_points: int = 0
    collocation_source: str = "default"
    derivative_pieces: int = 0
    boundary_holds: bool = True
    checks: list[LipschitzCheck] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return {
            "center_bound": _num_out(self.center_bound),
            "radius_bound": _num_out(self.radius_bound),
            "epsilon": float(self.epsilon),
            "eta_hat": _num_out(self.eta_hat),
            "obstacle_speed_bounds": {k: float(v) for k, v in self.obstacle_speed_bounds.items()},
            "condition_holds": bool(self.condition_holds),
            "collocation_points": int(self.collocation_points),
            "collocation_source": self.collocation_source,
            "derivative_pieces": int(self.derivative_pieces),
            "boundary_holds": bool(self.boundary_holds),
            "checks": [c.to_dict() for c in self.checks],
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> LipschitzReport:
        _no_extra(d, set(_LIPSCHITZ_SCHEMA["properties"]), "lipschitz")
        speeds = _get(d, "obstacle_speed_bounds", dict)
        for k, v in speeds.items():
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise _Bad(f"obstacle_speed_bounds['{k}'] must be a number")
        checks = _get(d, "checks", list)
        if not all(isinstance(c, dict) for c in checks):
            raise _Bad("lipschitz.checks must be a list of objects")
        return cls(
            _num_in(d, "center_bound", none=math.inf),
            _num_in(d, "radius_bound", none=math.inf),
            _num_in(d, "epsilon"),
            _num_in(d, "eta_hat", none=math.inf),
            {str(k): float(v) for k, v in speeds.items()},
            _get(d, "condition_holds", bool),
            _get(d, "collocation_points", int),
            _get(d, "collocation_source", str),
            _get(d, "derivative_pieces", int),
            _get(d, "boundary_holds", bool),
            [LipschitzCheck.from_dict(c) for c in checks],
        )


@dataclass(frozen=True)
class Certificate:
    """The result of :func:`pinstt_cli.verify` (see docs/verify.md).

    status: "certified" | "violated" | "inconclusive"; unproved_pieces: the time intervals
    (a, b) in seconds left unproved, sorted (merged into maximal intervals beyond 10000;
    a degenerate (t, t) for an unproved start or target check; empty when certified);
    reason: why an inconclusive run stopped ("max_depth", "time_budget", "max_pieces",
    "boundary": Γ(0) ⊆ S or Γ(t_c) ⊆ T not proved) or None.
    """

    status: str
    spec_sha256: str
    tube_sha256: str
    pinstt_version: str
    horizon: float
    constraints: list[ConstraintResult]
    counterexample: Counterexample | None
    unproved_pieces: list[tuple[float, float]]
    pieces_proved: int
    max_depth_reached: int
    lipschitz: LipschitzReport
    elapsed_s: float
    spec_name: str | None = None
    reason: str | None = None
    pieces_evaluated: int = 0
    settings: dict[str, Any] = field(default_factory=dict)
    speed_limits: list[SpeedResult] = field(default_factory=list)
    schema_version: int = SPEED_SCHEMA_VERSION

    @property
    def certified(self) -> bool:
        return self.status == "certified"

    @property
    def proves_speed(self) -> bool:
        """True when this certificate's "certified" includes the speed limits (schema 5);
        older ones (2, 3) proved the geometric constraints only."""
        return self.schema_version >= SPEED_SCHEMA_VERSION

    @property
    def min_margin(self) -> float:
        """The smallest proved margin lower bound over all constraints (m; speeds apart)."""
        return min((c.min_margin for c in self.constraints), default=math.inf)

    def speed_limit(self, name: str) -> SpeedResult | None:
        """The result of one speed limit ("center" or "radius"), None in older certificates."""
        return next((v for v in self.speed_limits if v.name == name), None)

    def constraint(self, name: str) -> ConstraintResult:
        for c in self.constraints:
            if c.name == name:
                return c
        raise KeyError(name)

    def to_dict(self) -> dict[str, Any]:
        v = int(self.schema_version)
        if v == SCHEMA_VERSION and any(c.kind == "visit" for c in self.constraints):
            v = VISITS_SCHEMA_VERSION
        out = {
            "schema_version": v,
            "status": self.status,
            "spec_name": self.spec_name,
            "spec_sha256": self.spec_sha256,
            "tube_sha256": self.tube_sha256,
            "pinstt_version": self.pinstt_version,
            "horizon": float(self.horizon),
            "constraints": [c.to_dict() for c in self.constraints],
            "counterexample": None
            if self.counterexample is None
            else self.counterexample.to_dict(),
            "unproved_pieces": [[float(a), float(b)] for a, b in self.unproved_pieces],
            "pieces_proved": int(self.pieces_proved),
            "pieces_evaluated": int(self.pieces_evaluated),
            "max_depth_reached": int(self.max_depth_reached),
            "reason": self.reason,
            "lipschitz": self.lipschitz.to_dict(),
            "settings": dict(self.settings),
            "elapsed_s": float(self.elapsed_s),
        }
        if v >= SPEED_SCHEMA_VERSION:
            out["speed_limits"] = [x.to_dict() for x in self.speed_limits]
        return out

    def to_json(self) -> str:
        """The file's text: :meth:`to_dict` and, last, ``payload_sha256`` over all of it."""
        d = self.to_dict()
        d["payload_sha256"] = payload_sha256(d)
        return json.dumps(d, indent=2, allow_nan=False) + "\n"

    @classmethod
    def from_dict(cls, d: Any) -> Certificate:
        """Validate plain JSON data into a Certificate; raises ArtifactError when malformed."""
        try:
            return cls._from_dict(d)
        except _Bad as exc:
            raise ArtifactError(f"invalid certificate: {exc}") from None

    @classmethod
    def _from_dict(cls, d: Any, require_payload: bool = False) -> Certificate:
        if not isinstance(d, dict):
            raise _Bad(f"a certificate is a JSON object (got {type(d).__name__})")
        version = d.get("schema_version")
        if version in OLDER_VERSIONS:
            raise _Bad(
                f"schema_version {version} was written by an older pinstt and does not name the "
                f"tube it proves by its content hash; {REVERIFY}"
            )
        if version not in READ_VERSIONS:
            raise _Bad(
                f"unknown schema_version {version!r} (this pinstt reads versions "
                f"{', '.join(map(str, READ_VERSIONS))})"
            )
        allowed = set(CERTIFICATE_SCHEMA["properties"])
        if version < SPEED_SCHEMA_VERSION:
            allowed.discard("speed_limits")
        _no_extra(d, allowed, "certificate")
        check_payload(d, require_payload, f"; {REVERIFY}")
        constraints = _get(d, "constraints", list)
        if not all(isinstance(c, dict) for c in constraints):
            raise _Bad("constraints must be a list of objects")
        pieces = _get(d, "unproved_pieces", list)
        out_pieces = []
        for p in pieces:
            if not (isinstance(p, list) and len(p) == 2):
                raise _Bad("unproved_pieces must be a list of [a, b] pairs")
            a, b = _num_in({"a": p[0]}, "a"), _num_in({"b": p[1]}, "b")
            out_pieces.append((a, b))
        cex = _get(d, "counterexample", dict, nullable=True)
        settings = _get(d, "settings", dict)
        speeds = []
        if version >= SPEED_SCHEMA_VERSION:
            items = _get(d, "speed_limits", list)
            if not all(isinstance(x, dict) for x in items):
                raise _Bad("speed_limits must be a list of objects")
            speeds = [SpeedResult.from_dict(x) for x in items]
            if [x.name for x in speeds] != list(SPEED_LIMIT_NAMES):
                raise _Bad(f"speed_limits must be {', '.join(SPEED_LIMIT_NAMES)}, in this order")
        cert = cls(
            status=_choice(d, "status", STATUSES),
            spec_sha256=_sha(d, "spec_sha256"),
            tube_sha256=_sha(d, "tube_sha256"),
            pinstt_version=_get(d, "pinstt_version", str),
            horizon=_num_in(d, "horizon"),
            constraints=_constraints(constraints, version),
            counterexample=None if cex is None else Counterexample.from_dict(cex),
            unproved_pieces=out_pieces,
            pieces_proved=_get(d, "pieces_proved", int),
            max_depth_reached=_get(d, "max_depth_reached", int),
            lipschitz=LipschitzReport.from_dict(_get(d, "lipschitz", dict)),
            elapsed_s=_num_in(d, "elapsed_s"),
            spec_name=_get(d, "spec_name", str, nullable=True),
            reason=_get(d, "reason", str, nullable=True),
            pieces_evaluated=_get(d, "pieces_evaluated", int),
            settings=settings,
            speed_limits=speeds,
            schema_version=SCHEMA_VERSION if version < SPEED_SCHEMA_VERSION else version,
        )
        why = contradiction(cert)
        if why is not None:
            raise _Bad(f"it contradicts itself: {why}")
        return cert


def _constraints(data: list[dict[str, Any]], version: int) -> list[ConstraintResult]:
    """The constraint results; visits (kind "visit") not in schema_version 2."""
    out = [ConstraintResult.from_dict(c) for c in data]
    if version == SCHEMA_VERSION and any(c.kind == "visit" for c in out):
        raise _Bad(f"constraints of kind 'visit' need schema_version {VISITS_SCHEMA_VERSION}")
    return out


def certificate_json_schema() -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of a certificate file."""
    return json.loads(json.dumps(CERTIFICATE_SCHEMA))


# ----------------------------------------------------------------------------------------
# Files
def save_certificate(cert: Certificate, path: str | Path) -> Path:
    """Write the certificate as JSON, atomically (a crash never leaves a partial file)."""
    return atomic_write_text(path, cert.to_json())


def _refuse_constant(name: str) -> Any:
    raise ValueError(f"{name} is not valid JSON")


def load_certificate(path: str | Path) -> Certificate:
    """Read a certificate; ArtifactError when missing, truncated, invalid or of another version.

    A fleet's certificate (schema_version 4) is read as a
    :class:`~pinstt_cli.proof.fleet_certificate.FleetCertificate`."""
    p = Path(path)
    try:
        if p.is_dir():
            raise ArtifactError(f"{p}: is a directory, not a certificate")
        size = p.stat().st_size
        if size > MAX_CERTIFICATE_BYTES:
            raise ArtifactError(f"{p}: too large for a certificate ({size} bytes)")
        raw = p.read_bytes()
    except FileNotFoundError:
        raise ArtifactError(f"{p}: no such file") from None
    except OSError as exc:
        raise ArtifactError(f"{p}: cannot read: {exc.strerror or exc}") from None
    try:
        data = json.loads(raw.decode("utf-8"), parse_constant=_refuse_constant)
    except (UnicodeDecodeError, json.JSONDecodeError, ValueError) as exc:
        raise ArtifactError(
            f"{p}: not a valid certificate (invalid or truncated JSON: {exc}); {REVERIFY}"
        ) from None
    try:
        if isinstance(data, dict) and data.get("schema_version") == 4:  # a fleet's
            from .fleet_certificate import FleetCertificate

            return FleetCertificate._from_dict(  # type: ignore[return-value]
                data, Certificate._from_dict, require_payload=True
            )
        return Certificate._from_dict(data, require_payload=True)
    except _Bad as exc:
        hint = "" if REVERIFY in str(exc) else f"; {REVERIFY}"
        raise ArtifactError(f"{p}: invalid certificate: {exc}{hint}") from None


def certificate_mismatch(cert: Certificate | dict[str, Any], tube: Any) -> str | None:
    """Why ``cert`` does not vouch for ``tube`` (another tube or spec), or None when it does.

    ``cert`` is a Certificate or its JSON data; ``tube`` a :class:`~pinstt_cli.tube.Tube`.
    The message names both tubes and both specs by hash (the first 12 hex digits).
    """
    data = cert.to_dict() if hasattr(cert, "to_dict") else dict(cert)
    fleet = getattr(tube, "agents", None) is not None  # a FleetTube: its fleet_sha256
    want_tube, want_spec = tube.sha256 if fleet else tube_sha256(tube), spec_sha256(tube.spec)
    got_tube, got_spec = data.get("tube_sha256"), data.get("spec_sha256")
    if got_tube == want_tube and got_spec == want_spec:
        if fleet:  # and every agent's certificate is of that agent's tube
            from .fleet_certificate import agent_certificates_mismatch

            return agent_certificates_mismatch(data, tube)
        return None
    return (
        f"it certifies tube {_short(got_tube)} of spec {_short(got_spec)}, not this tube "
        f"{_short(want_tube)} of spec {_short(want_spec)}"
    )


def _short(sha: Any) -> str:
    return str(sha)[:12] if isinstance(sha, str) and sha else "(none)"
