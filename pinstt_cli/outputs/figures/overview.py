"""The overview, the report's first figure: space and time at once. 2-D: a space-time view
(x, y, t) beside the top view; 3-D: a 3-D view and the three projections; 1-D: position
against time; n > 3: the first two axes."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ...geometry import Obstacles, workspace_bounds
from ...spec import Spec
from ..labels import MOST
from .style import (
    CMAP,
    MAP,
    OBSTACLE,
    START,
    TARGET,
    TRAJ,
    dense_times,
    is_dynamic,
    new_figure,
    stride,
)
from .top_view import top_view
from .visit_regions import visits_over_time, visits_space_time


def overview(spec: Spec, tube: Any, rollouts: Any = None) -> Any:
    """The first figure. 2-D: a space-time view (x, y, t) beside the top view with the tube
    snapshots coloured by time. 3-D: a 3-D view and the three projections xy, xz, yz."""
    if spec.dim == 2:
        fig = new_figure(11.5, 5.2, left=0.25, bottom=0.75, wspace=0.9)
        ax3 = fig.add_subplot(1, 2, 1, projection="3d")
        _space_time(ax3, spec, tube, rollouts)
        ax = fig.add_subplot(1, 2, 2)
        m = top_view(ax, spec, tube, rollouts)
        ax.set_title("top view: tube snapshots coloured by time")
        if m is not None:
            fig.colorbar(m, ax=ax, label="t [s]", shrink=0.85)
        _legend(ax, is_dynamic(spec), spec.task.grid_map is not None)
        return fig
    if spec.dim == 3:
        fig = new_figure(12.0, 9.5, left=0.6, bottom=0.85, wspace=1.0, hspace=0.9)
        ax3 = fig.add_subplot(2, 2, 1, projection="3d")
        _view_3d(ax3, spec, tube, rollouts)
        m = None
        for slot, (i, j) in zip((2, 3, 4), ((0, 1), (0, 2), (1, 2)), strict=True):
            ax = fig.add_subplot(2, 2, slot)
            m = top_view(ax, spec, tube, rollouts, i, j)
            ax.set_title(f"projection {'xyz'[i]}{'xyz'[j]}")
        if m is not None:
            fig.colorbar(m, ax=fig.axes[1:], label="t [s]", shrink=0.6)
        _legend(fig.axes[1], is_dynamic(spec))
        return fig
    if spec.dim == 1:
        fig = new_figure(8.0, 4.0)
        _space_time_1d(fig.add_subplot(1, 1, 1), spec, tube, rollouts)
        return fig
    fig = new_figure(6.5, 5.5)  # n > 3: the first two axes
    ax = fig.add_subplot(1, 1, 1)
    top_view(ax, spec, tube, rollouts)
    ax.set_title("projection onto the first two axes")
    return fig


def _space_time_1d(ax: Any, spec: Spec, tube: Any, rollouts: Any) -> None:
    """n = 1: position against time; obstacles and the tube as bands, trajectories on top."""
    task = spec.task
    t = dense_times(task.horizon, 400)
    obs = Obstacles.from_task(task)
    pos = obs.position(t)
    for k in range(obs.count):
        ext = obs.half[k, 0] + obs.radius[k]
        ax.fill_between(
            t,
            pos[:, k, 0] - ext,
            pos[:, k, 0] + ext,
            color=OBSTACLE,
            alpha=0.5,
            lw=0,
            label="obstacles" if k == 0 else None,
        )
    if tube is not None:
        c, r = tube.evaluate(t)
        ax.fill_between(
            t, c[:, 0] - r, c[:, 0] + r, color="#7fb3d5", alpha=0.5, lw=0, label="tube c ± r"
        )
        ax.plot(t, c[:, 0], color="#1f4e79", lw=1.0, ls="--")
    for ball, col, tt in ((task.start, START, 0.0), (task.target, TARGET, task.horizon)):
        c0, r0 = ball.center[0], ball.radius
        ax.plot([tt, tt], [c0 - r0, c0 + r0], color=col, lw=5, solid_capstyle="butt")
    ws = task.workspace
    lo, hi = (
        (ws.box.lower[0], ws.box.upper[0])
        if ws.box is not None
        else (ws.ball.center[0] - ws.ball.radius, ws.ball.center[0] + ws.ball.radius)
    )
    for v in (lo, hi):
        ax.axhline(v, color="black", lw=1.2)
    visits_over_time(ax, spec, 0)
    if rollouts is not None:
        s = stride(rollouts.t.size)
        for r_ in range(min(rollouts.y.shape[0], 10)):
            end = int(rollouts.last[r_]) + 1
            ax.plot(
                rollouts.t[:end:s],
                rollouts.y[r_, :end:s, 0],
                lw=1.0,
                color=TRAJ if rollouts.satisfied[r_] else "black",
                label="trajectories" if r_ == 0 else None,
            )
    ax.set_xlabel("t [s]")
    ax.set_ylabel("y [m]")
    ax.set_title("space-time: tube, obstacles and trajectories")
    ax.legend(loc="best")


def _legend(ax: Any, moving: bool, has_map: bool = False) -> None:
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles = [
        Patch(fc=START, alpha=0.4, label="start S"),
        Patch(fc=TARGET, alpha=0.4, label="target T"),
        Patch(
            fc=OBSTACLE, alpha=0.5, label="obstacle (band: its motion)" if moving else "obstacle"
        ),
        *([Patch(fc=MAP, label="map (occupied cells)")] if has_map else []),
        Line2D([], [], color="#444444", ls="--", lw=0.8, label="tube center"),
    ]
    handles += [h for h in ax.get_legend_handles_labels()[0] if h.get_label() != "tube center"]
    # below the figure, never over the workspace (the figure's bottom margin is its room)
    ax.figure.legend(
        handles=handles, loc="lower center", bbox_to_anchor=(0.5, 0.0), ncol=min(len(handles), 6),
        fontsize=7, frameon=False,
    )  # fmt: skip


def _floor(ax: Any, spec: Spec, obs: Obstacles, static: list[int]) -> None:
    """The floor (t = 0) of the space-time view: the map's boxes (grey) and the footprints of
    the ``static`` obstacles (red), each kind as one collection, cut to the workspace's box:
    a 3-D axes does not clip, and the part of a map beyond the workspace was drawn over the
    time axis and the x axis' label."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    ws_lo, ws_hi = workspace_bounds(spec.task.workspace)

    def cut(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = np.maximum(lo, ws_lo[:2]), np.minimum(hi, ws_hi[:2])
        keep = (lo < hi).all(axis=1)
        return lo[keep], hi[keep]

    def quads(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        z = np.zeros(len(lo))
        corners = [(lo[:, 0], lo[:, 1]), (hi[:, 0], lo[:, 1]), (hi[:, 0], hi[:, 1]),
                   (lo[:, 0], hi[:, 1])]  # fmt: skip
        return np.stack([np.stack([x, y, z], axis=1) for x, y in corners], axis=1)

    if spec.task.grid_map is not None and spec.task.grid_map.count:
        lo, hi = cut(*spec.task.grid_map.box_bounds)
        if len(lo):
            ax.add_collection3d(Poly3DCollection(quads(lo, hi), facecolor=MAP, edgecolor="none"))
    if static:
        ext = obs.half[static] + obs.radius[static, None]
        c = obs.center[static, :2]
        lo, hi = cut(c - ext[:, :2], c + ext[:, :2])
        if len(lo):
            ax.add_collection3d(
                Poly3DCollection(quads(lo, hi), facecolor=OBSTACLE, alpha=0.5, edgecolor="none")
            )


def _space_time(ax: Any, spec: Spec, tube: Any, rollouts: Any) -> None:
    """(x, y, t): the tube as a surface coloured by time, moving obstacles as swept red
    surfaces, static ones upright (on the floor when more than a handful), the map the floor."""
    import matplotlib

    horizon = spec.task.horizon
    th = np.linspace(0.0, 2.0 * math.pi, 41)
    times = np.linspace(0.0, horizon, 81)
    obs = Obstacles.from_task(spec.task)
    own = min(obs.count, len(spec.task.obstacles))  # the map's boxes are the floor
    pos = obs.position(times)[:, :own]
    static = [k for k in range(own) if spec.task.obstacles[k].motion is None]
    flat = static if len(static) > MOST else []
    _floor(ax, spec, obs, flat)
    visits_space_time(ax, spec)
    for k in range(own):
        if k in flat:
            continue
        if obs.is_box[k]:
            x, y = _box_outline(obs.half[k], 41)
        else:
            x, y = obs.radius[k] * np.cos(th), obs.radius[k] * np.sin(th)
        X = pos[:, k, 0, None] + x[None]
        Y = pos[:, k, 1, None] + y[None]
        Z = np.broadcast_to(times[:, None], X.shape)
        ax.plot_surface(X, Y, Z, color=OBSTACLE, alpha=0.22, linewidth=0, shade=True)
    if tube is not None:
        c, r = tube.evaluate(times)
        X = c[:, 0, None] + r[:, None] * np.cos(th)[None]
        Y = c[:, 1, None] + r[:, None] * np.sin(th)[None]
        Z = np.broadcast_to(times[:, None], X.shape)
        # coloured by time through the colormap (each quad by its mean t, which is its z):
        # matplotlib then builds the quads as arrays; given a colour per quad, it built them
        # one by one and converted 1 600 colours (a fifth of the overview's time)
        norm = matplotlib.colors.Normalize(0.0, horizon)
        ax.plot_surface(X, Y, Z, cmap=CMAP, norm=norm, alpha=0.45, linewidth=0, shade=False)
    if rollouts is not None:
        s = stride(rollouts.t.size)
        for r_ in range(min(rollouts.y.shape[0], 10)):
            end = int(rollouts.last[r_]) + 1
            ax.plot(
                rollouts.y[r_, :end:s, 0],
                rollouts.y[r_, :end:s, 1],
                rollouts.t[:end:s],
                color=TRAJ if rollouts.satisfied[r_] else "black",
                lw=1.2,
                zorder=10,
            )
    t = spec.task
    for ball, col, tt in ((t.start, START, 0.0), (t.target, TARGET, horizon)):
        ax.plot(
            ball.center[0] + ball.radius * np.cos(th),
            ball.center[1] + ball.radius * np.sin(th),
            np.full_like(th, tt),
            color=col,
            lw=2.0,
        )
    lo, hi = workspace_bounds(spec.task.workspace)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(0.0, horizon)
    from matplotlib.ticker import MaxNLocator

    xr, yr = hi[0] - lo[0], hi[1] - lo[1]
    m = max(xr, yr)  # space roughly to scale (no side under half the other), time a bit taller
    ax.set_box_aspect((max(xr, 0.5 * m), max(yr, 0.5 * m), 1.15 * m))
    ax.xaxis.set_major_locator(MaxNLocator(5, steps=[1, 2, 5, 10]))
    ax.yaxis.set_major_locator(MaxNLocator(5, steps=[1, 2, 5, 10]))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("t [s]")
    ax.set_title("space-time: tube (by time) and moving obstacles (red)")
    ax.view_init(elev=22, azim=-58)


def _box_outline(half: np.ndarray, count: int) -> tuple[np.ndarray, np.ndarray]:
    hx, hy = float(half[0]), float(half[1])
    corners = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy], [-hx, -hy]])
    s = np.linspace(0.0, 4.0, count)
    k = np.minimum(s.astype(int), 3)
    f = (s - k)[:, None]
    p = corners[k] * (1 - f) + corners[k + 1] * f
    return p[:, 0], p[:, 1]


