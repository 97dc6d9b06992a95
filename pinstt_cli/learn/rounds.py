"""What the rounds of a training share (:mod:`.training`, :mod:`.team`): the seeds of
escalation attempts and of the agents, the stall detector, the loss history's downsampling, an
agent's tube metadata and its refinement from its certificate."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..tube import architecture
from .trainer import Trainer

HISTORY_POINTS = 200  # the loss history is downsampled to about this many entries
REFINE_MARGIN_FACTOR = 2.0  # margin demanded at midpoints of pieces the verifier left unproved
STALL_EPOCHS = 250  # escalation: epochs without progress (see _Stall) that make a stall
STALL_REL = 0.01  # progress: the loss below (1 - STALL_REL) x its best, or fewer violated points


def derive_seed(seed: int, attempt: int) -> int:
    """The initialization seed of escalation attempt ``attempt`` (0: ``seed`` itself); also
    agent k's seed in a team (:class:`.team.Team`: agent 0 is seeded with ``seed``).

    numpy's SeedSequence of (seed, attempt): deterministic, and unrelated to seed + 1, ...
    (which a user may try by hand).
    """
    if attempt == 0:
        return int(seed)
    return int(np.random.SeedSequence([int(seed), int(attempt)]).generate_state(1)[0])


class _Stall:
    """Stall detector, called once per epoch with the loss and the per-point violations.

    Progress at an epoch: the loss is below (1 - STALL_REL) x the best loss recorded so far
    (which then becomes the best; the first epoch always is), or, at the first epoch and at
    epochs without such a loss drop, the number of violated collocation points (summed over
    the constraints) is below the smallest number counted so far. (Counting only where the
    loss did not drop keeps the detector almost free while training converges.) A stall:
    ``epochs`` consecutive epochs without progress.
    """

    def __init__(self, epochs: int = STALL_EPOCHS, rel: float = STALL_REL) -> None:
        self.epochs, self.rel = int(epochs), float(rel)
        self.best_loss, self.best_count = math.inf, math.inf
        self.last: int | None = None
        self.stalled = False

    def __call__(self, epoch: int, loss: float, viol: dict[str, Any]) -> bool:
        import torch

        first = self.last is None
        dropped = loss < self.best_loss * (1.0 - self.rel)
        if dropped:
            self.best_loss, self.last = loss, epoch
        if first or not dropped:
            with torch.no_grad():
                count = int(torch.stack([(v > 0).any(dim=1).sum() for v in viol.values()]).sum())
            if count < self.best_count:
                self.best_count, self.last = count, epoch
        self.stalled = epoch - int(self.last if self.last is not None else epoch) >= self.epochs
        return self.stalled


def _downsample(epochs: list[float], losses: list[float]) -> dict[str, list[float]]:
    """About HISTORY_POINTS evenly strided entries of the loss history, the last one kept."""
    if not losses:
        return {"epoch": [], "loss": []}
    stride = max(1, math.ceil(len(losses) / HISTORY_POINTS))
    keep = list(range(0, len(losses), stride))
    if keep[-1] != len(losses) - 1:
        keep.append(len(losses) - 1)
    return {"epoch": [epochs[i] for i in keep], "loss": [losses[i] for i in keep]}


def _metadata(tr: Trainer, stats: dict[str, Any]) -> dict[str, Any]:
    """Tube metadata: architecture and training statistics (collocation set included)."""
    col = {
        "collocation_points": int(tr.base_times.size),
        "collocation_extra_points": tr.extra_points,
        "collocation_spacing": float(tr.base_times[1] - tr.base_times[0]),
        "collocation_times": tr.times.tolist(),
    }
    arch = architecture(tr.spec, tr.hidden, tr.activation)
    return {"architecture": arch, "training": {**col, **stats}}


def _refine(tr: Trainer, cert: Any) -> bool:
    """Add collocation points from a certificate; False when nothing new can be added."""
    h = float(tr.base_times[1] - tr.base_times[0])
    margin = float(tr.spec.tube.margin)
    if cert.status == "violated" and getattr(cert, "counterexample", None) is not None:
        t = float(cert.counterexample.time)
        times = np.array([t, t - h / 4, t + h / 4, t - h / 2, t + h / 2])
        return tr.add_points(times, margin) > 0
    pieces = list(getattr(cert, "unproved_pieces", None) or [])
    if not pieces:
        return False
    mids = np.array([(float(a) + float(b)) / 2.0 for a, b in pieces])
    return tr.add_points(mids, REFINE_MARGIN_FACTOR * margin) > 0
