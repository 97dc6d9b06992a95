"""The agents of a task trained together (A >= 1) and the optimizer loop over them.

A :class:`Team` holds one :class:`~.trainer.Trainer` per agent (its network, ansatz and
collocation set, for its agent spec :func:`~pinstt_cli.spec.agent_spec`) and their
:class:`~.pairs.Pairs`. One epoch evaluates every agent's loss at its own collocation points
and the pair term at the pair times (none for one robot), and takes one Adam step for every
agent that moves:

    L = sum over agents of L_k + L_sep.

Only the *moving* agents are evaluated anew: those not met at the last epoch (a loss term
positive, or a check failed) and those in a violated pair (the others have no gradient, are
not stepped and keep their cached values, so an epoch costs in the agents that move). "Met"
means every agent's constraints hold at its points (:meth:`.trainer.Trainer.met`) and every
pair at the pair times. With one agent this is exactly one robot's training: the same
operations in the same order.

:func:`iterate` runs optimizer steps (Adam or L-BFGS) until the team is met, the epoch budget
ends or a stall detector says so. What to do with a round (escalation, refinement, the result)
is :mod:`.training`'s.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..spec import Spec
from ..tube import FleetTube, Tube, architecture, task_tube
from .pairs import SEPARATION, Pairs
from .rounds import _metadata, _refine, derive_seed
from .trainer import ACTIVE_MIN_PAIRS, PROGRESS_EVERY, Trainer

Report = Callable[[float, dict[str, int], str], None]  # (loss, violated points, phase)


@dataclass(frozen=True)
class Evaluation:
    """One epoch's evaluation: the total loss, per agent (total, terms, violations,
    boundary error) and whether it is met, and the pair term's violations."""

    total: Any
    agents: list[tuple[Any, ...]]
    met: list[bool]
    pairs: dict[str, Any]

    def detached(self) -> Evaluation:
        return Evaluation(self.total.detach(), [_detached(p) for p in self.agents], self.met,
                          {k: v.detach() for k, v in self.pairs.items()})  # fmt: skip


def _detached(res: tuple[Any, ...]) -> tuple[Any, ...]:
    total, terms, viol, bc_err = res
    return (total.detach(), {k: v.detach() for k, v in terms.items()},
            {k: v.detach() for k, v in viol.items()}, bc_err)  # fmt: skip


def _per_point(res: tuple[Any, ...]) -> tuple[Any, ...]:
    """``res`` with each violation reduced to its largest per point ((M, m) -> (M, 1)): all
    the counts and the stall detector read of them is which points are violated (an (M, K)
    obstacle matrix per agent is 4.6 MB on a warehouse map)."""
    total, terms, viol, bc_err = res
    return total, terms, {k: v.amax(dim=1, keepdim=True) if v.ndim == 2 and v.shape[1] > 1
                          else v for k, v in viol.items()}, bc_err  # fmt: skip


EAGER_AGENTS = 16  # from this many agents on, each agent's own loss is backpropagated at once


