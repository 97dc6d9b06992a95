"""The result of simulate: :class:`Rollouts` (trajectories + per-rollout T-RAS metrics) and the
chunked accumulation of those metrics (numpy only).

Metrics are folded in chunk by chunk of steps (:func:`accumulate_chunk`), so memory stays
bounded by one chunk however long the horizon; trajectories are kept at the recorded samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from .. import geometry
from .visits import VisitAccumulator, visit_label

SCHEMA_VERSION = 3  # 3: visits, visited, visit_margin; 2: input_limits, effort_l1, saturation
READS = (1, 2, 3)  # version 1: no limits, no saturation, effort_l1 unknown; 1-2: no visits


@dataclass(frozen=True)
class Rollouts:
    """K closed-loop runs: trajectories at the recorded times and per-rollout metrics.

    Trajectories (T recorded samples): ``t`` (T,) s; ``x`` (K, T, state_dim); ``u`` (K, T,
    input_dim), the input held from each sample to the next (the one at t_c is computed, not
    applied); ``e1`` (K, T); ``clearance`` (K, T) (+inf without obstacles); ``center`` (T, n),
    ``radius`` (T,) the tube. ``last`` (K,) is the last valid recorded index of each rollout.

    Metrics (K,): ``satisfied`` (inside the tube at every step, clear of every obstacle, inside
    the workspace, and in the target at t_c), ``violation_time`` (inf: none), ``reason``,
    ``worst_e1``, ``worst_e_inner`` (max |e_k| of stages >= 2), ``min_clearance``,
    ``target_distance`` (||y(t_c) - c_T||), ``effort`` (integral of ||u||^2 dt), ``effort_l1``
    (the control effort, integral of ||u|| dt), ``u_max`` (max |u_i|), ``u_max_inputs`` (K, m)
    (max |u_i| per input), ``saturated_share`` (the share of applied steps whose command
    exceeded ``input_limits``; 0 without limits), ``controller_time`` (s of controller work per
    step, amortized per rollout). Inputs are the applied ones (saturated when limited).

    Visits (``task.visits``, :mod:`pinstt_cli.sim.visits`): ``visits`` the run's list of
    {name, mode, window, region}; ``visited`` (K, V) bool, the rollout met visit q (inside the
    region at every step of a ``during`` window, at some step of a ``within`` one);
    ``visit_margin`` (K, V) m, its least (during) or greatest (within) region margin over the
    window. ``satisfied`` requires every visit met (a missed one is a T-RAS violation).
    """

    plant: str
    n: int
    order: int
    dt: float
    horizon: float
    seed: int
    steps: int
    record_every: int
    disturbance: str
    start_fraction: float
    input_limits: list[float] | None
    visits: list[dict[str, Any]]
    rollout_ids: np.ndarray
    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    e1: np.ndarray
    clearance: np.ndarray
    center: np.ndarray
    radius: np.ndarray
    last: np.ndarray
    satisfied: np.ndarray
    in_tube: np.ndarray
    collision_free: np.ndarray
    in_workspace: np.ndarray
    in_target: np.ndarray
    violation_time: np.ndarray
    reason: tuple[str, ...]
    worst_e1: np.ndarray
    worst_e_inner: np.ndarray
    min_clearance: np.ndarray
    target_distance: np.ndarray
    effort: np.ndarray
    effort_l1: np.ndarray
    u_max: np.ndarray
    u_max_inputs: np.ndarray
    saturated_share: np.ndarray
    controller_time: np.ndarray
    visited: np.ndarray
    visit_margin: np.ndarray
    metadata: dict[str, Any] = field(default_factory=dict)

    @property
    def count(self) -> int:
        return int(self.rollout_ids.size)

    @property
    def all_satisfied(self) -> bool:
        return bool(self.satisfied.all())

    def output(self) -> np.ndarray:
        """Recorded outputs y = x_1: (K, T, n)."""
        return self.x[:, :, : self.n]

    def metrics(self, i: int) -> dict[str, Any]:
        """The metrics of rollout row i as JSON data (inf -> None)."""
        out: dict[str, Any] = {"rollout": int(self.rollout_ids[i])}
        for name in METRIC_FIELDS:
            v = getattr(self, name)
            if name == "reason":
                out[name] = v[i]
            elif v.ndim > 1:
                out[name] = [_scalar(a) for a in v[i]]
            else:
                out[name] = _scalar(v[i])
        out["visits"] = self.visit_lines(i)
        return out

    def visit_lines(self, i: int) -> list[str]:
        """Rollout row i's visits in words: "visited pick during [3, 4]: yes" (one per visit)."""
        return [
            f"visited {visit_label(v['name'], v['mode'], v['window'])}: "
            f"{'yes' if self.visited[i, q] else 'no'}"
            for q, v in enumerate(self.visits)
            if q < self.visited.shape[1]
        ]

    def visit_counts(self) -> list[dict[str, Any]]:
        """Per visit: name, mode, window, label and how many of the rollouts met it."""
        k = self.count
        out = []
        for q, v in enumerate(self.visits):
            met = int(self.visited[:, q].sum()) if q < self.visited.shape[1] else None
            out.append({"name": v["name"], "mode": v["mode"], "window": list(v["window"]),
                        "label": visit_label(v["name"], v["mode"], v["window"]),
                        "visited": met, "rollouts": k,
                        "worst_margin": None if met is None or k == 0 else _scalar(
                            self.visit_margin[:, q].min())})  # fmt: skip
        return out

    @property
    def saturated(self) -> np.ndarray:
        """(K,) bool: the rollout's command exceeded an input limit at some applied step."""
        return self.saturated_share > 0.0

    def summary(self) -> dict[str, Any]:
        """Aggregates over all rollouts (JSON data)."""
        k = self.count
        return {
            "rollouts": k,
            "satisfied": int(self.satisfied.sum()),
            "all_satisfied": self.all_satisfied,
            "worst_e1": _scalar(self.worst_e1.max()),
            "min_clearance": _scalar(self.min_clearance.min()),
            "max_target_distance": _scalar(self.target_distance.max()),
            "mean_effort": _scalar(self.effort.mean()),
            "mean_effort_l1": _scalar(self.effort_l1.mean()),
            "u_max": _scalar(self.u_max.max()),
            "u_max_inputs": [_scalar(a) for a in self.u_max_inputs.max(axis=0)]
            if self.u_max_inputs.size
            else [],
            "input_limits": self.input_limits,
            "saturated_rollouts": int(self.saturated.sum()),
            "saturated_satisfied": int((self.saturated & self.satisfied).sum()),
            # left the tube or a funnel, or stopped on a non-finite state: not only e_1 >= 1
            "unsaturated_left_tube": int((~self.saturated & ~self.in_tube).sum()),
            "max_saturated_share": _scalar(self.saturated_share.max()),
            "controller_time_per_step": _scalar(self.controller_time.mean()),
            "visits": self.visit_counts(),
            "failures": [
                {"rollout": int(self.rollout_ids[i]), "reason": self.reason[i]}
                for i in np.flatnonzero(~self.satisfied)[:20]
            ],
        }

    def to_dict(self, trajectories: bool = True) -> dict[str, Any]:
        out: dict[str, Any] = {"schema_version": SCHEMA_VERSION}
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in TRAJECTORY_FIELDS and not trajectories:
                continue
            out[f.name] = _jsonable(v)
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Rollouts:
        if data.get("schema_version") not in READS:
            raise ValueError(f"unknown rollouts schema_version {data.get('schema_version')!r}")
        data = upgrade_v1(data) if data.get("schema_version") == 1 else data
        data = upgrade_v2(data) if data.get("schema_version") in (1, 2) else data
        kw: dict[str, Any] = {}
        for f in fields(cls):
            if f.name not in data:
                if f.name in TRAJECTORY_FIELDS:
                    kw[f.name] = np.zeros(0)
                    continue
                if f.name == "metadata":
                    continue
                raise ValueError(f"rollouts: missing field '{f.name}'")
            v = data[f.name]
            if f.name in RUN_SCALARS or f.name == "metadata":
                kw[f.name] = v
            elif f.name == "reason":
                kw[f.name] = tuple(v)
            else:
                dtype = bool if f.name in _BOOLS else (np.int64 if f.name in _INTS else float)
                if dtype is float:
                    v = _from_json(v)
                kw[f.name] = np.asarray(v, dtype=dtype)
        return cls(**kw)


