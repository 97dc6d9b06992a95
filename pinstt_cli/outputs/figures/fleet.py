"""A fleet's figures (``task.agents``): every agent in its own colour (:data:`AGENT_COLOURS`,
the log's), the top view, frames at evenly spaced times and their animated GIF, and the
separation over time.

Inputs: the fleet spec, the :class:`~pinstt_cli.tube.FleetTube` (or None) and the
:class:`~pinstt_cli.sim.rollout_metrics.FleetRollouts` (or None). Pure: data in, Figure out.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from ...geometry import Obstacles
from ...spec import Spec
from .style import dense_times, new_figure
from .top_view import (
    _ball,
    _obstacles_at,
    _workspace,
    frame_planes,
    frame_times,
    frame_title,
    map_image,
    planes_gif,
)

# matplotlib's tab10, the log's agent colours (outputs.fleet_log.AGENT_COLOURS)
AGENT_COLOURS = (
    "#1f77b4",
    "#ff7f0e",
    "#2ca02c",
    "#d62728",
    "#9467bd",
    "#8c564b",
    "#e377c2",
    "#7f7f7f",
    "#bcbd22",
    "#17becf",
)
SNAPSHOTS = 9


def agent_colour(a: int) -> str:
    return AGENT_COLOURS[a % len(AGENT_COLOURS)]


def _agents(spec: Spec) -> list[Any]:
    return list(spec.task.agents)


class _Scene(NamedTuple):
    """What every frame of a fleet reads, computed once: the obstacles, the tubes at 201
    times (or None) and each agent's recorded outputs (or None)."""

    obs: Obstacles
    dense: np.ndarray  # (T,)
    cs: np.ndarray | None  # (T, A, n)
    rs: np.ndarray | None  # (T, A)
    outputs: list[np.ndarray] | None  # per agent (K, T', n)


def _scene(spec: Spec, fleet: Any, fr: Any) -> _Scene:
    dense = dense_times(spec.task.horizon, 201)
    cs, rs = fleet.evaluate(dense) if fleet is not None else (None, None)
    outputs = None if fr is None else [ro.output() for ro in fr.agent_rollouts]
    return _Scene(Obstacles.from_task(spec.task), dense, cs, rs, outputs)


def _fleet_static(ax: Any, spec: Spec, plane: tuple[int, int] = (0, 1)) -> None:
    """What does not move: the workspace, the map, every agent's start, target and name."""
    i, j = plane
    _workspace(ax, spec, i, j)
    map_image(ax, spec, i, j)
    for a, ag in enumerate(_agents(spec)):
        col = agent_colour(a)
        _ball(
            ax,
            ag.start.center,
            ag.start.radius,
            i,
            j,
            fc=col,
            alpha=0.15,
            ec=col,
            lw=1.0,
            ls="--",
            zorder=2,
        )
        _ball(ax, ag.target.center, ag.target.radius, i, j, fc="none", ec=col, lw=1.5, zorder=2)
        ax.annotate(
            ag.name,
            (ag.start.center[i], ag.start.center[j]),
            ha="center",
            va="bottom",
            color=col,
            fontsize=7,
            zorder=7,
        )


def _fleet_moving(
    ax: Any,
    spec: Spec,
    fr: Any,
    scene: _Scene,
    t: float | None,
    plane: tuple[int, int] = (0, 1),
    blit: bool = False,
) -> list[Any]:
    """The obstacles at t and every agent's tube and robots in its colour. ``t`` None: the
    whole run (tube snapshots, centre paths, full trajectories); a time: the tubes and the
    robots at t and their paths so far. ``blit``: with the frame's title as a text artist (an
    animation's). Returns the artists added, so an animation can remove them."""
    i, j = plane
    before = set(ax.patches) | set(ax.lines) | set(ax.texts)
    _obstacles_at(ax, scene.obs, 0.0 if t is None else t, i, j, len(spec.task.obstacles))
    dense, cs, rs = scene.dense, scene.cs, scene.rs
    tt = dense if t is None else dense[dense <= t]
    if cs is not None:
        snap = (
            np.linspace(0, dense.size - 1, SNAPSHOTS).astype(int)
            if t is None
            else [int(np.searchsorted(dense, t).clip(0, dense.size - 1))]
        )
    for a in range(len(_agents(spec))):
        col = agent_colour(a)
        if cs is not None and rs is not None:
            for k in snap:
                _ball(
                    ax,
                    cs[k, a],
                    float(rs[k, a]),
                    i,
                    j,
                    fc=col,
                    alpha=0.12,
                    ec=col,
                    lw=0.6,
                    zorder=3,
                )
            m = tt.size if t is not None else dense.size
            ax.plot(
                cs[: max(m, 1), a, i], cs[: max(m, 1), a, j], color=col, lw=0.8, ls=":", zorder=4
            )
        if fr is not None and scene.outputs is not None:
            ro, y = fr.agent_rollouts[a], scene.outputs[a]
            upto = ro.t.size if t is None else int(np.searchsorted(ro.t, t, side="right"))
            for k in range(min(ro.count, 10)):
                end = min(upto, int(ro.last[k]) + 1)
                ax.plot(y[k, :end, i], y[k, :end, j], color=col, lw=1.0, alpha=0.8, zorder=5)
                if t is not None and end > 0:
                    ax.plot(y[k, end - 1, i], y[k, end - 1, j], "o", color=col, ms=3, zorder=6)
    if blit and t is not None:
        frame_title(ax, spec, t, plane, blit=True)
    return [x for x in (*ax.patches, *ax.lines, *ax.texts) if x not in before]


