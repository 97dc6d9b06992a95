"""Simulating a fleet (``task.agents``): every agent's plant and controller following its own
tube with its own disturbance, all agents stepped together (numpy only).

Each agent is simulated exactly as one robot (:func:`.simulation.batch_steps`, for its agent
spec :func:`~pinstt_cli.spec.fleet.agent_spec` with the fleet's system, controller and
simulation sections) with its own seed :func:`agent_seed` (seed, a), which draws its random
starts and its disturbance. Rollout k of the fleet is every agent's rollout k. The agents'
batches advance one chunk of steps at a time, in lockstep, so the robots' pairwise distances are
folded in at every step (:class:`.fleet_rollouts.SeparationAccumulator`) with memory bounded by
one chunk. Batches of rollouts may run in worker processes (``workers``), as for one robot:
the results do not depend on the batching.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import InputError
from ..spec import Spec, agent_specs
from . import simulation as S
from .fleet_rollouts import FleetRollouts, SeparationAccumulator, finish_separation


def agent_seed(seed: int, agent: int) -> int:
    """Agent ``agent``'s simulation seed, derived from the fleet's ``seed``: the first 32-bit
    word of ``numpy.random.SeedSequence([seed, agent])`` (distinct streams per agent)."""
    return int(np.random.SeedSequence([int(seed), int(agent)]).generate_state(1)[0])


def simulate_fleet(
    fleet: Any,
    spec: Spec | None = None,
    *,
    rollouts: int | None = None,
    seed: int | None = None,
    dt: float | None = None,
    workers: int | None = None,
    start_fraction: float | None = None,
    record_every: int = 1,
    progress: S.Progress | None = None,
) -> FleetRollouts:
    """K closed-loop rollouts of a :class:`~pinstt_cli.tube.FleetTube` (see the module doc);
    the arguments as :func:`.simulation.simulate`'s (``progress`` counts fleet rollout-steps)."""
    spec = fleet.spec if spec is None else spec
    if spec.task != fleet.spec.task:
        raise InputError("the spec's task differs from the task the tubes were trained for")
    k, seed, dt, workers, frac = S.resolve_settings(
        spec, rollouts, seed, dt, workers, start_fraction
    )
    subs = agent_specs(spec)
    seeds = [agent_seed(seed, a) for a in range(len(subs))]
    for sub in subs:
        S.check_settings(sub, k, seed, dt, workers, frac)
    args = (fleet, spec, seed, dt, record_every, frac)
    parts = S.run_batches(args, k, workers, progress, _fleet_batch, _fleet_worker)
    plant = S.make_plant(subs[0])
    agent_ro = tuple(
        S._merge([p["agents"][a] for p in parts], subs[a], plant, seeds[a], dt, record_every, frac)
        for a in range(len(subs))
    )
    sep = {
        name: np.concatenate([p["separation"][name] for p in parts], axis=0)
        for name in ("pair_min_distance", "pair_min_time", "pair_first_close")
    }
    return FleetRollouts(
        agents=tuple(spec.task.agent_names),
        separation_m=float(spec.task.separation_m),
        seed=int(seed),
        agent_seeds=tuple(seeds),
        agent_rollouts=agent_ro,
        pairs=parts[0]["separation"]["pairs"],
        metadata={"workers": len(parts)},
        **sep,
    )


def _fleet_worker(args: tuple, ids: np.ndarray) -> dict[str, Any]:
    return _fleet_batch(*args, ids, S.queue_progress())


def _fleet_batch(
    fleet: Any,
    spec: Spec,
    seed: int,
    dt: float,
    record_every: int,
    frac: float,
    ids: np.ndarray,
    progress: S.Progress | None,
) -> dict[str, Any]:
    """Every agent's batch of rollouts ``ids``, stepped together; the separation folded in."""
    subs = agent_specs(spec)
    agents = len(subs)
    kk = ids.size
    n = spec.dim
    n_obs = max(S.geometry.Obstacles.from_task(spec.task).count, 1)
    chunk = int(max(1, min(S.MAX_CHUNK_STEPS, S.CHUNK_ELEMENTS // (kk * n_obs * n * agents))))
    times = S.time_grid(spec.task.horizon, dt)
    steps = times.size - 1
    gens = [
        S.batch_steps(tube, sub, agent_seed(seed, a), dt, record_every, frac, ids, None, chunk)
        for a, (tube, sub) in enumerate(zip(fleet.tubes, subs, strict=True))
    ]
    acc = SeparationAccumulator(agents, kk, spec.task.separation_m)
    results: list[Any] = [None] * agents
    while results[0] is None:
        ys, stops, a0 = [], [], 0
        for a, g in enumerate(gens):
            try:
                a0, _b, y, stop = next(g)
            except StopIteration as done:
                results[a] = done.value
                continue
            ys.append(y)
            stops.append(stop)
        if ys:
            acc.fold(a0, ys, stops)
            if progress is not None:
                progress(min(a0 + ys[0].shape[0], steps) * kk, steps * kk)
    return {"agents": results, "separation": finish_separation(acc, times)}
