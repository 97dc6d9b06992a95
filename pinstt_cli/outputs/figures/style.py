"""What every report figure shares: off-screen matplotlib (Agg, no pyplot), the colours (each
agent's too), a new figure, its PNG bytes, and the sampling of [0, t_c]."""

from __future__ import annotations

import io
import math
from typing import Any

import numpy as np

from ...spec import Spec

CMAP = "viridis"
OBSTACLE = "#c0392b"
MAP = (0.32, 0.32, 0.34, 1.0)  # a map's occupied cells (RGBA)
START = "#2e86de"
TARGET = "#27ae60"
TRAJ = "#e8590c"
DPI = 100
# Margins in inches, the same on every figure (fixed: no layout engine). Constrained layout
# measured every tick label of every axes before each save, as much work as drawing the figure
# again (benchmarks/report.py); these fit the labels pinstt draws (9 pt ticks and labels).
MARGINS = {"left": 0.72, "right": 0.18, "bottom": 0.52, "top": 0.36, "wspace": 0.78,
           "hspace": 0.72}  # fmt: skip
SUPTITLE = 0.28  # more room at the top for a figure's suptitle
PNG_COMPRESS = 1  # zlib level of the PNGs: level 6 (Pillow's default) took 3x the time
DENSE = 1001  # samples of the tube over [0, t_c] for curves
# each agent of a fleet in its own colour: matplotlib's tab10, the log's scene's too
# (outputs.foxglove_scene.AGENT_RGB)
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


def agent_colour(a: int) -> str:
    """Agent ``a``'s colour (of :data:`AGENT_COLOURS`, cycling)."""
    return AGENT_COLOURS[a % len(AGENT_COLOURS)]


def setup_matplotlib() -> Any:
    """Import matplotlib for off-screen rendering (Agg); never selects a pyplot backend."""
    import matplotlib

    matplotlib.rcParams.update(
        {
            "font.size": 9,
            "axes.titlesize": 10,
            "axes.labelsize": 9,
            "legend.fontsize": 8,
            "axes.spines.top": False,
            "axes.spines.right": False,
            "figure.dpi": DPI,
            # a title at the top of its axes, not placed by measuring every y tick label
            # of the axes (matplotlib's automatic title position; our x ticks are never on
            # top, so only a 3-D view's title moves, a few pixels down)
            "axes.titley": 1.0,
        }
    )
    return matplotlib


def new_figure(width: float, height: float, **margins: float) -> Any:
    """A figure of ``width`` x ``height`` inches on an Agg canvas, its subplots placed by
    :data:`MARGINS` (inches; ``margins`` override some) when it is saved (:func:`png`)."""
    setup_matplotlib()
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=DPI)
    FigureCanvasAgg(fig)
    fig.pinstt_margins = {**MARGINS, **margins}
    return fig


_WARM: list[bool] = []  # [True] once warm_up has run in this process (or its parent)


def warm_up() -> None:
    """Import what drawing needs (matplotlib, Agg, the 3-D axes) and draw a tiny figure with
    text (the font loaded, matplotlib's caches filled): before forking workers
    (:mod:`..report.render`), so each does not do it again (0.4 s of CPU each). Once a
    process: ``pinstt report`` may warm up early, beside the certificate's proof."""
    if _WARM:
        return
    _WARM.append(True)
    import mpl_toolkits.mplot3d  # noqa: F401 - the overview's projection="3d"

    fig = new_figure(1.5, 1.2)
    fig.add_subplot(1, 1, 1).set_title("t = 0.00 s")
    png(fig)


def place(fig: Any) -> None:
    """Set the subplot parameters from the figure's margins in inches (its top-level grid of
    subplots; a suptitle gets room above it). Figures made elsewhere are left as they are."""
    m = getattr(fig, "pinstt_margins", None)
    if m is None:
        return
    rows, cols = 1, 1
    for ax in fig.axes:
        spec = ax.get_subplotspec() if hasattr(ax, "get_subplotspec") else None
        if spec is not None:
            rows, cols = spec.get_topmost_subplotspec().get_gridspec().get_geometry()
            break
    w, h = fig.get_size_inches()
    top = m["top"] + (SUPTITLE if fig._suptitle is not None else 0.0)
    aw = max((w - m["left"] - m["right"] - (cols - 1) * m["wspace"]) / cols, 0.1)
    ah = max((h - m["bottom"] - top - (rows - 1) * m["hspace"]) / rows, 0.1)
    fig.subplots_adjust(
        left=m["left"] / w, right=1 - m["right"] / w, bottom=m["bottom"] / h, top=1 - top / h,
        wspace=m["wspace"] / aw, hspace=m["hspace"] / ah,
    )  # fmt: skip


def ticks_in_view(fig: Any) -> None:
    """Fix each 2-D linear axis' major ticks to those its automatic locator puts inside the
    view: the same ticks are drawn, but matplotlib no longer makes (and positions, labels)
    the one or two beyond each end that its locator returns and it then leaves undrawn (a
    tick is five artists; the same pixels, benchmarks/report.py). Log axes, 3-D axes and
    axes with ticks chosen elsewhere keep theirs."""
    from matplotlib.ticker import AutoLocator, FixedLocator, MaxNLocator

    for ax in fig.axes:
        if getattr(ax, "name", "") != "rectilinear":
            continue
        fixed = ax.get_aspect() != "auto" and ax.get_adjustable() == "box"
        if fixed and ax.get_axes_locator() is None:
            ax.apply_aspect()  # its box shrunk first, as drawing does: the locator's count
        for axis in (ax.xaxis, ax.yaxis):
            loc = axis.get_major_locator()
            if axis.get_scale() != "linear" or type(loc) not in (AutoLocator, MaxNLocator):
                continue
            lo, hi = sorted(axis.get_view_interval())
            eps = 1e-10 * max(hi - lo, 1e-300)  # matplotlib keeps a tick within its rounding
            axis.set_major_locator(FixedLocator([v for v in loc() if lo - eps <= v <= hi + eps]))


