"""What every export says about where it comes from: the spec and tube hashes, and the
certificate's status as the proof gives it now.

:func:`certificate_for_export` finds the certificate as ``pinstt simulate`` does (the one
given with --certificate, else ``certificate.json`` next to TUBE), checks that it names this
tube and spec (:func:`~pinstt_cli.proof.certificate.certificate_mismatch`) and proves its
claim again (:func:`~pinstt_cli.proof.recheck.recheck`): the status written into an export
is that proof's, never the file's. A given certificate that is another tube's, or whose claim
does not reproduce, is bad input (exit 2); the one found next to TUBE only warns, and the
status says why it does not count ("for-another-tube", "not-reproduced", "unreadable").

:class:`Provenance` holds the result with the numbers a robot's integrator needs: the
weakest proved margin, the proved speeds of the tube (sup ||dc/dt||, sup |dr/dt|), per agent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .._version import __version__
from ..errors import EXIT_TASK_FAILED, PinsttError
from ..proof.recheck import Found, find_certificate, prove_found
from ..spec import agent_spec, spec_sha256
from ..tube import tube_sha256

ABSENT = "absent"


class UncertifiedError(PinsttError):
    """The tube is not certified and --allow-uncertified was not given (exit 1: an honest
    refusal, not bad input)."""

    exit_code = EXIT_TASK_FAILED


@dataclass(frozen=True)
class AgentInfo:
    """One agent's part: its name (None for one robot), tube hash and proved numbers."""

    name: str | None
    spec_sha256: str
    tube_sha256: str
    min_margin: float | None  # m, the agent's own weakest proved margin; None: no proof
    center_speed: float | None  # proved sup ||dc/dt|| (m/s)
    radius_speed: float | None  # proved sup |dr/dt| (m/s)
    weakest: str | None = None  # the constraint with the smallest proved margin
    constraints: tuple[tuple[str, str, float], ...] = ()  # (name, kind, proved margin in m)


@dataclass(frozen=True)
class Provenance:
    """The header of an export (every format writes it, in its own syntax)."""

    spec_name: str | None
    spec_sha256: str
    tube_sha256: str  # a fleet's: fleet_sha256
    status: str  # the proof's: certified | violated | inconclusive; or absent | ...
    allow_uncertified: bool
    agents: tuple[AgentInfo, ...]
    min_margin: float | None  # the whole certificate's (pairs included); None: no proof
    pair_margins: dict[tuple[str, str], float] = field(default_factory=dict)
    pinstt_version: str = __version__
    fleet: bool = False
    part_of: str | None = None  # an agent's export: the fleet's fleet_sha256

    @property
    def certified(self) -> bool:
        return self.status == "certified"

    def weakest(self) -> tuple[float, str] | None:
        """The smallest proved margin of a constraint other than the start and target
        inclusions (and of the pairs), with its name; None without a certificate."""
        if self.min_margin is None:
            return None
        rows = [
            (m, f"{'agent ' + str(a.name) + ': ' if a.name else ''}{name}")
            for a in self.agents
            for name, kind, m in a.constraints
            if kind not in ("start", "target")
        ]
        rows += [(m, f"pair {i} / {j}") for (i, j), m in self.pair_margins.items()]
        return min(rows, key=lambda r: r[0]) if rows else (self.min_margin, "all constraints")

    def warning(self) -> str | None:
        """The line an uncertified export carries in its header, None when certified."""
        if self.certified:
            return None
        return (
            f"NOT CERTIFIED (certificate: {self.status}); exported with "
            "--allow-uncertified: nothing about this tube is proved"
        )

    def lines(self) -> list[str]:
        """The header as plain "key: value" lines (comments of the C, CSV formats)."""
        out = [
            f"pinstt {self.pinstt_version} export of spec {self.spec_name or '(unnamed)'}",
            f"spec_sha256: {self.spec_sha256}",
            f"{'fleet' if self.fleet else 'tube'}_sha256: {self.tube_sha256}",
            *(
                [f"agent of the fleet {self.part_of} (the certificate is the fleet's)"]
                if self.part_of
                else []
            ),
            f"certificate_status: {self.status} (proved again at export)"
            if self.status in ("certified", "violated", "inconclusive")
            else f"certificate_status: {self.status}",
        ]
        weakest = self.weakest()
        if weakest is not None:
            out.append(
                f"weakest proved margin: {_num(weakest[0])} m ({weakest[1]}; the start and "
                "target inclusions aside: the exact ansatz meets S and T with margin 0)"
            )
        for a in self.agents:
            who = f"agent {a.name}: " if self.fleet else ""
            if self.fleet:
                out.append(f"{who}tube_sha256: {a.tube_sha256}")
            if a.center_speed is not None:
                out.append(
                    f"{who}proved max ||dc/dt||: {_num(a.center_speed)} m/s, max |dr/dt|: "
                    f"{_num(a.radius_speed)} m/s"
                )
        warn = self.warning()
        if warn:
            out.append(f"WARNING: {warn}")
        return out

    def to_dict(self) -> dict[str, Any]:
        return {
            "pinstt_version": self.pinstt_version,
            "spec_name": self.spec_name,
            "spec_sha256": self.spec_sha256,
            ("fleet_sha256" if self.fleet else "tube_sha256"): self.tube_sha256,
            "certificate_status": self.status,
            "certified": self.certified,
            "allow_uncertified": self.allow_uncertified,
            "min_margin_m": _finite(self.min_margin),  # the certificate's, start and target too
            "weakest_margin_m": None if self.weakest() is None else _finite(self.weakest()[0]),
            "weakest_constraint": None if self.weakest() is None else self.weakest()[1],
            "warning": self.warning(),
            **({"fleet_sha256_of_agent": self.part_of} if self.part_of else {}),
        }

    def agent(self, index: int) -> Provenance:
        """The provenance of agent ``index`` alone (an export of one agent of a fleet): its
        own tube and spec hashes, the fleet's status (the pairs are part of the proof)."""
        a = self.agents[index]
        return Provenance(
            spec_name=self.spec_name if a.name is None else f"{self.spec_name}/{a.name}",
            spec_sha256=a.spec_sha256,
            tube_sha256=a.tube_sha256,
            status=self.status,
            allow_uncertified=self.allow_uncertified,
            agents=(
                AgentInfo(
                    None,
                    a.spec_sha256,
                    a.tube_sha256,
                    a.min_margin,
                    a.center_speed,
                    a.radius_speed,
                    a.weakest,
                    a.constraints,
                ),
            ),
            min_margin=a.min_margin,
            pinstt_version=self.pinstt_version,
            part_of=self.tube_sha256,
        )


