"""A 2-D axis' major ticks drawn by one of matplotlib's own ticks moved along the axis.

matplotlib makes one :class:`~matplotlib.axis.Tick` per tick location, five artists each
(two tick marks, a grid line, two labels), and sets each one's properties one by one; a tick
costs more to make than to draw, and the ticks were a quarter of a report's drawing
(docs/report.md). :func:`rows_of_ticks`, called just before a figure is saved with its ticks
fixed to those in view (``style.ticks_in_view``), hands each plain axis' major ticks to a
:class:`TickRow`: the axis' first tick (made by matplotlib with the axis' tick parameters) is
moved to each location, given its label and drawn there, as matplotlib would draw every tick;
the axis then draws none itself, and its label is placed where matplotlib would put it (off
the tick labels' extents and the spine, by its ``labelpad``). The same pixels
(tests/test_figure_ticks.py). An axis with anything else (a log scale, minor ticks, an
offset or a multiplier, labels aligned across axes, the label on the other side, axes placed
by a locator or of a fixed aspect that adjusts their limits, which move when drawn) keeps
matplotlib's ticks. An axes of a fixed aspect in a shrunk box (the top views) is placed first,
as drawing places it again, and then has its rows; the animations' and the strip's panels
(:mod:`.blit`) too, drawn once under their moving parts.
"""

from __future__ import annotations

import functools
from typing import Any

_MOVED = "pinstt_tick_row"  # attribute of an axis whose ticks a TickRow draws


def _artist_base() -> type:
    from matplotlib.artist import Artist

    return Artist


def rows_of_ticks(fig: Any) -> None:
    """Each plain 2-D axis' major ticks of ``fig`` drawn by a :class:`TickRow` (see the module);
    others as they are. Call after the figure is placed and its ticks fixed, before drawing.
    With a matplotlib that lacks what a row reads of its internals, nothing is changed."""
    from matplotlib.ticker import FixedLocator, NullLocator

    if not supported():
        return
    renderer = None
    for ax in fig.axes:
        if (
            getattr(ax, "name", "") != "rectilinear"
            or not ax.axison
            or ax.get_axes_locator() is not None  # placed again when drawn: its labels move
            or (ax.get_aspect() != "auto" and ax.get_adjustable() != "box")
        ):
            continue
        if ax.get_aspect() != "auto":  # a fixed aspect in a shrunk box: the box placed now,
            ax.apply_aspect()  # as drawing places it again (the same box: its labels stay)
        for axis, side in ((ax.xaxis, "bottom"), (ax.yaxis, "left")):
            if getattr(axis, _MOVED, False) or not _plain(axis, side, FixedLocator, NullLocator):
                continue
            locs = list(axis.get_major_locator()())
            labels = axis.major.formatter.format_ticks(locs)
            if axis.major.formatter.get_offset():  # an offset or a multiplier: matplotlib's
                continue
            if renderer is None:
                renderer = fig.canvas.get_renderer()
            row = TickRow(axis, locs, labels)
            _place_label(axis, side, row.label_extents(renderer), row)
            axis.set_major_locator(NullLocator())
            ax.add_artist(row)
            setattr(axis, _MOVED, True)


@functools.cache
def supported() -> bool:
    """Whether this matplotlib has the internals a :class:`TickRow` reads (written against
    matplotlib 3.11: ``Axis._tick_group_visible``, ``Spine._adjust_location``,
    ``transforms._interval_contains_close``, ``get_figure(root=)``). Another matplotlib keeps
    its own ticks: the same pixels, at matplotlib's cost, rather than an AttributeError."""
    import inspect

    from matplotlib import axis, spines, transforms

    return (
        hasattr(axis.Axis, "_tick_group_visible")
        and hasattr(spines.Spine, "_adjust_location")
        and hasattr(transforms, "_interval_contains_close")
        and "root" in inspect.signature(axis.Axis.get_figure).parameters
    )


def _plain(axis: Any, side: str, fixed: type, null: type) -> bool:
    """An axis whose major ticks a TickRow draws as matplotlib would."""
    name = "x" if side == "bottom" else "y"
    fig = axis.get_figure(root=False)
    return (
        axis.get_visible()
        and axis.get_scale() == "linear"
        and type(axis.get_major_locator()) is fixed
        and type(axis.get_minor_locator()) is null
        and axis.get_label_position() == side
        and not _aligned(fig, name, axis.axes)
        and len(axis.get_major_locator()()) > 0
    )


