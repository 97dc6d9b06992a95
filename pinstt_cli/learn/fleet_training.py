"""Train a fleet's tubes together: each agent's physics loss plus the pairwise separation loss.

Every agent has its own network and ansatz (a :class:`~.trainer.Trainer` for its agent spec,
:func:`~pinstt_cli.spec.fleet.agent_spec`), warm-started from the base curves of
:func:`~.fleet_plan.plan_fleet`. One epoch evaluates every agent's loss at its own
collocation points and the separation loss at the fleet's pair times (the collocation grid
of the horizon, plus refinement points):

    L_sep = w_o * sum over active pairs and pair times of relu(margin + separation
            + r_i + r_j - ||c_i - c_j||),

and takes one Adam step for every agent. The active pairs are recomputed every ACTIVE_EVERY
epochs (without gradients): the pairs whose smallest gap over the pair times is below a buffer
that covers how far two tubes can move in those epochs; the others cost nothing. "Met" means
every agent's constraints hold at its points and every pair (all of them, checked) at the pair
times. Then the verifier in the loop: each agent's tube by :func:`~pinstt_cli.proof.verify`,
the pairs by :func:`~pinstt_cli.proof.separation.prove_separation`; a counterexample or the
unproved pieces become new points (of the agent, or pair times), as in :mod:`.training`.
Training stops early when STALL_EPOCHS epochs pass without progress (the loss 1 % below its
best, or fewer violated points): the fleet is then "not converged", as at the end of the budget
(there is no escalation for fleets yet).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from .._version import __version__
from ..proof.collocation import collocation_times
from ..spec import Spec
from ..spec.fleet import agent_specs
from ..tube import FleetTube, architecture
from .fleet_plan import plan_fleet
from .result import TrainProgress
from .rounds import (
    REFINE_MARGIN_FACTOR,
    _downsample,
    _metadata,
    _refine,
    _Stall,
    derive_seed,
)
from .trainer import (
    ACTIVE_BUFFER,
    ACTIVE_MIN_PAIRS,
    PROGRESS_EVERY,
    Trainer,
    _torch_threads,
    resolve_options,
    workspace_extent,
)

ACTIVE_EVERY = 10  # epochs between recomputations of the active pairs
STALL_EPOCHS = 1000  # training stops after this many epochs without progress (training._Stall)
PAIR_EPS = 1e-12  # inside the square root of the pair distance (its gradient at 0)


class FleetTrainer:
    """The agents' trainers, the pair times and the active pairs."""

    def __init__(self, spec: Spec, subs: list[Spec], bases: list[Any], seed: int, device: Any,
                 dtype: Any) -> None:  # fmt: skip
        import torch

        self.torch, self.spec, self.subs = torch, spec, subs
        self.trainers = [
            Trainer(sub, derive_seed(seed, k), device, dtype, None, None, ACTIVE_MIN_PAIRS, b)
            for k, (sub, b) in enumerate(zip(subs, bases, strict=True))
        ]
        for tr, b in zip(self.trainers, bases, strict=True):
            if b is not None:
                tr.zero_output()
        self.sep = spec.task.separation_m
        self.margin = float(spec.tube.margin)
        self.weight = float(spec.tube.weights.obstacle)
        self.buffer = ACTIVE_BUFFER * workspace_extent(spec)
        self.pi, self.pj = (
            torch.as_tensor(x, device=device) for x in np.triu_indices(len(subs), 1)
        )
        self.pairs_all = torch.arange(len(self.pi), device=device)
        base = collocation_times(subs[0])  # the same grid for every agent (one horizon)
        self.base_pair_count = len(base)
        self.set_pair_times(base, np.full(base.shape, self.margin))
        self.active = self.pairs_all
        self.since = ACTIVE_EVERY  # recompute the active pairs at the first epoch
        self.invalidate()

    def set_pair_times(self, times: np.ndarray, margins: np.ndarray) -> None:
        order = np.argsort(times, kind="stable")
        self.pair_times, self.pair_margins = times[order], margins[order]
        tr0 = self.trainers[0]
        t = self.torch.as_tensor(self.pair_times, dtype=tr0.dtype, device=tr0.device)
        self.pair_margin_t = self.torch.as_tensor(self.pair_margins, dtype=tr0.dtype,
                                                  device=tr0.device)  # fmt: skip
        self.at = [tr.ansatz_at(t) for tr in self.trainers]

    def add_pair_times(self, times: np.ndarray, margin: float) -> int:
        horizon = float(self.spec.task.horizon)
        times = np.unique(np.clip(np.asarray(times, float), 0.0, horizon))
        new = times[~np.isin(times, self.pair_times)]
        have = np.isin(self.pair_times, times) & (self.pair_margins < margin)
        if not len(new) and not have.any():
            return 0
        margins = np.where(have, margin, self.pair_margins)
        self.set_pair_times(np.concatenate([self.pair_times, new]),
                            np.concatenate([margins, np.full(new.shape, margin)]))  # fmt: skip
        self.since = ACTIVE_EVERY
        self.invalidate()
        return int(len(new) + have.sum())

    def _pair_state(self) -> tuple[Any, Any]:
        """Centers (M, A, n) and radii (M, A) of every agent at the pair times."""
        out = [tr.forward(a) for tr, a in zip(self.trainers, self.at, strict=True)]
        return (self.torch.stack([o[0] for o in out], dim=1),
                self.torch.stack([o[1] for o in out], dim=1))  # fmt: skip

    def _gaps(self, c: Any, r: Any, idx: Any) -> Any:
        """margin + separation + r_i + r_j - ||c_i - c_j|| for the pairs idx: (M, P)."""
        i, j = self.pi[idx], self.pj[idx]
        d = c[:, i] - c[:, j]
        dist = self.torch.sqrt((d * d).sum(-1) + PAIR_EPS)
        return self.pair_margin_t[:, None] + self.sep + r[:, i] + r[:, j] - dist

    def invalidate(self) -> None:
        """Forget the cached evaluations (after the points changed)."""
        self.cache: list[Any] = [None] * len(self.trainers)
        self.moving = np.ones(len(self.trainers), bool)

    def evaluate(self) -> tuple[Any, list[tuple[Any, ...]], Any]:
        """(total loss, per agent (total, terms, violations, boundary error), pair violations
        (M, P_active)).

        Only the *moving* agents are evaluated anew: those whose own loss was positive or
        that were in a violated pair at the last epoch (the others have no gradient, are not
        stepped and keep their cached values, so an epoch costs in the agents that move)."""
        torch = self.torch
        per, cs, rs = [], [], []
        for k, tr in enumerate(self.trainers):
            if self.moving[k] or self.cache[k] is None:
                res = tr.evaluate()
                c, r, _, _ = tr.forward(self.at[k])
                det = (res[0].detach(), {a: b.detach() for a, b in res[1].items()},
                       {a: b.detach() for a, b in res[2].items()}, res[3])  # fmt: skip
                self.cache[k] = (det, c.detach(), r.detach())
                per.append(res)
                cs.append(c)
                rs.append(r)
            else:
                per.append(self.cache[k][0])
                cs.append(self.cache[k][1])
                rs.append(self.cache[k][2])
        c, r = torch.stack(cs, dim=1), torch.stack(rs, dim=1)
        if self.since >= ACTIVE_EVERY:
            with torch.no_grad():
                allg = self._gaps(c, r, self.pairs_all).amax(dim=0)
                self.active = torch.nonzero(allg > -self.buffer).reshape(-1)
            self.since = 0
        self.since += 1
        pv = torch.relu(self._gaps(c, r, self.active))
        with torch.no_grad():
            moving = np.array([float(p[0].detach()) > 0.0 for p in per])
            hit = self.active[pv.amax(dim=0) > 0] if pv.numel() else self.active[:0]
            moving[self.pi[hit].cpu().numpy()] = True
            moving[self.pj[hit].cpu().numpy()] = True
        self.moving = moving
        total = sum(p[0] for p in per) + self.weight * pv.sum()
        return total, per, pv

    def met(self, per: list[tuple[Any, ...]], pv: Any) -> bool:
        if any(not tr.met(p[0].detach().item(), p[1], p[3])
               for tr, p in zip(self.trainers, per, strict=True)):  # fmt: skip
            return False
        if pv.numel() and float(pv.detach().max()) > 0.0:
            return False
        with self.torch.no_grad():  # every pair, not only the active ones
            c, r = self._pair_state()
            return bool((self._gaps(c, r, self.pairs_all) <= 0).all())

    def step(self, total: Any) -> None:
        if not total.requires_grad:
            return
        total.backward()
        for k, tr in enumerate(self.trainers):
            if self.moving[k] and tr.theta.grad is not None:
                tr.adam.step()
            else:
                tr.theta.grad = None

    def fleet(self, stats: dict[str, Any]) -> FleetTube:
        tubes = tuple(tr.tube(_metadata(tr, {"converged": stats["converged"]}))
                      for tr in self.trainers)  # fmt: skip
        arch = architecture(self.subs[0])
        meta = {
            "architecture": arch,
            "training": {**stats, "pair_times": self.pair_times.tolist(),
                         "pair_extra_points": len(self.pair_times) - self.base_pair_count},
        }  # fmt: skip
        return FleetTube(self.spec, tubes, meta)


