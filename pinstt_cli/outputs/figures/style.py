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
LAYOUT = "constrained"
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
        }
    )
    return matplotlib


def new_figure(width: float, height: float) -> Any:
    setup_matplotlib()
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=DPI, layout=LAYOUT)
    FigureCanvasAgg(fig)
    return fig


def png(fig: Any, dpi: int = DPI) -> bytes:
    """The figure as PNG bytes (Agg)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, metadata={"Software": None})
    return buf.getvalue()


def dense_times(horizon: float, count: int = DENSE) -> np.ndarray:
    return np.linspace(0.0, horizon, count)


def is_dynamic(spec: Spec) -> bool:
    return any(ob.motion is not None for ob in spec.task.obstacles)


def stride(count: int, most: int = 1500) -> int:
    return max(1, math.ceil(count / most))
