"""The certificate of a fleet (schema_version 4): every agent's certificate and the pairs.

A fleet certificate vouches for one :class:`~pinstt_cli.tube.FleetTube` (``tube_sha256`` is
:func:`~pinstt_cli.tube.fleet_sha256`) of one fleet spec. ``status`` is "certified" only when
every agent's own certificate is and every pair is proved separated over [0, t_c]; "violated"
when an agent's constraint or a pair is violated (proved); else "inconclusive".
``constraints`` lists one entry of kind ``separation`` per pair (``agents`` names the two), with
a proved lower bound of its margin ||c_i - c_j|| - r_i - r_j - separation; ``weakest_pair`` is
the pair with the smallest bound; ``counterexample`` names the agent(s), the time and the margin.
``agent_certificates`` holds each agent's full certificate (schema_version 5, as
``pinstt verify`` writes for one robot; 2 or 3 in older files). ``payload_sha256`` covers
the rest, as for one robot.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Any

from .certificate_fields import _Bad, _num_in, _num_out, check_payload, payload_sha256

FLEET_SCHEMA_VERSION = 4
PAIR_STATUSES = ("proved", "violated", "unproved")


@dataclass(frozen=True)
class SeparationResult:
    """One pair's constraint (kind "separation")."""

    agents: tuple[str, str]
    min_margin: float  # proved lower bound (m), -inf when none
    worst_time: float
    status: str  # "proved" | "violated" | "unproved"
    sampled_margin: float

    @property
    def name(self) -> str:
        return f"separation {self.agents[0]} {self.agents[1]}"

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "kind": "separation",
            "agents": list(self.agents),
            "min_margin": _num_out(self.min_margin),
            "worst_time": float(self.worst_time),
            "status": self.status,
            "sampled_margin": _num_out(self.sampled_margin),
        }

    @classmethod
    def from_dict(cls, d: Any) -> SeparationResult:
        if not isinstance(d, dict) or d.get("kind") != "separation":
            raise _Bad("a fleet's constraints are objects of kind 'separation'")
        ag = d.get("agents")
        if not (isinstance(ag, list) and len(ag) == 2 and all(isinstance(a, str) for a in ag)):
            raise _Bad("a separation constraint names its two agents (agents: [a, b])")
        if d.get("status") not in PAIR_STATUSES:
            raise _Bad(f"separation status must be one of {', '.join(PAIR_STATUSES)}")
        return cls((ag[0], ag[1]), _num_in(d, "min_margin", none=-math.inf),
                   _num_in(d, "worst_time"), d["status"],
                   _num_in(d, "sampled_margin", none=-math.inf))  # fmt: skip


@dataclass(frozen=True)
class FleetCounterexample:
    """A proved violation: of a pair (two agents) or of one agent's own constraint."""

    time: float
    constraint: str
    margin: float
    agents: tuple[str, ...]
    obstacle: str | None = None

    def to_dict(self) -> dict[str, Any]:
        return {"time": float(self.time), "constraint": self.constraint,
                "margin": _num_out(self.margin), "agents": list(self.agents),
                "obstacle": self.obstacle}  # fmt: skip

    @classmethod
    def from_dict(cls, d: Any) -> FleetCounterexample:
        if not isinstance(d, dict) or not isinstance(d.get("agents"), list):
            raise _Bad("a fleet counterexample names its agents")
        return cls(_num_in(d, "time"), str(d.get("constraint")),
                   _num_in(d, "margin", none=-math.inf), tuple(str(a) for a in d["agents"]),
                   d.get("obstacle"))  # fmt: skip


