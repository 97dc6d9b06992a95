"""Small specs and tubes shared by the train-stage tests (fast: tiny networks, few points)."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from pinstt_cli.spec import Spec, spec_from_dict
from pinstt_cli.tube import Tube, layer_shapes

TINY: dict[str, Any] = {
    "version": 1,
    "name": "tiny",
    "task": {
        "horizon": 2.0,
        "workspace": {"box": {"lower": [0.0, 0.0], "upper": [4.0, 4.0]}},
        "start": {"center": [0.5, 0.5], "radius": 0.3},
        "target": {"center": [3.5, 3.5], "radius": 0.3},
        "min_radius": 0.1,
        "obstacles": [
            {"name": "rock", "ball": {"center": [2.0, 2.0], "radius": 0.4}},
            {
                "name": "crate",
                "box": {"lower": [1.0, 2.6], "upper": [1.4, 3.0]},
                "motion": {"linear": {"velocity": [0.1, 0.0]}},
            },
        ],
    },
    "tube": {"hidden": [8], "collocation_points": 33, "epochs": 400},
    "system": {"plant": "single_integrator"},
}


def tiny_dict(**tube: Any) -> dict[str, Any]:
    """The tiny spec as data, with ``tube`` fields overridden."""
    data = copy.deepcopy(TINY)
    data["tube"].update(tube)
    return data


def tiny_spec(**tube: Any) -> Spec:
    return spec_from_dict(tiny_dict(**tube))


def write_tiny(path: Path, **tube: Any) -> Path:
    path.write_text(yaml.safe_dump(tiny_dict(**tube), sort_keys=False), encoding="utf-8")
    return path


def random_tube(spec: Spec, seed: int = 0, scale: float = 1.0) -> Tube:
    """A tube with random float64 weights of the spec's architecture (no training)."""
    rng = np.random.default_rng(seed)
    ws, bs = [], []
    for out, inp in layer_shapes(spec):
        ws.append(rng.normal(0.0, scale, (out, inp)))
        bs.append(rng.normal(0.0, scale, out))
    return Tube(spec, tuple(ws), tuple(bs), spec.tube.activation, {})


# 11.31 m between the centres in t_c = 1 s at L_c = 2 m/s: the deadline test proves it
# infeasible; t_c >= 5.65 s would pass (tests/test_diagnosis.py, tests/test_readable_output.py)
DEADLINE = """\
version: 1
name: deadline
task:
  horizon: 1.0
  workspace: {box: {lower: [0, 0], upper: [10, 10]}}
  start: {center: [1, 1], radius: 0.5}
  target: {center: [9, 9], radius: 0.5}
  min_radius: 0.2
tube:
  lipschitz: {center: 2.0}
system: {plant: single_integrator}
"""


def proof_inputs(tube: Any) -> tuple[str, tuple[tuple[float, ...], ...]]:
    """What ``verify`` reads of a tube or fleet: the function (its sha256 covers the spec, the
    base curve and every weight) and each agent's collocation times (the Lipschitz route's
    epsilon, proof/lipschitz.collocation_times), the only metadata a proof reads."""
    tubes = getattr(tube, "tubes", (tube,))
    times = tuple(tuple(t.metadata["training"]["collocation_times"]) for t in tubes)
    return tube.sha256, times


def train_and_prove(spec: Spec, **kw: Any) -> tuple[Any, Any]:
    """``train(spec, **kw)`` and the certificate of the tube it returns: the verifier in the
    training loop (``verify``, the default) is recorded, and its last call read what verify
    reads of the tube returned (:func:`proof_inputs`), so its certificate is what
    ``verify(tube)`` gives again (verify is deterministic; the same JSON, checked on the
    crossing fleet of tests/test_fleet.py): one proof instead of two."""
    from pinstt_cli.learn.training import train
    from pinstt_cli.proof.verification import verify

    seen: list[tuple[Any, Any]] = []

    def verifier(tube: Any) -> Any:
        cert = verify(tube)
        seen.append((proof_inputs(tube), cert))
        return cert

    result = train(spec, verifier=verifier, **kw)
    assert seen and seen[-1][0] == proof_inputs(result.tube), "the last proof was of another tube"
    return result, seen[-1][1]
