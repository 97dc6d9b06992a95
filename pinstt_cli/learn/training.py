"""Train the tubes of a task with A >= 1 agents: one robot's tube PINN Γ(t) = B(c(t), r(t)), or
one per agent of a fleet (``task.agents``), trained together; full-batch Adam on time
collocation points.

The method of the paper (Basu, Das, Jagtap: "Learning Spatiotemporal Tubes for Temporal
Reach-Avoid-Stay Tasks using Physics-Informed Neural Networks"), with three changes:

* the boundary conditions hold exactly by construction (the ansatz of :mod:`pinstt_cli.tube`);
  the paper's soft MSE boundary loss stays available as ``tube.boundary: penalty``;
* the workspace box is constrained per face, not through an inscribed ball;
* verifier in the loop: once the loss is exactly zero, the continuous-time verifier
  (:mod:`pinstt_cli.proof.verification`) checks the tube; a counterexample time (or
  the midpoints of the pieces it could not prove) joins the collocation set (of the agent, or
  the pair times) and training goes on, until the tube is certified or the budget
  (``tube.refinement_rounds``, ``tube.epochs``) ends.

Training stops as soon as every loss term is exactly 0 (every constraint holds with the margin
at every collocation point, every pair at every pair time) or when the epoch budget is spent.

Collocation points (``tube.collocation_points: auto``, see :func:`auto_collocation_points`):
M evenly spaced times including 0 and t_c, spacing h = t_c / (M - 1); every t in [0, t_c] is
within epsilon = h / 2 of a point (the Lipschitz route of the verifier uses this epsilon).

One path for every A: :func:`train` plans the warm start, runs the first round (attempts) on a
:class:`.team.Team` of the agents (one :class:`~.trainer.Trainer` each, and their pairs,
:mod:`.pairs`: none when A = 1), then verification and refinement. What one robot and a
fleet do differently is data of that path (:func:`_regime`): a robot tries the straight line
first, plans with :func:`.planning.plan`, climbs the escalation ladder on a stall and may
finish with L-BFGS; a fleet plans with :func:`.fleet_plan.plan_fleet`, starts exactly on its
warm start and stops after FLEET_STALL_EPOCHS epochs without progress. The result types are
in :mod:`.result`; the regime's ``pack`` (:func:`_regime`) picks the result's record.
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
from ..spec import Spec, agent_specs
from ..spec.robot_speed import choose_acceleration, choose_speeds, with_speeds
from ..tube import FleetTube, Tube
from .fleet_plan import fleet_candidates
from .planning import SEARCH_DIMS, Candidates, deadline_check, robot_candidates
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
from .team import Evaluation, Team, adam_step, iterate, lbfgs, optimize  # noqa: F401
from .trainer import (  # noqa: F401  (re-exported: the trainer's constants and helpers)
    ACTIVE_BUFFER,
    BOUNDARY_TOL,
    MAX_REFINE_POINTS,
    OUTPUT_SCALE,
    PROGRESS_EVERY,
    Adam,
    Trainer,
    _torch_threads,
    init_parameters,
    resolve_device,
    resolve_options,
    workspace_extent,
)

LBFGS_FRACTION = 0.1  # with tube.lbfgs: L-BFGS iterations after Adam, as a fraction of epochs
ACTIVE_MIN_PAIRS = 20_000  # points x obstacles from which the obstacle term uses an active set
ATTEMPT_SHARE = 0.2  # an attempt but the last runs at most this share of the epoch budget
MIN_ATTEMPT_EPOCHS = 500  # and at least this many; budgets under 2x this never escalate
EASY_EPOCHS = 50  # the first attempt, from the straight line, before any route search
EASY_PAUSE = 30  # ... paused here to plan when its loss is still above EASY_PAUSE_LOSS x its
EASY_PAUSE_LOSS = 0.04  # first (late meeters are below); resumed when no route is found
UNDECIDED_EPOCHS = 150  # epochs from the straight line when no route was found nor a proof
# (the paper specs meet every constraint in 5-30 epochs from the straight line) ...
EASY_WORK = 6_000_000  # ... but at most this many (point x obstacle) pair-epochs, at least 5
# epochs: on a scene with a thousand obstacles the route is cheaper than gradient steps
FAST_WORK = 150_000_000  # (point x obstacle) pair-epochs, at least FAST_MIN_EPOCHS epochs,
FAST_MIN_EPOCHS = 50  # when every route's base curve breaks L_c: 50-70 epochs (1.3-1.9 s)
# on a 256 x 256 MovingAI map, the whole budget on a small scene
FLEET_STALL_EPOCHS = 1000  # a fleet stops after this many epochs without progress (_Stall)

_AUTO: Any = object()


@dataclass(frozen=True)
class _Regime:
    """What one robot and a fleet do differently: data of the one path (docs/train.md)."""

    plan: Callable[..., tuple[Candidates, dict[str, Any], dict[str, float]]]  # warm starts
    easy: bool  # a short attempt from the straight line before planning
    escalate: bool  # restart a stalled attempt up the ladder (escalation_config)
    lbfgs: bool  # tube.lbfgs is honoured
    zero_start: bool  # the network's last layer starts at zero on a planned base curve
    stall_epochs: int | None  # the last attempt and the refinement rounds stop on a stall
    split: Callable[[Any], tuple[tuple[Any, ...], Any]]  # certificate -> (agents', pairs')
    pack: Callable[..., Tube | FleetTube]  # the tube and its training record


def _regime(spec: Spec) -> _Regime:
    """One robot: the easy attempt, :func:`.planning.plan`, escalation (``tube.escalate``),
    ``tube.lbfgs``, no stall stop after the last attempt. A fleet: its prioritized warm start
    (:func:`.fleet_plan.plan_fleet`) taken exactly, no escalation nor L-BFGS (yet), a stop
    after FLEET_STALL_EPOCHS epochs without progress."""
    cfg = spec.tube
    if spec.task.agent_count == 1:  # fleet boundary: the regimes differ (docs/train.md)
        return _Regime(
            plan=robot_candidates, easy=True, escalate=cfg.escalate, lbfgs=cfg.lbfgs,
            zero_start=True, stall_epochs=None, split=lambda cert: ((cert,), None),
            pack=_pack_robot,
        )  # fmt: skip
    return _Regime(
        plan=fleet_candidates, easy=False, escalate=False, lbfgs=False, zero_start=True,
        stall_epochs=FLEET_STALL_EPOCHS,
        split=lambda cert: (tuple(cert.agent_certificates), cert.separation), pack=_pack_fleet,
    )  # fmt: skip


def prove_no_tube(spec: Spec) -> Any:
    """Run again the decision that makes :func:`train` say "infeasible (proved)": each
    agent's deadline and visit-window tests and the plan (one robot's route search, then the
    sound prover; a fleet's :func:`.fleet_plan.plan_fleet`). All of it is deterministic
    (budgets in work), so a claim in a file can be checked before it is shown. Returns the
    TaskInfeasible (its reason and boxes) when the task is proved infeasible now, else None."""
    from ..errors import TaskInfeasible, TaskUndecided

    if spec.task.end_open:  # an any_of target: each member; a free end: only end-independent
        from .target_end import prove_open_end

        return prove_open_end(spec, prove_no_tube)
    subs = agent_specs(spec)
    try:
        for sub in subs:
            deadline_check(sub)
        # a mission's plan: its base curve, and a visit out of reach (learn/visit_reach.py)
        _regime(spec).plan(spec, subs, True, False)
    except TaskInfeasible as exc:
        return exc
    except TaskUndecided:  # no visit order timed within t_c (learn/visit_orders.py): no claim
        return None
    return None


def _default_verifier() -> Callable[[Any], Any]:
    """The verifier in the loop: :func:`pinstt_cli.proof.verification.verify` (A >= 1)."""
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
    """Train the tube of ``spec`` (:func:`_train_for`). A robot with ``system.input_limits``
    and no ``tube.lipschitz.center`` of the user's is trained for the speed bounds
    :func:`pinstt_cli.spec.robot_speed.choose_speeds` picks (a tube it can follow); the tube
    embeds ``spec`` as given and the verifier in the loop proves what ``spec`` demands. When
    the chosen bounds admit no tube (TaskInfeasible), the spec is trained as written, so a
    claim "infeasible (proved)" is always about the user's spec; so it is too when training for
    them does not converge (never worse than the spec as written). The choice (or None) is
    ``metadata["training"]["speed_choice"]``. An open end (``task.target.any_of``, or a free
    end) is trained for each concrete end in turn (:mod:`.target_end`)."""
    if spec.task.end_open:
        from .target_end import train_open_end

        return train_open_end(spec, train, seed=seed, epochs=epochs, device=device,
                              verifier=verifier, progress=progress, route=route)  # fmt: skip
    choice = choose_speeds(spec) or choose_acceleration(spec)
    kw = {"seed": seed, "epochs": epochs, "device": device, "progress": progress,
          "route": route}  # fmt: skip
    if choice is None:
        return _train_for(spec, verifier=verifier, **kw)
    from ..errors import TaskInfeasible, TaskUndecided

    check = _default_verifier() if verifier is _AUTO else verifier
    own = None if check is None else (lambda tube: check(_embed(tube, spec)))
    record: dict[str, Any] = choice.to_dict()
    chosen = with_speeds(spec, choice)
    try:
        res = _train_for(chosen, verifier=own, **kw)
    except (TaskInfeasible, TaskUndecided) as exc:  # undecided: learn/visit_orders.py
        record["used"] = False
        none = "no tube exists" if isinstance(exc, TaskInfeasible) else "no tube tried"
        record["text"] = (f"{choice.text}; {none} for those bounds ({exc}): trained "
                          "for the spec's own tube.lipschitz")  # fmt: skip
        res = _train_for(spec, verifier=verifier, **kw)
    else:
        if not res.converged and route:  # the short undecided budget: the whole one from the line
            again = _train_for(chosen, verifier=own, **{**kw, "route": False})
            if again.converged:
                res = again
                record["text"] = (f"{choice.text}; trained from the straight line (the route "
                                  "search found no route for those bounds)")  # fmt: skip
        record["used"] = bool(res.converged)
        if not res.converged:  # the chosen bounds too tight to train: the spec as written
            record["text"] = (
                f"{choice.text}; not converged for those bounds in {res.epochs} epochs: "
                "trained for the spec's own tube.lipschitz (simulate's speed condition says "
                "whether that tube can be followed)"
            )
            res = _train_for(spec, verifier=verifier, **kw)
    tube = _embed(res.tube, spec)
    tube.metadata["training"]["speed_choice"] = record
    return TrainResult.from_dict(tube.metadata["training"], tube)


def _embed(tube: Tube | FleetTube, spec: Spec) -> Tube | FleetTube:
    """``tube`` (trained for chosen speed bounds) with the user's ``spec`` (and its agent
    specs) embedded in place of the one it was trained for."""
    return tube.with_spec(spec)


def _train_for(
    spec: Spec,
    *,
    seed: int | None = None,
    epochs: int | None = None,
    device: str | None = None,
    verifier: Any = _AUTO,
    progress: Callable[[TrainProgress], None] | None = None,
    route: bool = True,
) -> TrainResult:
    """Train the tube of ``spec`` as written; returns a :class:`TrainResult` whose ``.tube`` is
    the task's tube: a :class:`~pinstt_cli.tube.Tube` for one robot, a
    :class:`~pinstt_cli.tube.FleetTube` for a fleet (``task.agents``; the result's fields are
    then the fleet's record).

    seed, epochs, device override ``spec.tube.seed``, ``.epochs``, ``.device`` (the embedded
    spec stays as given). ``verifier``: a callable ``tube -> certificate`` (with ``.status``
    "certified" | "violated" | "inconclusive", ``.counterexample.time``,
    ``.unproved_pieces``; a fleet's also ``.agent_certificates`` and ``.separation``) used for
    refinement; by default :func:`pinstt_cli.proof.verification.verify`; None disables
    refinement. ``progress`` is called every PROGRESS_EVERY epochs and at phase changes with a
    :class:`TrainProgress`. ``route``: plan first (one robot: :func:`.planning.plan`, the
    deadline test, the straight-line check, the route search and the infeasibility proof; a
    fleet: :func:`.fleet_plan.plan_fleet`; raises TaskInfeasible when no tube exists); False
    starts from the straight line(s) as pinstt 0.1 did.

    The epoch budget counts optimizer steps over all refinement rounds. When it runs out in a
    refinement round, the result is the last tube that met every constraint at its own
    collocation set (``converged`` stays true; ``verified`` says what the verifier found).
    """
    t_start = time.perf_counter()
    cfg = spec.tube
    seed, budget, dev_name, dev, dtype = resolve_options(spec, seed, epochs, device)
    if verifier is _AUTO:
        verifier = _default_verifier()
    regime = _regime(spec)

    threads = 1 if dev.type == "cpu" else None  # small tensors: one thread is fastest
    with _torch_threads(threads):
        hist: tuple[list[float], list[float]] = ([], [])
        state = {"epoch": 0, "round": 0}
        opt_time, verified = 0.0, None
        best = None  # (snapshot, evaluation) of the last team that met every constraint

        def report(loss: float, counts: dict[str, int], phase: str) -> None:
            if progress is not None:
                progress(TrainProgress(state["epoch"], budget, loss, counts, state["round"], phase))

        t0 = time.perf_counter()
        escalate = regime.escalate and budget >= 2 * MIN_ATTEMPT_EPOCHS
        final_stall = None if regime.stall_epochs is None else _Stall(regime.stall_epochs)
        rnd = _Round(spec, agent_specs(spec), regime, seed, dev, dtype, state, budget, hist,
                     report, escalate, final_stall)  # fmt: skip
        team, met, ev, attempts, route_rec, route_times = _first_round(rnd, route)
        opt_time -= route_times.get("time_s", 0.0)  # planning is timed on its own
        opt_time += time.perf_counter() - t0
        while True:
            t0 = time.perf_counter()
            if state["round"] > 0:  # the first round ran in _attempts
                met, ev = optimize(team, state, budget, hist, report, final_stall)
            if not met and regime.lbfgs:
                extra = max(1, int(budget * LBFGS_FRACTION))
                met, ev = lbfgs(team, state, budget + extra, hist, report)
            opt_time += time.perf_counter() - t0
            if not met:
                break
            best = (team.snapshot(), ev)
            if verifier is None:
                break
            report(ev.total.item(), team.counts(ev), "verify")
            cert = verifier(team.task_tube({"converged": True}))
            verified = str(cert.status)
            if verified == "certified" or state["round"] >= cfg.refinement_rounds:
                break
            if not team.refine(*regime.split(cert)):
                break
            state["round"] += 1

        if not met and best is not None:  # the budget ran out in a refinement round
            team.restore(best[0])
            met, ev = True, best[1]
        final_terms = team.terms(ev)
        final_loss = team.weighted(final_terms)
        counts = team.counts(ev)
        report(final_loss, counts, "done")
        stats = {
            "converged": bool(met),
            "epochs": state["epoch"],
            "wall_time_s": time.perf_counter() - t_start,
            "optimization_time_s": opt_time,
            "final_loss": final_loss,
            "final_terms": final_terms,
            "violated_points": counts,
            "history": _downsample(*hist),
            "refinement_rounds": state["round"],
            "verified": verified,
            "seed": seed,
            "device": dev_name,
            "dtype": cfg.dtype,
            "learning_rate": cfg.learning_rate,
            "pinstt_version": __version__,
        }
        plan = {
            "route": route_rec,
            "planning_time_s": route_times.get("time_s", 0.0),
            "route_search_time_s": route_times.get("search_s", 0.0),
        }
        stalled = bool(final_stall is not None and final_stall.stalled)
        tube = regime.pack(team, stats, plan, attempts, stalled)
    return TrainResult.from_dict(tube.metadata["training"], tube)


def _pack_robot(team: Team, stats: dict[str, Any], plan: dict[str, Any],
                attempts: list[dict[str, Any]], stalled: bool) -> Tube:  # fmt: skip
    """One robot's tube with its training record (the task's tube is the agent's): the
    attempts (escalation), the candidate trained from and the network trained."""
    tr = team.trainers[0]
    route = {**plan["route"], "candidate": attempts[-1].get("route", "straight line")}
    full = {**stats, "attempts": attempts, **plan, "route": route, "hidden": list(tr.hidden),
            "activation": tr.activation}  # fmt: skip
    return team.task_tube(full, own=full)


def _pack_fleet(team: Team, stats: dict[str, Any], plan: dict[str, Any],
                attempts: list[dict[str, Any]], stalled: bool) -> FleetTube:  # fmt: skip
    """A fleet's tube with its record (the FleetTube's): the agents, whether training
    stalled and the pair times; each agent's tube says whether it converged."""
    return team.task_tube({**stats, **plan, "agents": len(team.trainers), "stalled": stalled})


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
    """What the attempts of the first round share: the task and its agents, the regime, the
    device, the epoch counter, the budget, the loss history, the progress callback and the
    stall detector of the last attempt (None: it runs to the end of the budget)."""

    spec: Spec
    subs: list[Spec]
    regime: _Regime
    seed: int
    device: Any
    dtype: Any
    state: dict[str, int]
    budget: int
    hist: tuple[list[float], list[float]]
    report: Callable[[float, dict[str, int], str], None]
    escalate: bool
    final_stall: Any = None

    def team(self, bases: tuple[Any, ...], hidden: Any = None, activation: Any = None,
             seed: int | None = None) -> Team:  # fmt: skip
        """The agents' trainers from ``bases`` (agent k seeded with derive_seed(seed, k))."""
        seed = self.seed if seed is None else seed
        return Team(self.spec, self.subs, bases, seed, self.device, self.dtype, hidden,
                    activation, self.regime.zero_start, ACTIVE_MIN_PAIRS)  # fmt: skip


def _attempts(
    rnd: _Round, candidates: Candidates
) -> tuple[Team, bool, Evaluation, list[dict[str, Any]]]:
    """The first round of Adam, restarted with :func:`escalation_config` on a stall.

    Without ``escalate``: one attempt with the spec's network over the whole budget (the
    behaviour of pinstt before escalation, and a fleet's). With it, an attempt ends when it
    meets every constraint (then training goes on with it), when it stalls (:class:`_Stall`),
    or when it has run its share, max(ATTEMPT_SHARE x budget, MIN_ATTEMPT_EPOCHS) epochs; the
    attempt that would leave fewer than MIN_ATTEMPT_EPOCHS epochs after its share is the last
    and runs to the end of the budget, or to ``final_stall`` (a fleet's). Epochs count over all
    attempts. When none meets, the attempt with the lowest final loss is returned.
    Returns (team, met, last evaluation, attempt records).
    """
    spec, seed, state = rnd.spec, rnd.seed, rnd.state
    budget, hist, report, escalate = rnd.budget, rnd.hist, rnd.report, rnd.escalate
    cfg = spec.tube
    share = max(int(ATTEMPT_SHARE * budget), MIN_ATTEMPT_EPOCHS)
    log: list[dict[str, Any]] = []
    best: tuple[float, Team, Evaluation] | None = None
    attempt = 0
    straight = [all(b is None for b in cand) for cand in candidates]
    routes = straight.count(False)
    while True:
        k, rung = _rung(attempt, len(candidates))
        hidden, act, s = escalation_config(cfg.hidden, cfg.activation, seed, rung)
        team = rnd.team(candidates[k], hidden, act, s)
        start = state["epoch"]
        last = not escalate or budget - (start + share) < MIN_ATTEMPT_EPOCHS
        cap = budget if last else start + share
        stall = rnd.final_stall if last else _Stall()
        met, ev = iterate(team, state, cap, hist, report, team.step, "adam", stall)
        loss = float(ev.total.item())
        outcome = "met" if met else "stalled" if stall is not None and stall.stalled else (
            "budget" if last else "share")  # fmt: skip
        log.append({
            "attempt": attempt, "hidden": list(hidden), "activation": act, "seed": s,
            "start_epoch": start, "epochs": state["epoch"] - start, "final_loss": loss,
            "violated_points": int(sum(team.counts(ev).values())), "outcome": outcome,
            "route": "straight line" if straight[k] else f"route {k + 1} of {routes}",
        })  # fmt: skip
        if met:
            return team, met, ev, log
        if best is None or loss < best[0]:
            best = (loss, team, ev)
        if last or state["epoch"] >= budget:
            return best[1], False, best[2], log
        attempt += 1


def _first_round(rnd: _Round, route: bool) -> tuple[Any, ...]:
    """The first round: every agent's deadline test, a short attempt from the straight line
    (one robot without a grid map: the easy case stays free: EASY_EPOCHS at most, fewer on
    large scenes (EASY_WORK), paused at EASY_PAUSE for the plan when much loss is left, and
    resumed unless a route goes first); then, if it did not meet every constraint, the plan (route
    candidates, or a proof of infeasibility) and the attempts of :func:`_attempts` from its
    candidates. Returns (team, met, evaluation, attempt records), the planning record
    (deterministic) and its timings."""
    spec, subs, state = rnd.spec, rnd.subs, rnd.state
    if route or spec.task.visits:
        for sub in subs:
            deadline_check(sub)  # raises TaskInfeasible: no tube can arrive in time
    easy: list[dict[str, Any]] = []
    planned = None  # the plan, when the easy attempt paused for it
    if (rnd.regime.easy and route and not spec.task.visits and spec.dim in SEARCH_DIMS
            and spec.tube.boundary == "exact" and spec.task.grid_map is None):  # fmt: skip
        # a grid map (task.map) plans first: its straight line crosses walls of cells that
        # gradient steps do not bend around (on the MovingAI maps the easy attempt never met
        # and the first route met in 0 epochs: docs/train.md, "Hard tasks")
        team = rnd.team((None,) * len(subs))
        tr = team.trainers[0]
        pairs = tr.times.size * max(1, spec.task.obstacle_count)  # a map's boxes included
        cap = min(EASY_EPOCHS, max(5, EASY_WORK // pairs), rnd.budget)
        first = len(rnd.hist[1])  # the index of its first loss
        met, ev = iterate(team, state, min(cap, EASY_PAUSE), rnd.hist, rnd.report, team.step,
                          "adam")  # fmt: skip
        if not met and state["epoch"] < cap:
            # paused: with much of its loss left, plan (a proof of infeasibility raises here);
            # when the straight line is still the first candidate (no route; an
            # acceleration-limited robot's) or was not planned for, the same attempt resumes
            # to cap, the same floats as one call (docs/train.md, "The first round"); else
            # the routes are tried (most never meet: EASY_EPOCHS - EASY_PAUSE epochs saved)
            if float(ev.total.item()) > EASY_PAUSE_LOSS * rnd.hist[1][first]:
                planned = rnd.regime.plan(spec, subs, route, True)
            if planned is None or all(b is None for b in planned[0][0]):
                for h in rnd.hist:
                    h.pop()  # the evaluation at the pause, made again at the resume
                met, ev = iterate(team, state, cap, rnd.hist, rnd.report, team.step, "adam")
        easy.append({
            "attempt": 0, "hidden": list(tr.hidden), "activation": tr.activation,
            "seed": rnd.seed, "start_epoch": 0, "epochs": state["epoch"],
            "final_loss": float(ev.total.item()),
            "violated_points": int(sum(team.counts(ev).values())),
            "outcome": "met" if met else "easy budget", "route": "straight line",
        })  # fmt: skip
        if met:
            rec = {"method": "straight line", "feasibility": "feasible"}
            return team, met, ev, easy, rec, {}
        del team, tr  # its loss problem (a map's: (M, K, n) positions) is not needed any more
    if planned is None:
        planned = rnd.regime.plan(spec, subs, route, bool(easy))
    candidates, rec, times = planned
    if rec.get("feasibility") == "undecided" and all(b is None for c in candidates for b in c):
        # no route and no proof: a short try from the straight line, not minutes of descent
        rnd.budget = min(rnd.budget, state["epoch"] + UNDECIDED_EPOCHS)
    elif rec.get("base_speed") is not None:
        # every route's base curve is faster than L_c among static obstacles (learn/planning.py
        # _too_fast): on a large map descent does not slow such a route in thousands of epochs
        # (MovingAI, docs/train.md "Fast failure"); a small scene keeps its budget (it trains)
        pairs = collocation_times(spec).size * max(1, spec.task.obstacle_count)
        rnd.budget = min(rnd.budget, state["epoch"] + max(FAST_MIN_EPOCHS, FAST_WORK // pairs))
    team, met, ev, log = _attempts(rnd, candidates)
    for i, a in enumerate(log):
        a["attempt"] = i + len(easy)
    return team, met, ev, easy + log, rec, times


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