def _aligned(fig: Any, name: str, ax: Any) -> bool:
    """Whether ``ax``'s ``name`` axis label is aligned with other axes' (``align_xlabels``)."""
    groups = getattr(fig, "_align_label_groups", {})
    grouper = groups.get(name)
    if grouper is None:
        return False
    return len(list(grouper.get_siblings(ax))) > 1


def _place_label(axis: Any, side: str, extents: list[Any], row: TickRow) -> None:
    """Put the axis label where matplotlib's automatic position would: ``labelpad`` points
    beyond the union of the tick labels' extents and the spine's (with its tick marks)."""
    from matplotlib import transforms

    ax = axis.axes
    dpi = axis.get_figure(root=True).dpi
    spine = ax.spines.get(side)
    box = transforms.Bbox.union(
        [*extents, ax.get_window_extent() if spine is None else _spine_extent(spine, row, dpi)]
    )
    x, y = axis.label.get_position()
    pad = axis.labelpad * dpi / 72
    if side == "bottom":
        tr = transforms.blended_transform_factory(ax.transAxes, transforms.IdentityTransform())
        axis.set_label_coords(x, box.y0 - pad, transform=tr)  # x: axes coordinates
    else:
        tr = transforms.blended_transform_factory(transforms.IdentityTransform(), ax.transAxes)
        axis.set_label_coords(box.x0 - pad, y, transform=tr)  # y: axes coordinates


def _spine_extent(spine: Any, row: TickRow, dpi: float) -> Any:
    """The extent of a bottom or left ``spine`` with its axis' major tick marks, as
    matplotlib's ``Spine.get_window_extent`` gives it, but from the row's one tick: asked of
    the spine, matplotlib makes the axis a tick per location first (``_update_ticks``), the
    cost the row avoids (3 % of the demo's report; the same box, tests/test_figure_ticks.py)."""
    from matplotlib import transforms
    from matplotlib.patches import Patch

    spine._adjust_location()
    bb = Patch.get_window_extent(spine)  # the spine's own line (Spine's base class)
    axis = spine.axis
    if axis is None or not axis.get_visible() or not axis._tick_group_visible(axis._major_tick_kw):
        return bb
    shown = axis.get_transform().transform(sorted(axis.get_view_interval()))
    if not any(
        transforms._interval_contains_close(shown, axis.get_transform().transform(loc))
        for loc in row._locs
    ):
        return bb  # no tick drawn: none pads the spine
    tick = row._tick
    if not tick.tick1line.get_visible():
        return bb
    padout, padin = {"out": (1.0, 0.0), "in": (0.0, 1.0)}.get(tick._tickdir, (0.5, 0.5))
    padout, padin = padout * tick._size / 72 * dpi, padin * tick._size / 72 * dpi
    ticked = bb.frozen()
    if spine.spine_type == "left":
        ticked.x0, ticked.x1 = ticked.x0 - padout, ticked.x1 + padin
    elif spine.spine_type == "bottom":
        ticked.y0, ticked.y1 = ticked.y0 - padout, ticked.y1 + padin
    return transforms.Bbox.union([bb, ticked])


class TickRow(_artist_base()):  # type: ignore[misc]
    """The major ticks of ``axis`` at ``locs`` labelled ``labels``, drawn by the axis' first
    tick moved to each location in turn (see the module)."""

    def __init__(self, axis: Any, locs: list[float], labels: list[str]) -> None:
        super().__init__()
        self._tick = axis.get_major_ticks(1)[0]
        self._locs = list(locs)
        self._labels = list(labels)
        self.set_zorder(axis.get_zorder())
        self.set_figure(axis.get_figure(root=False))

    def _at(self, k: int) -> Any:
        tick = self._tick
        tick.update_position(self._locs[k])
        tick.label1.set_text(self._labels[k])
        tick.label2.set_text(self._labels[k])
        return tick

    def label_extents(self, renderer: Any) -> list[Any]:
        """The window extent of each visible label (for the axis label's place)."""
        out = []
        for k in range(len(self._locs)):
            label = self._at(k).label1
            if label.get_visible() and label.get_in_layout():
                out.append(label.get_window_extent(renderer))
        return out

    def draw(self, renderer: Any) -> None:
        if not self.get_visible():
            return
        for k in range(len(self._locs)):
            self._at(k).draw(renderer)
        self.stale = False