def _weakest(cert: Any) -> str | None:
    rows = list(getattr(cert, "constraints", None) or [])
    return None if not rows else str(min(rows, key=lambda c: c.min_margin).name)


def _num(v: float | None) -> str:
    return "-" if v is None else f"{v:.6g}"


def _finite(v: float | None) -> float | None:
    return None if v is None or not math.isfinite(v) else float(v)


def certificate_for_export(tube: Any, tube_path: Path, cert_path: Path | None) -> Found:
    """The tube's certificate, checked and proved again, as ``pinstt simulate`` finds it
    (:func:`~pinstt_cli.proof.recheck.find_certificate`, :func:`~.recheck.prove_found`)."""
    return prove_found(find_certificate(tube, tube_path, cert_path), tube)


def provenance(tube: Any, found: Found, allow_uncertified: bool) -> Provenance:
    """The provenance of an export of ``tube`` with the certificate ``found``."""
    from ..sim.limits import certificate_speeds

    cert = found.certificate
    subs = list(cert.per_agent) if cert is not None else []
    names = tube.spec.task.agent_names or (None,)  # one robot's agent has no name
    agents = []
    for i, sub_tube in enumerate(tube.agent_tubes):
        sub = subs[i] if i < len(subs) else None
        speeds = certificate_speeds(sub) if sub is not None else (None, None)
        agents.append(
            AgentInfo(
                names[i],
                spec_sha256(agent_spec(tube.spec, i)),
                tube_sha256(sub_tube),
                None if sub is None else float(sub.min_margin),
                speeds[0],
                speeds[1],
                _weakest(sub),
                tuple(
                    (str(c.name), str(c.kind), float(c.min_margin))
                    for c in getattr(sub, "constraints", None) or ()
                ),
            )
        )
    pairs = {tuple(p.agents): float(p.min_margin) for p in (cert.pairs if cert else ())}
    return Provenance(
        spec_name=tube.spec.name,
        spec_sha256=spec_sha256(tube.spec),
        tube_sha256=tube.sha256,
        status=found.status,
        allow_uncertified=allow_uncertified,
        agents=tuple(agents),
        min_margin=None if cert is None else float(cert.min_margin),
        pair_margins=pairs,
        fleet=tube.spec.task.agent_count > 1,  # how the header names the tube: a fleet's hash
    )


def refuse_uncertified(prov: Provenance, tube_path: Path) -> None:
    """UncertifiedError (exit 1) unless the tube is certified or --allow-uncertified."""
    if prov.certified or prov.allow_uncertified:
        return
    hint = {
        ABSENT: f"no certificate.json next to it; prove it first: pinstt verify {tube_path}",
        "violated": "the proof found a violation",
        "inconclusive": "the proof did not cover all of [0, t_c]",
    }.get(prov.status, f"verify it: pinstt verify {tube_path}")
    raise UncertifiedError(
        f"{tube_path}: the tube is not certified (certificate: {prov.status}; {hint}); "
        "pinstt exports certified tubes only, unless --allow-uncertified is given"
    )
