"""The top view: a plane (axes i, j) of the workspace with its sets, the obstacles and their
motion, tube balls and trajectories; as the overview's panel, as frames at a few times and as
an animated GIF (tasks with moving obstacles; :func:`planes_gif` makes the agents' too). A task's
map is the background image (its occupied cells), not thousands of patches; a handful of
obstacles are labelled, never hundreds (:mod:`..labels`)."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from ...geometry import Obstacles, workspace_bounds
from ...spec import Spec
from ..labels import labelled
from .blit import KEEP, blit_frames, planes, stamped
from .gif import gif_bytes
from .style import (
    AGENT_COLOURS,
    CMAP,
    MAP,
    OBSTACLE,
    START,
    TARGET,
    TRAJ,
    dense_times,
    new_figure,
    stride,
)
from .visit_regions import visits_in_plane

SNAPSHOTS = 14  # tube snapshots in the overview
# an animation's flat colours kept exact in its palette (gif.palette_for): each agent's, the
# obstacles', the start's, the target's, the trajectories'
KEPT_COLOURS = (*AGENT_COLOURS, OBSTACLE, START, TARGET, TRAJ)


# Drawing primitives on a 2-D axes showing axes (i, j) of the workspace
def _add(ax: Any, patch: Any) -> None:
    """A patch on ``ax``; its data limits updated only while the axes autoscale (a top view's
    limits are the workspace's: finding a circle's extent was a third of a frame's time)."""
    if ax.get_autoscalex_on() or ax.get_autoscaley_on():
        ax.add_patch(patch)
    else:
        ax.add_artist(patch)


def _ball(ax: Any, center: Any, radius: float, i: int, j: int, **kw: Any) -> None:
    from matplotlib.patches import Circle

    _add(ax, Circle((center[i], center[j]), radius, **kw))


def _box(ax: Any, lower: Any, upper: Any, i: int, j: int, **kw: Any) -> None:
    from matplotlib.patches import Rectangle

    _add(ax, Rectangle((lower[i], lower[j]), upper[i] - lower[i], upper[j] - lower[j], **kw))


def _shapes(ax: Any, obs: Obstacles, k: int, pos: np.ndarray, i: int, j: int, **kw: Any) -> None:
    """Obstacle k at each of the positions ``pos`` (P, n), as one collection (the same look
    as P patches: each shape is drawn with its own alpha)."""
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Circle, Rectangle

    if obs.is_box[k]:
        h = obs.half[k]
        shapes = [Rectangle((p[i] - h[i], p[j] - h[j]), 2 * h[i], 2 * h[j]) for p in pos]
    else:
        shapes = [Circle((p[i], p[j]), float(obs.radius[k])) for p in pos]
    ax.add_collection(PatchCollection(shapes, **kw), autolim=False)


def _obstacle(ax: Any, obs: Obstacles, k: int, pos: np.ndarray, i: int, j: int, **kw: Any) -> None:
    """Obstacle k with its center at ``pos`` (n,)."""
    if obs.is_box[k]:
        _box(ax, pos - obs.half[k], pos + obs.half[k], i, j, **kw)
    else:
        _ball(ax, pos, float(obs.radius[k]), i, j, **kw)


def _workspace(ax: Any, spec: Spec, i: int, j: int, pad: float = 0.04) -> None:
    ws = spec.task.workspace
    lo, hi = workspace_bounds(ws)
    if ws.box is not None:
        _box(ax, lo, hi, i, j, fill=False, ec="black", lw=1.2, zorder=1)
    else:
        c, r = np.asarray(ws.ball.center, float), float(ws.ball.radius)
        _ball(ax, c, r, i, j, fill=False, ec="black", lw=1.2, zorder=1)
    span = max(hi[i] - lo[i], hi[j] - lo[j])
    ax.set_xlim(lo[i] - pad * span, hi[i] + pad * span)
    ax.set_ylim(lo[j] - pad * span, hi[j] + pad * span)
    ax.set_aspect("equal")
    names = "xyz" if spec.dim <= 3 else [f"y{k}" for k in range(spec.dim)]
    ax.set_xlabel(f"{names[i]} [m]")
    ax.set_ylabel(f"{names[j]} [m]")


def map_image(ax: Any, spec: Spec, i: int = 0, j: int = 1, zorder: float = 1.5) -> None:
    """The map's occupied cells as an image under everything else (2-D tasks with a map)."""
    grid = spec.task.grid_map
    if grid is None or (i, j) != (0, 1):
        return
    occ = grid.occupied()
    rgba = np.zeros((*occ.shape, 4))
    rgba[occ] = MAP
    (x0, y0), (x1, y1) = grid.lower_corner, grid.upper_corner
    ax.imshow(rgba, extent=(x0, x1, y0, y1), origin="upper", interpolation="nearest",
              zorder=zorder, aspect="equal")  # fmt: skip


def _sets(ax: Any, spec: Spec, i: int, j: int) -> None:
    t = spec.task
    _ball(
        ax, t.start.center, t.start.radius, i, j, fc=START, alpha=0.25, ec=START, lw=1.5, zorder=2
    )
    _ball(ax, t.target.center, t.target.radius, i, j, fc=TARGET, alpha=0.25, ec=TARGET, lw=1.5)
    for ball, name, col in ((t.start, "S", START), (t.target, "T", TARGET)):
        ax.annotate(
            name,
            (ball.center[i], ball.center[j]),
            ha="center",
            va="center",
            color=col,
            fontweight="bold",
            zorder=6,
        )


def _obstacles_at(
    ax: Any, obs: Obstacles, t: float, i: int, j: int, count: int | None = None, **kw: Any
) -> None:
    """The first ``count`` obstacles (default all) at time t."""
    pos = obs.position(np.asarray([t]))[0]
    style = {"fc": OBSTACLE, "alpha": 0.55, "ec": OBSTACLE, "lw": 1.0, "zorder": 3, **kw}
    for k in range(obs.count if count is None else min(count, obs.count)):
        _obstacle(ax, obs, k, pos[k], i, j, **style)


def _obstacle_motion(ax: Any, spec: Spec, obs: Obstacles, i: int, j: int) -> None:
    """Static obstacles solid; moving ones as a faint band of their positions over [0, t_c].

    Only the user's obstacles: a map's boxes are its image (:func:`map_image`)."""
    times = np.linspace(0.0, spec.task.horizon, 41)
    own = min(obs.count, len(spec.task.obstacles))
    pos = obs.position(times)[:, :own]  # (T, K, n)
    for k in range(own):
        if spec.task.obstacles[k].motion is None:
            _obstacle(ax, obs, k, pos[0, k], i, j, fc=OBSTACLE, alpha=0.55, ec=OBSTACLE, zorder=3)
            continue
        _shapes(ax, obs, k, pos[:, k], i, j, fc=OBSTACLE, alpha=0.025, ec="none", zorder=2)
        ax.plot(pos[:, k, i], pos[:, k, j], color=OBSTACLE, lw=0.8, ls=":", zorder=3)
        _obstacle(ax, obs, k, pos[0, k], i, j, fill=False, ec=OBSTACLE, lw=1.0, ls="--", zorder=3)
    moving = [ob.motion is not None for ob in spec.task.obstacles[:own]]
    for k in labelled(obs.names[:own], moving):
        # above the obstacle's top edge at t = 0, not on its outline or its band
        top = float(obs.half[k][j]) if obs.is_box[k] else float(obs.radius[k])
        ax.annotate(
            obs.names[k],
            (pos[0, k, i], pos[0, k, j] + top),
            xytext=(0, 3),
            textcoords="offset points",
            ha="center",
            va="bottom",
            fontsize=7,
            color="#7b241c",
            zorder=7,
        )


def _trajectories(
    ax: Any, rollouts: Any, i: int, j: int, most: int = 20, label: bool = True
) -> None:
    if rollouts is None:
        return
    k = min(rollouts.y.shape[0], most)
    s = stride(rollouts.t.size)
    for r in range(k):
        end = int(rollouts.last[r]) + 1
        y = rollouts.y[r, :end:s]
        y = np.vstack([y, rollouts.y[r, end - 1]])
        ok = bool(rollouts.satisfied[r])
        ax.plot(
            y[:, i],
            y[:, j],
            color=TRAJ if ok else "black",
            lw=1.3 if r == 0 else 0.8,
            alpha=1.0 if r == 0 else 0.6,
            zorder=5,
            label=("trajectories" if ok else "failed rollout") if label and r == 0 else None,
        )
        if not ok:
            ax.plot(y[-1, i], y[-1, j], "x", color="black", ms=6, zorder=6)


def _tube_snapshots(ax: Any, tube: Any, i: int, j: int, count: int = SNAPSHOTS) -> Any:
    import matplotlib

    times = np.linspace(0.0, tube.horizon, count)
    c, r = tube.evaluate(times)
    cmap = matplotlib.colormaps[CMAP]
    norm = matplotlib.colors.Normalize(0.0, tube.horizon)
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Circle

    cols = cmap(norm(times))
    face = cols.copy()
    face[:, 3] = 0.25  # filled at alpha 0.25, the outline at 0.25 too (as a patch's alpha)
    balls = [Circle((ck[i], ck[j]), float(rk)) for ck, rk in zip(c, r, strict=True)]
    ax.add_collection(PatchCollection(balls, facecolors=face, edgecolors=face, linewidths=1.4,
                                      zorder=4), autolim=False)  # fmt: skip
    cd, _ = tube.evaluate(dense_times(tube.horizon, 400))
    ax.plot(cd[:, i], cd[:, j], color="#444444", lw=0.8, ls="--", zorder=4, label="tube center")
    return matplotlib.cm.ScalarMappable(norm=norm, cmap=cmap)


def top_view(ax: Any, spec: Spec, tube: Any, rollouts: Any, i: int = 0, j: int = 1) -> Any:
    """Workspace, obstacles (with their motion), tube snapshots by time, trajectories."""
    obs = Obstacles.from_task(spec.task)
    _workspace(ax, spec, i, j)
    map_image(ax, spec, i, j)
    _obstacle_motion(ax, spec, obs, i, j)
    _sets(ax, spec, i, j)
    visits_in_plane(ax, spec, i, j)
    mappable = _tube_snapshots(ax, tube, i, j) if tube is not None else None
    _trajectories(ax, rollouts, i, j)
    return mappable


def frame_times(horizon: float, count: int = 6) -> np.ndarray:
    return np.linspace(0.0, horizon, count)


frame_planes = planes  # the planes a frame shows (.blit.planes)


def _plane_label(spec: Spec, i: int, j: int) -> str:
    return f"{'xyz'[i]}-{'xyz'[j]} plane" if spec.dim == 3 else ""


def _frame_static(ax: Any, spec: Spec, i: int = 0, j: int = 1) -> None:
    _workspace(ax, spec, i, j)
    map_image(ax, spec, i, j)
    _sets(ax, spec, i, j)


def _frame_dynamic(
    ax: Any,
    spec: Spec,
    tube: Any,
    rollouts: Any,
    t: float,
    obs: Obstacles,
    blit: bool = False,
    plane: tuple[int, int] = (0, 1),
) -> list[Any]:
    """The parts of a frame at time t in ``plane`` (axes i, j): obstacles and the tube ball at
    t, the paths so far. Returns the artists added, so an animation can remove them before the
    next frame.
    """
    import matplotlib

    i, j = plane
    before = set(ax.patches) | set(ax.lines) | set(ax.texts) | set(ax.collections)
    _obstacles_at(ax, obs, t, i, j, len(spec.task.obstacles))  # the map is in the background
    visits_in_plane(ax, spec, i, j, t)  # the regions whose window is open at t
    if tube is not None:
        col = matplotlib.colormaps[CMAP](t / spec.task.horizon)
        c, r = tube.evaluate(np.asarray([t]))
        _ball(ax, c[0], float(r[0]), i, j, fc=col, alpha=0.35, ec=col, lw=1.5, zorder=4)
        past = np.linspace(0.0, t, max(2, int(200 * t / spec.task.horizon)))
        cp, _ = tube.evaluate(past)
        ax.plot(cp[:, i], cp[:, j], color="#444444", lw=0.7, ls="--", zorder=4)
    if rollouts is not None:
        _paths_so_far(ax, rollouts, t, i, j)
    frame_title(ax, spec, t, plane, blit)
    return [a for a in (*ax.patches, *ax.lines, *ax.texts, *ax.collections) if a not in before]


def _paths_so_far(ax: Any, rollouts: Any, t: float, i: int, j: int) -> None:
    """The first 10 rollouts' paths up to t and each one's robot at t: one collection of the
    paths and one line of the robots' markers (as a line and a marker per rollout look, but
    two artists instead of twenty: a frame of ten rollouts took three times a frame of one)."""
    from matplotlib.collections import LineCollection
    from matplotlib.lines import Line2D

    paths = _paths_upto(rollouts, t, i, j)
    if not paths:
        return
    ax.add_collection(LineCollection(paths, colors=TRAJ, linewidths=1.0, zorder=5,
                                     capstyle="projecting", joinstyle="round"),
                      autolim=False)  # fmt: skip
    ends = np.asarray([p[-1] for p in paths])
    ax.add_line(Line2D(ends[:, 0], ends[:, 1], ls="none", marker="o", color=TRAJ, ms=3.5,
                       zorder=6))  # fmt: skip


def _paths_upto(rollouts: Any, t: float, i: int, j: int) -> list[np.ndarray]:
    """The first 10 rollouts' paths up to t in plane (i, j), each (P, 2), its robot at t last."""
    upto = int(np.searchsorted(rollouts.t, t, side="right"))
    s = stride(upto + 1, 600)
    paths = []
    for r_ in range(min(rollouts.y.shape[0], 10)):
        end = min(upto, int(rollouts.last[r_]) + 1)
        if end < 1:
            continue
        y = rollouts.y[r_, :end:s]
        paths.append(np.vstack([y, rollouts.y[r_, end - 1]])[:, [i, j]])
    return paths


def frame_title(ax: Any, spec: Spec, t: float, plane: tuple[int, int], blit: bool) -> None:
    """``t = ... s`` (a 3-D task: with the plane's label) above a frame; ``blit``: as a text
    artist, redrawn with the frame's moving parts (an animation's title changes each frame)."""
    label = _plane_label(spec, *plane)
    title = f"t = {t:.2f} s" + (f", {label}" if label else "")
    if blit:  # stamped on each frame by Pillow (.blit.stamped)
        stamped(ax.text(0.5, 1.01, title, transform=ax.transAxes, ha="center", va="bottom",
                        fontsize=10))  # fmt: skip
    else:
        ax.set_title(title)


def frames(spec: Spec, tube: Any, rollouts: Any = None, count: int = 6) -> Any:
    """A strip of frames at evenly spaced times (for tasks with moving obstacles); a 3-D task
    has one row per time with its three projections (x-y, x-z, y-z), each labelled."""
    obs = Obstacles.from_task(spec.task)
    planes = frame_planes(spec)
    if len(planes) > 1:
        count = min(count, 4)
        fig = new_figure(3.6 * len(planes), 3.5 * count)
        for k, t in enumerate(frame_times(spec.task.horizon, count)):
            for p, plane in enumerate(planes):
                ax = fig.add_subplot(count, len(planes), k * len(planes) + p + 1)
                _frame_static(ax, spec, *plane)
                _frame_dynamic(ax, spec, tube, rollouts, float(t), obs, plane=plane)
        return fig
    cols = 3 if count > 4 else count
    rows = math.ceil(count / cols)
    fig = new_figure(3.6 * cols, 3.5 * rows)
    for k, t in enumerate(frame_times(spec.task.horizon, count)):
        ax = fig.add_subplot(rows, cols, k + 1)
        _frame_static(ax, spec)
        _frame_dynamic(ax, spec, tube, rollouts, float(t), obs)
        if k % cols:
            ax.set_ylabel("")
        if k < count - cols:
            ax.set_xlabel("")
    return fig


class _FrameParts:
    """One robot's moving parts of an animation frame in one plane, made at the first frame
    and moved to each next time (:func:`_frame_dynamic` draws the same, each frame anew):
    making a frame's dozen artists again was about half of drawing it. A mission's visit
    regions, shown only while their window is open, are still made per frame."""

    def __init__(self, ax: Any, spec: Spec, tube: Any, rollouts: Any, obs: Obstacles,
                 plane: tuple[int, int]) -> None:  # fmt: skip
        """Make the kept artists (drawn only through :meth:`at`: the animation's background
        is taken before them), in :func:`_frame_dynamic`'s styles."""
        from matplotlib.collections import LineCollection
        from matplotlib.lines import Line2D

        self.ax, self.spec, self.tube, self.rollouts, self.obs = ax, spec, tube, rollouts, obs
        self.plane = plane
        i, j = plane
        n = len(ax.patches)
        _obstacles_at(ax, obs, 0.0, i, j, len(spec.task.obstacles))
        parts: dict[str, Any] = {"obstacles": list(ax.patches[n:])}
        if tube is not None:
            c, r = tube.evaluate(np.asarray([0.0]))
            _ball(ax, c[0], float(r[0]), i, j, fc="none", alpha=0.35, ec="none", lw=1.5,
                  zorder=4)  # fmt: skip
            parts["ball"] = ax.patches[-1]
            (parts["past"],) = ax.plot([], [], color="#444444", lw=0.7, ls="--", zorder=4)
        if rollouts is not None:
            parts["paths"] = ax.add_collection(
                LineCollection([], colors=TRAJ, linewidths=1.0, zorder=5, capstyle="projecting",
                               joinstyle="round"), autolim=False)  # fmt: skip
            parts["robots"] = ax.add_line(Line2D([], [], ls="none", marker="o", color=TRAJ,
                                                 ms=3.5, zorder=6))  # fmt: skip
        frame_title(ax, spec, 0.0, plane, blit=True)
        parts["title"] = ax.texts[-1]
        for v in parts.values():
            for artist in v if isinstance(v, list) else [v]:
                artist.set_gid(KEEP)
        self.parts = parts

    def at(self, t: float) -> list[Any]:
        """The frame's artists at time t (the kept ones moved there), in the order
        :func:`_frame_dynamic` returns them (patches, lines, texts, collections)."""
        import matplotlib

        ax, spec, parts = self.ax, self.spec, self.parts
        i, j = self.plane
        before = set(ax.patches) | set(ax.lines) | set(ax.texts) | set(ax.collections)
        visits_in_plane(ax, spec, i, j, t)
        new = [a for a in (*ax.patches, *ax.lines, *ax.texts, *ax.collections) if a not in before]
        pos = self.obs.position(np.asarray([t]))[0]
        obs = self.obs
        for k, patch in enumerate(parts["obstacles"]):
            if obs.is_box[k]:
                patch.set_xy((pos[k][i] - obs.half[k][i], pos[k][j] - obs.half[k][j]))
            else:
                patch.set_center((pos[k][i], pos[k][j]))
        kinds = [set(ax.patches), set(ax.lines), set(ax.texts)]
        patches = [*parts["obstacles"], *(a for a in new if a in kinds[0])]
        lines = [a for a in new if a in kinds[1]]
        if self.tube is not None:
            col = matplotlib.colormaps[CMAP](t / spec.task.horizon)
            c, r = self.tube.evaluate(np.asarray([t]))
            ball = parts["ball"]
            ball.set_center((c[0][i], c[0][j]))
            ball.set_radius(float(r[0]))
            ball.set_facecolor(col)
            ball.set_edgecolor(col)
            past = np.linspace(0.0, t, max(2, int(200 * t / spec.task.horizon)))
            cp, _ = self.tube.evaluate(past)
            parts["past"].set_data(cp[:, i], cp[:, j])
            patches.append(ball)
            lines.append(parts["past"])
        colls = [a for a in new if not any(a in kind for kind in kinds)]
        if self.rollouts is not None:
            paths = _paths_upto(self.rollouts, t, i, j)
            parts["paths"].set_visible(bool(paths))
            parts["robots"].set_visible(bool(paths))
            if paths:
                parts["paths"].set_segments(paths)
                ends = np.asarray([p[-1] for p in paths])
                parts["robots"].set_data(ends[:, 0], ends[:, 1])
            lines.append(parts["robots"])
            colls.append(parts["paths"])
        label = _plane_label(spec, *self.plane)
        parts["title"].set_text(f"t = {t:.2f} s" + (f", {label}" if label else ""))
        texts = [a for a in new if a in kinds[2]]
        return [*patches, *lines, parts["title"], *texts, *colls]


def _moved_parts(spec: Spec, tube: Any, rollouts: Any) -> Callable[..., list[Any]]:
    """``moving(ax, plane, t)`` of :mod:`.blit`: each plane's :class:`_FrameParts`, made at
    its first time and moved to each next one."""
    obs = Obstacles.from_task(spec.task)
    parts: dict[tuple[int, int], _FrameParts] = {}

    def moving(ax: Any, plane: tuple[int, int], t: float) -> list[Any]:
        if plane not in parts:
            parts[plane] = _FrameParts(ax, spec, tube, rollouts, obs, plane)
        return parts[plane].at(t)

    return moving


def frames_png(spec: Spec, tube: Any, rollouts: Any = None, count: int = 6) -> bytes:
    """:func:`frames` as the report draws it, PNG bytes (:func:`.strip.frame_strip`): the
    same frames at the same times, each panel's axes drawn once and the moving parts of each
    time blitted over them; every panel has its ticks and axis labels."""
    from .strip import frame_strip

    shown = frame_planes(spec)
    count = min(count, 4) if len(shown) > 1 else count
    times = frame_times(spec.task.horizon, count)
    static = lambda ax, plane: _frame_static(ax, spec, *plane)  # noqa: E731
    return frame_strip(shown, static, _moved_parts(spec, tube, rollouts), times, (3.6, 3.5))


def animation_gif(
    spec: Spec, tube: Any, rollouts: Any = None, count: int = 40, size: float = 5.5
) -> bytes:
    """An animated GIF (``count`` frames over [0, t_c], 10 frames per second) of the top view
    (``size`` inches at 100 dpi: 550 px); a 3-D task's shows its three projections side by
    side, each labelled. Each plane's moving parts are made once, then moved
    (:class:`_FrameParts`)."""
    static = lambda ax, plane: _frame_static(ax, spec, *plane)  # noqa: E731
    return planes_gif(spec, static, _moved_parts(spec, tube, rollouts), count, size)


def planes_gif(
    spec: Spec,
    static: Callable[[Any, tuple[int, int]], None],
    moving: Callable[[Any, tuple[int, int], float], list[Any]],
    count: int = 40,
    size: float = 5.5,
) -> bytes:
    """The animation machinery (one robot's :func:`animation_gif`, the agents' of
    :mod:`.agents`): one panel per plane of :func:`frame_planes` (a 3-D task: three side by
    side), ``static(ax, plane)`` drawn once, then at each of ``count`` times over [0, t_c]
    ``moving(ax, plane, t)`` blitted over it (:func:`.blit.blit_frames`); 10 frames per
    second, ``size`` inches at 100 dpi (550 px; a 3-D task's 2.2 times as wide), 64 colours."""
    shown = frame_planes(spec)
    wide = len(shown) > 1
    figsize = (size * (2.2 if wide else 1.0), size * (0.8 if wide else 1.0))
    times = np.linspace(0.0, spec.task.horizon, count)
    return gif_bytes(blit_frames(shown, static, moving, times, figsize), keep=KEPT_COLOURS)
