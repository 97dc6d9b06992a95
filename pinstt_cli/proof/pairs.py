"""The pairs' rows of a multi-agent certificate: one separation row per pair of agents, the
weakest pair and a pair's counterexample, read from a
:class:`~.separation.SeparationProof` (which proves them) and from and to JSON.

A pair's row (kind ``separation``) names its two agents and holds a proved lower bound of its
margin ||c_i - c_j|| - r_i - r_j - separation over [0, t_c]. A task with one agent has no pair:
every list here is then empty. The certificate that holds these rows is
:class:`~.certificate.FleetCertificate`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from .certificate_fields import _Bad, _num_in, _num_out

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


def pair_names(names: Sequence[str]) -> list[tuple[str, str]]:
    """Every pair of agents (i < j, in np.triu_indices order) by name; none for one agent."""
    return [(names[i], names[j]) for i in range(len(names)) for j in range(i + 1, len(names))]


def pair_rows(sep: Any, names: Sequence[str]) -> tuple[SeparationResult, ...]:
    """The rows of a :class:`~.separation.SeparationProof`'s pairs, named by ``names``."""
    return tuple(
        SeparationResult((names[p.i], names[p.j]), p.min_margin, p.worst_time, p.status,
                         p.sampled_margin)
        for p in sep.pairs
    )  # fmt: skip


def pair_counterexample(sep: Any, names: Sequence[str]) -> FleetCounterexample | None:
    """The separation proof's counterexample (two agents, a time, a margin < 0), or None."""
    if sep.counterexample is None:
        return None
    i, j, t, m = sep.counterexample
    return FleetCounterexample(t, f"separation {names[i]} {names[j]}", m, (names[i], names[j]))


def weakest_pair(rows: Sequence[SeparationResult]) -> SeparationResult | None:
    """The pair with the smallest proved margin (then sampled margin); None without pairs."""
    return min(rows, key=lambda c: (c.min_margin, c.sampled_margin), default=None)
