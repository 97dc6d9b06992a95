"""Physics losses of the tube PINN: sums of ReLUs over time collocation points (torch).

The paper's physics loss L_p = sum_k w_k L_pk with, at collocation points t_r, r = 1..M,
and eta_hat = -margin (a margin demanded at every point):

    L_workspace = sum_r sum_f ReLU(margin - m_f(t_r))      m_f: the workspace margins of
                                                           :func:`geometry.workspace_margins`
                                                           (ball: r_Y - ||c - c_Y|| - r; box:
                                                           c_i - r - lower_i, upper_i - c_i - r)
    L_radius    = sum_r ReLU(r_d + margin - r(t_r))
    L_obstacle  = sum_r sum_j ReLU(margin + r(t_r) - d(c(t_r), U_j(t_r)))
    L_lip_c     = sum_r ReLU(||dc/dt(t_r)|| - L_c)
    L_lip_r     = sum_r ReLU(|dr/dt(t_r)| - L_r)

d is the signed point-to-set distance of :mod:`pinstt_cli.geometry` (exact outside, negative
inside, so a center inside a box is still pushed out). Each term is >= 0 and is exactly 0 iff
its constraint holds with the margin at every point (a sum of nonnegative floats is 0 iff
every summand is 0). The workspace box is handled per face, not through an inscribed ball.

With ``tube.boundary: penalty`` the paper's soft boundary loss is added:

    L_bc = w_b * ( ||c(0) - c_S||^2 + (r(0) - r_S)^2 + ||c(t_c) - c_T||^2 + (r(t_c) - r_T)^2 )

Everything that does not depend on the network (obstacle positions at the collocation
points, workspace bounds) is precomputed once in a :class:`LossProblem`, so one loss
evaluation is a handful of vectorized tensor operations over all points and obstacles.
Gradients are finite everywhere: torch's norm has a zero subgradient at the zero vector.

Shapes: M collocation points, K obstacles, n the task dimension.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np
import torch

from ..geometry import Obstacles, disc_workspace
from ..spec import Spec
from ..spec.robot_speed import START_VELOCITY_TOL, tracked_start_velocity
from ..spec.visits import until_times
from .visits import visit_constants, visit_violations

FAR_AWAY = 1e6  # m: where a door is after its key's τ (the loss sees no obstacle there)

TERMS = ("workspace", "radius", "obstacle", "lipschitz_center", "lipschitz_radius")
BOUNDARY_TERM = "boundary"
ACCEL_TERM = "lipschitz_acceleration"  # only with tube.lipschitz.acceleration
START_TERM = "start_velocity"  # only for a robot the tracking law follows (sim/tracking.py)


def start_velocity_violation(dc0: torch.Tensor, p: LossProblem) -> torch.Tensor:
    """relu(||dc/dt(0) - v_0|| - START_VELOCITY_TOL), (1, 1): a tracked double integrator
    starts at v_0, and the tube must start with it (docs/simulate.md)."""
    assert p.start_velocity is not None
    gap = torch.linalg.vector_norm(dc0 - p.start_velocity, dim=-1, keepdim=True)
    return torch.relu(gap - START_VELOCITY_TOL)


def acceleration_violation(a_c: torch.Tensor, p: LossProblem) -> torch.Tensor:
    """relu(||d²c/dt²|| - A) per point (M, 1), from the tube's d²c/dt² (M, n)
    (:func:`pinstt_cli.tube_acceleration.second_derivative`)."""
    assert p.lip_acceleration is not None
    return torch.relu(torch.linalg.vector_norm(a_c, dim=-1, keepdim=True) - p.lip_acceleration)


@dataclass(frozen=True)
class LossProblem:
    """The constants of the physics loss at M collocation points (torch tensors).

    ``margin`` is per point (M,): refinement points may demand more than the base margin.
    """

    times: torch.Tensor  # (M,) seconds
    margin: torch.Tensor  # (M,) the margin demanded at each point (-eta_hat)
    ws_kind: str  # "ball" | "box"
    ws_center: torch.Tensor  # (n,) ball workspace center (box: unused)
    ws_radius: float  # ball workspace radius (box: unused)
    ws_lower: torch.Tensor  # (n,) box workspace lower corner (ball: unused)
    ws_upper: torch.Tensor  # (n,) box workspace upper corner (ball: unused)
    min_radius: float  # r_d
    obs_pos: torch.Tensor  # (M, K, n) obstacle centers at the collocation times
    obs_half: torch.Tensor  # (K, n) box half-widths (0 for balls)
    obs_radius: torch.Tensor  # (K,) ball radii (0 for boxes)
    obs_is_box: tuple[bool, ...]  # (K,) which obstacles are boxes
    ball_pos: torch.Tensor  # (M, Kb, n) the ball obstacles' centers
    ball_radius: torch.Tensor  # (Kb,)
    box_pos: torch.Tensor  # (M, Kx, n) the box obstacles' centers
    box_half: torch.Tensor  # (Kx, n)
    box_radius: torch.Tensor  # (Kx,) zeros
    obs_order: torch.Tensor  # (K,) column order: cat([balls, boxes])[:, obs_order] = obstacles
    lip_center: float  # L_c
    lip_radius: float  # L_r
    weights: dict[str, float]  # w_p per term (and w_b for "boundary")
    visit: dict[str, Any] | None = None  # task.visits: masks and regions (learn/visits.py)
    lip_acceleration: float | None = None  # A (tube.lipschitz.acceleration; None: none)
    start_velocity: torch.Tensor | None = None  # (n,) dc/dt(0) a tracked robot needs

    @property
    def points(self) -> int:
        return int(self.times.shape[0])


def build_problem(
    spec: Spec,
    times: np.ndarray,
    margin: np.ndarray | float | None = None,
    *,
    dtype: torch.dtype = torch.float64,
    device: str | torch.device = "cpu",
    visit_times: Any = None,
    visit_branches: Any = None,
) -> LossProblem:
    """Precompute the loss constants for ``spec`` at collocation ``times`` (M,).

    ``margin``: a scalar or an (M,) array; default ``spec.tube.margin`` everywhere.
    """
    task, tube = spec.task, spec.tube
    t = np.asarray(times, dtype=np.float64).reshape(-1)
    m = np.array(
        np.broadcast_to(np.asarray(tube.margin if margin is None else margin, float), t.shape)
    )
    n = task.dim

    def ten(x: Any) -> torch.Tensor:
        return torch.as_tensor(np.asarray(x, dtype=np.float64), dtype=dtype, device=device)

    obs = Obstacles.from_task(task)
    doors = obs.count and any(ob.until is not None for ob in task.obstacles)
    # static obstacles (a map's boxes): one row of positions, broadcast to the M points as a
    # view (expand), not M copies: a 100-agent fleet on a warehouse map held 100 x 9 MB
    static = bool(obs.count) and not doors and float(np.max(obs.speed_bound())) == 0.0
    rows = t[:1] if static else t
    pos = obs.position(rows) if obs.count else np.zeros((rows.shape[0], 0, n))
    if doors:
        gone = t[:, None] > until_times(task, visit_times)[None, :]  # a door after its key's τ
        pos[gone] = FAR_AWAY
    is_box = np.asarray(obs.is_box, dtype=bool).reshape(-1)
    m_points = t.shape[0]

    def full(a: np.ndarray) -> torch.Tensor:
        x = ten(a)
        return x.expand(m_points, *x.shape[1:]) if static else x

    obs_pos = full(pos)

    def columns(mask: np.ndarray) -> torch.Tensor:
        """pos[:, mask]: a view of obs_pos when the columns are contiguous (a map's thousands
        of boxes follow the user's obstacles: no second (M, K, n) copy), else a copy."""
        idx = np.flatnonzero(mask)
        if idx.size and idx[-1] - idx[0] + 1 == idx.size:
            return obs_pos[:, int(idx[0]) : int(idx[-1]) + 1]
        return full(pos[:, mask])

    v_start = tracked_start_velocity(spec)  # a double integrator's tracking law
    ws = disc_workspace(task)  # shrunk by the robot's footprint (geometry.py)
    zero = np.zeros(n)
    w = tube.weights
    return LossProblem(
        times=ten(t),
        margin=ten(m),
        ws_kind="ball" if ws.ball is not None else "box",
        ws_center=ten(ws.ball.center if ws.ball is not None else zero),
        ws_radius=float(ws.ball.radius) if ws.ball is not None else 0.0,
        ws_lower=ten(ws.box.lower if ws.box is not None else zero),
        ws_upper=ten(ws.box.upper if ws.box is not None else zero),
        min_radius=float(task.min_radius),
        obs_pos=obs_pos,
        obs_half=ten(obs.half.reshape(-1, n)),
        obs_radius=ten(obs.radius),
        obs_is_box=tuple(bool(b) for b in obs.is_box),
        ball_pos=columns(~is_box),
        ball_radius=ten(obs.radius[~is_box]),
        box_pos=columns(is_box),
        box_half=ten(obs.half.reshape(-1, n)[is_box]),
        box_radius=ten(obs.radius[is_box]),
        obs_order=torch.as_tensor(
            np.argsort(np.concatenate([np.flatnonzero(~is_box), np.flatnonzero(is_box)])),
            device=device,
        ),
        lip_center=float(tube.lipschitz.center),
        lip_radius=float(tube.lipschitz.radius),
        weights={
            "workspace": float(w.workspace),
            "radius": float(w.radius),
            "obstacle": float(w.obstacle),
            "lipschitz_center": float(w.lipschitz),
            "lipschitz_radius": float(w.lipschitz),
            ACCEL_TERM: float(w.lipschitz),
            START_TERM: float(w.lipschitz),
            BOUNDARY_TERM: float(w.boundary),
            "visit": 1.0,
        },
        visit=visit_constants(spec, t, visit_times, visit_branches),
        lip_acceleration=None
        if tube.lipschitz.acceleration is None
        else float(tube.lipschitz.acceleration),
        start_velocity=None if v_start is None else ten(v_start),
    )


# ----------------------------------------------------------------------------------------
# Distances and margins (pure functions)
def signed_distance(
    x: torch.Tensor, pos: torch.Tensor, half: torch.Tensor, radius: torch.Tensor
) -> torch.Tensor:
    """Signed distance of points x (M, n) to K obstacles at positions pos (M, K, n): (M, K).

    q = |x - o| - half;  sd = ||max(q, 0)|| + min(max_i q_i, 0) - radius  (the formula of
    :meth:`geometry.Obstacles.signed_distance`, with the positions precomputed).
    """
    q = (x[:, None, :] - pos).abs() - half
    outside = torch.linalg.vector_norm(q.clamp(min=0.0), dim=-1)
    inside = q.amax(dim=-1).clamp(max=0.0)
    return outside + inside - radius


def obstacle_distance(c: torch.Tensor, p: LossProblem) -> torch.Tensor:
    """Signed distance of the centers c (M, n) to every obstacle of ``p``: (M, K).

    Balls take the short form ||c - o|| - rho (the same value as :func:`signed_distance` with
    zero half-widths, in fewer operations); boxes the general one. Columns in obstacle order.
    """
    parts = []
    ball, box = _one_row(p.ball_pos), _one_row(p.box_pos)
    if p.ball_pos.shape[1]:
        parts.append(torch.linalg.vector_norm(c[:, None, :] - ball, dim=-1) - p.ball_radius)
    if p.box_pos.shape[1] or not parts:
        parts.append(signed_distance(c, box, p.box_half, p.box_radius))
    if len(parts) == 1:
        return parts[0]
    return torch.cat(parts, dim=1)[:, p.obs_order]


def _one_row(pos: torch.Tensor) -> torch.Tensor:
    """Static positions broadcast to every point (an expanded view, stride 0 over the points)
    as their one row (1, K, n): the differences with c then come out in the usual layout
    (with the expanded operand they were twice as slow)."""
    return pos[:1] if pos.shape[0] > 1 and pos.stride(0) == 0 else pos


def workspace_margin(c: torch.Tensor, r: torch.Tensor, p: LossProblem) -> torch.Tensor:
    """Workspace margins (M, m), >= 0 iff B(c, r) lies in the workspace: ball m=1, box m=2n."""
    if p.ws_kind == "ball":
        return (p.ws_radius - torch.linalg.vector_norm(c - p.ws_center, dim=-1) - r)[:, None]
    rr = r[:, None]
    return torch.cat([c - rr - p.ws_lower, p.ws_upper - c - rr], dim=1)


def violations(
    c: torch.Tensor,
    r: torch.Tensor,
    dc: torch.Tensor,
    dr: torch.Tensor,
    p: LossProblem,
    active: ActiveSet | None = None,
) -> dict[str, torch.Tensor]:
    """Per-point violations, each >= 0 and 0 iff the constraint holds (with the margin).

    Returns term -> (M, m) tensor: workspace (M, 1 or 2n), radius (M, 1), obstacle (M, K),
    lipschitz_center (M, 1), lipschitz_radius (M, 1). With an ``active`` set (large tasks,
    :func:`active_set`) the obstacle term is its per-point sum over the active pairs, (M, 1).
    """
    mg = p.margin[:, None]
    out = {
        "workspace": torch.relu(mg - workspace_margin(c, r, p)),
        "radius": torch.relu(p.min_radius + mg - r[:, None]),
        "obstacle": (
            obstacle_violations(c, r, p) if active is None else pair_violations(c, r, active)
        ),
        "lipschitz_center": torch.relu(
            torch.linalg.vector_norm(dc, dim=-1, keepdim=True) - p.lip_center
        ),
        "lipschitz_radius": torch.relu(dr[:, None].abs() - p.lip_radius),
    }
    if p.visit is not None:
        out["visit"] = visit_violations(c, r, p.margin, p.visit)
    return out


def loss_terms(
    c: torch.Tensor, r: torch.Tensor, dc: torch.Tensor, dr: torch.Tensor, p: LossProblem
) -> dict[str, torch.Tensor]:
    """The unweighted physics terms L_p1..L_p5 (scalars): the sums of :func:`violations`."""
    return {k: v.sum() for k, v in violations(c, r, dc, dr, p).items()}


def boundary_loss(
    c0: torch.Tensor,
    r0: torch.Tensor,
    c1: torch.Tensor,
    r1: torch.Tensor,
    c_start: torch.Tensor,
    r_start: float,
    c_target: torch.Tensor,
    r_target: float,
) -> torch.Tensor:
    """The paper's soft boundary loss (unweighted): squared errors of Γ(0) vs S, Γ(t_c) vs T.

    c0, c1: (n,) centers at t = 0 and t = t_c; r0, r1: scalar radii.
    """
    return (
        ((c0 - c_start) ** 2).sum()
        + (r0 - r_start) ** 2
        + ((c1 - c_target) ** 2).sum()
        + (r1 - r_target) ** 2
    )


def weighted_total(terms: dict[str, torch.Tensor], weights: dict[str, float]) -> torch.Tensor:
    """sum_k w_k L_k over the given terms."""
    total = None
    for k, v in terms.items():
        x = v if weights[k] == 1.0 else weights[k] * v  # (1.0 * v == v: skip the op)
        total = x if total is None else total + x
    assert total is not None
    return total


def violated_points(viol: dict[str, torch.Tensor]) -> dict[str, int]:
    """Number of collocation points at which each constraint is violated."""
    return {k: int((v > 0).any(dim=1).sum()) for k, v in viol.items()}


# ----------------------------------------------------------------------------------------
# Large tasks: the obstacle term in chunks of points, and an active set of pairs
CHUNK_ELEMENTS = 1 << 21  # points x obstacles x n per chunk (16 MiB per float64 temporary)
ACTIVE_GROUP = 16  # consecutive points per group in the bounding test of active_set


def _chunk_rows(p: LossProblem, chunk_elements: int) -> int:
    m, k, n = p.obs_pos.shape
    return max(1, chunk_elements // max(1, k * n))


def _rows(p: LossProblem, a: int, b: int) -> LossProblem:
    """The problem at the points a..b-1 only (the per-point fields: times, margin, *_pos)."""
    per_point = ("times", "margin")
    return replace(p, **{f.name: getattr(p, f.name)[a:b] for f in fields(p)
                         if f.name in per_point or f.name.endswith("_pos")})  # fmt: skip


def _obstacle_argument(c: torch.Tensor, r: torch.Tensor, p: LossProblem, a: int, b: int):
    """margin + r - d(c, U_j) for the points a..b-1 and every obstacle: (b - a, K)."""
    if a == 0 and b == p.margin.shape[0]:  # every point (one chunk, the common case): the
        # same values without the per-point fields sliced and the problem copied each epoch
        return p.margin[:, None] + r[:, None] - obstacle_distance(c, p)
    return p.margin[a:b, None] + r[a:b, None] - obstacle_distance(c[a:b], _rows(p, a, b))


def obstacle_violations(
    c: torch.Tensor, r: torch.Tensor, p: LossProblem, chunk_elements: int = CHUNK_ELEMENTS
) -> torch.Tensor:
    """ReLU(margin + r - d(c, U_j)) for every point and obstacle: (M, K), in chunks of points.

    Chunks of at most ``chunk_elements // (K n)`` points go through the same element-wise
    operations as one unchunked evaluation (each entry depends on its own point only, and the
    norm and max reduce over the last axis per entry), so the values, and their gradients
    through torch.cat, are bitwise identical for every chunk size (tests/test_scale.py).
    Without a graph (torch.no_grad) the temporaries stay below ``chunk_elements`` each.
    """
    m = p.obs_pos.shape[0]
    rows = _chunk_rows(p, chunk_elements)
    if rows >= m:
        return torch.relu(_obstacle_argument(c, r, p, 0, m))
    parts = [_obstacle_argument(c, r, p, a, min(a + rows, m)) for a in range(0, m, rows)]
    return torch.relu(torch.cat(parts))


def any_obstacle_violation(
    c: torch.Tensor, r: torch.Tensor, p: LossProblem, chunk_elements: int = CHUNK_ELEMENTS
) -> bool:
    """Is any (point, obstacle) pair violated? :func:`obstacle_violations` > 0 anywhere, chunk
    by chunk (the same values), stopping at the first violated chunk: memory of one chunk."""
    m = p.obs_pos.shape[0]
    rows = _chunk_rows(p, chunk_elements)
    with torch.no_grad():
        for a in range(0, m, rows):
            if bool((_obstacle_argument(c, r, p, a, min(a + rows, m)) > 0).any()):
                return True
    return False


@dataclass(frozen=True)
class ActiveSet:
    """The (point, obstacle) pairs within ``buffer`` of a violation when the set was built.

    A pair left out had margin + r_ref - d_ref <= -buffer at the tube (c_ref, r_ref) of the
    build. d is 1-Lipschitz in the center (an exact signed distance), so while
    drift = max_m ||c_m - c_ref,m|| + |r_m - r_ref,m| < buffer / 2 (:meth:`valid`) every pair
    left out has margin + r - d <= -buffer / 2 < 0: its violation is exactly 0 (the float error
    of the formula, ~1e-15 of the magnitudes, is far below buffer / 2), and the pruned term is
    the full one up to the order of summation. Each pair's violation is computed by the same
    operations as its entry of :func:`obstacle_violations`. Shapes: P pairs, M points.
    """

    point: torch.Tensor  # (P,) int64 collocation point index
    obstacle: torch.Tensor  # (P,) int64 obstacle index
    pos: torch.Tensor  # (P, n) obstacle center at the point's time
    half: torch.Tensor  # (P, n) box half-widths (0 for balls)
    radius: torch.Tensor  # (P,) ball radii (0 for boxes)
    margin: torch.Tensor  # (P,)
    c_ref: torch.Tensor  # (M, n) the tube at the build
    r_ref: torch.Tensor  # (M,)
    buffer: float
    boxes: tuple[torch.Tensor, torch.Tensor]  # per group of points, obstacle center boxes

    @property
    def pairs(self) -> int:
        return int(self.point.shape[0])

    def drift(self, c: torch.Tensor, r: torch.Tensor) -> float:
        """max over points of ||c - c_ref|| + |r - r_ref|."""
        with torch.no_grad():
            d = torch.linalg.vector_norm(c - self.c_ref, dim=-1) + (r - self.r_ref).abs()
            return float(d.max()) if d.numel() else 0.0

    def valid(self, c: torch.Tensor, r: torch.Tensor) -> bool:
        """True while every pair left out provably has zero violation (see the class doc)."""
        return self.drift(c, r) < 0.5 * self.buffer


def _group_boxes(p: LossProblem, size: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Per group of ``size`` consecutive points, the box of every obstacle's center: 2 (G, K, n)."""
    m, k, n = p.obs_pos.shape
    g = -(-m // size)
    pad = g * size - m
    pos = p.obs_pos
    if pad:  # repeat the last point: the boxes stay the same
        pos = torch.cat([pos, pos[-1:].expand(pad, k, n)])
    pos = pos.reshape(g, size, k, n)
    return pos.amin(dim=1), pos.amax(dim=1)


def active_set(
    c: torch.Tensor,
    r: torch.Tensor,
    p: LossProblem,
    buffer: float,
    previous: ActiveSet | None = None,
    group: int = ACTIVE_GROUP,
) -> ActiveSet:
    """The pairs with margin + r - d > -buffer at the tube (c, r).

    A cheap bounding test first: per group of ``group`` consecutive points, the box of the
    tube's centers and the box of each obstacle's centers (``previous`` carries those of the
    same problem over) give a lower bound of d for every pair of the group; only the
    (point, obstacle) pairs of groups that pass are evaluated. Memory O(pairs tested).
    """
    m, k, n = p.obs_pos.shape
    with torch.no_grad():
        c, r = c.detach(), r.detach()
        boxes = previous.boxes if previous is not None else _group_boxes(p, group)
        g = boxes[0].shape[0]
        pad = g * group - m
        cc = torch.cat([c, c[-1:].expand(pad, n)]) if pad else c
        rr = torch.cat([r, r[-1:].expand(pad)]) if pad else r
        mm = torch.cat([p.margin, p.margin[-1:].expand(pad)]) if pad else p.margin
        c_lo = cc.reshape(g, group, n).amin(dim=1)[:, None]  # (G, 1, n)
        c_hi = cc.reshape(g, group, n).amax(dim=1)[:, None]
        reach = (rr.reshape(g, group).amax(dim=1) + mm.reshape(g, group).amax(dim=1))[:, None]
        lo, hi = boxes[0] - p.obs_half, boxes[1] + p.obs_half  # obstacle boxes (G, K, n)
        gap = torch.maximum(lo - c_hi, c_lo - hi).clamp(min=0.0)
        lower = torch.linalg.vector_norm(gap, dim=-1) - p.obs_radius  # <= d in the group
        cand = torch.nonzero(reach - lower > -buffer)  # (group, obstacle) pairs that may hit
        offs = torch.arange(group, device=c.device)
        pt = (cand[:, :1] * group + offs).reshape(-1)
        ob = cand[:, 1:].expand(-1, group).reshape(-1)
        keep = pt < m
        pt, ob = pt[keep], ob[keep]
        pos, half, rad, mg = p.obs_pos[pt, ob], p.obs_half[ob], p.obs_radius[ob], p.margin[pt]
        q = (c[pt] - pos).abs() - half
        sd = torch.linalg.vector_norm(q.clamp(min=0.0), dim=-1) + q.amax(dim=-1).clamp(max=0.0)
        hit = mg + r[pt] - (sd - rad) > -buffer
        pt, ob = pt[hit], ob[hit]
        return ActiveSet(
            pt, ob, pos[hit], half[hit], rad[hit], mg[hit], c.clone(), r.clone(), float(buffer),
            boxes,
        )  # fmt: skip


def pair_violations(c: torch.Tensor, r: torch.Tensor, act: ActiveSet) -> torch.Tensor:
    """The obstacle violations of the active pairs, summed per point: (M, 1).

    The general signed distance (a ball is a box with zero half-widths: ||max(|d|, 0)|| + 0
    - rho is bitwise ||d|| - rho), so balls and boxes go in one pass.
    """
    q = (c[act.point] - act.pos).abs() - act.half
    outside = torch.linalg.vector_norm(q.clamp(min=0.0), dim=-1)
    inside = q.amax(dim=-1).clamp(max=0.0)
    v = torch.relu(act.margin + r[act.point] - (outside + inside - act.radius))
    out = torch.zeros(r.shape[0], dtype=r.dtype, device=r.device)
    return out.index_add(0, act.point, v)[:, None]


class ActivePairs:
    """The active set's whole lifecycle on one collocation set (one :class:`LossProblem`).

    Below ``min_pairs`` points x obstacles the obstacle term is dense (:meth:`current` is
    None). Above, :meth:`current` returns an :class:`ActiveSet`, built at the first call and
    rebuilt whenever the tube has drifted so far that a pair left out could be violated
    (:meth:`ActiveSet.valid`). :meth:`confirm` revalidates a zero loss densely: the active
    set's invariant implies it, and the check makes sure; a failed check drops the set, so
    the next evaluation rebuilds it. The trainer only asks for losses and violations.
    """

    def __init__(self, problem: LossProblem, min_pairs: int, buffer: float) -> None:
        self.problem, self.min_pairs, self.buffer = problem, int(min_pairs), float(buffer)
        self.active: ActiveSet | None = None
        self.at: tuple[torch.Tensor, torch.Tensor] | None = None
        self.builds = 0

    @property
    def dense(self) -> bool:
        p = self.problem
        return p.obs_pos.shape[0] * p.obs_pos.shape[1] < self.min_pairs

    def current(self, c: torch.Tensor, r: torch.Tensor) -> ActiveSet | None:
        """The active set valid at the tube (c, r), or None when the term is dense."""
        if self.dense:
            return None
        if self.active is None or not self.active.valid(c, r):
            self.active = active_set(c, r, self.problem, self.buffer, self.active)
            self.builds += 1
        self.at = (c.detach(), r.detach())
        return self.active

    def confirm(self) -> bool:
        """After a zero obstacle term: True when every pair, active or not, is unviolated at
        the tube of the last evaluation; False (and the set dropped) otherwise."""
        if self.active is None or self.at is None:
            return True
        c, r = self.at
        ok = not any_obstacle_violation(c, r, self.problem)
        if not ok:
            self.active = None
        return ok
