"""Train the tube PINN Γ(t) = B(c(t), r(t)) of a spec: full-batch Adam on time collocation points.

The method of the paper (Basu, Das, Jagtap: "Learning Spatiotemporal Tubes for Temporal
Reach-Avoid-Stay Tasks using Physics-Informed Neural Networks"), with three changes:

* the boundary conditions hold exactly by construction (the ansatz of :mod:`pinstt_cli.tube`);
  the paper's soft MSE boundary loss stays available as ``tube.boundary: penalty``;
* the workspace box is constrained per face, not through an inscribed ball;
* verifier in the loop: once the loss is exactly zero, the continuous-time verifier
  (:mod:`pinstt_cli.proof.verification`) checks the tube; a counterexample time (or
  the midpoints of the pieces it could not prove) joins the collocation set and training goes
  on, until the tube is certified or the budget (``tube.refinement_rounds``, ``tube.epochs``)
  ends.

Training stops as soon as every loss term is exactly 0 (every constraint holds with the margin
at every collocation point) or when the epoch budget is spent.

Collocation points (``tube.collocation_points: auto``, see :func:`auto_collocation_points`):
M evenly spaced times including 0 and t_c, spacing h = t_c / (M - 1); every t in [0, t_c] is
within epsilon = h / 2 of a point (the Lipschitz route of the verifier uses this epsilon).

The parametrization and the optimizer loop are :mod:`.trainer`'s; the result types are in
:mod:`.result`; this module runs the rounds: the first one with escalation, then verification
and refinement.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from .._version import __version__
from ..proof.collocation import (  # noqa: F401  (re-exported: training.collocation_times)
    MAX_POINTS,
    MIN_POINTS,
    auto_collocation_points,
    collocation_times,
)
from ..spec import Spec
from .planning import SEARCH_DIMS, deadline_check, plan, split_timing
from .result import TrainProgress, TrainResult
from .rounds import (  # noqa: F401  (re-exported: what the rounds of a training share)
    HISTORY_POINTS,
    REFINE_MARGIN_FACTOR,
    STALL_EPOCHS,
    STALL_REL,
    _downsample,
    _metadata,
    _refine,
    _Stall,
    derive_seed,
)
from .trainer import (  # noqa: F401  (re-exported: the trainer's constants and helpers)
    ACTIVE_BUFFER,
    BOUNDARY_TOL,
    MAX_REFINE_POINTS,
    OUTPUT_SCALE,
    PROGRESS_EVERY,
    Adam,
    Trainer,
    _torch_threads,
    adam_step,
    init_parameters,
    iterate,
    lbfgs,
    optimize,
    resolve_device,
    resolve_options,
    workspace_extent,
)
from .visits import visit_base_curve

LBFGS_FRACTION = 0.1  # with tube.lbfgs: L-BFGS iterations after Adam, as a fraction of epochs
ACTIVE_MIN_PAIRS = 20_000  # points x obstacles from which the obstacle term uses an active set
ATTEMPT_SHARE = 0.2  # an attempt but the last runs at most this share of the epoch budget
MIN_ATTEMPT_EPOCHS = 500  # and at least this many; budgets under 2x this never escalate
EASY_EPOCHS = 50  # the first attempt, from the straight line, before any route search
# (the paper specs meet every constraint in 5-30 epochs from the straight line) ...
EASY_WORK = 6_000_000  # ... but at most this many (point x obstacle) pair-epochs, at least 5
# epochs: on a scene with a thousand obstacles the route is cheaper than gradient steps

_AUTO: Any = object()


def prove_no_tube(spec: Spec) -> Any:
    """Run again the decision that makes :func:`train` say "infeasible (proved)": the
    deadline and visit-window tests and the plan (route search, then the sound prover), for
    one robot or, per agent, for a fleet (:func:`.fleet_plan.plan_fleet`). All of it is
    deterministic (budgets in work), so a claim in a file can be checked before it is shown.
    Returns the TaskInfeasible (its reason and boxes) when the task is proved infeasible now,
    else None."""
    from ..errors import TaskInfeasible

    try:
        if spec.task.is_fleet:
            from ..spec import agent_specs
            from .fleet_plan import plan_fleet

            plan_fleet(spec, agent_specs(spec))
        else:
            deadline_check(spec)
            if not spec.task.visits:
                plan(spec)
    except TaskInfeasible as exc:
        return exc
    return None


def _default_verifier() -> Callable[[Any], Any]:
    """The verifier in the loop: :func:`pinstt_cli.proof.verification.verify`."""
    from ..proof.verification import verify

    return verify


def train(
    spec: Spec,
    *,
    seed: int | None = None,
    epochs: int | None = None,
    device: str | None = None,
    verifier: Any = _AUTO,
    progress: Callable[[TrainProgress], None] | None = None,
    route: bool = True,
) -> TrainResult:
    """Train the tube of ``spec``; returns a :class:`TrainResult` whose ``.tube`` is the tube.

    seed, epochs, device override ``spec.tube.seed``, ``.epochs``, ``.device`` (the embedded
    spec stays as given). ``verifier``: a callable ``tube -> certificate`` (with ``.status``
    "certified" | "violated" | "inconclusive", ``.counterexample.time``,
    ``.unproved_pieces``) used for refinement; by default
    :func:`pinstt_cli.proof.verification.verify`; None disables refinement. ``progress`` is
    called every PROGRESS_EVERY epochs and at phase changes with a :class:`TrainProgress`.
    ``route``: plan first (:func:`.planning.plan`: the deadline test, the straight-line
    check, the route search and the infeasibility proof; raises TaskInfeasible when no tube
    exists); False starts from the straight line as pinstt 0.1 did. A fleet spec
    (``task.agents``) trains with :func:`.fleet_training.train_fleet`; the result's ``.tube`` is
    then a :class:`~pinstt_cli.tube.FleetTube`.

    The epoch budget counts optimizer steps over all refinement rounds. When it runs out in a
    refinement round, the result is the last tube that met every constraint at its own
    collocation set (``converged`` stays true; ``verified`` says what the verifier found).
    """
    import torch

    if spec.task.is_fleet:  # one tube per agent, trained together (docs/train.md, "Fleets")
        from .fleet_training import train_fleet

        fleet = train_fleet(spec, seed=seed, epochs=epochs, device=device,
                            verifier=True if verifier is _AUTO else verifier, progress=progress,
                            route=route)  # fmt: skip
        return TrainResult.from_dict(fleet.metadata["training"], fleet)
    t_start = time.perf_counter()
    cfg = spec.tube
    seed, budget, dev_name, dev, dtype = resolve_options(spec, seed, epochs, device)
    if verifier is _AUTO:
        verifier = _default_verifier()

    threads = 1 if dev.type == "cpu" else None  # small tensors: one thread is fastest
    with _torch_threads(threads):
        from . import losses

        hist: tuple[list[float], list[float]] = ([], [])
        state = {"epoch": 0, "round": 0}
        opt_time, verified = 0.0, None
        best = None  # (parameters, extra-point count, terms, violations) of the last met tube

        def report(loss: float, viol: dict[str, Any], phase: str) -> None:
            if progress is not None:
                counts = losses.violated_points(viol)
                progress(TrainProgress(state["epoch"], budget, loss, counts, state["round"], phase))

        t0 = time.perf_counter()
        escalate = cfg.escalate and budget >= 2 * MIN_ATTEMPT_EPOCHS
        rnd = _Round(spec, seed, dev, dtype, state, budget, hist, report, escalate)
        tr, met, total, terms, viol, attempts, route_rec, route_times = _first_round(rnd, route)
        opt_time -= route_times.get("time_s", 0.0)  # planning is timed on its own
        opt_time += time.perf_counter() - t0
        while True:
            t0 = time.perf_counter()
            if state["round"] > 0:  # the first round ran in _attempts
                met, total, terms, viol = optimize(tr, state, budget, hist, report)
            if not met and cfg.lbfgs:
                extra = max(1, int(budget * LBFGS_FRACTION))
                met, total, terms, viol = lbfgs(tr, state, budget + extra, hist, report)
            opt_time += time.perf_counter() - t0
            if not met:
                break
            best = (tr.theta.detach().clone(), (tr.times, tr.margins), terms, viol)
            if verifier is None:
                break
            report(total.item(), viol, "verify")
            cert = verifier(tr.tube(_metadata(tr, {"converged": True})))
            verified = str(cert.status)
            if verified == "certified" or state["round"] >= cfg.refinement_rounds:
                break
            if not _refine(tr, cert):
                break
            state["round"] += 1

        if not met and best is not None:  # the budget ran out in a refinement round
            with torch.no_grad():
                tr.theta.copy_(best[0])
            tr.set_points(*best[1])
            met, terms, viol = True, best[2], best[3]
        final_terms = {k: v.item() for k, v in terms.items()}
        final_loss = float(sum(tr.problem.weights[k] * v for k, v in final_terms.items()))
        report(final_loss, viol, "done")
        stats = {
            "converged": bool(met),
            "epochs": state["epoch"],
            "wall_time_s": time.perf_counter() - t_start,
            "optimization_time_s": opt_time,
            "final_loss": final_loss,
            "final_terms": final_terms,
            "violated_points": losses.violated_points(viol),
            "history": _downsample(*hist),
            "refinement_rounds": state["round"],
            "verified": verified,
            "seed": seed,
            "device": dev_name,
            "dtype": cfg.dtype,
            "learning_rate": cfg.learning_rate,
            "pinstt_version": __version__,
            "attempts": attempts,
            "route": {**route_rec, "candidate": attempts[-1].get("route", "straight line")},
            "planning_time_s": route_times.get("time_s", 0.0),
            "route_search_time_s": route_times.get("search_s", 0.0),
            "hidden": list(tr.hidden),
            "activation": tr.activation,
        }
        meta = _metadata(tr, stats)
        tube = tr.tube(meta)
    return TrainResult.from_dict(meta["training"], tube)


# ----------------------------------------------------------------------------------------
# Escalation: restart a stalled first round with another initialization / architecture
def escalation_config(
    hidden: tuple[int, ...], activation: str, seed: int, attempt: int
) -> tuple[tuple[int, ...], str, int]:
    """(hidden, activation, seed) of attempt ``attempt``: the ladder of docs/train.md.

    0: the spec's network and seed; 1: the same network, a derived seed; 2: the other
    activation (sin, or tanh when the spec asks for sin); 3: twice the widths; 4: twice the
    widths and the other activation; then rungs 1-4 again, each with a new derived seed.
    """
    hidden = tuple(int(h) for h in hidden)
    alt = "tanh" if activation == "sin" else "sin"
    wide = tuple(2 * h for h in hidden)
    rungs = [(hidden, activation), (hidden, activation), (hidden, alt), (wide, activation)]
    rungs.append((wide, alt))
    h, act = rungs[attempt] if attempt < len(rungs) else rungs[1 + (attempt - 1) % 4]
    return h, act, derive_seed(seed, attempt)


@dataclass
class _Round:
    """What the attempts of the first round share: the task, the device, the epoch counter,
    the budget, the loss history and the progress callback."""

    spec: Spec
    seed: int
    device: Any
    dtype: Any
    state: dict[str, int]
    budget: int
    hist: tuple[list[float], list[float]]
    report: Callable[[float, dict[str, Any], str], None]
    escalate: bool


def _attempts(
    rnd: _Round, bases: tuple[Any, ...] = (None,)
) -> tuple[Trainer, bool, Any, dict[str, Any], dict[str, Any], list[dict[str, Any]]]:
    """The first round of Adam, restarted with :func:`escalation_config` on a stall.

    Without ``escalate``: one attempt with the spec's network over the whole budget (the
    behaviour of pinstt before escalation). With it, an attempt ends when it meets every
    constraint (then training goes on with it), when it stalls (:class:`_Stall`), or when it
    has run its share, max(ATTEMPT_SHARE x budget, MIN_ATTEMPT_EPOCHS) epochs; the attempt
    that would leave fewer than MIN_ATTEMPT_EPOCHS epochs after its share is the last and
    runs to the end of the budget without stall detection. Epochs count over all attempts.
    When none meets, the attempt with the lowest final loss is returned.
    Returns (trainer, met, total, terms, violations, attempt records).
    """
    spec, seed, device, dtype, state = rnd.spec, rnd.seed, rnd.device, rnd.dtype, rnd.state
    budget, hist, report, escalate = rnd.budget, rnd.hist, rnd.report, rnd.escalate
    cfg = spec.tube
    share = max(int(ATTEMPT_SHARE * budget), MIN_ATTEMPT_EPOCHS)
    log: list[dict[str, Any]] = []
    best: tuple[float, Trainer, tuple[Any, ...]] | None = None
    attempt = 0
    routes = sum(b is not None for b in bases)
    while True:
        k, rung = _rung(attempt, len(bases))
        hidden, act, s = escalation_config(cfg.hidden, cfg.activation, seed, rung)
        tr = Trainer(spec, s, device, dtype, hidden, act, ACTIVE_MIN_PAIRS, bases[k])
        start = state["epoch"]
        last = not escalate or budget - (start + share) < MIN_ATTEMPT_EPOCHS
        cap = budget if last else start + share
        stall = None if last else _Stall()
        met, total, terms, viol = iterate(tr, state, cap, hist, report, adam_step(tr), "adam",
                                           stall)  # fmt: skip
        loss = float(total.item())
        outcome = "met" if met else "stalled" if stall is not None and stall.stalled else (
            "budget" if last else "share")  # fmt: skip
        log.append({
            "attempt": attempt, "hidden": list(hidden), "activation": act, "seed": s,
            "start_epoch": start, "epochs": state["epoch"] - start, "final_loss": loss,
            "violated_points": int(sum(losses_count(viol).values())), "outcome": outcome,
            "route": "straight line" if bases[k] is None else f"route {k + 1} of {routes}",
        })  # fmt: skip
        if met:
            return tr, met, total, terms, viol, log
        if best is None or loss < best[0]:
            best = (loss, tr, (total, terms, viol))
        if last or state["epoch"] >= budget:
            tr, (total, terms, viol) = best[1], best[2]
            return tr, False, total, terms, viol, log
        attempt += 1


def _first_round(rnd: _Round, route: bool) -> tuple[Any, ...]:
    """The first round: the deadline test, a short attempt from the straight line (the easy
    case stays free: EASY_EPOCHS at most, fewer on large scenes (EASY_WORK), no search);
    then, if it did not meet every constraint, the plan (route candidates, or a proof of
    infeasibility) and the attempts of :func:`_attempts` from its candidates. Returns
    _attempts' tuple plus the planning record (deterministic) and its timings."""
    spec, seed, device, dtype, state = rnd.spec, rnd.seed, rnd.device, rnd.dtype, rnd.state
    if spec.task.visits:  # a mission: the base curve through the regions (learn/visits.py)
        deadline_check(spec)
        t0 = time.perf_counter()
        base, rec = visit_base_curve(spec, route)
        took = time.perf_counter() - t0
        out = _attempts(rnd, (base,))
        return (*out, {**rec, "feasibility": "route found"}, {"time_s": took, "search_s": took})
    if not route:
        out = _attempts(rnd)
        return (*out, {"method": "straight line (route off)"}, {})
    deadline_check(spec)  # raises TaskInfeasible: no tube can arrive in time
    easy: list[dict[str, Any]] = []
    if spec.dim in SEARCH_DIMS and spec.tube.boundary == "exact":
        tr = Trainer(spec, seed, device, dtype, None, None, ACTIVE_MIN_PAIRS)
        pairs = tr.times.size * max(1, spec.task.obstacle_count)  # a map's boxes included
        cap = min(EASY_EPOCHS, max(5, EASY_WORK // pairs), rnd.budget)
        met, total, terms, viol = iterate(
            tr, state, cap, rnd.hist, rnd.report, adam_step(tr), "adam"
        )
        easy.append({
            "attempt": 0, "hidden": list(tr.hidden), "activation": tr.activation, "seed": seed,
            "start_epoch": 0, "epochs": state["epoch"], "final_loss": float(total.item()),
            "violated_points": int(sum(losses_count(viol).values())),
            "outcome": "met" if met else "easy budget", "route": "straight line",
        })  # fmt: skip
        if met:
            rec = {"method": "straight line", "feasibility": "feasible"}
            return tr, met, total, terms, viol, easy, rec, {}
        del tr  # its loss problem (a map's: (M, K, n) positions) is not needed any more
    the_plan = plan(spec)
    rec, times = split_timing(the_plan.record)
    bases = tuple(b for b in the_plan.bases if b is not None) if easy else the_plan.bases
    tr, met, total, terms, viol, log = _attempts(rnd, bases or (None,))
    for i, a in enumerate(log):
        a["attempt"] = i + len(easy)
    return tr, met, total, terms, viol, easy + log, rec, times


def _rung(attempt: int, candidates: int) -> tuple[int, int]:
    """(base curve index, escalation rung) of an attempt: with C > 1 candidates (routes, then
    the straight line) the first C attempts switch candidates with the spec's network and seed;
    later ones climb the ladder of :func:`escalation_config` from the first candidate."""
    if attempt < candidates:
        return attempt, 0
    return 0, attempt - candidates + 1


def losses_count(viol: dict[str, Any]) -> dict[str, int]:
    """Violated collocation points per constraint (:func:`pinstt_cli.losses.violated_points`)."""
    from .losses import violated_points

    return violated_points(viol)
