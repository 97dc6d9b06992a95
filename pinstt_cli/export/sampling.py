"""The times and values the sampled formats (ros2, csv, json) write."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InputError

DEFAULT_RATE = 50.0  # Hz
MAX_SAMPLES = 5_000_000  # per agent: a sampled export stays a file people open


def sample_times(horizon: float, rate: float) -> np.ndarray:
    """t_k = k / rate for k < K and t_K = t_c (K = ceil(t_c rate); only the last step may be
    shorter): (K + 1,)."""
    if not (math.isfinite(rate) and rate > 0):
        raise InputError(f"--rate must be a positive number of samples per second (got {rate})")
    steps = max(1, math.ceil(horizon * rate - 1e-9))
    if steps + 1 > MAX_SAMPLES:
        raise InputError(
            f"--rate {rate:g} Hz over {horizon:g} s gives {steps + 1} samples "
            f"(more than {MAX_SAMPLES}); lower the rate"
        )
    t = np.arange(steps + 1, dtype=np.float64) / rate
    t[-1] = horizon
    return t


@dataclass(frozen=True)
class Samples:
    """One agent's tube at the times t: c (K, n), r (K,), dc/dt (K, n), dr/dt (K,)."""

    t: np.ndarray
    c: np.ndarray
    r: np.ndarray
    dc: np.ndarray
    dr: np.ndarray


def sample(tube: Any, t: np.ndarray) -> Samples:
    """pinstt's own evaluation of ``tube`` (one agent's) at the times ``t``."""
    c, r = tube.evaluate(t)
    dc, dr = tube.derivative(t)
    return Samples(t, c, r, dc, dr)


AXES = ("x", "y", "z")


def axis_names(n: int) -> list[str]:
    """x, y, z for n <= 3, else 0, 1, ..., n - 1."""
    return list(AXES[:n]) if n <= 3 else [str(i) for i in range(n)]
