"""The tube's speed limits, proved: ||dc/dt|| <= L_c and |dr/dt| <= L_r on all of [0, t_c].

``tube.lipschitz.center`` (L_c) and ``tube.lipschitz.radius`` (L_r) are constraints of the task,
not only of training: the infeasibility prover and the deadline test prove that no tube exists
*with ||dc/dt|| <= L_c* (docs/train.md), so "certified" must prove the same bound or the two
answers could disagree on one spec (a tube faster than L_c certified where "infeasible" was
proved). The verifier (:mod:`.verification`) carries the two margins

    m_c(t) = L_c - ||dc/dt(t)||        m_r(t) = L_r - |dr/dt(t)|        (m/s)

as two more columns beside the geometric margins: a piece is proved only when both are >= 0
on it, by the interval enclosure of dc/ds, dr/ds over the piece (dc/dt = dc/ds / t_c), and a
counterexample is a time where a margin is negative with a proved upper bound < 0.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .enclosures import TubeBounds, TubeParams, ansatz_bounds
from .intervals import abs_hi, div_hi, div_lo, lower_finite, norm_hi, norm_lo, sub_hi, sub_lo

SPEED_NAMES = ("speed:center", "speed:radius")
SPEED_KIND = "speed"


def speed_limits(spec: Any) -> np.ndarray:
    """(L_c, L_r) of the spec (m/s): ``tube.lipschitz.center`` and ``.radius``."""
    lip = spec.tube.lipschitz
    return np.array([float(lip.center), float(lip.radius)])


def _lower(limits: np.ndarray, dc: Any, dr: Any, horizon: float) -> np.ndarray:
    """Proved lower bounds of (m_c, m_r) from enclosures of dc/ds (P, n) and dr/ds (P,)."""
    vc = div_hi(norm_hi(dc), horizon)
    vr = div_hi(abs_hi(dr), horizon)
    return lower_finite(np.stack([sub_lo(limits[0], vc), sub_lo(limits[1], vr)], axis=1))


def speed_lower(tb: TubeBounds, limits: np.ndarray, horizon: float) -> np.ndarray:
    """Proved lower bounds of the two speed margins over each piece of ``tb``: (P, 2)."""
    return _lower(limits, tb.dc, tb.dr, horizon)


def speed_margins(tube: Any, t: np.ndarray, limits: np.ndarray) -> np.ndarray:
    """True (float64) speed margins at times t (T,): (T, 2)."""
    dc, dr = tube.derivative(np.asarray(t, float))
    return np.stack([limits[0] - np.linalg.norm(dc, axis=1), limits[1] - np.abs(dr)], axis=1)


def speed_upper(params: TubeParams, s: np.ndarray, limits: np.ndarray) -> np.ndarray:
    """Proved upper bounds of the two speed margins at the exact points s = t / t_c: (T, 2).

    Negative where the tube is proved faster than its limit there (a counterexample)."""
    s = np.asarray(s, float)
    _, _, dc, dr = ansatz_bounds(params, (s, s), derivative=True)
    h = params.horizon
    vc = div_lo(norm_lo(dc), h)
    lo_r = np.where((dr[0] <= 0) & (dr[1] >= 0), 0.0, np.minimum(np.abs(dr[0]), np.abs(dr[1])))
    vr = div_lo(lo_r, h)
    out = np.stack([sub_hi(limits[0], vc), sub_hi(limits[1], vr)], axis=1)
    return np.where(np.isnan(out), np.inf, out)
