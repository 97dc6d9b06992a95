"""Closed-loop simulation of a task with A >= 1 agents: every agent's plant + tube controller +
disturbance, K rollouts at once, all agents stepped together (numpy only).

Agents: a one-robot spec is one agent (a robot is a fleet of one); ``task.agents`` gives A >= 2.
Agent a is simulated exactly as one robot (:func:`batch_steps`) for its agent spec
(:func:`~pinstt_cli.spec.agent_spec`), following its own tube (``tube.agent_tubes[a]``), with
its own seed (:func:`agent_seeds`: one robot's is ``seed`` itself, agent a of a fleet's
:func:`agent_seed` (seed, a)), which draws its random starts and its disturbance. Rollout k of
the task is every agent's rollout k. The agents' batches advance one chunk of steps at a time,
in lockstep, so the robots' pairwise separation is folded in at every step
(:mod:`.separation`; zero pairs for one robot) with memory bounded by one chunk. The result is
:func:`~.rollout_metrics.task_rollouts`: :class:`Rollouts` for one robot, :class:`FleetRollouts`
for a fleet.

Time grid: t_j = j dt for j < S and t_S = t_c (S = ceil(t_c / dt); only the last step may be
shorter). Integration is fixed-step RK4 (:func:`rk4_step`). The control is a sampled-data
(zero-order hold) law, like a digital controller running at 1/dt: u_j is computed once from the
measured state x(t_j) and the tube at t_j, and held over [t_j, t_{j+1}) while RK4 integrates the
plant with the disturbance evaluated at its own stage times (sinusoid) or held as well (none,
constant, uniform).

Rollouts (per agent, with the agent's seed): rollout 0 starts at the start center (or
``system.initial_state``); rollout i > 0 at an output drawn uniformly in the open start ball
with ``numpy.random.default_rng((seed, i, 0))`` and an independent disturbance
(pinstt_cli.disturbance). Rollouts are independent rows of the same arrays, so batching them
(``workers``) cannot change any result.

A rollout whose normalized error reaches 1 (stage 1: it left the tube; stage k >= 2: it left its
funnel) or whose state stops being finite is stopped there: its trajectory ends at that sample
(later samples repeat its last state) and its violation is recorded. The other rollouts go on.

Input limits (``system.input_limits``, one bound per plant input): the command is clipped to
|u_i| <= limit_i before it is applied, and every applied step whose command exceeded a limit
counts as saturated (``Rollouts.saturated_share``). The controller's guarantee assumes an
unsaturated input, so it is claimed only for rollouts that never saturated.

Metrics are computed at every step, in chunks of steps so memory stays bounded; trajectories
are kept every ``record_every``-th sample (always including t = 0 and t_c).

Numerics: the tube is evaluated at every control time before the steps, in one batched pass,
with BLAS on one thread (OpenBLAS's threads cost far more than they save on products of
(T, 32) by (32, 32), and the sums a threaded product makes depend on the core count); one
rollout is stepped on Python floats (:mod:`.float_step`, the same numbers as the array loop).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Generator
from functools import singledispatch
from typing import Any

import numpy as np

from .. import geometry
from ..errors import InputError
from ..plants import make_plant
from ..proof.blas import single_threaded_blas
from ..spec import Spec, agent_specs
from ..tube import FleetTube, Tube
from .controller import ControllerConfig, FunnelController
from .disturbance import make_disturbance
from .float_step import FloatRollout
from .metric_accumulator import MetricAccumulator, accumulate_chunk
from .rollout_metrics import (  # noqa: F401  (Rollouts and FleetRollouts are re-exported)
    METRIC_FIELDS,
    TRAJECTORY_FIELDS,
    FleetRollouts,
    Rollouts,
    task_rollouts,
)
from .separation import PAIR_FIELDS, SeparationAccumulator, finish_separation
from .stepping import exceeds, finite, recorded_indices, rk4_step, time_grid  # noqa: F401
from .tracking import tracking_acceleration, tracking_law
from .visits import visit_info

CHUNK_ELEMENTS = 2_000_000  # bound on samples x rollouts x obstacles x n per metrics chunk
MAX_CHUNK_STEPS = 1000
TUBE_CHUNK = 1 << 14  # control times per tube evaluation (bounded memory on long horizons)

Progress = Callable[[int, int], None]  # (rollout-steps done, total)


# ----------------------------------------------------------------------------------------
# The simulation
def simulate(
    tube: Tube | FleetTube,
    spec: Spec | None = None,
    *,
    rollouts: int | None = None,
    seed: int | None = None,
    dt: float | None = None,
    workers: int | None = None,
    start_fraction: float | None = None,
    record_every: int = 1,
    progress: Progress | None = None,
) -> Rollouts | FleetRollouts:
    """Run K closed-loop rollouts of ``spec.system`` for every agent following its tube of
    ``tube`` (a :class:`~pinstt_cli.tube.Tube` or a :class:`~pinstt_cli.tube.FleetTube`; see
    the module doc): :class:`Rollouts` for one robot, :class:`FleetRollouts` for a fleet.

    ``spec`` defaults to the tube's own spec; when given, its task must equal the tube's (its
    system, controller and simulation sections may differ). ``rollouts``, ``seed``, ``dt``,
    ``workers`` and ``start_fraction`` override ``spec.simulation``. ``record_every`` = s
    keeps every s-th sample of the trajectories (0: only t = 0 and t_c); metrics always use
    every step. ``progress`` is called with (rollout-steps done, total), a rollout-step being
    a step of every agent. Raises InputError for inconsistent settings.
    """
    spec = tube.spec if spec is None else spec.with_end_of(tube.spec)  # an end it chose
    if spec.task != tube.spec.task:
        raise InputError("the spec's task differs from the task the tube was trained for")
    k, seed, dt, workers, frac = resolve_settings(spec, rollouts, seed, dt, workers, start_fraction)
    subs = agent_specs(spec)
    plants = [check_settings(sub, k, seed, dt, workers, frac) for sub in subs]
    seeds = agent_seeds(tube, seed)
    args = (tube, spec, seed, dt, record_every, frac)
    parts = run_batches(args, k, workers, progress)
    agent_ro = tuple(
        _merge([p["agents"][a] for p in parts], sub, plant, s, dt, record_every, frac)
        for a, (sub, plant, s) in enumerate(zip(subs, plants, seeds, strict=True))
    )
    separation = {name: np.concatenate([p["separation"][name] for p in parts], axis=0)
                  for name in PAIR_FIELDS[1:]}  # fmt: skip
    separation["pairs"] = parts[0]["separation"]["pairs"]
    meta = {"workers": len(parts)}
    return task_rollouts(tube, spec, agent_ro, separation, seed, tuple(seeds), meta)


simulate_fleet = simulate  # the name fleets were simulated by before (public API)


def agent_seed(seed: int, agent: int) -> int:
    """Agent ``agent``'s simulation seed in a fleet, derived from the fleet's ``seed``: the
    first 32-bit word of ``numpy.random.SeedSequence([seed, agent])`` (distinct streams)."""
    return int(np.random.SeedSequence([int(seed), int(agent)]).generate_state(1)[0])


@singledispatch
def agent_seeds(tube: Any, seed: int) -> list[int]:
    """Every agent's simulation seed, by the tube's kind (one function per type): a robot's
    ``[seed]`` (its rollouts are those of the seed itself), agent a of a fleet's
    :func:`agent_seed` (seed, a)."""
    return [int(seed)]


@agent_seeds.register(FleetTube)
def _fleet_seeds(tube: FleetTube, seed: int) -> list[int]:
    return [agent_seed(seed, a) for a in range(len(tube.tubes))]


def resolve_settings(
    spec: Spec,
    rollouts: int | None,
    seed: int | None,
    dt: float | None,
    workers: int | None,
    start_fraction: float | None,
) -> tuple[int, int, float, int, float]:
    """(K, seed, dt, workers, start_fraction): each argument, or ``spec.simulation``'s value
    where it is None."""
    sim = spec.simulation
    return (
        sim.rollouts if rollouts is None else int(rollouts),
        sim.seed if seed is None else int(seed),
        sim.dt if dt is None else float(dt),
        sim.workers if workers is None else int(workers),
        sim.start_fraction if start_fraction is None else float(start_fraction),
    )


def check_settings(spec: Spec, k: int, seed: int, dt: float, workers: int, frac: float) -> Any:
    """simulate's checks of the settings (InputError), without simulating; returns the plant."""
    if not 0.0 < frac <= 1.0:
        raise InputError(f"start_fraction must be in (0, 1] (got {frac})")
    if k < 1:
        raise InputError(f"rollouts must be >= 1 (got {k})")
    if not (dt > 0 and math.isfinite(dt)):
        raise InputError(f"dt must be a positive number (got {dt})")
    if workers < 1:
        raise InputError(f"workers must be >= 1 (got {workers})")
    if seed < 0:
        raise InputError(f"seed must be >= 0 (got {seed})")
    try:
        plant = make_plant(spec)
        ControllerConfig.from_spec(spec.controller, plant.order, dt, plant.DEFAULT_GAINS)
        input_limits(spec, plant)
    except (KeyError, ValueError) as exc:
        raise InputError(str(exc.args[0] if exc.args else exc)) from None
    return plant


