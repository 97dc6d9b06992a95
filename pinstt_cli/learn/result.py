"""What training returns: :class:`TrainResult` (also the checkpoint's training record) and the
:class:`TrainProgress` its callback receives."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from .._version import __version__
from ..tube import Tube


@dataclass(frozen=True)
class TrainProgress:
    """What the progress callback receives."""

    epoch: int  # epochs run so far (all rounds)
    budget: int  # epoch budget
    loss: float  # weighted total loss
    violated: dict[str, int]  # violated collocation points per constraint
    round: int  # refinement round (0 = first training)
    phase: str  # "adam" | "lbfgs" | "verify" | "done"


@dataclass(frozen=True)
class TrainResult:
    """The outcome of :func:`train`. ``tube.metadata["training"]`` holds ``to_dict()``."""

    tube: Tube
    # every constraint met with the margin at every collocation point (at t = 0 and t_c the
    # constraint itself; next to an end ball or a fleet pair's end nearer a constraint than the
    # margin, its own margin + END_CAP_RATE (0.5 m/s) times the time from that end: docs/train.md)
    converged: bool
    epochs: int  # optimizer steps run, all rounds together
    wall_time_s: float  # the whole train() call (verifier included)
    optimization_time_s: float  # optimizer steps only
    final_loss: float
    final_terms: dict[str, float]
    violated_points: dict[str, int]
    history: dict[str, list[float]] = field(default_factory=dict)  # epoch, loss (downsampled)
    refinement_rounds: int = 0
    verified: str | None = None  # last verifier status, None when no verifier ran
    collocation_points: int = 0  # base grid M
    extra_points: int = 0  # points added by refinement
    spacing: float = 0.0  # h of the base grid, seconds
    collocation_times: tuple[float, ...] = ()  # every point trained on (base and extra), sorted
    seed: int = 0
    device: str = "cpu"
    dtype: str = "float64"
    learning_rate: float = 0.0
    pinstt_version: str = __version__
    attempts: tuple[dict[str, Any], ...] = ()  # every (re)start: config, epochs, loss, outcome
    hidden: tuple[int, ...] = ()  # the architecture trained (after escalation)
    activation: str = ""
    route: dict[str, Any] = field(default_factory=dict)  # planning: search, candidate, proof
    planning_time_s: float = 0.0  # deadline test, straight-line check, route search, proof
    route_search_time_s: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        """Plain data (no tube): what the checkpoint stores as training statistics."""
        return {
            "converged": self.converged,
            "epochs": self.epochs,
            "wall_time_s": self.wall_time_s,
            "optimization_time_s": self.optimization_time_s,
            "final_loss": self.final_loss,
            "final_terms": dict(self.final_terms),
            "violated_points": dict(self.violated_points),
            "history": {k: list(v) for k, v in self.history.items()},
            "refinement_rounds": self.refinement_rounds,
            "verified": self.verified,
            "collocation_points": self.collocation_points,
            "collocation_extra_points": self.extra_points,
            "collocation_spacing": self.spacing,
            "collocation_times": list(self.collocation_times),
            "seed": self.seed,
            "device": self.device,
            "dtype": self.dtype,
            "learning_rate": self.learning_rate,
            "pinstt_version": self.pinstt_version,
            "attempts": [dict(a) for a in self.attempts],
            "hidden": list(self.hidden),
            "activation": self.activation,
            "route": dict(self.route),
            "planning_time_s": self.planning_time_s,
            "route_search_time_s": self.route_search_time_s,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any], tube: Tube) -> TrainResult:
        return cls(
            tube=tube,
            converged=bool(data["converged"]),
            epochs=int(data["epochs"]),
            wall_time_s=float(data["wall_time_s"]),
            optimization_time_s=float(data["optimization_time_s"]),
            final_loss=float(data["final_loss"]),
            final_terms={k: float(v) for k, v in data["final_terms"].items()},
            violated_points={k: int(v) for k, v in data["violated_points"].items()},
            history={k: [float(x) for x in v] for k, v in data.get("history", {}).items()},
            refinement_rounds=int(data.get("refinement_rounds", 0)),
            verified=data.get("verified"),
            collocation_points=int(data.get("collocation_points", 0)),
            extra_points=int(data.get("collocation_extra_points", 0)),
            spacing=float(data.get("collocation_spacing", 0.0)),
            collocation_times=tuple(float(x) for x in data.get("collocation_times", ())),
            seed=int(data.get("seed", 0)),
            device=str(data.get("device", "cpu")),
            dtype=str(data.get("dtype", "float64")),
            learning_rate=float(data.get("learning_rate", 0.0)),
            pinstt_version=str(data.get("pinstt_version", "")),
            attempts=tuple(dict(a) for a in data.get("attempts", ())),
            hidden=tuple(int(h) for h in data.get("hidden", ())),
            activation=str(data.get("activation", "")),
            route=dict(data.get("route", {}) or {}),
            planning_time_s=float(data.get("planning_time_s", 0.0)),
            route_search_time_s=float(data.get("route_search_time_s", 0.0)),
        )