class Team:
    """The agents' trainers (one per agent spec, warm-started from ``bases``) and their pairs."""

    def __init__(self, spec: Spec, subs: list[Spec], bases: tuple[Any, ...], seed: int,
                 device: Any, dtype: Any, hidden: tuple[int, ...] | None = None,
                 activation: str | None = None, zero_start: bool = False,
                 active_min_pairs: int = ACTIVE_MIN_PAIRS) -> None:  # fmt: skip
        import torch

        from .base_curve import resolve_base

        bases = tuple(resolve_base(b) for b in bases)  # a deferred candidate's spline, now
        self.torch, self.spec, self.subs = torch, spec, subs
        self.trainers = [
            Trainer(
                sub, derive_seed(seed, k), device, dtype, hidden, activation, active_min_pairs, b
            )
            for k, (sub, b) in enumerate(zip(subs, bases, strict=True))
        ]
        if zero_start:  # a planned warm start is not disturbed by the initialization
            for tr, b in zip(self.trainers, bases, strict=True):
                if b is not None:
                    tr.zero_output()
        self.pairs = Pairs(spec, self.trainers)
        # a large fleet backpropagates each agent's own loss as soon as it is evaluated, so one
        # agent's graph (its points against a map's boxes: ~20 MB on a warehouse) is alive at
        # a time instead of all of them until the step (100 agents: 2 GB); the pair terms keep
        # their one backward. Smaller fleets keep the single backward (the same sums, in the
        # same order, as before)
        self.eager = len(self.trainers) >= EAGER_AGENTS
        self.invalidate()

    def invalidate(self) -> None:
        """Forget the cached evaluations (after the points or the weights changed)."""
        self.cache: list[Any] = [None] * len(self.trainers)
        self.moving = np.ones(len(self.trainers), bool)

    # ------------------------------------------------------------------------------------
    def evaluate(self) -> Evaluation:
        """The loss at the current weights: the moving agents evaluated anew, the others
        from the cache."""
        per, met, states, fresh = [], [], [], []
        for k, tr in enumerate(self.trainers):
            if self.moving[k] or self.cache[k] is None:
                res = tr.evaluate()
                ok = tr.met(res[0].detach().item(), res[1], res[3])
                if self.eager:  # its gradient now, its graph freed, its violations per point
                    if res[0].requires_grad:
                        tr.theta.grad = None
                        res[0].backward()
                    res = _per_point(_detached(res))
                here = self.pairs.state(k)
                fresh.append(k)
            else:
                res, ok, here = self.cache[k]
            per.append(res)
            met.append(ok)
            states.append(here)
        pair_terms = self.pairs.terms(states)
        moving = np.array([not ok for ok in met])
        self.pairs.mark(pair_terms, moving)
        self.moving = moving
        for k in fresh:  # the cache is read only for an agent that does not move: only its
            # evaluation is kept (detached), not every moving agent's every epoch
            here = states[k]
            kept = None if here is None else (here[0].detach(), here[1].detach())
            self.cache[k] = None if moving[k] else (_detached(per[k]), met[k], kept)
        return Evaluation(self._total(per, pair_terms), per, met, pair_terms)

    def _total(self, per: list[tuple[Any, ...]], pair_terms: dict[str, Any]) -> Any:
        total = per[0][0]
        for p in per[1:]:
            total = total + p[0]
        for pv in pair_terms.values():
            total = total + self.pairs.weight * pv.sum()
        return total

    def loss(self) -> Any:
        """The total loss with every agent evaluated anew (L-BFGS's closure)."""
        per = [tr.evaluate() for tr in self.trainers]
        states = [self.pairs.state(k) for k in range(len(self.trainers))]
        return self._total(per, self.pairs.terms(states))

    def met(self, ev: Evaluation) -> bool:
        return all(ev.met) and self.pairs.met(ev.pairs)

    def step(self, total: Any) -> None:
        """One Adam step for every moving agent."""
        if total.requires_grad:
            total.backward()
        elif not self.eager:
            return
        for k, tr in enumerate(self.trainers):
            if self.moving[k] and tr.theta.grad is not None:
                tr.adam.step()
            else:
                tr.theta.grad = None

    # ------------------------------------------------------------------------------------
    def counts(self, ev: Evaluation) -> dict[str, int]:
        """Violated points per constraint, summed over the agents, and the pair times with a
        violated pair ("separation")."""
        from .losses import violated_points

        counts: dict[str, int] = {}
        for p in ev.agents:
            for k, v in violated_points(p[2]).items():
                counts[k] = v if k not in counts else counts[k] + v
        return {**counts, **self.pairs.counts(ev.pairs)}

    def terms(self, ev: Evaluation) -> dict[str, float]:
        """Every loss term, summed over the agents, and the pair term."""
        terms: dict[str, float] = {}
        for p in ev.agents:
            for k, v in p[1].items():
                x = float(v.detach().item())
                terms[k] = x if k not in terms else terms[k] + x
        for k, pv in ev.pairs.items():
            terms[k] = float(pv.detach().sum().item())
        return terms

    def weighted(self, terms: dict[str, float]) -> float:
        """sum_k w_k L_k of :meth:`terms`."""
        weights = {**self.trainers[0].problem.weights, SEPARATION: self.pairs.weight}
        return float(sum(weights[k] * v for k, v in terms.items()))

    def violations(self, ev: Evaluation) -> dict[Any, Any]:
        """The per-point violations of the moving agents and of the pairs (a stall
        detector's input: the agents that do not move have no violated point)."""
        out: dict[Any, Any] = {(k, name): v for k, p in enumerate(ev.agents) if self.moving[k]
                               for name, v in p[2].items()}  # fmt: skip
        return {**out, **ev.pairs}

    # ------------------------------------------------------------------------------------
    def snapshot(self) -> tuple[Any, ...]:
        """The weights and every point set (to come back to with :meth:`restore`)."""
        thetas = [tr.theta.detach().clone() for tr in self.trainers]
        return thetas, [(tr.times, tr.margins) for tr in self.trainers], self.pairs.snapshot()

    def restore(self, snap: tuple[Any, ...]) -> None:
        thetas, points, pair_times = snap
        with self.torch.no_grad():
            for tr, theta, pts in zip(self.trainers, thetas, points, strict=True):
                tr.theta.copy_(theta)
                tr.set_points(*pts)
        self.pairs.set_times(*pair_times)
        self.invalidate()

    def refine(self, agent_certificates: tuple[Any, ...], separation: Any) -> bool:
        """New points from a certificate: each agent's own (:func:`.rounds._refine`), and pair
        times from the separation proof (None without pairs). False when nothing is new."""
        added = False
        for tr, cert in zip(self.trainers, agent_certificates, strict=True):
            if cert.status != "certified":
                added |= _refine(tr, cert)
        added |= self.pairs.refine(separation)
        self.invalidate()
        return bool(added)

    def task_tube(self, stats: dict[str, Any], own: dict[str, Any] | None = None
                  ) -> Tube | FleetTube:  # fmt: skip
        """The task's tube (:func:`pinstt_cli.tube.task_tube`): every agent's tube with
        ``own`` (default: whether it converged) as its training record, and for a fleet the
        record ``stats`` with the pair times."""
        own = {"converged": stats["converged"]} if own is None else own
        tubes = tuple(tr.tube(_metadata(tr, own)) for tr in self.trainers)
        meta = {"architecture": architecture(self.subs[0]),
                "training": {**stats, **self.pairs.record()}}  # fmt: skip
        return task_tube(self.spec, tubes, meta)


