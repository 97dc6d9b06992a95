"""pinstt: learn, certify and follow spatiotemporal tubes for temporal reach-avoid-stay tasks.

Public API (imported lazily, so ``import pinstt_cli`` does not load torch)::

    spec = load_spec("specs/omnibot-dynamic.yaml")
    result = train(spec)              # -> TrainResult with .tube
    tube = load_tube("tube.pt")       # -> Tube with evaluate(t), derivative(t), spec
    cert = verify(tube)               # -> Certificate naming tube_sha256(tube) and its spec
    certificate_mismatch(cert, tube)  # -> None: the certificate vouches for this tube
    rollouts = simulate(tube, spec)   # -> Rollouts (a FleetTube: FleetRollouts)
    record = run_pipeline("specs/omnibot-dynamic.yaml")  # -> RunRecord (runs/<name>/...)
    res = replan(tube, spec, t0, world)  # -> ReplanResult: a proved continuation from t0
"""

from __future__ import annotations

import importlib
from typing import Any

from ._version import __version__
from .errors import ArtifactError, InputError, PinsttError, SpecError

__all__ = [
    "__version__",
    "ArtifactError",
    "InputError",
    "PinsttError",
    "Spec",
    "SpecError",
    "load_spec",
    "Tube",
    "load_tube",
    "save_tube",
    "train",
    "TrainResult",
    "verify",
    "Certificate",
    "load_certificate",
    "certificate_mismatch",
    "tube_sha256",
    "simulate",
    "Rollouts",
    "simulate_fleet",
    "FleetRollouts",
    "build_report",
    "generate_report",
    "run_pipeline",
    "RunRecord",
    "replan",
    "ReplanResult",
    "world_at",
]

# name -> module that defines it; loaded on first access (PEP 562)
_LAZY = {
    # the spec too (pydantic's models, numpy: 0.3 s), so that `pinstt report` forks its
    # drawer before any of it is imported (cli.early)
    "Spec": "spec",
    "load_spec": "spec",
    "Tube": "tube",
    "load_tube": "learn.checkpoint",
    "save_tube": "learn.checkpoint",
    "train": "learn.training",
    "TrainResult": "learn.training",
    "verify": "proof.verification",
    "Certificate": "proof.certificate",
    "load_certificate": "proof.certificate",
    "certificate_mismatch": "proof.certificate",
    "tube_sha256": "tube",
    "simulate": "sim.simulation",
    "Rollouts": "sim.simulation",
    "simulate_fleet": "sim.simulation",  # the same function as simulate (kept for old code)
    "FleetRollouts": "sim.simulation",
    "build_report": "outputs.report",
    "generate_report": "pipeline",
    "run_pipeline": "pipeline",
    "RunRecord": "pipeline",
    "replan": "replanning",
    "ReplanResult": "replanning",
    "world_at": "replanning",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module 'pinstt_cli' has no attribute '{name}'")
