"""Report figures (matplotlib, Agg, no pyplot): pure functions from spec, tube, rollouts to PNG.

Every builder returns a :class:`matplotlib.figure.Figure` made without pyplot, so importing this
package or building a figure never touches a user's interactive backend; :func:`png` renders one
to bytes with the Agg canvas. Inputs are plain data:

* ``spec``: a :class:`~pinstt_cli.spec.Spec`; ``tube``: a :class:`~pinstt_cli.tube.Tube`
  (anything with ``evaluate(t) -> (T, n), (T,)``);
* ``rollouts``: a :class:`~pinstt_cli.outputs.report.RolloutData` (times ``t`` (T,), outputs
  ``y`` (K, T, n), inputs ``u`` (K, T, m), ``e1`` (K, T), ``last`` (K,) the last valid sample);
* ``certificate``: the certificate as JSON data (``Certificate.to_dict()``).

Colours: the tube and the frames are coloured by time with ``viridis`` (dark = t = 0, yellow =
t_c); obstacles are red, the start set blue, the target set green, trajectories orange-red.

``style.py`` holds what they share; ``top_view.py`` the plane at a time (frames, animation),
``overview.py`` space and time at once, ``series.py`` the curves over time, ``fleet.py`` a
fleet's figures (its GIF made by top_view's machinery).
"""

from .feasibility import feasibility
from .fleet import fleet_animation_gif, fleet_frames, fleet_top_view, separation_plot
from .overview import overview
from .series import clearance, controls, e1_curves, loss_curve, margin_curves, tube_vs_time
from .style import (
    CMAP,
    DENSE,
    DPI,
    OBSTACLE,
    START,
    TARGET,
    TRAJ,
    dense_times,
    is_dynamic,
    new_figure,
    png,
)
from .top_view import animation_gif, frame_times, frames, top_view

__all__ = [
    "CMAP",
    "DENSE",
    "DPI",
    "OBSTACLE",
    "START",
    "TARGET",
    "TRAJ",
    "animation_gif",
    "clearance",
    "controls",
    "dense_times",
    "e1_curves",
    "feasibility",
    "fleet_animation_gif",
    "fleet_frames",
    "fleet_top_view",
    "frame_times",
    "frames",
    "is_dynamic",
    "loss_curve",
    "margin_curves",
    "new_figure",
    "overview",
    "png",
    "separation_plot",
    "top_view",
    "tube_vs_time",
]
