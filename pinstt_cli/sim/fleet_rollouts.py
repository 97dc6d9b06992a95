"""The result of simulating a fleet: :class:`FleetRollouts` (one :class:`Rollouts` per agent and
the robots' pairwise separation) and its chunked accumulation (numpy only).

Rollout k of the fleet is every agent's rollout k, simulated together. The separation metric is
the real robots' distance: for every rollout and every pair (i, j), the minimum over every
simulation step of ||y_i - y_j|| (y the output position; robots are points), folded in chunk by
chunk of steps (:class:`SeparationAccumulator`), so memory stays bounded whatever the horizon.
A step counts for a pair while both robots' rollouts are still running (a stopped rollout has
no samples after it stopped).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .rollout_metrics import Rollouts, _from_json, _jsonable, _scalar

FLEET_SCHEMA_VERSION = 1  # the fleet part of a log's summary (pinstt.Summary "fleet")


def pair_indices(count: int) -> np.ndarray:
    """The pairs (i, j), i < j, of ``count`` agents in row-major order: (P, 2) int."""
    i, j = np.triu_indices(count, k=1)
    return np.stack([i, j], axis=1).astype(np.int64)


class SeparationAccumulator:
    """Per rollout and pair: the least distance, when it happened, and the first step at which
    the robots were not more than ``separation`` apart."""

    def __init__(self, agents: int, k: int, separation: float) -> None:
        self.pairs = pair_indices(agents)
        p = self.pairs.shape[0]
        self.separation = float(separation)
        self.min_distance = np.full((k, p), np.inf)
        self.min_step = np.zeros((k, p), dtype=np.int64)
        self.first_close = np.full((k, p), -1, dtype=np.int64)

    def fold(self, a: int, ys: list[np.ndarray], stops: list[np.ndarray]) -> None:
        """Samples a..a+m-1 of every agent: ``ys`` A arrays (m, K, n), ``stops`` A arrays (K,)
        (the last valid sample of each rollout)."""
        m = ys[0].shape[0]
        idx = np.arange(a, a + m)
        valid = np.stack([idx[:, None] <= s[None, :] for s in stops])  # (A, m, K)
        y = np.stack(ys)  # (A, m, K, n)
        col = 0
        for i in range(y.shape[0] - 1):
            d = np.sqrt(((y[i + 1 :] - y[i]) ** 2).sum(axis=-1))  # (A-i-1, m, K)
            ok = valid[i + 1 :] & valid[i]
            d = np.where(ok, d, np.inf)
            cols = slice(col, col + d.shape[0])
            col += d.shape[0]
            best = d.min(axis=1).T  # (K, A-i-1)
            when = a + d.argmin(axis=1).T
            closer = best < self.min_distance[:, cols]
            self.min_distance[:, cols] = np.where(closer, best, self.min_distance[:, cols])
            self.min_step[:, cols] = np.where(closer, when, self.min_step[:, cols])
            close = d <= self.separation
            hit = close.any(axis=1).T & (self.first_close[:, cols] < 0)
            self.first_close[:, cols] = np.where(
                hit, a + close.argmax(axis=1).T, self.first_close[:, cols]
            )


@dataclass(frozen=True)
class FleetRollouts:
    """K closed-loop runs of a fleet: one :class:`Rollouts` per agent (``agent_rollouts``, in the
    agents' order, each simulated with its own seed ``agent_seeds[a]``) and the separation.

    Per rollout and pair (``pairs`` (P, 2), agent indices i < j): ``pair_min_distance`` (K, P)
    m, the least ||y_i - y_j|| over every step; ``pair_min_time`` (K, P) s, when;
    ``pair_first_close`` (K, P) s, the first time they were not more than ``separation_m``
    apart (inf: never). Derived per rollout: ``min_distance``, ``closest_pair``,
    ``separated`` (min_distance > separation_m: the robots stayed apart, and by the spec's
    separation), ``in_tubes`` (every robot stayed in its own tube, which implies separation by
    the proof) and ``satisfied`` (every agent satisfies its own task and ``separated``).
    """

    agents: tuple[str, ...]
    separation_m: float
    seed: int
    agent_seeds: tuple[int, ...]
    agent_rollouts: tuple[Rollouts, ...]
    pairs: np.ndarray
    pair_min_distance: np.ndarray
    pair_min_time: np.ndarray
    pair_first_close: np.ndarray
    metadata: dict[str, Any] = field(default_factory=dict)

    # the run's settings, the same for every agent
    def __getattr__(self, name: str) -> Any:
        if "agent_rollouts" in self.__dict__ and name in (
            "plant",
            "n",
            "order",
            "dt",
            "horizon",
            "steps",
            "record_every",
            "disturbance",
            "start_fraction",
            "input_limits",
            "rollout_ids",
            "t",
        ):
            return getattr(self.agent_rollouts[0], name)
        raise AttributeError(name)

    @property
    def count(self) -> int:
        return self.agent_rollouts[0].count

    @property
    def min_distance(self) -> np.ndarray:
        """(K,) the least distance between any two robots over the run (m)."""
        return self.pair_min_distance.min(axis=1)

    @property
    def closest_pair(self) -> np.ndarray:
        """(K,) the index into ``pairs`` of each rollout's closest pair."""
        return self.pair_min_distance.argmin(axis=1)

    @property
    def separated(self) -> np.ndarray:
        return self.min_distance > self.separation_m

    @property
    def in_tubes(self) -> np.ndarray:
        return np.all([r.in_tube for r in self.agent_rollouts], axis=0)

    @property
    def satisfied(self) -> np.ndarray:
        own = np.all([r.satisfied for r in self.agent_rollouts], axis=0)
        return own & self.separated

    @property
    def all_satisfied(self) -> bool:
        return bool(self.satisfied.all())

    def pair_names(self, p: int) -> list[str]:
        i, j = self.pairs[p]
        return [self.agents[int(i)], self.agents[int(j)]]

    def reason(self, k: int) -> str:
        """Rollout row k's first violation: an agent's own (prefixed by its name) or a pair
        that came within the separation; "" when it satisfies the fleet task."""
        events = []
        for name, r in zip(self.agents, self.agent_rollouts, strict=True):
            if not r.satisfied[k]:
                events.append((float(r.violation_time[k]), f"{name}: {r.reason[k]}"))
        close = np.flatnonzero(np.isfinite(self.pair_first_close[k]))
        for p in close:
            t = float(self.pair_first_close[k, p])
            a, b = self.pair_names(int(p))
            events.append(
                (
                    t,
                    f"{a} and {b} came within {self.separation_m:g} m at t={t:.4g}s"
                    f" (closest {self.pair_min_distance[k, p]:.4g} m)",
                )
            )
        return min(events)[1] if events else ""

    def metrics(self, k: int) -> dict[str, Any]:
        """Rollout row k's fleet metrics as JSON data (the agents' own: ``agent_rollouts``)."""
        p = int(self.closest_pair[k])
        return {
            "rollout": int(self.rollout_ids[k]),
            "satisfied": bool(self.satisfied[k]),
            "reason": self.reason(k),
            "min_distance": _scalar(self.min_distance[k]),
            "closest_agents": self.pair_names(p),
            "closest_time": _scalar(self.pair_min_time[k, p]),
            "separated": bool(self.separated[k]),
            "in_tubes": bool(self.in_tubes[k]),
            "agents_satisfied": [bool(r.satisfied[k]) for r in self.agent_rollouts],
        }

    def summary(self) -> dict[str, Any]:
        """Aggregates over all rollouts (JSON data), each agent's own summary under ``agents``."""
        k = self.count
        md = self.min_distance
        worst = int(np.argmin(md)) if k else 0
        p = int(self.closest_pair[worst]) if k else 0
        return {
            "rollouts": k,
            "satisfied": int(self.satisfied.sum()),
            "all_satisfied": self.all_satisfied,
            "agents": list(self.agents),
            "separation_m": self.separation_m,
            "min_distance": _scalar(md.min()) if k else None,
            "closest": {
                "rollout": int(self.rollout_ids[worst]),
                "agents": self.pair_names(p),
                "time": _scalar(self.pair_min_time[worst, p]),
            }
            if k
            else None,
            "separated_rollouts": int(self.separated.sum()),
            "in_tubes_rollouts": int(self.in_tubes.sum()),
            "worst_e1": max((_scalar(r.worst_e1.max()) or 0.0) for r in self.agent_rollouts),
            "min_clearance": _scalar(min(r.min_clearance.min() for r in self.agent_rollouts)),
            "saturated_rollouts": int(
                np.any([r.saturated for r in self.agent_rollouts], axis=0).sum()
            ),
            "per_agent": [
                {
                    "agent": a,
                    "satisfied": int(r.satisfied.sum()),
                    "rollouts": r.count,
                    "worst_e1": _scalar(r.worst_e1.max()),
                    "min_clearance": _scalar(r.min_clearance.min()),
                    "max_target_distance": _scalar(r.target_distance.max()),
                }
                for a, r in zip(self.agents, self.agent_rollouts, strict=True)
            ],
            "failures": [
                {"rollout": int(self.rollout_ids[i]), "reason": self.reason(i)}
                for i in np.flatnonzero(~self.satisfied)[:20]
            ],
        }

    def fleet_dict(self) -> dict[str, Any]:
        """The fleet's own fields as JSON data (a log's summary "fleet"; :meth:`from_parts`)."""
        return {
            "schema_version": FLEET_SCHEMA_VERSION,
            "agents": list(self.agents),
            "separation_m": self.separation_m,
            "seed": self.seed,
            "agent_seeds": list(self.agent_seeds),
            "pairs": self.pairs.tolist(),
            "pair_min_distance": _jsonable(self.pair_min_distance),
            "pair_min_time": _jsonable(self.pair_min_time),
            "pair_first_close": _jsonable(self.pair_first_close),
        }

    @classmethod
    def from_parts(
        cls,
        data: dict[str, Any],
        agent_rollouts: tuple[Rollouts, ...],
        metadata: dict[str, Any] | None = None,
    ) -> FleetRollouts:
        """The inverse of :meth:`fleet_dict`, with the agents' rollouts read separately."""
        if data.get("schema_version") != FLEET_SCHEMA_VERSION:
            raise ValueError(
                f"unknown fleet rollouts schema_version {data.get('schema_version')!r}"
            )
        k = agent_rollouts[0].count
        pairs = np.asarray(data["pairs"], dtype=np.int64).reshape(-1, 2)

        def arr(name: str) -> np.ndarray:
            return np.asarray(_from_json(data[name]), dtype=float).reshape(k, pairs.shape[0])

        return cls(
            agents=tuple(str(a) for a in data["agents"]),
            separation_m=float(data["separation_m"]),
            seed=int(data["seed"]),
            agent_seeds=tuple(int(s) for s in data["agent_seeds"]),
            agent_rollouts=tuple(agent_rollouts),
            pairs=pairs,
            pair_min_distance=arr("pair_min_distance"),
            pair_min_time=arr("pair_min_time"),
            pair_first_close=arr("pair_first_close"),
            metadata=dict(metadata or {}),
        )

    def distance_series(self) -> np.ndarray:
        """(K, T) the least distance between any two robots at each recorded sample (from the
        recorded trajectories; a stopped rollout holds its last state). The metrics above use
        every step; this is for plots."""
        ys = np.stack([r.output() for r in self.agent_rollouts])  # (A, K, T, n)
        out = np.full(ys.shape[1:3], np.inf)
        for i in range(ys.shape[0] - 1):
            d = np.sqrt(((ys[i + 1 :] - ys[i]) ** 2).sum(axis=-1)).min(axis=0)
            out = np.minimum(out, d)
        return out


def finish_separation(acc: SeparationAccumulator, times: np.ndarray) -> dict[str, np.ndarray]:
    """The accumulator's arrays in seconds (inf: never close)."""
    first = np.where(acc.first_close >= 0, times[np.maximum(acc.first_close, 0)], math.inf)
    return {
        "pairs": acc.pairs,
        "pair_min_distance": acc.min_distance,
        "pair_min_time": times[acc.min_step],
        "pair_first_close": first,
    }