def _verify_fleet(fleet: FleetTube) -> Any:
    from ..proof.verification import verify

    return verify(fleet)


def train_fleet(
    spec: Spec,
    *,
    seed: int | None = None,
    epochs: int | None = None,
    device: str | None = None,
    verifier: Any = True,
    progress: Callable[[TrainProgress], None] | None = None,
    route: bool = True,
) -> FleetTube:
    """Train the tubes of the fleet spec ``spec``; returns the :class:`FleetTube` (its
    ``metadata["training"]`` says whether it converged and what the verifier found).

    ``verifier``: True for :func:`pinstt_cli.proof.verification.verify` in the
    loop, None for none, or a callable fleet -> certificate. ``route``: plan the warm start
    (:func:`.fleet_plan.plan_fleet`; raises TaskInfeasible when an agent cannot arrive in
    time); False: every agent from its straight line.
    """
    import torch

    t_start = time.perf_counter()
    cfg = spec.tube
    seed, budget, dev_name, dev, dtype = resolve_options(spec, seed, epochs, device)
    verify = _verify_fleet if verifier is True else verifier
    subs = agent_specs(spec)
    if route:
        bases, plan_rec = plan_fleet(spec, subs)
    else:
        bases, plan_rec = [None] * len(subs), {"method": "straight lines (route off)"}
    plan_s = float(plan_rec.pop("time_s", 0.0))
    search_s = float(plan_rec.pop("search_s", 0.0))
    threads = 1 if dev.type == "cpu" else None
    with _torch_threads(threads):
        ft = FleetTrainer(spec, subs, bases, seed, dev, dtype)
        hist: tuple[list[float], list[float]] = ([], [])
        epoch, rnd, verified, met = 0, 0, None, False
        opt_time = 0.0
        best = None
        per: list[Any] = []
        pv: Any = None
        total: Any = None

        def report(loss: float, phase: str) -> None:
            if progress is not None:
                counts = _violated_counts(per, pv)
                progress(TrainProgress(epoch, budget, loss, counts, rnd, phase))

        stall, stalled = _Stall(STALL_EPOCHS), False
        while True:
            t0 = time.perf_counter()
            while True:
                total, per, pv = ft.evaluate()
                loss = float(total.detach().item())
                hist[0].append(float(epoch))
                hist[1].append(loss)
                met = loss == 0.0 and ft.met(per, pv)
                if met or epoch >= budget:
                    break
                # the agents that do not move have no violated point: leave them out
                viol = {f"{k}.{name}": v for k, p in enumerate(per) if ft.moving[k]
                        for name, v in p[2].items()}  # fmt: skip
                if stall(epoch, loss, {**viol, "separation": pv}):
                    stalled = True
                    break
                if epoch % PROGRESS_EVERY == 0:
                    report(loss, "adam")
                ft.step(total)
                epoch += 1
            opt_time += time.perf_counter() - t0
            if not met:
                break
            best = ([tr.theta.detach().clone() for tr in ft.trainers],
                    [(tr.times, tr.margins) for tr in ft.trainers],
                    (ft.pair_times, ft.pair_margins))  # fmt: skip
            if verify is None:
                break
            report(loss, "verify")
            cert = verify(ft.fleet({"converged": True}))
            verified = str(cert.status)
            if verified == "certified" or rnd >= cfg.refinement_rounds:
                break
            if not _refine_fleet(ft, cert):
                break
            ft.invalidate()
            rnd += 1
        if not met and best is not None:  # the budget ran out in a refinement round
            with torch.no_grad():
                for tr, theta, pts in zip(ft.trainers, best[0], best[1], strict=True):
                    tr.theta.copy_(theta)
                    tr.set_points(*pts)
            ft.set_pair_times(*best[2])
            ft.invalidate()
            met = True
        final = float(total.detach().item()) if total is not None else math.nan
        report(final, "done")
        terms: dict[str, float] = {}
        for p in per:  # summed over the agents, and the pairs' term
            for k, v in p[1].items():
                terms[k] = terms.get(k, 0.0) + float(v.detach().item())
        terms["separation"] = float(pv.detach().sum().item()) if pv is not None else 0.0
        counts = _violated_counts(per, pv)
        stats = {
            "converged": bool(met),
            "epochs": epoch,
            "wall_time_s": time.perf_counter() - t_start,
            "optimization_time_s": opt_time,
            "final_loss": 0.0 if met else final,
            "final_terms": {k: 0.0 for k in terms} if met else terms,
            "violated_points": {k: 0 for k in counts} if met else counts,
            "history": _downsample(*hist),
            "refinement_rounds": rnd,
            "verified": verified,
            "seed": seed,
            "device": dev_name,
            "dtype": cfg.dtype,
            "learning_rate": cfg.learning_rate,
            "pinstt_version": __version__,
            "route": plan_rec,
            "planning_time_s": plan_s,
            "route_search_time_s": search_s,
            "agents": len(subs),
            "stalled": stalled,
        }
        return ft.fleet(stats)


