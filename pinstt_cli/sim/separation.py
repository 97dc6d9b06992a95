"""The robots' pairwise separation in simulation, folded in chunk by chunk of steps (numpy only).

For every rollout and every pair (i, j), i < j, of the task's agents: the least distance
||y_i - y_j|| over every simulation step (y the output position; robots are points), when it
happened, and the first step at which the robots were not more than the separation apart. A
step counts for a pair while both robots' rollouts are still running (a stopped rollout has no
samples after it stopped). The simulation (:mod:`.simulation`) folds every chunk of its agents'
samples in (:meth:`SeparationAccumulator.fold`), so memory stays bounded whatever the horizon.
One robot has zero pairs: every array has P = 0 columns and folding does nothing.
"""

from __future__ import annotations

import math

import numpy as np

PAIR_FIELDS = ("pairs", "pair_min_distance", "pair_min_time", "pair_first_close")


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
        (the last valid sample of each rollout). Pairs (i, j > i) are taken agent i at a time."""
        m = ys[0].shape[0]
        idx = np.arange(a, a + m)
        valid = [idx[:, None] <= s[None, :] for s in stops]  # A arrays (m, K)
        col = 0
        for i in range(len(ys) - 1):
            d = np.sqrt(((np.stack(ys[i + 1 :]) - ys[i]) ** 2).sum(axis=-1))  # (A-i-1, m, K)
            ok = np.stack(valid[i + 1 :]) & valid[i]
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


def finish_separation(acc: SeparationAccumulator, times: np.ndarray) -> dict[str, np.ndarray]:
    """The accumulator's arrays by :data:`PAIR_FIELDS` name, in seconds (inf: never close)."""
    first = np.where(acc.first_close >= 0, times[np.maximum(acc.first_close, 0)], math.inf)
    return {
        "pairs": acc.pairs,
        "pair_min_distance": acc.min_distance,
        "pair_min_time": times[acc.min_step],
        "pair_first_close": first,
    }
