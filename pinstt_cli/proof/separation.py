"""``prove_separation(tubes, separation)``: a fleet's tubes pairwise disjoint at every instant.

For agents i < j the margin is m_ij(t) = ||c_i(t) - c_j(t)|| - r_i(t) - r_j(t) - separation;
the tubes are disjoint (with the separation) over [0, t_c] iff m_ij(t) >= 0 for every t.

The proof is the interval route of :mod:`.verification`, per pair: [0, t_c] is split into
dyadic pieces of s = t / t_c; on every piece the rounding-safe enclosures of c and r of each
agent (:func:`~pinstt_cli.proof.enclosures.tube_bounds`, the mean-value form included) give

    m_ij >= norm_lo([c_i] - [c_j]) - hi([r_i]) - hi([r_j]) - separation    (rounded down).

A pair whose bound is >= 0 on a piece is proved there and leaves it; the root piece [0, t_c]
is evaluated first (the first level's pieces next), so pairs far apart are pruned at once, as
obstacles are. An unproved pair's piece is tested at its midpoint by the enclosure of the
degenerate interval [s, s]: an *upper* bound of the margin < 0 there is a proved violation (a
counterexample: the two agents, the time, the margin); otherwise the piece is bisected, down to
``max_depth``. Pieces are processed level by level, vectorized over pieces and pairs.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from .enclosures import TubeParams, ansatz_bounds, tube_bounds
from .intervals import down, iv_sub, norm_hi, norm_lo, up

DEFAULT_MAX_DEPTH = 24
DEFAULT_INITIAL_DEPTH = 6
MAX_FRONTIER = 1 << 20  # (piece, pair) rows at one level beyond this: stop, inconclusive
DEFAULT_MAX_WORK = 1 << 24  # the work budget: (piece, pair) rows evaluated in all
SAMPLES = 513  # the sampled margin (an upper bound of the true minimum, for reference)


@dataclass(frozen=True)
class PairResult:
    """One pair over the whole horizon: a proved lower bound of its margin (-inf: violated or
    unproved), where it is smallest (a piece midpoint, or the counterexample's time), the
    status ("proved" | "violated" | "unproved") and the smallest sampled margin."""

    i: int
    j: int
    min_margin: float
    worst_time: float
    status: str
    sampled_margin: float


@dataclass(frozen=True)
class SeparationProof:
    """The result of :func:`prove_separation`."""

    status: str  # "certified" | "violated" | "inconclusive"
    pairs: list[PairResult]
    counterexample: tuple[int, int, float, float] | None  # (i, j, time, margin < 0)
    unproved_pieces: list[tuple[float, float]]  # seconds, merged
    pieces_evaluated: int
    max_depth_reached: int
    elapsed_s: float
    reason: str | None = None
    settings: dict[str, object] = field(default_factory=dict)


def _bounds(
    params: list[TubeParams], agents: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Enclosures over the pieces [lo, hi] (in s) for the given agents: c lo and hi
    (A, P, n) and r hi (A, P); NaN for the agents not asked for."""
    a, p, n = len(params), len(lo), len(params[0].c_start)
    c_lo, c_hi = np.full((a, p, n), np.nan), np.full((a, p, n), np.nan)
    r_hi = np.full((a, p), np.nan)
    for k in agents:
        tb = tube_bounds(params[k], lo, hi)
        c_lo[k], c_hi[k], r_hi[k] = tb.c[0], tb.c[1], tb.r[1]
    return c_lo, c_hi, r_hi


def _margin_lower(
    c_lo: np.ndarray, c_hi: np.ndarray, r_hi: np.ndarray, piece: np.ndarray, i: np.ndarray,
    j: np.ndarray, sep: float,
) -> np.ndarray:  # fmt: skip
    """Lower bounds of m_ij on the rows (piece, i, j)."""
    d = iv_sub((c_lo[i, piece], c_hi[i, piece]), (c_lo[j, piece], c_hi[j, piece]))
    rad = up(up(r_hi[i, piece] + r_hi[j, piece]) + sep)
    return down(norm_lo(d) - rad)


def _margin_upper_at(
    params: list[TubeParams], s: np.ndarray, i: np.ndarray, j: np.ndarray, sep: float
) -> np.ndarray:
    """Upper bounds of m_ij at the points s (one per row), by the enclosures of [s, s]."""
    rows = np.arange(len(s))
    n = len(params[0].c_start)
    c_lo, c_hi = np.full((len(params), len(s), n), np.nan), np.full((len(params), len(s), n),
                                                                     np.nan)  # fmt: skip
    r_lo = np.full((len(params), len(s)), np.nan)
    for k in np.unique(np.concatenate([i, j])):
        c, r, _, _ = ansatz_bounds(params[k], (s, s), derivative=False)
        c_lo[k], c_hi[k], r_lo[k] = c[0], c[1], r[0]
    d = iv_sub((c_lo[i, rows], c_hi[i, rows]), (c_lo[j, rows], c_hi[j, rows]))
    return up(up(norm_hi(d) - down(r_lo[i, rows] + r_lo[j, rows])) - sep)


def pair_gaps(c: np.ndarray, r: np.ndarray, separation: float) -> np.ndarray:
    """The pair margins ||c_i - c_j|| - r_i - r_j - separation of centers (T, A, n) and radii
    (T, A), every pair i < j in np.triu_indices order, in float64 (no proof): (T, P)."""
    i, j = np.triu_indices(c.shape[1], 1)
    d = np.linalg.norm(c[:, i] - c[:, j], axis=-1)
    return d - r[:, i] - r[:, j] - separation


def sampled_margins(tubes: list, sep: float, samples: int = SAMPLES) -> tuple[np.ndarray, ...]:
    """(i, j, smallest sampled margin, its time) per pair i < j, float64 at ``samples`` times."""
    t = np.linspace(0.0, float(tubes[0].horizon), samples)
    out = [tb.evaluate(t) for tb in tubes]
    c = np.stack([o[0] for o in out], axis=1)
    r = np.stack([o[1] for o in out], axis=1)
    i, j = np.triu_indices(len(tubes), 1)
    m = pair_gaps(c, r, sep)
    k = np.argmin(m, axis=0)
    return i, j, m[k, np.arange(len(i))], t[k]


def prove_separation(
    tubes: list,
    separation: float,
    *,
    max_depth: int = DEFAULT_MAX_DEPTH,
    initial_depth: int = DEFAULT_INITIAL_DEPTH,
    time_budget: float | None = None,
    max_work: int | None = DEFAULT_MAX_WORK,
) -> SeparationProof:
    """Prove (or refute) m_ij(t) >= 0 for every pair of ``tubes`` (single Tubes of one horizon)
    and every t in [0, t_c]; see the module docstring.

    max_work: the work budget, (pair, piece) bounds evaluated in all (None: no limit); a level
    that would pass it is not started (reason "work_budget"), so the result does not depend on
    the machine's load. time_budget: seconds (None: no clock), an optional second stop."""
    start = time.perf_counter()
    deadline = math.inf if time_budget is None else start + float(time_budget)
    sep = float(separation)
    horizon = float(tubes[0].horizon)
    params = [TubeParams.from_tube(t) for t in tubes]
    for k, p in enumerate(params):  # enclosures of NaN are not bounds: refuse, never prove
        if not all(np.isfinite(w).all() for w in (*p.weights, *p.biases)):
            raise ValueError(f"agent {k}'s tube has non-finite weights (NaN or infinity)")
    pi, pj, sampled, sampled_t = sampled_margins(tubes, sep)
    npairs = len(pi)
    min_lb = np.full(npairs, np.inf)  # over the pieces where the pair was proved
    pending = np.zeros(npairs, bool)  # the pair still had unproved pieces when the loop stopped
    worst = np.zeros(npairs)
    bad: tuple[int, int, float, float] | None = None
    unproved: list[tuple[float, float]] = []
    evaluated, depth_reached, reason = 0, 0, None
    with np.errstate(all="ignore"):
        # root piece: every pair; then the first level for the pairs left
        lo, hi = np.array([0.0]), np.array([1.0])
        rows_piece = np.zeros(npairs, int)
        rows_pair = np.arange(npairs)
        depth = 0
        work = 0
        budget = math.inf if max_work is None else max_work
        while len(rows_pair):
            if work + len(rows_pair) > budget:  # counted in work: the same under any load
                reason = "work_budget"
                for p in np.unique(rows_piece):
                    unproved.append((float(lo[p]) * horizon, float(hi[p]) * horizon))
                pending[rows_pair] = True
                break
            work += len(rows_pair)
            need = np.unique(np.concatenate([pi[rows_pair], pj[rows_pair]]))
            c_lo, c_hi, r_hi = _bounds(params, need, lo, hi)
            evaluated += len(lo)
            depth_reached = depth
            lb = _margin_lower(c_lo, c_hi, r_hi, rows_piece, pi[rows_pair], pj[rows_pair], sep)
            lb = np.where(np.isnan(lb), -np.inf, lb)
            mid = 0.5 * (lo + hi)
            ok = lb >= 0.0
            # the proved bound of a pair: the min over the pieces where it was proved
            q, v, tm = rows_pair[ok], lb[ok], mid[rows_piece[ok]] * horizon
            order = np.lexsort((v, q))
            uq, first = np.unique(q[order], return_index=True)
            vv, tt = v[order][first], tm[order][first]
            better = vv < min_lb[uq]
            min_lb[uq[better]], worst[uq[better]] = vv[better], tt[better]
            left_piece, left_pair = rows_piece[~ok], rows_pair[~ok]
            if not len(left_pair):
                break
            if depth >= initial_depth:  # a point test at the midpoints: a violation?
                ub = _margin_upper_at(params, mid[left_piece], pi[left_pair], pj[left_pair], sep)
                hit = np.flatnonzero(ub < 0.0)
                if len(hit):
                    h = hit[int(np.argmin(ub[hit]))]
                    q = int(left_pair[h])
                    bad = (int(pi[q]), int(pj[q]), float(mid[left_piece[h]]) * horizon,
                           float(ub[h]))  # fmt: skip
                    pending[left_pair] = True
                    break
            if depth >= max_depth or time.perf_counter() > deadline or (
                    2 * len(left_pair) > MAX_FRONTIER):  # fmt: skip
                reason = ("max_depth" if depth >= max_depth else "time_budget"
                          if time.perf_counter() > deadline else "max_pieces")  # fmt: skip
                for p in np.unique(left_piece):
                    unproved.append((float(lo[p]) * horizon, float(hi[p]) * horizon))
                pending[left_pair] = True  # not proved on every piece: never "proved"
                break
            # bisect the pieces that hold unproved pairs (to the initial depth: all pieces)
            pieces = np.unique(left_piece)
            remap = -np.ones(len(lo), int)
            remap[pieces] = np.arange(len(pieces))
            a, b = lo[pieces], hi[pieces]
            m = 0.5 * (a + b)
            lo, hi = np.concatenate([a, m]), np.concatenate([m, b])
            half = len(pieces)
            rows_piece = np.concatenate([remap[left_piece], remap[left_piece] + half])
            rows_pair = np.concatenate([left_pair, left_pair])
            depth += 1
    proved = ~pending & np.isfinite(min_lb) & (min_lb >= 0)
    status_of = np.where(proved, "proved", "unproved")
    results = []
    for q in range(npairs):
        st = str(status_of[q])
        lbq = float(min_lb[q]) if st == "proved" else -math.inf
        wt = float(worst[q]) if st == "proved" else float(sampled_t[q])
        if bad is not None and (bad[0], bad[1]) == (int(pi[q]), int(pj[q])):
            st, wt = "violated", bad[2]
        results.append(PairResult(int(pi[q]), int(pj[q]), lbq, wt, st, float(sampled[q])))
    if bad is not None:
        status = "violated"
    elif all(r.status == "proved" for r in results):
        status = "certified"
    else:
        status = "inconclusive"
    return SeparationProof(
        status, results, bad, _merge(unproved), evaluated, depth_reached,
        time.perf_counter() - start, reason if status == "inconclusive" else None,
        {"max_depth": max_depth, "initial_depth": initial_depth, "time_budget": time_budget,
         "max_work": max_work},
    )  # fmt: skip


def _merge(pieces: list[tuple[float, float]]) -> list[tuple[float, float]]:
    out: list[list[float]] = []
    for a, b in sorted(pieces):
        if out and a <= out[-1][1]:
            out[-1][1] = max(out[-1][1], b)
        else:
            out.append([a, b])
    return [(a, b) for a, b in out]