def png(fig: Any, dpi: int = DPI) -> bytes:
    """The figure as PNG bytes (Agg; placed by :func:`place`, its ticks those in view
    (:func:`ticks_in_view`), a plain axis' drawn by one tick moved along it
    (:mod:`.tick_rows`), a fast zlib level); PNG bytes already drawn (the frames' strip) as
    they are. Drawn on the figure's canvas, not through ``savefig``: a matplotlibrc's
    ``savefig.*`` settings (a facecolor, a tight bounding box) do not apply, so a report's
    figures are laid out as pinstt places them whatever the user's matplotlib settings;
    ``figure.*`` ones do (a transparent figure is written as RGBA)."""
    if isinstance(fig, bytes):
        return fig
    from . import tick_rows

    place(fig)
    ticks_in_view(fig)
    tick_rows.rows_of_ticks(fig)  # each plain axis' ticks: one tick moved along it
    was = fig.dpi
    if was != dpi:  # as savefig(dpi=...) does, for the drawing only
        fig.set_dpi(dpi)
    try:
        fig.canvas.draw()
        return png_bytes(np.asarray(fig.canvas.buffer_rgba()), dpi)
    finally:
        if was != dpi:
            fig.set_dpi(was)


def png_bytes(rgba: np.ndarray, dpi: float = DPI) -> bytes:
    """PNG bytes of the RGBA pixels ``rgba`` (H, W, 4) uint8 at ``dpi`` (a fast zlib level, no
    metadata beyond the resolution, as matplotlib's savefig writes with ``Software`` removed).
    Opaque pixels (every figure: a white figure patch) are written as RGB: the same pixels, a
    quarter less to filter and compress (30 % less time, 11 % smaller files for the demo's
    figures); any transparency is kept as RGBA."""
    from PIL import Image

    opaque = bool((rgba[..., 3] == 255).all())
    img = Image.fromarray(np.ascontiguousarray(rgba[..., :3]) if opaque else rgba,
                          "RGB" if opaque else "RGBA")  # fmt: skip
    buf = io.BytesIO()
    img.save(buf, format="PNG", compress_level=PNG_COMPRESS, dpi=(dpi, dpi))
    return buf.getvalue()


# a power's digits and minus sign as superscripts (DejaVu Sans, matplotlib's font, has them)
_SUPERSCRIPT = str.maketrans("-0123456789", "\u207b\u2070\u00b9\u00b2\u00b3\u2074\u2075\u2076"
                             "\u2077\u2078\u2079")  # fmt: skip


def plain_log_labels(axis: Any) -> None:
    """A log ``axis``' tick labels (major and minor) as plain text, ``10²``, ``2×10⁻¹``, in
    place of the mathtext matplotlib writes for them (``$\\mathdefault{10^{2}}$``): the same
    characters in the same font, without parsing TeX (the parser was more than half of the
    loss figure's drawing, its first use in a process another 0.05 s). A label of another
    form is left as matplotlib writes it, and so is every label when matplotlib draws its text
    with TeX (``text.usetex``). The superscript digits are the font's own glyphs, a little
    smaller than mathtext's raised digits (6 against 8 pixels at 9 pt)."""
    import matplotlib
    from matplotlib.ticker import Formatter

    class Plain(Formatter):
        """matplotlib's formatter of the axis (which ticks it labels, how), its labels as
        :func:`plain_power` writes them."""

        def __init__(self, inner: Any) -> None:
            self.inner = inner

        def __call__(self, x: float, pos: Any = None) -> str:
            label = self.inner(x, pos)
            # TeX (text.usetex, a user's matplotlibrc) has no superscript characters set up:
            # its labels stay matplotlib's
            return label if matplotlib.rcParams["text.usetex"] else plain_power(label)

        def set_locs(self, locs: Any) -> None:
            self.inner.set_locs(locs)

        def set_axis(self, axis: Any) -> None:
            super().set_axis(axis)
            self.inner.set_axis(axis)

    axis.set_major_formatter(Plain(axis.get_major_formatter()))
    axis.set_minor_formatter(Plain(axis.get_minor_formatter()))


def plain_power(label: str) -> str:
    """``$\\mathdefault{M\\times10^{E}}$`` (M optional) as ``M×10ᴱ`` in superscript digits;
    any other label as it is."""
    import re

    m = re.fullmatch(r"\$\\mathdefault\{(?:(\d+(?:\.\d+)?)\\times)?10\^\{(-?\d+)\}\}\$", label)
    if m is None:
        return label
    mant, exp = m.groups()
    return (f"{mant}\u00d7" if mant else "") + "10" + exp.translate(_SUPERSCRIPT)


def dense_times(horizon: float, count: int = DENSE) -> np.ndarray:
    return np.linspace(0.0, horizon, count)


def is_dynamic(spec: Spec) -> bool:
    return any(ob.motion is not None for ob in spec.task.obstacles)


def stride(count: int, most: int = 1500) -> int:
    return max(1, math.ceil(count / most))
