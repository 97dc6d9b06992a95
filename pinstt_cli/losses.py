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

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from .geometry import Obstacles
from .spec import Spec

TERMS = ("workspace", "radius", "obstacle", "lipschitz_center", "lipschitz_radius")
BOUNDARY_TERM = "boundary"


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
    pos = obs.position(t) if obs.count else np.zeros((t.shape[0], 0, n))
    is_box = np.asarray(obs.is_box, dtype=bool).reshape(-1)
    ws = task.workspace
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
        obs_pos=ten(pos),
        obs_half=ten(obs.half.reshape(-1, n)),
        obs_radius=ten(obs.radius),
        obs_is_box=tuple(bool(b) for b in obs.is_box),
        ball_pos=ten(pos[:, ~is_box]),
        ball_radius=ten(obs.radius[~is_box]),
        box_pos=ten(pos[:, is_box]),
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
            BOUNDARY_TERM: float(w.boundary),
        },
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
    if p.ball_pos.shape[1]:
        parts.append(torch.linalg.vector_norm(c[:, None, :] - p.ball_pos, dim=-1) - p.ball_radius)
    if p.box_pos.shape[1] or not parts:
        parts.append(signed_distance(c, p.box_pos, p.box_half, p.box_radius))
    if len(parts) == 1:
        return parts[0]
    return torch.cat(parts, dim=1)[:, p.obs_order]


def workspace_margin(c: torch.Tensor, r: torch.Tensor, p: LossProblem) -> torch.Tensor:
    """Workspace margins (M, m), >= 0 iff B(c, r) lies in the workspace: ball m=1, box m=2n."""
    if p.ws_kind == "ball":
        return (p.ws_radius - torch.linalg.vector_norm(c - p.ws_center, dim=-1) - r)[:, None]
    rr = r[:, None]
    return torch.cat([c - rr - p.ws_lower, p.ws_upper - c - rr], dim=1)


def violations(
    c: torch.Tensor, r: torch.Tensor, dc: torch.Tensor, dr: torch.Tensor, p: LossProblem
) -> dict[str, torch.Tensor]:
    """Per-point violations, each >= 0 and 0 iff the constraint holds (with the margin).

    Returns term -> (M, m) tensor: workspace (M, 1 or 2n), radius (M, 1), obstacle (M, K),
    lipschitz_center (M, 1), lipschitz_radius (M, 1).
    """
    mg = p.margin[:, None]
    out = {
        "workspace": torch.relu(mg - workspace_margin(c, r, p)),
        "radius": torch.relu(p.min_radius + mg - r[:, None]),
        "obstacle": torch.relu(mg + r[:, None] - obstacle_distance(c, p)),
        "lipschitz_center": torch.relu(
            torch.linalg.vector_norm(dc, dim=-1, keepdim=True) - p.lip_center
        ),
        "lipschitz_radius": torch.relu(dr[:, None].abs() - p.lip_radius),
    }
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
