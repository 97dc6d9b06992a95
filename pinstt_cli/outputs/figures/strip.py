"""The frames at a few times as one PNG, drawn as the animation is (:mod:`.blit`): the panel
without its moving parts (axes, ticks, labels, workspace, map, start, target) is drawn once,
each time's moving parts over a copy of it, and the panels are laid out in a grid. Drawing the
same axes once per time instead was most of the frames' figure (one robot's six frames: six
axes of ticks and labels; benchmarks/report.py)."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from .blit import blit_frames
from .style import png_bytes


def frame_strip(
    shown: Sequence[tuple[int, int]],
    static: Callable[[Any, tuple[int, int]], None],
    moving: Callable[[Any, tuple[int, int], float], list[Any]],
    times: Sequence[float],
    panel: tuple[float, float],
) -> bytes:
    """PNG bytes: one panel (``panel`` inches, 100 dpi) per time of ``times`` when ``shown``
    is one plane, three to a row (two or four times: side by side); several planes: a row per
    time with its planes side by side. Every panel carries its axes' ticks and labels and its
    title ``t = ... s`` (a 3-D task's with the plane's label)."""
    wide = len(shown)
    tiles = blit_frames(shown, static, moving, times, (panel[0] * wide, panel[1]))
    count, h, w, _ = tiles.shape
    cols = 1 if wide > 1 else (3 if count > 4 else count)
    rows = math.ceil(count / cols)
    sheet = np.full((rows * h, cols * w, 4), 255, np.uint8)
    for k in range(count):
        r, c = divmod(k, cols)
        sheet[r * h : (r + 1) * h, c * w : (c + 1) * w] = tiles[k]
    return png_bytes(sheet)
