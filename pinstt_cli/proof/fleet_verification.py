"""``verify_fleet(fleet)``: every agent's T-RAS constraints and every pair's separation, proved
over the whole horizon; a :class:`~.fleet_certificate.FleetCertificate`.

Each agent's tube is verified as one robot's (:func:`~.verification.verify`, for its agent
spec); the pairs by :func:`~.separation.prove_separation`. Budgets are counted in work: each
agent's proof has ``max_pieces`` pieces, the pairs their own budget of (piece, pair) bounds.
An optional time budget is shared: the agents' proofs first, the pairs with what is left (at
least a tenth of it).
"""

from __future__ import annotations

import time
from typing import Any

from .._version import __version__
from ..errors import ArtifactError
from ..spec import agent_spec, spec_sha256
from .fleet_certificate import FleetCertificate, FleetCounterexample, SeparationResult
from .separation import prove_separation
from .verification import DEFAULT_MAX_DEPTH, DEFAULT_MAX_PIECES, DEFAULT_TIME_BUDGET, verify


def verify_fleet(
    fleet: Any,
    *,
    max_depth: int = DEFAULT_MAX_DEPTH,
    time_budget: float | None = DEFAULT_TIME_BUDGET,
    max_pieces: int | None = DEFAULT_MAX_PIECES,
) -> FleetCertificate:
    """Prove (or refute) a :class:`~pinstt_cli.tube.FleetTube`; see the module docstring."""
    start = time.perf_counter()
    names = fleet.agents
    _check_agents(fleet)

    def left(floor: float) -> float | None:
        """What is left of the shared budget, at least ``floor`` of it."""
        if time_budget is None:
            return None
        return max(time_budget - (time.perf_counter() - start), floor * time_budget)

    certs = [verify(tube, max_depth=max_depth, time_budget=left(0.05), max_pieces=max_pieces)
             for tube in fleet.tubes]  # fmt: skip
    sep = prove_separation(list(fleet.tubes), fleet.spec.task.separation_m,
                           max_depth=max_depth, time_budget=left(0.1))  # fmt: skip
    pairs = tuple(
        SeparationResult((names[p.i], names[p.j]), p.min_margin, p.worst_time, p.status,
                         p.sampled_margin)
        for p in sep.pairs
    )  # fmt: skip
    cex = None
    if sep.counterexample is not None:
        i, j, t, m = sep.counterexample
        cex = FleetCounterexample(t, f"separation {names[i]} {names[j]}", m, (names[i], names[j]))
    else:
        for name, c in zip(names, certs, strict=True):
            if c.counterexample is not None:
                x = c.counterexample
                cex = FleetCounterexample(x.time, x.constraint, x.margin, (name,), x.obstacle)
                break
    statuses = [c.status for c in certs] + [sep.status]
    if "violated" in statuses:
        status = "violated"
    elif all(s == "certified" for s in statuses):
        status = "certified"
    else:
        status = "inconclusive"
    reason = None
    if status == "inconclusive":
        why = [f"{n}: {c.reason}" for n, c in zip(names, certs, strict=True)
               if c.status == "inconclusive"]  # fmt: skip
        if sep.status == "inconclusive":
            why.append(f"separation: {sep.reason}")
        reason = "; ".join(why) or None
    return FleetCertificate(
        status=status, spec_sha256=spec_sha256(fleet.spec), tube_sha256=fleet.sha256,
        pinstt_version=__version__, horizon=float(fleet.horizon), agents=tuple(names),
        agent_certificates=tuple(certs), constraints=pairs, counterexample=cex,
        unproved_pieces=list(sep.unproved_pieces), elapsed_s=time.perf_counter() - start,
        separation=sep, spec_name=fleet.spec.name, reason=reason,
        settings={"max_depth": max_depth, "time_budget": time_budget, "max_pieces": max_pieces},
    )  # fmt: skip


def _check_agents(fleet: Any) -> None:
    """Each agent's tube must be for that agent's spec: :func:`verify` proves a tube against
    the spec it carries, so a tube of another fleet's (or another agent's) spec would be
    certified for constraints that are not this fleet's."""
    names = fleet.agents
    if len(fleet.tubes) != len(names):
        raise ArtifactError(f"fleet: {len(fleet.tubes)} tubes for {len(names)} agents")
    for i, (name, tube) in enumerate(zip(names, fleet.tubes, strict=True)):
        if spec_sha256(tube.spec) != spec_sha256(agent_spec(fleet.spec, i)):
            raise ArtifactError(f"fleet: the tube of agent {name} was made for another spec "
                                f"({tube.spec.name or 'unnamed'}), not this agent's")  # fmt: skip