@dataclass(frozen=True)
class FleetCertificate:
    """The result of :func:`pinstt_cli.proof.fleet_verification.verify_fleet`."""

    status: str
    spec_sha256: str
    tube_sha256: str
    pinstt_version: str
    horizon: float
    agents: tuple[str, ...]
    agent_certificates: tuple[Any, ...]  # each a proof.certificate.Certificate
    constraints: tuple[SeparationResult, ...]
    counterexample: FleetCounterexample | None
    unproved_pieces: list[tuple[float, float]]  # the pairs' (seconds); agents' are their own
    elapsed_s: float
    separation: Any = None  # the SeparationProof (in memory only)
    spec_name: str | None = None
    reason: str | None = None
    settings: dict[str, Any] = field(default_factory=dict)
    schema_version: int = FLEET_SCHEMA_VERSION

    @property
    def certified(self) -> bool:
        return self.status == "certified"

    @property
    def proves_speed(self) -> bool:
        """True when every agent's certificate includes the speed limits (schema 5)."""
        return all(getattr(c, "proves_speed", False) for c in self.agent_certificates)

    @property
    def weakest_pair(self) -> SeparationResult | None:
        if not self.constraints:
            return None
        return min(self.constraints, key=lambda c: (c.min_margin, c.sampled_margin))

    @property
    def min_margin(self) -> float:
        own = [c.min_margin for c in self.agent_certificates]
        return min([*own, *(c.min_margin for c in self.constraints)], default=math.inf)

    def to_dict(self) -> dict[str, Any]:
        w = self.weakest_pair
        return {
            "schema_version": FLEET_SCHEMA_VERSION,
            "status": self.status,
            "spec_name": self.spec_name,
            "spec_sha256": self.spec_sha256,
            "tube_sha256": self.tube_sha256,
            "pinstt_version": self.pinstt_version,
            "horizon": float(self.horizon),
            "agents": list(self.agents),
            "constraints": [c.to_dict() for c in self.constraints],
            "weakest_pair": None if w is None else w.to_dict(),
            "counterexample": None if self.counterexample is None
            else self.counterexample.to_dict(),
            "unproved_pieces": [[float(a), float(b)] for a, b in self.unproved_pieces],
            "reason": self.reason,
            "settings": dict(self.settings),
            "elapsed_s": float(self.elapsed_s),
            "agent_certificates": [c.to_dict() for c in self.agent_certificates],
        }  # fmt: skip

    def to_json(self) -> str:
        d = self.to_dict()
        d["payload_sha256"] = payload_sha256(d)
        return json.dumps(d, indent=2, allow_nan=False) + "\n"

    @classmethod
    def _from_dict(
        cls, d: Any, parse_agent: Any, require_payload: bool = False
    ) -> FleetCertificate:
        """Validate a fleet certificate's JSON data; ``parse_agent`` reads each agent's
        certificate (``Certificate._from_dict``; :func:`~.certificate.load_certificate`
        passes it)."""
        if not isinstance(d, dict) or d.get("schema_version") != FLEET_SCHEMA_VERSION:
            raise _Bad("not a fleet certificate (schema_version 4)")
        keys = set(cls.__dataclass_fields__) - {"separation", "schema_version"}
        allowed = keys | {"schema_version", "weakest_pair", "payload_sha256"}
        extra = sorted(set(d) - allowed)
        if extra:
            raise _Bad(f"unknown field(s) in fleet certificate: {', '.join(extra)}")
        check_payload(d, require_payload)
        if d.get("status") not in ("certified", "violated", "inconclusive"):
            raise _Bad("status must be certified, violated or inconclusive")
        agents = d.get("agents")
        subs = d.get("agent_certificates")
        if not (isinstance(agents, list) and isinstance(subs, list) and len(agents) == len(subs)):
            raise _Bad("agents and agent_certificates must be lists of the same length")
        certs = tuple(parse_agent(c) for c in subs)
        cons = d.get("constraints")
        if not isinstance(cons, list):
            raise _Bad("constraints must be a list")
        cex = d.get("counterexample")
        pieces = d.get("unproved_pieces")
        if not (isinstance(pieces, list)
                and all(isinstance(p, list) and len(p) == 2 for p in pieces)):  # fmt: skip
            raise _Bad("unproved_pieces must be a list of [a, b] pairs")
        settings = d.get("settings") or {}
        if not isinstance(settings, dict):
            raise _Bad("settings must be an object")
        pairs = tuple(SeparationResult.from_dict(c) for c in cons)
        names = [str(a) for a in agents]
        want = [(names[i], names[j]) for i in range(len(names)) for j in range(i + 1, len(names))]
        if [p.agents for p in pairs] != want:
            raise _Bad("constraints must be one separation per pair of agents, in order")
        if d["status"] == "certified" and not (
            all(c.certified for c in certs) and all(p.status == "proved" for p in pairs)
            and cex is None
        ):  # fmt: skip
            raise _Bad("status 'certified', but an agent or a pair is not proved")
        return cls(
            status=d["status"], spec_sha256=str(d.get("spec_sha256")),
            tube_sha256=str(d.get("tube_sha256")), pinstt_version=str(d.get("pinstt_version")),
            horizon=_num_in(d, "horizon"), agents=tuple(str(a) for a in agents),
            agent_certificates=certs,
            constraints=pairs,
            counterexample=None if cex is None else FleetCounterexample.from_dict(cex),
            unproved_pieces=[(_num_in({"a": a}, "a"), _num_in({"b": b}, "b")) for a, b in pieces],
            elapsed_s=_num_in(d, "elapsed_s"), spec_name=d.get("spec_name"),
            reason=d.get("reason"), settings=dict(settings),
        )  # fmt: skip


def agent_certificates_mismatch(data: dict[str, Any], fleet: Any) -> str | None:
    """Why the agent certificates of a fleet certificate's JSON data are not those of the
    fleet's agents' tubes (in order), or None when each is."""
    from ..spec import agent_spec, spec_sha256
    from ..tube import tube_sha256

    subs = data.get("agent_certificates")
    if not isinstance(subs, list) or len(subs) != len(fleet.tubes):
        return f"it does not hold one certificate per agent ({len(fleet.tubes)})"
    for i, (name, sub, tube) in enumerate(zip(fleet.agents, subs, fleet.tubes, strict=True)):
        if not isinstance(sub, dict) or (sub.get("tube_sha256"), sub.get("spec_sha256")) != (
                tube_sha256(tube), spec_sha256(agent_spec(fleet.spec, i))):  # fmt: skip
            return f"its certificate of agent {name} is another tube's"
    return None