TRAJECTORY_FIELDS = ("t", "x", "u", "e1", "clearance", "center", "radius", "last")
METRIC_FIELDS = (
    "satisfied",
    "in_tube",
    "collision_free",
    "in_workspace",
    "in_target",
    "violation_time",
    "reason",
    "worst_e1",
    "worst_e_inner",
    "min_clearance",
    "target_distance",
    "effort",
    "effort_l1",
    "u_max",
    "u_max_inputs",
    "saturated_share",
    "controller_time",
    "visited",
    "visit_margin",
)
RUN_SCALARS = (
    "plant",
    "n",
    "order",
    "dt",
    "horizon",
    "seed",
    "steps",
    "record_every",
    "disturbance",
    "start_fraction",
    "input_limits",
    "visits",
)
BOOL_METRICS = ("satisfied", "in_tube", "collision_free", "in_workspace", "in_target", "visited")
_BOOLS = BOOL_METRICS
_INTS = ("rollout_ids", "last")


def upgrade_v1(data: dict[str, Any]) -> dict[str, Any]:
    """A version-1 record (or a log's run and per-rollout metrics) with the fields version 2
    added: no input limits, so no saturation; effort_l1 and u_max_inputs were not recorded
    (effort_l1 NaN, u_max_inputs empty)."""
    k = len(data.get("satisfied") or data.get("rollout_ids") or [])
    return {
        "input_limits": None,
        "effort_l1": [math.nan] * k,
        "u_max_inputs": [[] for _ in range(k)],
        "saturated_share": [0.0] * k,
        **data,
    }


