"""The pairs of a task's agents in training: the separation loss on the active pairs, the pair
times and their refinement from a separation proof (docs/train.md, "Fleets").

The pairs are ``np.triu_indices(A, 1)``: none for one robot (A = 1), and then there is no pair
term, every pair is met and there is nothing to refine. For A >= 2, the pair term is evaluated
at the *pair times* (the collocation grid of the horizon, plus refinement points):

    L_sep = w_o * sum over active pairs and pair times of relu(margin + separation
            + r_i + r_j - ||c_i - c_j||).

The active pairs are recomputed every ACTIVE_EVERY epochs (without gradients): the pairs whose
smallest gap over the pair times is below a buffer that covers how far two tubes can move in
those epochs; the others cost nothing. "Met" checks every pair, active or not. A separation
counterexample or the pieces the proof left unproved become new pair times, as an agent's own
certificate gives it new collocation points (:func:`.rounds._refine`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..proof.collocation import collocation_times
from ..spec import Spec
from .rounds import REFINE_MARGIN_FACTOR
from .trainer import ACTIVE_BUFFER, Trainer, end_caps, workspace_extent

ACTIVE_EVERY = 10  # epochs between recomputations of the active pairs
PAIR_EPS = 1e-12  # inside the square root of the pair distance (its gradient at 0)
SEPARATION = "separation"  # the pair term's name (loss terms, violated points)


class Pairs:
    """The agents' pairs, their pair times (and margins) and the active pairs."""

    def __init__(self, spec: Spec, trainers: list[Trainer]) -> None:
        import torch

        self.torch, self.spec, self.trainers = torch, spec, trainers
        tr0 = trainers[0]
        self.dtype, self.device = tr0.dtype, tr0.device
        self.sep = spec.task.separation_m
        self.margin = float(spec.tube.margin)
        self.weight = float(spec.tube.weights.obstacle)
        self.buffer = ACTIVE_BUFFER * workspace_extent(spec)
        pi, pj = np.triu_indices(len(trainers), 1)
        self.count = len(pi)
        self.members = sorted({int(k) for k in (*pi, *pj)})  # the agents in a pair
        self.pi, self.pj = (torch.as_tensor(x, device=self.device) for x in (pi, pj))
        self.pairs_all = torch.arange(self.count, device=self.device)
        base = collocation_times(tr0.spec)  # the same grid for every agent (one horizon)
        self.base_count = len(base)
        self.set_times(base, np.full(base.shape, self.margin))
        self.active = self.pairs_all
        self.since = ACTIVE_EVERY  # recompute the active pairs at the first epoch

    # ------------------------------------------------------------------------------------
    # The pair times
    def set_times(self, times: np.ndarray, margins: np.ndarray) -> None:
        """Use the pair times ``times`` (any order), demanding ``margins`` at each."""
        torch = self.torch
        order = np.argsort(times, kind="stable")
        self.times, self.margins = times[order], margins[order]
        t = torch.as_tensor(self.times, dtype=self.dtype, device=self.device)
        self.margin_t = torch.as_tensor(self.margins, dtype=self.dtype, device=self.device)
        cap = self._end_caps(self.times)
        self.cap_t = None if cap is None else torch.as_tensor(cap, dtype=self.dtype,
                                                               device=self.device)  # fmt: skip
        self.at = {k: self.trainers[k].ansatz_at(t) for k in self.members}

    def _end_caps(self, t: np.ndarray) -> np.ndarray | None:
        """The margin each pair may be asked at the pair times ``t``, (M, P), where the exact
        ansatz pins both tubes of a pair nearer each other than ``tube.margin`` (issue F5: two
        valid starts 0.001 m beyond the separation stalled training after 1474 epochs on a
        tube verify certifies): at the pinned end only hold (0), else the pair's own end
        margin plus END_CAP_RATE times the time from that end, as :meth:`.Trainer._end_caps`
        for one robot's end balls. None when every pair has the margin at both ends (every
        other fleet untouched). Training's targets only: the proof asks every pair at every
        instant."""
        tr = self.trainers
        if not self.count or not all(x.exact for x in tr):
            return None
        if not hasattr(self, "_end_margin"):
            pi, pj = self.pi.cpu().numpy(), self.pj.cpu().numpy()
            ends = []
            for which in ("start", "target"):
                c = np.array([getattr(x.bc, f"c_{which}") for x in tr], float)
                r = np.array([getattr(x.bc, f"r_{which}") for x in tr], float)
                gap = np.linalg.norm(c[pi] - c[pj], axis=1) - r[pi] - r[pj] - self.sep
                ends.append(np.maximum(gap, 0.0))
            self._end_margin = tuple(ends)
        m_s, m_t = self._end_margin
        if not ((m_s < self.margin).any() or (m_t < self.margin).any()):
            return None
        ends = ((m_s, 0.0), (m_t, float(self.spec.task.horizon)))
        return end_caps(t, ends, self.margin, hold=True)

    def add_times(self, times: np.ndarray, margin: float) -> int:
        """Demand ``margin`` at ``times``; returns how many pair times were added or tightened
        (the active pairs are recomputed at the next epoch)."""
        horizon = float(self.spec.task.horizon)
        times = np.unique(np.clip(np.asarray(times, float), 0.0, horizon))
        new = times[~np.isin(times, self.times)]
        have = np.isin(self.times, times) & (self.margins < margin)
        if not len(new) and not have.any():
            return 0
        margins = np.where(have, margin, self.margins)
        self.set_times(np.concatenate([self.times, new]),
                       np.concatenate([margins, np.full(new.shape, margin)]))  # fmt: skip
        self.since = ACTIVE_EVERY
        return int(len(new) + have.sum())

    def snapshot(self) -> tuple[np.ndarray, np.ndarray]:
        return self.times, self.margins

    def record(self) -> dict[str, Any]:
        """What a fleet's training record says of the pair times."""
        return {"pair_times": self.times.tolist(),
                "pair_extra_points": len(self.times) - self.base_count}  # fmt: skip

    # ------------------------------------------------------------------------------------
    # The pair term
    def state(self, k: int) -> tuple[Any, Any] | None:
        """Agent k's centers (M, n) and radii (M,) at the pair times (None: in no pair)."""
        if k not in self.at:
            return None
        c, r, _, _ = self.trainers[k].forward(self.at[k])
        return c, r

    def _gaps(self, c: Any, r: Any, idx: Any) -> Any:
        """margin + separation + r_i + r_j - ||c_i - c_j|| for the pairs idx: (M, P)."""
        i, j = self.pi[idx], self.pj[idx]
        d = c[:, i] - c[:, j]
        dist = self.torch.sqrt((d * d).sum(-1) + PAIR_EPS)
        margin = self.margin_t[:, None]
        if self.cap_t is not None:  # pairs pinned near each other at an end (_end_caps)
            margin = self.torch.minimum(margin, self.cap_t[:, idx])
        return margin + self.sep + r[:, i] + r[:, j] - dist

    def terms(self, states: list[Any]) -> dict[str, Any]:
        """The pair term's per-point violations {"separation": (M, P_active)} from every
        agent's :meth:`state` (empty without pairs)."""
        if not self.count:
            return {}
        torch = self.torch
        c = torch.stack([s[0] for s in states], dim=1)
        r = torch.stack([s[1] for s in states], dim=1)
        if self.since >= ACTIVE_EVERY:
            with torch.no_grad():
                allg = self._gaps(c, r, self.pairs_all).amax(dim=0)
                self.active = torch.nonzero(allg > -self.buffer).reshape(-1)
            self.since = 0
        self.since += 1
        return {SEPARATION: torch.relu(self._gaps(c, r, self.active))}

    def mark(self, terms: dict[str, Any], moving: np.ndarray) -> None:
        """Set ``moving`` for both agents of every violated pair."""
        with self.torch.no_grad():
            for pv in terms.values():
                hit = self.active[pv.amax(dim=0) > 0] if pv.numel() else self.active[:0]
                moving[self.pi[hit].cpu().numpy()] = True
                moving[self.pj[hit].cpu().numpy()] = True

    def met(self, terms: dict[str, Any]) -> bool:
        """No active pair violated at the pair times, and no pair at all (checked)."""
        if any(pv.numel() and float(pv.detach().max()) > 0.0 for pv in terms.values()):
            return False
        if not self.count:
            return True
        torch = self.torch
        with torch.no_grad():  # every pair, not only the active ones
            out = [self.trainers[k].forward(self.at[k]) for k in self.members]
            c = torch.stack([o[0] for o in out], dim=1)
            r = torch.stack([o[1] for o in out], dim=1)
            return bool((self._gaps(c, r, self.pairs_all) <= 0).all())

    def counts(self, terms: dict[str, Any]) -> dict[str, int]:
        """The pair times with a violated pair."""
        return {k: int((v > 0).any(dim=1).sum()) if v.numel() else 0 for k, v in terms.items()}

    # ------------------------------------------------------------------------------------
    def refine(self, separation: Any) -> bool:
        """New pair times from a separation proof (:func:`pinstt_cli.proof.separation.
        prove_separation`'s result; None without pairs): around its counterexample, or at the
        midpoints of the pieces it left unproved (with REFINE_MARGIN_FACTOR x the margin)."""
        if separation is None:
            return False
        h = float(self.times[1] - self.times[0]) if len(self.times) > 1 else 1.0
        if separation.counterexample is not None:
            t = float(separation.counterexample[2])
            times = np.array([t, t - h / 4, t + h / 4, t - h / 2, t + h / 2])
            return self.add_times(times, self.margin) > 0
        if separation.unproved_pieces:
            mids = np.array([(a + b) / 2 for a, b in separation.unproved_pieces])
            return self.add_times(mids, REFINE_MARGIN_FACTOR * self.margin) > 0
        return False