def _view_3d(ax: Any, spec: Spec, tube: Any, rollouts: Any) -> None:
    """3-D tasks: obstacles at t = 0, tube spheres at a few times, trajectories."""
    import matplotlib

    u, v = np.meshgrid(np.linspace(0, 2 * math.pi, 25), np.linspace(0, math.pi, 13))
    sx, sy, sz = np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v)
    obs = Obstacles.from_task(spec.task)
    pos = obs.position(np.asarray([0.0]))[0]
    for k in range(obs.count):
        if obs.is_box[k]:
            _cuboid(ax, pos[k] - obs.half[k], pos[k] + obs.half[k])
        else:
            rho = obs.radius[k]
            ax.plot_surface(
                pos[k, 0] + rho * sx,
                pos[k, 1] + rho * sy,
                pos[k, 2] + rho * sz,
                color=OBSTACLE,
                alpha=0.35,
                linewidth=0,
            )
    if tube is not None:
        times = np.linspace(0.0, tube.horizon, 9)
        c, r = tube.evaluate(times)
        cmap = matplotlib.colormaps[CMAP]
        for tk, ck, rk in zip(times, c, r, strict=True):
            ax.plot_wireframe(
                ck[0] + rk * sx,
                ck[1] + rk * sy,
                ck[2] + rk * sz,
                color=cmap(tk / tube.horizon),
                lw=0.4,
                alpha=0.7,
            )
        cd, _ = tube.evaluate(dense_times(tube.horizon, 300))
        ax.plot(cd[:, 0], cd[:, 1], cd[:, 2], color="#444444", ls="--", lw=0.8)
    if rollouts is not None:
        s = stride(rollouts.t.size)
        for r_ in range(min(rollouts.y.shape[0], 10)):
            end = int(rollouts.last[r_]) + 1
            y = rollouts.y[r_, :end:s]
            ax.plot(
                y[:, 0], y[:, 1], y[:, 2], color=TRAJ if rollouts.satisfied[r_] else "black", lw=1.2
            )
    lo, hi = workspace_bounds(spec.task.workspace)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(tuple(hi[:3] - lo[:3]))  # equal scales: balls look round
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title("3-D view (tube spheres coloured by time)")


def _cuboid(ax: Any, lo: np.ndarray, hi: np.ndarray) -> None:
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    x = [lo[0], hi[0]]
    y = [lo[1], hi[1]]
    z = [lo[2], hi[2]]
    v = np.array([[x[a], y[b], z[c]] for a in (0, 1) for b in (0, 1) for c in (0, 1)])
    faces = [[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4], [1, 3, 7, 5]]
    ax.add_collection3d(
        Poly3DCollection([v[f] for f in faces], facecolor=OBSTACLE, alpha=0.3, edgecolor="#7b241c")
    )
