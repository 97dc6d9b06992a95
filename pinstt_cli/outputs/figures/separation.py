"""The pairs of a task's agents over time (a fleet's, ``task.agents``; one robot has none): the
tubes' least pair margin and the robots' least pairwise distance beside the separation.

Inputs: the spec, the tube (a :class:`~pinstt_cli.tube.FleetTube`, or None) and the rollouts (a
:class:`~pinstt_cli.sim.rollout_metrics.FleetRollouts`, or None). Pure: data in, Figure out.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ...spec import Spec
from .style import dense_times, new_figure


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
