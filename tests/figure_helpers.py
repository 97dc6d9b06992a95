"""A stand-in for the figures' PNG rendering, for tests that check which figures a report has,
which it reuses and which it draws again, not their pixels.

A report's figures are each built (matplotlib artists from the spec, tube, certificate and
rollouts) and then rendered by ``pinstt_cli.outputs.figures.png`` (Agg: layout, ticks, text,
rasterizing, PNG encoding): four fifths of a figure's CPU is the rendering. Every figure a
report draws is also rendered for real elsewhere in the suite, with at least the artists a
test here builds (tests/test_report.py's full report and its 1-D and 3-D overviews,
tests/test_pipeline.py's first run, tests/test_fleet_outputs.py's fleet run,
tests/test_map_outputs.py's map run, the overview of tests/test_visit_outputs.py's task with
visits); a test that only reads which figures there are can build them and skip the
rendering. :func:`stand_in_png` builds the same figures (so a figure that fails to build still
fails the test) and gives each the bytes of a digest of what it draws: the data of every
artist (lines, collections, patches, images, texts), so the same inputs give the same bytes
and a changed tube changes the bytes of the figures that show it.
"""

from __future__ import annotations

import hashlib
from typing import Any

import numpy as np
import pytest

SIGNATURE = b"\x89PNG\r\n\x1a\n"  # what a reader checks first; the rest is no PNG


def _update(h: Any, value: Any) -> None:
    if value is None:
        return
    if isinstance(value, str):
        h.update(value.encode())
        return
    arr = np.ma.filled(np.ma.asarray(value, dtype=float), np.nan)
    h.update(str(arr.shape).encode() + arr.tobytes())


def _artists(artist: Any) -> Any:
    """``artist`` and every artist under it, in order, but no axis' ticks (matplotlib makes
    those when asked for them: most of a figure's drawing time, and no data of the figure)."""
    from matplotlib.axis import Axis

    yield artist
    for child in artist.get_children():
        if not isinstance(child, Axis):
            yield from _artists(child)


def figure_digest(fig: Any) -> bytes:
    """SIGNATURE + the sha256 of every artist's type and data, in the figure's own order."""
    h = hashlib.sha256()
    for a in _artists(fig):
        h.update(type(a).__name__.encode())
        for getter in ("get_xydata", "get_offsets", "get_verts", "get_text", "get_array"):
            f = getattr(a, getter, None)
            if f is None:
                continue
            try:
                _update(h, f())
            except (TypeError, ValueError, AttributeError):  # not data of this artist kind
                continue
        for path in getattr(a, "get_paths", lambda: [])() or []:
            _update(h, path.vertices)
        for private in ("_verts3d", "_vec", "_segments3d", "_offsets3d"):  # 3-D artists' data
            data = getattr(a, private, None)
            if data is not None:
                try:
                    _update(h, np.asarray(data, dtype=float))
                except (TypeError, ValueError):
                    _update(h, repr(data))
    return SIGNATURE + h.digest()


def stand_in_png(monkeypatch: pytest.MonkeyPatch, calls: list[int] | None = None) -> None:
    """Every report figure of this test gets :func:`figure_digest` instead of its rendered PNG
    (PNG bytes given as they are, as ``png`` does: the frames' strip); each call appends 1 to
    ``calls`` when given. Counting needs every figure drawn in this process: a forked figure
    worker's calls would append to its own copy of ``calls``, so the report's figures are then
    drawn on one process (pipeline.artifacts.figure_workers gives 2 when a core is free, as on
    an idle machine, and these counts came out short)."""
    from pinstt_cli.outputs import figures as F
    from pinstt_cli.pipeline import artifacts, stages

    def png(fig: Any, *_a: Any, **_kw: Any) -> bytes:
        if calls is not None:
            calls.append(1)
        return fig if isinstance(fig, bytes) else figure_digest(fig)

    monkeypatch.setattr(F, "png", png)
    if calls is not None:
        for module in (artifacts, stages):
            monkeypatch.setattr(module, "figure_workers", lambda: 1)
