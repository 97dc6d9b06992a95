"""Helpers shared by the verify tests: specs and tubes built directly from numpy weights."""

from __future__ import annotations

from typing import Any

import numpy as np

from pinstt_cli.spec import Spec, spec_from_dict
from pinstt_cli.tube import Tube


def make_spec(
    *,
    horizon: float = 10.0,
    box: tuple[list[float], list[float]] | None = ([-1.0, -3.0], [11.0, 3.0]),
    ball_ws: tuple[list[float], float] | None = None,
    start: tuple[list[float], float] = ([0.0, 0.0], 0.2),
    target: tuple[list[float], float] = ([10.0, 0.0], 0.2),
    min_radius: float = 0.1,
    obstacles: list[dict[str, Any]] | None = None,
    hidden: tuple[int, ...] = (8,),
    activation: str = "tanh",
    boundary: str = "exact",
    collocation: int | str = "auto",
) -> Spec:
    ws = {"ball": {"center": ball_ws[0], "radius": ball_ws[1]}} if ball_ws else None
    if ws is None:
        ws = {"box": {"lower": list(box[0]), "upper": list(box[1])}}
    data = {
        "version": 1,
        "name": "test",
        "task": {
            "horizon": horizon,
            "workspace": ws,
            "start": {"center": list(start[0]), "radius": start[1]},
            "target": {"center": list(target[0]), "radius": target[1]},
            "min_radius": min_radius,
            "obstacles": obstacles or [],
        },
        "tube": {
            "hidden": list(hidden),
            "activation": activation,
            "boundary": boundary,
            "collocation_points": collocation,
        },
        "system": {"plant": "single_integrator"},
    }
    return spec_from_dict(data)


def shapes(spec: Spec) -> list[tuple[int, int]]:
    sizes = [1, *spec.tube.hidden, spec.dim + 1]
    return [(sizes[i + 1], sizes[i]) for i in range(len(sizes) - 1)]


def random_tube(
    spec: Spec, rng: np.random.Generator, scale: float = 1.0, out_scale: float = 1.0,
    metadata: dict[str, Any] | None = None,
) -> Tube:  # fmt: skip
    ws, bs = [], []
    sh = shapes(spec)
    for i, (o, k) in enumerate(sh):
        w = rng.normal(0.0, scale * 2.0 / np.sqrt(k), size=(o, k))
        b = rng.normal(0.0, 0.5 * scale, size=o)
        if i == len(sh) - 1:
            w, b = w * out_scale, b * out_scale
        ws.append(w)
        bs.append(b)
    return Tube(spec, tuple(ws), tuple(bs), spec.tube.activation, metadata or {})


def straight_tube(spec: Spec, metadata: dict[str, Any] | None = None) -> Tube:
    """All-zero last layer: c and r interpolate linearly from S to T."""
    rng = np.random.default_rng(0)
    ws, bs = [], []
    sh = shapes(spec)
    for i, (o, k) in enumerate(sh):
        last = i == len(sh) - 1
        ws.append(np.zeros((o, k)) if last else rng.normal(size=(o, k)))
        bs.append(np.zeros(o) if last else rng.normal(size=o))
    return Tube(spec, tuple(ws), tuple(bs), spec.tube.activation, metadata or {})


def forged_certified(data: dict[str, Any]) -> dict[str, Any]:
    """A violated certificate's JSON data edited into a "certified" one that agrees with
    itself and carries its own payload hash: what a forger writes (the file alone cannot
    tell; only the proof run again catches it)."""
    from pinstt_cli.proof.certificate import payload_sha256

    rows = [{**c, "status": "proved", "min_margin": abs(c["min_margin"] or 1.0)}
            for c in data["constraints"]]  # fmt: skip
    speeds = [{**v, "status": "proved"} for v in data["speed_limits"]]
    forged = {**data, "status": "certified", "counterexample": None, "constraints": rows,
              "unproved_pieces": [], "reason": None, "speed_limits": speeds}  # fmt: skip
    forged.pop("payload_sha256")
    forged["payload_sha256"] = payload_sha256(forged)
    return forged