def upgrade_v2(data: dict[str, Any]) -> dict[str, Any]:
    """A record from before visits were judged (versions 1 and 2, or a log before its
    version 4): no visits recorded (``visits`` empty, ``visited`` and ``visit_margin`` (K, 0))."""
    k = len(data.get("satisfied") or data.get("rollout_ids") or [])
    return {"visits": [], "visited": [[] for _ in range(k)],
            "visit_margin": [[] for _ in range(k)], **data}  # fmt: skip


def _scalar(v: Any) -> Any:
    if isinstance(v, np.bool_ | bool):
        return bool(v)
    if isinstance(v, np.integer):
        return int(v)
    v = float(v)
    return v if math.isfinite(v) else None


def _jsonable(v: Any) -> Any:
    if isinstance(v, np.ndarray):
        return _nan_to_none(v.tolist()) if v.dtype.kind == "f" else v.tolist()
    if isinstance(v, tuple):
        return list(v)
    return v


def _nan_to_none(a: Any) -> Any:
    if isinstance(a, list):
        return [_nan_to_none(b) for b in a]
    return a if math.isfinite(a) else None


def _from_json(a: Any) -> Any:
    if isinstance(a, list):
        return [_from_json(b) for b in a]
    return math.inf if a is None else a


class MetricAccumulator:
    """Per-rollout running metrics over chunks of samples."""

    def __init__(
        self, k: int, obstacles: geometry.Obstacles, task, inputs: int = 1, times=None
    ) -> None:
        self.obstacles = obstacles
        self.task = task
        self.visits = (
            VisitAccumulator(task, np.asarray(times, float), k)
            if times is not None and task.visit_list
            else None
        )
        self.effort_l1 = np.zeros(k)
        self.u_max_inputs = np.zeros((k, inputs))
        self.worst_e1 = np.zeros(k)
        self.worst_ei = np.zeros(k)
        self.min_clear = np.full(k, np.inf)
        self.min_ws = np.full(k, np.inf)
        self.first_collision = np.full(k, -1)  # sample index
        self.collision_obstacle = np.full(k, -1)
        self.first_outside = np.full(k, -1)
        self.effort = np.zeros(k)
        self.u_max = np.zeros(k)
        self.final_y = np.zeros((k, task.dim))

    def clearance(self, y: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Min signed distance over obstacles of points y (C, K, n) at t (C,): (C, K) and argmin."""
        ob = self.obstacles
        if ob.count == 0:
            shape = y.shape[:2]
            return np.full(shape, np.inf), np.full(shape, -1)
        pos = ob.position(t)  # (C, M, n)
        # geometry.Obstacles.signed_distance batched over rollouts, obstacle by obstacle and
        # axis by axis (numpy reductions over a short last axis are slow):
        # q_i = |y_i - o_i| - half_i, sd = ||max(q, 0)|| + min(max_i q_i, 0) - radius
        best = which = None
        for j in range(ob.count):
            out2 = qmax = None
            for i in range(y.shape[2]):
                q = np.abs(y[:, :, i] - pos[:, j, i, None]) - ob.half[j, i]  # (C, K)
                pq = np.maximum(q, 0.0)
                out2 = pq * pq if out2 is None else out2 + pq * pq
                qmax = q if qmax is None else np.maximum(qmax, q)
            sd = np.sqrt(out2) + np.minimum(qmax, 0.0) - ob.radius[j]
            if best is None:
                best, which = sd, np.zeros(sd.shape, dtype=np.int64)
            else:
                closer = sd < best
                best = np.where(closer, sd, best)
                which = np.where(closer, j, which)
        return best, which

    def finish(self, times, stop, stop_kind, centers, radii) -> dict[str, Any]:
        task = self.task
        k = stop.size
        steps = times.size - 1
        c_t = np.asarray(task.target.center, dtype=float)
        target_distance = np.sqrt(((self.final_y - c_t) ** 2).sum(axis=1))
        stopped = stop < steps
        stopped |= np.asarray([s != "" for s in stop_kind])
        in_target = (~stopped) & (target_distance <= task.target.radius)
        in_tube = np.asarray([s == "" for s in stop_kind]) & (self.worst_e1 < 1.0)
        collision_free = self.first_collision < 0
        in_workspace = self.first_outside < 0
        inf = math.inf
        vt = np.full(k, inf)
        reasons = []
        nv = len(task.visit_list) if self.visits is not None else 0
        if self.visits is not None:
            vis = self.visits.finish(times, stop, self.final_y)
        else:
            vis = {"visited": np.zeros((k, 0), bool), "visit_margin": np.zeros((k, 0)),
                   "events": [[] for _ in range(k)]}  # fmt: skip
        visits_met = vis["visited"].all(axis=1) if nv else np.ones(k, bool)
        for i in range(k):
            events = list(vis["events"][i])
            if stop_kind[i]:
                what = {
                    "tube": "left the tube",
                    "non-finite state": "state became non-finite",
                }.get(stop_kind[i], f"left the {stop_kind[i]}")
                events.append((times[stop[i]], f"{what} at t={times[stop[i]]:.4g}s"))
            if self.first_collision[i] >= 0:
                j = self.first_collision[i]
                name = self.obstacles.names[self.collision_obstacle[i]]
                events.append((times[j], f"hit obstacle '{name}' at t={times[j]:.4g}s"))
            if self.first_outside[i] >= 0:
                j = self.first_outside[i]
                events.append((times[j], f"left the workspace at t={times[j]:.4g}s"))
            if events:
                events.sort(key=lambda e: e[0])
                vt[i] = events[0][0]
                reasons.append(events[0][1])
            elif not in_target[i]:
                vt[i] = times[-1]
                reasons.append(
                    f"missed the target at t_c (distance {target_distance[i]:.4g} > "
                    f"radius {task.target.radius:g})"
                )
            else:
                reasons.append("")
        satisfied = in_tube & collision_free & in_workspace & in_target & ~stopped & visits_met
        return {
            "visited": vis["visited"],
            "visit_margin": vis["visit_margin"],
            "satisfied": satisfied,
            "in_tube": in_tube,
            "collision_free": collision_free,
            "in_workspace": in_workspace,
            "in_target": in_target,
            "violation_time": vt,
            "reason": reasons,
            "worst_e1": self.worst_e1,
            "worst_e_inner": self.worst_ei,
            "min_clearance": self.min_clear,
            "target_distance": target_distance,
            "effort": self.effort,
            "effort_l1": self.effort_l1,
            "u_max": self.u_max,
            "u_max_inputs": self.u_max_inputs,
        }


def workspace_margin(y: np.ndarray, ws: Any) -> np.ndarray:
    """Smallest workspace margin of points y (..., n), >= 0 iff inside: (...).

    The same margins as geometry.workspace_margins with r = 0 (ball: r_Y - ||y - c_Y||; box:
    min_i min(y_i - lower_i, upper_i - y_i)), one axis at a time.
    """
    if ws.ball is not None:
        s = None
        for i, ci in enumerate(ws.ball.center):
            d = y[..., i] - ci
            s = d * d if s is None else s + d * d
        return ws.ball.radius - np.sqrt(s)
    out = None
    for i, (lo, hi) in enumerate(zip(ws.box.lower, ws.box.upper, strict=True)):
        mi = np.minimum(y[..., i] - lo, hi - y[..., i])
        out = mi if out is None else np.minimum(out, mi)
    return out


def accumulate_chunk(
    acc: MetricAccumulator, times, a, b, bx, bu, be1, bei, stop, plant, rec_pos, outs
) -> None:
    """Fold samples a..b-1 (buffer rows 0..b-a-1) into the metrics and recorded trajectories."""
    m = b - a
    n = plant.n
    tt = times[a:b]
    idx = np.arange(a, b)
    valid = idx[:, None] <= stop[None, :]  # (m, K)
    applied = valid & (idx[:, None] < stop[None, :])  # u_j was applied over [t_j, t_j+1)
    y = bx[:m, :, :n]
    if acc.visits is not None:
        acc.visits.fold(a, y, valid)
    clear, which = acc.clearance(y, tt)
    ws = workspace_margin(y, acc.task.workspace)
    e1 = np.where(valid, be1[:m], 0.0)
    acc.worst_e1 = np.maximum(acc.worst_e1, np.nan_to_num(e1, nan=np.inf).max(axis=0))
    acc.worst_ei = np.maximum(acc.worst_ei, np.where(valid, bei[:m], 0.0).max(axis=0))
    cl = np.where(valid, clear, np.inf)
    acc.min_clear = np.minimum(acc.min_clear, cl.min(axis=0))
    hit = valid & (clear <= 0.0)
    out = valid & (ws < 0.0)
    for flag, first in ((hit, acc.first_collision), (out, acc.first_outside)):
        rows = np.flatnonzero(flag.any(axis=0) & (first < 0))
        for i in rows:
            jj = int(np.argmax(flag[:, i]))
            first[i] = a + jj
            if flag is hit:
                acc.collision_obstacle[i] = which[jj, i]
    h = np.diff(times)
    hh = np.append(h, 0.0)[a:b]
    uu = np.where(applied[:, :, None], bu[:m], 0.0)
    sq = (uu * uu).sum(axis=2)
    acc.effort += (sq * hh[:, None]).sum(axis=0)
    acc.effort_l1 += (np.sqrt(sq) * hh[:, None]).sum(axis=0)
    per_input = np.abs(uu).max(axis=0)  # (K, m)
    acc.u_max_inputs = np.maximum(acc.u_max_inputs, per_input)
    acc.u_max = np.maximum(acc.u_max, per_input.max(axis=1))
    ends = (stop >= a) & (stop < b)
    for i in np.flatnonzero(ends):
        acc.final_y[i] = bx[stop[i] - a, i, :n]
    pos = rec_pos[a:b]
    keep = pos >= 0
    if keep.any():
        out_x, out_u, out_e1, out_cl = outs
        p = pos[keep]
        out_x[:, p] = bx[:m][keep].transpose(1, 0, 2)
        out_u[:, p] = bu[:m][keep].transpose(1, 0, 2)
        out_e1[:, p] = be1[:m][keep].T
        out_cl[:, p] = clear[keep].T
