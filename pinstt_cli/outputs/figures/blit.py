"""Pictures of one scene at several times, drawn by blitting: what does not move is drawn once,
then at each time only the moving parts are drawn over a copy of it. The animation
(:func:`.top_view.planes_gif`) and the frames' strip (:func:`.strip.frame_strip`) are made so:
axes, ticks, labels, the workspace, the map, the start and the target cost one drawing, not one
per frame. A frame's title, which changes each time, is stamped on the frame's pixels with
Pillow (:func:`stamped`): matplotlib's text layout and glyph rendering of each new string were
40 % of an animation's drawing."""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ...spec import Spec
from .style import DPI, setup_matplotlib, ticks_in_view

KEEP = "pinstt:keep"  # gid of a moving artist kept for the next time (moved, not remade)
_STAMPED = "pinstt_stamped"  # attribute of a text stamped with Pillow (:func:`stamped`)
_H_ANCHOR = {"left": "l", "center": "m", "right": "r"}
_V_ANCHOR = {"bottom": "d", "baseline": "s", "top": "a", "center": "m", "center_baseline": "m"}


def stamped(text: Any) -> Any:
    """Mark a moving Text artist (outside what moves, like a frame's title) to be drawn on each
    frame by Pillow (:func:`_stamp`) instead of by matplotlib: in its font (the file matplotlib
    finds for it), size, colour and alignment, antialiased. A text Pillow cannot draw as
    matplotlib would (rotated, several lines, mathtext or TeX, a font file Pillow cannot open)
    is drawn by matplotlib as before. Returns it."""
    setattr(text, _STAMPED, True)
    return text


@functools.cache
def _font(path: str, px: float) -> Any:
    """Pillow's font of the file ``path`` at ``px`` pixels; None when Pillow cannot open it."""
    from PIL import ImageFont

    try:
        return ImageFont.truetype(path, size=px, layout_engine=ImageFont.Layout.BASIC)
    except (OSError, ValueError):
        return None


def _stamp_font(text: Any, dpi: float) -> Any:
    """The Pillow font to stamp ``text`` with (:func:`stamped`), or None: draw it with
    matplotlib (not marked, rotated, several lines, mathtext or TeX, an alignment or a font
    Pillow does not have)."""
    from matplotlib import cbook, font_manager

    s = text.get_text()
    if (
        not getattr(text, _STAMPED, False)
        or text.get_rotation() % 360 != 0
        or "\n" in s
        or text.get_usetex()
        or cbook.is_math_text(s)
        or text.get_horizontalalignment() not in _H_ANCHOR
        or text.get_verticalalignment() not in _V_ANCHOR
    ):
        return None
    return _font(font_manager.findfont(text.get_fontproperties()), text.get_fontsize() * dpi / 72)


def _stamp(frame: np.ndarray, text: Any, font: Any) -> None:
    """Draw the Text artist ``text`` on ``frame`` (H, W, 4) uint8 in place with Pillow's
    ``font`` (:func:`_stamp_font`), where matplotlib would: at its position, with its
    horizontal and vertical alignment."""
    from matplotlib import colors
    from PIL import Image, ImageDraw

    s = text.get_text()
    if not s or not text.get_visible():
        return
    anchor = _H_ANCHOR[text.get_horizontalalignment()] + _V_ANCHOR[text.get_verticalalignment()]
    x, y = text.get_transform().transform(text.get_unitless_position())
    y = frame.shape[0] - y  # rows count from the top
    left, top, right, bottom = font.getbbox(s, anchor=anchor)
    x0, y0 = max(0, math.floor(x + left) - 1), max(0, math.floor(y + top) - 1)
    x1 = min(frame.shape[1], math.ceil(x + right) + 1)
    y1 = min(frame.shape[0], math.ceil(y + bottom) + 1)
    if x1 <= x0 or y1 <= y0:
        return
    rgba = tuple(round(255 * v) for v in colors.to_rgba(text.get_color(), text.get_alpha()))
    im = Image.fromarray(frame[y0:y1, x0:x1], "RGBA")
    ImageDraw.Draw(im).text((x - x0, y - y0), s, font=font, fill=rgba, anchor=anchor)
    frame[y0:y1, x0:x1] = np.asarray(im)


def planes(spec: Spec) -> list[tuple[int, int]]:
    """The planes a frame shows: x-y; for a 3-D task also x-z and y-z (a sphere seen only from
    above seems to be crossed by a path that passes over or under it)."""
    return [(0, 1), (0, 2), (1, 2)] if spec.dim == 3 else [(0, 1)]


def blit_frames(
    shown: Sequence[tuple[int, int]],
    static: Callable[[Any, tuple[int, int]], None],
    moving: Callable[[Any, tuple[int, int], float], list[Any]],
    times: Sequence[float],
    figsize: tuple[float, float],
) -> np.ndarray:
    """(F, H, W, 4) uint8: a figure of ``figsize`` inches (100 dpi) with one panel per plane
    of ``shown`` side by side, ``static(ax, plane)`` drawn once, then at each of ``times``
    ``moving(ax, plane, t)`` (the artists it added or moved, the title included) drawn over
    it in z-order; each artist is then removed, except those whose gid is :data:`KEEP` (moved
    by the next call). Each frame is the canvas's RGBA buffer as it is, with the texts marked
    :func:`stamped` drawn on it last."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from . import tick_rows  # matplotlib's Artist at import: imported only to draw

    setup_matplotlib()
    fig = Figure(figsize=figsize, dpi=DPI)
    FigureCanvasAgg(fig)
    axes = [fig.add_subplot(1, len(shown), p + 1) for p in range(len(shown))]
    fig.subplots_adjust(left=0.14 / len(shown), right=0.98, bottom=0.12, top=0.9, wspace=0.3)
    for ax, plane in zip(axes, shown, strict=True):
        static(ax, plane)
    canvas = fig.canvas
    ticks_in_view(fig)  # the panels' ticks drawn as a figure's are (style.png)
    tick_rows.rows_of_ticks(fig)
    canvas.draw()  # axes, ticks, workspace, S and T once; then blit the moving parts
    background = canvas.copy_from_bbox(fig.bbox)
    renderer = canvas.get_renderer()  # the one draw_artist asks for each artist (same size)
    frames = None
    for f, t in enumerate(times):
        canvas.restore_region(background)
        added, stamps = [], []
        for ax, plane in zip(axes, shown, strict=True):
            mine = moving(ax, plane, float(t))
            for artist in sorted(mine, key=lambda a: a.get_zorder()):
                font = _stamp_font(artist, fig.dpi) if hasattr(artist, _STAMPED) else None
                if font is not None:
                    stamps.append((artist, font))
                else:
                    artist.draw(renderer)  # ax.draw_artist(artist), its renderer kept
            added += mine
        rgba = np.asarray(canvas.buffer_rgba())
        if frames is None:
            frames = np.empty((len(times), *rgba.shape), np.uint8)
        frames[f] = rgba
        for text, font in stamps:
            _stamp(frames[f], text, font)
        for artist in added:
            if artist.get_gid() != KEEP:
                artist.remove()
    return frames
