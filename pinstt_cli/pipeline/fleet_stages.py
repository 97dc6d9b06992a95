"""The verify and simulate stages of ``pinstt run`` for a fleet (``task.agents``): what they
record in run.json and log (the stage runner, :mod:`.stages`, calls them)."""

from __future__ import annotations

from pathlib import Path
from typing import Any


def fleet_verify_summary(cert: Any) -> tuple[dict[str, Any], str]:
    """A fleet certificate's run.json summary and the stage's one-line message."""
    w = cert.weakest_pair
    summary = {
        "status": cert.status,
        "agents": list(cert.agents),
        "agent_statuses": [c.status for c in cert.agent_certificates],
        "min_margin": cert.min_margin,
        "weakest_pair": None if w is None else list(w.agents),
        "weakest_pair_margin": None if w is None else w.min_margin,
        "elapsed_s": cert.elapsed_s,
    }
    n = len(cert.agents)
    if cert.certified:
        msg = f"certified: {n} agents" + (
            f" (weakest pair {' / '.join(w.agents)}: {w.min_margin:.4g} m)" if w else ""
        )
    elif cert.counterexample is not None:
        ce = cert.counterexample
        msg = (
            f"{cert.status}: {ce.constraint} ({', '.join(ce.agents)}) at t = {ce.time:.6g} s,"
            f" margin {ce.margin:.3g}"
        )
    else:
        msg = f"{cert.status} ({cert.reason or 'unproved pieces left'})"
    return summary, msg


def simulate_fleet_stage(
    spec: Any, fleet: Any, cert: Any, status: str | None, path: Path, progress: Any, log: Any
) -> tuple[Any, dict[str, Any], str]:
    """Simulate the fleet, write its log at 50 Hz; -> (FleetRollouts, summary, message)."""
    from ..outputs.mcap_log import DEFAULT_LOG_RATE, write_rollouts
    from ..sim.limits import certificate_speeds, speed_check
    from ..sim.simulation import simulate
    from ..spec import agent_specs

    warned = None
    certs = getattr(cert, "agent_certificates", None) or [None] * len(fleet.tubes)
    for name, sub, c in zip(fleet.agents, agent_specs(spec), certs, strict=True):
        check = speed_check(sub, *certificate_speeds(c))
        if check is not None and check.level != "ok":
            log(f"simulate: {check.level}: agent {name}: {check.message}")
            warned = warned or f"agent {name}: {check.message}"
    fr = simulate(fleet, spec, progress=progress)
    write_rollouts(
        path,
        fr,
        fleet,
        spec=spec,
        certificate_status=status,
        speed_check=warned,
        log_rate=DEFAULT_LOG_RATE,
    )
    s = fr.summary()
    msg = (
        f"{s['satisfied']}/{s['rollouts']} rollouts satisfy the fleet task; closest robots "
        f"{s['min_distance']:.4g} m apart"
    )
    if s.get("failures"):
        msg += f" (rollout {s['failures'][0]['rollout']}: {s['failures'][0]['reason']})"
    summary = {k: v for k, v in s.items() if k != "failures"}
    if warned:
        summary["speed_check"] = warned
    return fr, summary, msg