def _violated_counts(per: list[tuple[Any, ...]], pv: Any) -> dict[str, int]:
    """Violated points per constraint, summed over the agents, and the pair times with a
    violated pair ("separation")."""
    from .losses import violated_points

    counts: dict[str, int] = {}
    for p in per:
        for k, v in violated_points(p[2]).items():
            counts[k] = counts.get(k, 0) + v
    counts["separation"] = int((pv > 0).any(dim=1).sum()) if pv is not None and pv.numel() else 0
    return counts


def _refine_fleet(ft: FleetTrainer, cert: Any) -> bool:
    """New points from a fleet certificate: an agent's own (as :func:`.training._refine`) or
    pair times around a separation counterexample / in unproved pair pieces."""
    added = False
    for tr, sub_cert in zip(ft.trainers, cert.agent_certificates, strict=True):
        if sub_cert.status != "certified":
            added |= _refine(tr, sub_cert)
    sep = cert.separation
    h = float(ft.pair_times[1] - ft.pair_times[0]) if len(ft.pair_times) > 1 else 1.0
    if sep.counterexample is not None:
        t = float(sep.counterexample[2])
        added |= ft.add_pair_times(np.array([t, t - h / 4, t + h / 4, t - h / 2, t + h / 2]),
                                   ft.margin) > 0  # fmt: skip
    elif sep.unproved_pieces:
        mids = np.array([(a + b) / 2 for a, b in sep.unproved_pieces])
        added |= ft.add_pair_times(mids, REFINE_MARGIN_FACTOR * ft.margin) > 0
    return bool(added)