def run_batches(args: tuple, k: int, workers: int, progress: Progress | None) -> list[Any]:
    """Rollouts 0..K-1 split into ``min(workers, K)`` batches: :func:`_batch` (``*args``,
    ids, progress) in this process when that is one, else :func:`run_parallel`."""
    ids = np.arange(k, dtype=np.int64)
    workers = min(workers, k)
    if workers == 1:
        return [_batch(*args, ids, progress)]
    return run_parallel(args, np.array_split(ids, workers), progress)


_QUEUE: Any = None


def _init_worker(queue: Any) -> None:
    global _QUEUE
    _QUEUE = queue


def queue_progress() -> Progress:
    """In a worker process: a progress callback that sends increments to the parent."""
    last = [0]

    def report(done: int, total: int) -> None:  # the parent sums increments of all batches
        if _QUEUE is not None:
            _QUEUE.put(done - last[0])
            last[0] = done

    return report


def _worker(args: tuple, ids: np.ndarray) -> dict[str, Any]:
    return _batch(*args, ids, queue_progress())


def run_parallel(args: tuple, batches: list[np.ndarray], progress: Progress | None) -> list[Any]:
    """Run :func:`_batch` (``*args``, batch) for each batch in worker processes (spawned, so
    the parent's threads don't matter); ``args[1]`` is the spec and ``args[3]`` the step dt
    (for the progress total)."""
    import multiprocessing as mp
    import queue as queue_mod
    from concurrent.futures import ProcessPoolExecutor, wait

    ctx = mp.get_context("spawn")
    q = ctx.Queue()
    steps = time_grid(args[1].task.horizon, args[3]).size - 1
    total = steps * sum(b.size for b in batches)
    with ProcessPoolExecutor(
        len(batches), mp_context=ctx, initializer=_init_worker, initargs=(q,)
    ) as ex:
        futs = [ex.submit(_worker, args, b) for b in batches]
        pending = set(futs)
        done_steps = 0
        while pending:
            finished, pending = wait(pending, timeout=0.2)
            try:
                while True:
                    done_steps += q.get_nowait()
            except queue_mod.Empty:
                pass
            if progress is not None:
                progress(min(done_steps, total), total)
        return [f.result() for f in futs]