def fleet_top_view(spec: Spec, fleet: Any, fr: Any = None) -> Any:
    """The workspace from above (x-y; a 3-D task also x-z, y-z) with every agent."""
    planes = frame_planes(spec) if spec.dim >= 2 else []
    fig = new_figure(5.5 * max(1, len(planes)), 5.0)
    if not planes:  # a 1-D fleet: the agents' centres over time
        ax = fig.add_subplot(1, 1, 1)
        t = dense_times(spec.task.horizon, 201)
        if fleet is not None:
            cs, _ = fleet.evaluate(t)
            for a, ag in enumerate(_agents(spec)):
                ax.plot(t, cs[:, a, 0], color=agent_colour(a), label=ag.name)
            ax.legend(loc="best")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("x [m]")
        return fig
    scene = _scene(spec, fleet, fr)
    for q, plane in enumerate(planes):
        ax = fig.add_subplot(1, len(planes), q + 1)
        _fleet_static(ax, spec, plane)
        _fleet_moving(ax, spec, fr, scene, None, plane)
    return fig


def fleet_frames(spec: Spec, fleet: Any, fr: Any = None, count: int = 6) -> Any:
    """The fleet at ``count`` evenly spaced times (x-y plane): tubes and robots at t."""
    times = frame_times(spec.task.horizon, count)
    cols = min(3, count)
    rows = -(-count // cols)
    fig = new_figure(4.0 * cols, 3.8 * rows)
    scene = _scene(spec, fleet, fr)
    for q, t in enumerate(times):
        ax = fig.add_subplot(rows, cols, q + 1)
        _fleet_static(ax, spec)
        _fleet_moving(ax, spec, fr, scene, float(t))
        ax.set_title(f"t = {t:.3g} s")
    return fig


def fleet_animation_gif(
    spec: Spec, fleet: Any, fr: Any = None, count: int = 40, size: float = 5.5
) -> bytes:
    """The fleet's animated GIF, made as one robot's (:func:`.top_view.planes_gif`: ``count``
    frames over [0, t_c], 10 per second, 550 px wide; a 3-D task: x-y, x-z and y-z side by
    side, each labelled): each agent's tube ball and robots at t in its colour, the paths so
    far, the obstacles at t (as :func:`fleet_frames` draws one frame)."""
    scene = _scene(spec, fleet, fr)

    def moving(ax: Any, plane: tuple[int, int], t: float) -> list[Any]:
        return _fleet_moving(ax, spec, fr, scene, t, plane, blit=True)

    return planes_gif(spec, lambda ax, plane: _fleet_static(ax, spec, plane), moving, count, size)


def pair_margin_series(fleet: Any, separation: float, times: np.ndarray) -> np.ndarray:
    """min over pairs of ||c_i - c_j|| - r_i - r_j - separation at ``times``: (T,)."""
    from ...proof.separation import pair_gaps

    cs, rs = fleet.evaluate(times)
    return pair_gaps(cs, rs, separation).min(axis=1)


def separation_plot(spec: Spec, fleet: Any, fr: Any = None, proved: float | None = None) -> Any:
    """The tubes' least pair margin over time (from the tubes), the robots' least pairwise
    distance per rollout (from the recorded trajectories) and the separation."""
    fig = new_figure(7.5, 3.6)
    ax = fig.add_subplot(1, 1, 1)
    sep = float(spec.task.separation_m)
    if fleet is not None:
        t = dense_times(spec.task.horizon)
        ax.plot(
            t,
            pair_margin_series(fleet, sep, t),
            color="#333333",
            lw=1.6,
            label="tubes: min pair margin ‖c_i−c_j‖−r_i−r_j−sep",
        )
    if proved is not None and np.isfinite(proved):
        ax.axhline(proved, color="#333333", ls="--", lw=1.0, label="proved lower bound")
    if fr is not None:
        d = fr.distance_series()
        for k in range(min(fr.count, 20)):
            ax.plot(
                fr.t,
                d[k],
                color="#e8590c",
                lw=0.9,
                alpha=0.6,
                label="robots: min pairwise distance" if k == 0 else None,
            )
    ax.axhline(sep, color="#c0392b", lw=1.0, ls=":", label=f"separation {sep:g} m")
    ax.axhline(0.0, color="black", lw=0.5)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("[m]")
    ax.legend(loc="best")
    return fig
