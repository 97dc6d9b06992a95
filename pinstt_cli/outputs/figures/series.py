"""Curves over time: the tube's center and radius, its margins against the certified bounds,
the rollouts' normalized error e_1 and controls, and the training loss."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ...geometry import Obstacles, workspace_margin_names, workspace_margins
from ...spec import Spec
from ..labels import MOST, is_map_box
from .style import OBSTACLE, TARGET, TRAJ, dense_times, new_figure, plain_log_labels, stride
from .visit_regions import visits_over_time


def tube_vs_time(spec: Spec, tube: Any, rollouts: Any = None) -> Any:
    """c_i(t) with the band c_i ± r (and the rollouts' outputs), and r(t) against r_d."""
    n = spec.dim
    t = dense_times(spec.task.horizon)
    c, r = tube.evaluate(t)
    names = "xyz" if n <= 3 else [f"y{k}" for k in range(n)]
    fig = new_figure(11.0, 2.6 + 0.2 * n)
    for i in range(n):
        ax = fig.add_subplot(1, n + 1, i + 1)
        ax.fill_between(
            t, c[:, i] - r, c[:, i] + r, color="#7fb3d5", alpha=0.4, lw=0, label="c ± r"
        )
        ax.plot(t, c[:, i], color="#1f4e79", lw=1.2, label="c(t)")
        visits_over_time(ax, spec, i)
        if rollouts is not None:
            s = stride(rollouts.t.size)
            for k in range(min(rollouts.y.shape[0], 10)):
                end = int(rollouts.last[k]) + 1
                ax.plot(
                    rollouts.t[:end:s],
                    rollouts.y[k, :end:s, i],
                    color=TRAJ,
                    lw=0.8,
                    alpha=0.9,
                    label="rollouts" if k == 0 else None,
                )
        ax.set_xlabel("t [s]")
        ax.set_ylabel(f"{names[i]} [m]")
        ax.set_title(f"center c_{names[i]}(t)")
        if i == 0:
            ax.legend(loc="best")
    ax = fig.add_subplot(1, n + 1, n + 1)
    ax.plot(t, r, color="#1f4e79", lw=1.2, label="r(t)")
    ax.axhline(spec.task.min_radius, color=OBSTACLE, ls="--", lw=1.0, label="r_d")
    ax.set_ylim(0.0, max(float(r.max()), spec.task.min_radius) * 1.15)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("r [m]")
    ax.set_title("radius r(t)")
    ax.legend(loc="best")
    return fig


NEAREST_MAP = "obstacle:@nearest-map-box"  # margin_curves' key of the map's one curve


def margin_curves(
    spec: Spec, tube: Any, t: np.ndarray, nearest_map: bool = False
) -> dict[str, np.ndarray]:
    """Margins of the tube over times t (T,): one curve per certificate constraint name.

    ``obstacle:<name>``: d(c(t), U_j(t)) - r(t) (signed distance); ``workspace...``: each face
    (box) or the ball margin; ``radius``: r(t) - r_d. Same names as the certificate's.
    ``nearest_map``: a map's (or a union's gaps') boxes as one curve, :data:`NEAREST_MAP`,
    the nearest box at each time (:func:`nearest_boxes`: the same numbers as the least of
    their curves, without computing a curve per box).
    """
    c, r = tube.evaluate(t)
    task = spec.task
    out: dict[str, np.ndarray] = {}
    ws = workspace_margins(c, r, task.workspace)
    for k, name in enumerate(workspace_margin_names(task.workspace)):
        out[name] = ws[:, k]
    out["radius"] = r - task.min_radius
    if task.obstacle_count:
        obs = Obstacles.from_task(task)
        own = len(task.obstacles)
        if nearest_map and own < obs.count and _static(obs, own):
            out[NEAREST_MAP] = nearest_boxes(obs, own, c, t) - r
            obs = obs.take(np.arange(own))  # the same numbers for these columns
        sd = obs.signed_distance(c, t) - r[:, None]
        for k, name in enumerate(obs.names):
            out[f"obstacle:{name}"] = sd[:, k]
    return out


def _static(obs: Obstacles, first: int) -> bool:
    """Do the obstacles ``first``.. (a map's boxes) stand still over the whole horizon?"""
    k = np.arange(first, obs.count)
    gone = obs.gone is not None and not np.isposinf(obs.gone[k]).all()
    moving = np.any(obs.omega[k] != 0) or np.any(obs.velocity[k] != 0)
    return obs.is_box[k].all() and not gone and not moving and max(obs.wp_index, default=-1) < first


def nearest_boxes(obs: Obstacles, first: int, c: np.ndarray, t: np.ndarray,
                  chunk: int = 64) -> np.ndarray:  # fmt: skip
    """min over the static boxes ``first``.. of ``obs`` of the signed distance of c(t): (T,),
    the same numbers as ``obs.signed_distance(c, t)[:, first:].min(1)``. For each run of
    ``chunk`` samples, a box whose distance to the bounding box of those centers exceeds the
    largest, over those samples, of the distance to the 8 boxes nearest it cannot be the
    nearest at any of them: only the others are computed (a 2 000-box map's thousands of
    columns, a few dozen)."""
    idx = np.arange(first, obs.count)
    lo, hi, rad = obs.center[idx] - obs.half[idx], obs.center[idx] + obs.half[idx], obs.radius[idx]
    out = np.empty(len(t))
    for a in range(0, len(t), chunk):
        p, tt = c[a : a + chunk], t[a : a + chunk]
        gap = np.maximum(np.maximum(lo - p.max(0), p.min(0) - hi), 0.0)  # (B, n) per axis
        dist = np.sqrt((gap * gap).sum(1))
        lower = dist - rad  # <= the signed distance of every point of the bounding box
        near = np.argsort(lower, kind="stable")[:8]
        top = float(obs.take(idx[near]).signed_distance(p, tt).min(1).max())
        keep = (dist == 0) | (lower <= top + 1e-9 * (1.0 + abs(top)))
        out[a : a + chunk] = obs.take(idx[keep]).signed_distance(p, tt).min(1)
    return out


def clearance(spec: Spec, tube: Any, certificate: dict[str, Any] | None = None) -> Any:
    """Margins over time with the certified lower bounds (dashed) of the certificate.

    Left: clearance of the tube to every obstacle, d(c(t), U_j(t)) - r(t). Right: the
    workspace margin (smallest face) and the radius margin r(t) - r_d. A certified bound is the
    proved minimum over the whole of [0, t_c] (``constraints[].min_margin``).
    """
    import matplotlib

    t = dense_times(spec.task.horizon, 2001)
    curves = margin_curves(spec, tube, t, nearest_map=True)
    bounds = {}
    if certificate is not None:
        for con in certificate.get("constraints", []):
            mm = con.get("min_margin")
            bounds[con["name"]] = (-math.inf if mm is None else float(mm), con.get("worst_time"))
    fig = new_figure(11.0, 3.6)
    colors = matplotlib.colormaps["tab10"]
    obstacle_names = _obstacle_curves(spec, curves, bounds)
    groups = [("tube clearance to each obstacle", obstacle_names)] if obstacle_names else []
    ws_names = [k for k in curves if k.startswith("workspace")]
    groups.append(("workspace and radius margins", ["workspace", "radius"]))
    for g, (title, names) in enumerate(groups):
        ax = fig.add_subplot(1, len(groups), g + 1)
        for k, name in enumerate(names):
            col = colors(k % 10)
            if name == "workspace":
                y = np.min([curves[w] for w in ws_names], axis=0)
                cands = [bounds[w] for w in ws_names if w in bounds]
                bound = min(cands, key=lambda b: b[0]) if cands else None
                label = "workspace (nearest face)" if len(ws_names) > 1 else "workspace"
            else:
                y, bound = curves[name], bounds.get(name)
                label = name.removeprefix("obstacle:")
            ax.plot(t, y, color=col, lw=1.2, label=label)
            if bound is not None and math.isfinite(bound[0]):
                ax.axhline(bound[0], color=col, ls="--", lw=0.9)
                if bound[1] is not None:
                    ax.plot([bound[1]], [bound[0]], "v", color=col, ms=5)
        ax.axhline(0.0, color="black", lw=0.8)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("margin [m]")
        ax.set_title(title)
        lo = min(
            0.0,
            min(
                float(
                    np.min(
                        curves[n]
                        if n != "workspace"
                        else np.min([curves[w] for w in ws_names], axis=0)
                    )
                )
                for n in names
            ),
        )
        ax.set_ylim(bottom=lo - 0.05 * (ax.get_ylim()[1] - lo))
        ax.legend(loc="best", ncol=2 if len(names) > 4 else 1)
    if certificate is not None:
        fig.suptitle(
            f"certificate: {certificate.get('status', '?')} — dashed: proved lower bound over all "
            "of [0, t_c], ▼ where it is smallest; black: 0",
            fontsize=9,
        )
    return fig


def _obstacle_curves(
    spec: Spec, curves: dict[str, np.ndarray], bounds: dict[str, Any]
) -> list[str]:
    """The obstacle curves to draw: a handful (labels.MOST), never hundreds. The map's boxes
    are one curve (the nearest box at each time), and beyond a handful of other obstacles the
    rest too; their bound is the smallest of theirs. Adds those curves to ``curves`` and
    ``bounds`` and returns the names, in the certificate's order."""
    nearest = curves.pop(NEAREST_MAP, None)  # the map's boxes' least, computed as one
    names = [k for k in curves if k.startswith("obstacle:")]
    boxes = spec.task.obstacle_count - len(spec.task.obstacles)
    maps = [k for k in names if is_map_box(k, boxes)]
    if nearest is not None:
        maps = [f"obstacle:{name}" for name in Obstacles.from_task(spec.task).names[-boxes:]]
    own = [k for k in names if k not in set(maps)]
    keep, rest = own, []
    if len(own) > MOST:
        order = sorted(own, key=lambda k: float(curves[k].min()))
        keep = [k for k in own if k in set(order[: MOST - 1])]
        rest = [k for k in own if k not in set(keep)]
    out = list(keep)
    for label, group in ((f"{len(rest)} other obstacles (nearest)", rest),
                         (f"the map ({len(maps)} boxes, nearest)", maps)):  # fmt: skip
        if not group:
            continue
        key = f"obstacle:{label}"
        if group is maps and nearest is not None:
            curves[key] = nearest
        else:
            curves[key] = np.min([curves[k] for k in group], axis=0)
        got = [bounds[k] for k in group if k in bounds]
        if got:
            bounds[key] = min(got, key=lambda b: b[0])
        out.append(key)
    return out


def e1_curves(rollouts: Any) -> Any:
    """Normalized error e_1(t) = ||y - c(t)|| / r(t) of each rollout; 1 is the tube's boundary."""
    fig = new_figure(7.0, 3.2)
    ax = fig.add_subplot(1, 1, 1)
    s = stride(rollouts.t.size)
    for k in range(min(rollouts.e1.shape[0], 30)):
        end = int(rollouts.last[k]) + 1
        ok = bool(rollouts.satisfied[k])
        ax.plot(
            rollouts.t[:end:s],
            rollouts.e1[k, :end:s],
            lw=1.0 if k == 0 else 0.7,
            color=_rollout_color(k) if ok else "black",
            alpha=1.0 if k == 0 else 0.7,
            label=(f"rollout {k}" + ("" if ok else " (failed)")) if k < 5 else None,
        )
        if not ok:
            ax.plot(rollouts.t[end - 1], rollouts.e1[k, end - 1], "x", color="black")
    ax.axhline(1.0, color=OBSTACLE, ls="--", lw=1.0, label="tube boundary (e_1 = 1)")
    ax.set_ylim(0.0, 1.08)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("e_1")
    ax.set_title("normalized error e_1(t) = ||y - c(t)|| / r(t)")
    ax.legend(loc="best", ncol=2)
    return fig


def controls(rollouts: Any, names: list[str] | None = None, limits: Any = None) -> Any:
    """Control inputs u_i(t) of each rollout (held over each step), one panel per component;
    ``names`` label the panels' y axes (with units), ``limits`` (one bound per input) are drawn
    as dashed lines at ±limit."""
    m = rollouts.u.shape[2]
    names = names or [f"u{i + 1}" for i in range(m)]
    if limits is not None and len(limits) != m:
        limits = None
    fig = new_figure(11.0, 3.0)
    s = stride(rollouts.t.size)
    for i in range(m):
        ax = fig.add_subplot(1, m, i + 1)
        for k in range(min(rollouts.u.shape[0], 10)):
            end = int(rollouts.last[k]) + 1
            ax.step(
                rollouts.t[:end:s],
                rollouts.u[k, :end:s, i],
                where="post",
                color=_rollout_color(k),
                lw=1.0 if k == 0 else 0.6,
                alpha=1.0 if k == 0 else 0.7,
                label=f"rollout {k}" if i == 0 and k < 5 else None,
            )
        if limits is not None:
            lim = float(limits[i])
            for sign in (1.0, -1.0):
                ax.axhline(
                    sign * lim,
                    color=OBSTACLE,
                    ls="--",
                    lw=1.0,
                    label="input limit" if i == 0 and sign > 0 else None,
                )
        ax.set_xlabel("t [s]")
        ax.set_ylabel(names[i])
        ax.set_title(names[i].split(" [")[0])
        if i == 0 and (rollouts.u.shape[0] > 1 or limits is not None):
            ax.legend(loc="best")
    return fig


def _rollout_color(k: int) -> Any:
    """Rollout 0 in the trajectory colour, the others from tab10."""
    return TRAJ if k == 0 else _OTHERS[(k - 1) % len(_OTHERS)]


_OTHERS = ("tab:blue", "tab:green", "tab:purple", "tab:brown", "tab:pink", "tab:olive", "tab:cyan")


def loss_curve(history: dict[str, list[float]], converged: bool | None = None) -> Any:
    """Training loss against epoch (log scale; an exact zero is marked, it has no logarithm)."""
    fig = new_figure(6.0, 3.2)
    ax = fig.add_subplot(1, 1, 1)
    ep = np.asarray(history.get("epoch", []), float)
    loss = np.asarray(history.get("loss", []), float)
    pos = loss > 0
    if pos.any():
        ax.semilogy(ep[pos], loss[pos], "-o", ms=2.5, color="#1f4e79", lw=1.2)
        plain_log_labels(ax.yaxis)
    zero = np.flatnonzero(loss == 0)
    if zero.size:
        e0 = ep[zero[0]]
        ax.axvline(e0, color=TARGET, ls="--", lw=1.0)
        ax.annotate(
            f"loss = 0 at epoch {int(e0)}",
            (e0, 0.5),
            xycoords=("data", "axes fraction"),
            rotation=90,
            ha="right",
            va="center",
            color=TARGET,
        )
    ax.set_xlabel("epoch")
    ax.set_ylabel("physics loss")
    state = "" if converged is None else (" (converged)" if converged else " (not converged)")
    ax.set_title("training loss" + state)
    return fig