def _batch(
    tube: Tube | FleetTube,
    spec: Spec,
    seed: int,
    dt: float,
    record_every: int,
    start_fraction: float,
    ids: np.ndarray,
    progress: Progress | None,
) -> dict[str, Any]:
    """Simulate the rollouts ``ids`` (K,) of every agent as one vectorized batch per agent
    (:func:`batch_steps`), the agents stepped together one chunk at a time and the robots'
    pairwise separation folded in: {"agents": each agent's arrays by name, "separation":
    :func:`~.separation.finish_separation`'s arrays}."""
    subs = agent_specs(spec)
    seeds = agent_seeds(tube, seed)
    kk = ids.size
    n_obs = max(geometry.Obstacles.from_task(spec.task).count, 1)
    size = kk * n_obs * make_plant(subs[0]).n * len(subs)  # samples x obstacles x n per step
    chunk = int(max(1, min(MAX_CHUNK_STEPS, CHUNK_ELEMENTS // size)))
    times = time_grid(spec.task.horizon, dt)
    steps = times.size - 1
    gens = [
        batch_steps(t, sub, s, dt, record_every, start_fraction, ids, chunk)
        for t, sub, s in zip(tube.agent_tubes, subs, seeds, strict=True)
    ]
    acc = SeparationAccumulator(len(gens), kk, spec.task.separation_m)
    results: list[Any] = [None] * len(gens)
    while results[0] is None:
        ys, stops, a0 = [], [], 0
        for a, g in enumerate(gens):
            try:
                with single_threaded_blas():  # the tube's products: see the module doc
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


def batch_steps(
    tube: Tube,
    spec: Spec,
    seed: int,
    dt: float,
    record_every: int,
    start_fraction: float,
    ids: np.ndarray,
    chunk: int,
) -> Generator[tuple[int, int, np.ndarray, np.ndarray], None, dict[str, Any]]:
    """One agent's batch of rollouts ``ids`` (K,) (one robot: ``spec`` its agent spec, ``tube``
    its tube, ``seed`` its seed), ``chunk`` steps at a time: after samples a..b-1 are simulated
    and folded into the metrics it yields ``(a, b, y, stop)`` (y (b - a, K, n) the outputs of
    those samples, valid until the next step; stop (K,) the last valid sample so far), and it
    returns the batch's arrays by name. :func:`_batch` steps every agent's together."""
    task = spec.task
    plant = make_plant(spec)
    n, order, kk = plant.n, plant.order, ids.size
    times = time_grid(task.horizon, dt)
    steps = times.size - 1
    centers, radii = _tube_at(tube, times)  # the tube at every control time
    # a double integrator's law (sim/tracking), its ω chosen for the starts drawn here
    ctrl, accel = tracking_law(spec, tube, times, start_fraction, dt), None
    if ctrl is None:
        config = ControllerConfig.from_spec(spec.controller, order, dt, plant.DEFAULT_GAINS)
        ctrl = FunnelController(config, plant.n)
    else:
        accel = tracking_acceleration(tube, times)
    feed = (plant.FEEDFORWARD and order == 1) or accel is not None
    velocity = _tube_velocity(tube, times) if feed else None
    limits = input_limits(spec, plant)
    lim_list = None if limits is None else limits.tolist()
    saturated = np.zeros(kk, dtype=np.int64)  # applied steps whose command exceeded a limit
    x = _initial_states(plant, spec, ids, seed, start_fraction)
    dist = make_disturbance(spec.system.disturbance, plant.state_dim, ids, seed)
    obstacles = geometry.Obstacles.from_task(task)
    if any(ob.until is not None for ob in task.obstacles):  # a door opens at its key's τ
        from dataclasses import replace

        from ..spec.visits import until_times

        vt = None if tube.base is None else tube.base.visit_times
        obstacles = replace(obstacles, gone=until_times(task, vt))

    def stages_of(xx: np.ndarray) -> list[np.ndarray]:
        return [xx[:, i * n : (i + 1) * n] for i in range(order)]

    p = ctrl.funnel_p(stages_of(x), centers[0], float(radii[0]))
    rec_idx = recorded_indices(steps, record_every)
    rec_pos = np.full(steps + 1, -1)
    rec_pos[rec_idx] = np.arange(rec_idx.size)
    tr = rec_idx.size
    out_x = np.empty((kk, tr, plant.state_dim))
    out_u = np.empty((kk, tr, plant.input_dim))
    out_e1 = np.empty((kk, tr))
    out_cl = np.empty((kk, tr))

    stop = np.full(kk, steps)  # last valid sample per rollout
    stop_kind = [""] * kk
    active = np.ones(kk, dtype=bool)
    all_active = True
    acc = MetricAccumulator(kk, obstacles, task, plant.input_dim, times)

    buf_x = np.empty((chunk, kk, plant.state_dim))
    buf_u = np.empty((chunk, kk, plant.input_dim))
    buf_e1 = np.empty((chunk, kk))
    buf_ei = np.zeros((chunk, kk))
    outs = (out_x, out_u, out_e1, out_cl)
    ctime = 0.0
    held = dist.held
    rhs, actuate, control = plant.rhs, plant.actuate, ctrl.control
    perf = time.perf_counter
    slices = [slice(i * n, (i + 1) * n) for i in range(order)]
    tlist, rlist = times.tolist(), radii.tolist()  # Python floats: cheaper scalar arithmetic
    # each time's c, dc/dt, d²c/dt² as a (1, n) row: the same differences with (K, n) states,
    # and for K = 1 numpy's same-shape loop instead of a broadcast (half the cost)
    c_rows = centers[:, None, :]
    v_rows = None if velocity is None else velocity[:, None, :]
    a_rows = None if accel is None else accel[:, None, :]
    # one rollout: the same steps on Python floats (sim/float_step: the same numbers)
    forms = plant.float_forms() if kk == 1 and hasattr(ctrl, "control_floats") else None
    fl = None if forms is None else FloatRollout(
        plant, forms, ctrl, x, p, (centers, radii, velocity, accel), times, lim_list
    )  # fmt: skip
    for a in range(0, steps + 1, chunk):
        with np.errstate(over="ignore", invalid="ignore"):  # blow-ups: isfinite below
            b = min(a + chunk, steps + 1)
            # disturbance samples of this chunk: at t_j (and t_{j+1}) and at mid-steps
            jj = np.arange(a, min(b + 1, steps + 1))
            w_at = dist.block(times[jj], np.minimum(jj, steps - 1))
            if not held:
                tm = 0.5 * (times[a:b] + times[np.minimum(np.arange(a, b) + 1, steps)])
                w_mid = dist.block(tm, np.arange(a, b))
            if fl is not None:
                fl.run(a, b, w_at, None if held else w_mid, (buf_x, buf_u, buf_e1, buf_ei))
                stop[0], stop_kind[0], saturated[0] = fl.stop, fl.kind, fl.saturated
            for j in range(a, b) if fl is None else ():
                t = tlist[j]
                stages = [x[:, sl] for sl in slices] if order > 1 else [x[:, :n]]
                c0 = perf()
                ff = None if v_rows is None else v_rows[j]
                aa = None if a_rows is None else a_rows[j]
                cs = control(t, stages, c_rows[j], rlist[j], p, velocity=ff, acceleration=aa)
                u = actuate(x, cs.command)
                ctime += perf() - c0
                if limits is not None and exceeds(u, lim_list):
                    over = np.abs(u) > limits
                    if over.any():  # saturate; count the applied steps (not the one at t_c)
                        if j < steps:
                            saturated += over.any(axis=1) & active
                        u = np.clip(u, -limits, limits)
                if cs.bad is not None:
                    newly = cs.bad & active
                    for i in np.flatnonzero(newly):
                        stop[i] = j
                        stage = int(cs.bad_stage[i])
                        stop_kind[i] = "tube" if stage == 1 else f"stage-{stage} funnel"
                    if newly.any():
                        active &= ~newly
                        all_active = False
                if not all_active:
                    u = np.where(active[:, None], u, 0.0)
                r = j - a
                buf_x[r] = x
                buf_u[r] = u
                buf_e1[r] = cs.e1
                if order > 1:
                    buf_ei[r] = cs.e_inner
                if j == steps:
                    break
                # RK4 with the input held over [t_j, t_j+1) (zero-order hold)
                h = tlist[j + 1] - t
                w0 = w_at[r]
                if held:
                    wm = w1 = w0
                else:
                    wm, w1 = w_mid[r], w_at[r + 1]
                th = t + 0.5 * h
                k1 = rhs(t, x, u, w0)
                k2 = rhs(th, x + (0.5 * h) * k1, u, wm)
                k3 = rhs(th, x + (0.5 * h) * k2, u, wm)
                k4 = rhs(t + h, x + h * k3, u, w1)
                xn = x + (h / 6.0) * (k1 + k4 + 2.0 * (k2 + k3))
                if not finite(xn):  # some entry is inf or NaN
                    bad = ~np.isfinite(xn).all(axis=1) & active
                    for i in np.flatnonzero(bad):
                        stop[i] = j
                        stop_kind[i] = "non-finite state"
                    active &= ~bad
                    all_active = False
                if not all_active:
                    xn = np.where(active[:, None], xn, x)
                x = xn
            accumulate_chunk(
                acc, times, a, b, buf_x, buf_u, buf_e1, buf_ei, stop, plant, rec_pos, outs
            )
        yield a, b, buf_x[: b - a, :, :n], stop
    if fl is not None:
        ctime = fl.ctime
    last = np.minimum(np.searchsorted(rec_idx, stop, side="right") - 1, tr - 1)
    metrics = acc.finish(times, stop, stop_kind, centers, radii)
    metrics["controller_time"] = np.full(kk, ctime / (steps + 1) / kk)
    metrics["saturated_share"] = saturated / np.maximum(stop, 1)
    return {
        "ids": ids,
        "t": times[rec_idx],
        "x": out_x,
        "u": out_u,
        "e1": out_e1,
        "clearance": out_cl,
        "center": centers[rec_idx],
        "radius": radii[rec_idx],
        "last": last,
        **metrics,
    }


def input_limits(spec: Spec, plant) -> np.ndarray | None:
    """``system.input_limits`` as an (input_dim,) array (None: no limits); ValueError when
    their number is not the plant's number of inputs."""
    lim = spec.system.input_limits
    if lim is None:
        return None
    if len(lim) != plant.input_dim:
        raise ValueError(
            f"system.input_limits has {len(lim)} entries, but plant {spec.system.plant} has "
            f"{plant.input_dim} inputs"
        )
    return np.asarray(lim, dtype=float)


def _limits_list(spec: Spec) -> list[float] | None:
    lim = spec.system.input_limits
    return None if lim is None else [float(v) for v in lim]


def _tube_velocity(tube: Tube, times: np.ndarray) -> np.ndarray:
    """dc/dt at every control time (chunked like :func:`_tube_at`): (T, n)."""
    parts = np.array_split(times, -(-times.size // TUBE_CHUNK))
    return np.concatenate([tube.derivative(t)[0] for t in parts])


def _tube_at(tube: Tube, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tube.evaluate at every control time, in (balanced) chunks of at most TUBE_CHUNK times:
    the network's temporaries (~2 kB per time) stay bounded on long horizons."""
    if times.size <= TUBE_CHUNK:
        return tube.evaluate(times)
    parts = [tube.evaluate(t) for t in np.array_split(times, -(-times.size // TUBE_CHUNK))]
    return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])


def _initial_states(plant, spec: Spec, ids: np.ndarray, seed: int, frac: float) -> np.ndarray:
    """x(0) per rollout: rollout 0 at the start center / initial_state, others uniform in the
    ball B(c_S, frac * r_S) (strictly inside the start ball)."""
    task = spec.task
    n = plant.n
    center = np.asarray(task.start.center, dtype=float)
    x0 = spec.system.initial_state
    rest = None if x0 is None else np.asarray(x0[n:], dtype=float)
    if rest is not None and rest.size < plant.state_dim - n:  # the entries left out: 0
        rest = np.concatenate([rest, np.zeros(plant.state_dim - n - rest.size)])
    y0 = np.empty((ids.size, n))
    for row, i in enumerate(ids):
        if i == 0:
            y0[row] = center if x0 is None else np.asarray(x0[:n], dtype=float)
            continue
        rng = np.random.default_rng((int(seed), int(i), 0))
        d = rng.standard_normal(n)
        d /= max(float(np.linalg.norm(d)), 1e-300)
        rad = task.start.radius * frac * rng.random() ** (1.0 / n) * (1.0 - 1e-9)
        y0[row] = center + rad * d
    return plant.initial_state(
        y0, None if rest is None else np.broadcast_to(rest, (ids.size, rest.size))
    )


# How the batches of rollouts merge: these arrays are the same in every batch, the others
# have one row per rollout (Rollouts' trajectory and metric fields).
_SHARED = ("t", "center", "radius")
_PER_ROLLOUT = tuple(
    f for f in (*TRAJECTORY_FIELDS, *METRIC_FIELDS) if f not in _SHARED and f != "reason"
)


def _merge(
    parts: list[dict], spec: Spec, plant, seed: int, dt: float, record_every: int, frac: float
) -> Rollouts:
    first = parts[0]

    def cat(name: str) -> np.ndarray:
        return np.concatenate([p[name] for p in parts], axis=0)

    reason: list[str] = []
    for p in parts:
        reason.extend(p["reason"])
    return Rollouts(
        plant=spec.system.plant,
        n=plant.n,
        order=plant.order,
        dt=float(dt),
        horizon=float(spec.task.horizon),
        seed=int(seed),
        steps=int(time_grid(spec.task.horizon, dt).size - 1),
        record_every=int(record_every),
        disturbance=spec.system.disturbance.kind,
        input_limits=_limits_list(spec),
        visits=visit_info(spec.task),
        start_fraction=float(frac),
        rollout_ids=cat("ids"),
        reason=tuple(reason),
        **{name: first[name] for name in _SHARED},
        **{name: cat(name) for name in _PER_ROLLOUT},
        metadata={"workers": len(parts)},
    )