# ----------------------------------------------------------------------------------------
# The optimizer loop
def adam_step(team: Team) -> Callable[[Any], None]:
    return team.step


def optimize(
    team: Team,
    state: dict[str, int],
    budget: int,
    hist: tuple[list[float], list[float]],
    report: Report,
    stall: Callable[[int, float, dict[Any, Any]], bool] | None = None,
) -> tuple[bool, Evaluation]:
    """Adam steps until the team is met, ``budget`` epochs ran or ``stall`` says so."""
    return iterate(team, state, budget, hist, report, team.step, "adam", stall)


def lbfgs(
    team: Team,
    state: dict[str, int],
    budget: int,
    hist: tuple[list[float], list[float]],
    report: Report,
) -> tuple[bool, Evaluation]:
    """L-BFGS iterations (strong Wolfe line search) after Adam, until met or ``budget``."""
    opt = team.torch.optim.LBFGS(
        [tr.theta for tr in team.trainers],
        lr=1.0,
        max_iter=1,
        history_size=20,
        line_search_fn="strong_wolfe",
    )

    def closure() -> Any:
        opt.zero_grad(set_to_none=True)
        total = team.loss()
        total.backward()
        return total

    def step(_total: Any) -> None:
        opt.step(closure)
        team.invalidate()  # every agent's weights moved

    return iterate(team, state, budget, hist, report, step, "lbfgs")


def iterate(
    team: Team,
    state: dict[str, int],
    budget: int,
    hist: tuple[list[float], list[float]],
    report: Report,
    step: Callable[[Any], Any],
    phase: str,
    stall: Callable[[int, float, dict[Any, Any]], bool] | None = None,
) -> tuple[bool, Evaluation]:
    """Evaluate, record, stop when met, at ``budget`` or when ``stall`` says so, else take one
    ``step`` of the loss. Returns (met, the last evaluation, detached)."""
    while True:
        ev = team.evaluate()
        loss = ev.total.detach().item()
        hist[0].append(float(state["epoch"]))
        hist[1].append(loss)
        met = team.met(ev)
        if (
            met
            or state["epoch"] >= budget
            or (stall is not None and stall(state["epoch"], loss, team.violations(ev)))
        ):
            return met, ev.detached()
        if state["epoch"] % PROGRESS_EVERY == 0:
            report(loss, team.counts(ev), phase)
        step(ev.total)
        state["epoch"] += 1
