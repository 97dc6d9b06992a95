"""Where a visit's anchor holds: a point of its eroded region clear of the lasting obstacles.

The base curve holds still at each visit's anchor (learn/visits.py). Its point is the centre
of the region eroded by r_d + margin (projected into it), which is the best place when
nothing is near. When that centre lies within r_d + margin of a *lasting* obstacle (static,
no ``until``: a pillar in the middle of the region, a grown obstacle over half of it), no tube
can hold there, the legs into it find no way, and training bends the curve out of the
obstacle for its whole budget (a held-out box visit with a pillar at its centre: 5 attempts,
2396 epochs, 32 s of CPU). :meth:`ClearPoints.point` then moves the anchor to the point of a
grid over the eroded region nearest the centre whose clearance is at least
r_d + CLEAR_MARGINS * margin, or, if none has it, to the clearest one (when it is clearer).
Regions whose centre is clear keep it: the same base curves as before for every such mission.
A heuristic for the base curve only: the visit is proved as always (proof/visits.py).
"""

from __future__ import annotations

import numpy as np

from ..geometry import Obstacles
from ..spec import Spec
from ..spec.visits import Region, until_index

GRID = 25  # points per axis over the eroded region's box (2-D; 3-D: GRID_3D)
GRID_3D = 13
CLEAR_MARGINS = 3.0  # the clearance asked of a moved anchor: r_d + this many margins


def lasting_indices(spec: Spec, obs: Obstacles) -> list[int]:
    """The obstacles of ``obs`` (``Obstacles.from_task``) that stay where they are for the
    whole horizon: static, without ``until`` (a map's boxes included)."""
    task = spec.task
    return [j for j in range(obs.count)
            if (j >= len(task.obstacles) or until_index(task, j) is None)
            and obs.omega[j] == 0 and not np.any(obs.velocity[j]) and not np.any(obs.amp[j])
            and j not in obs.wp_index]  # fmt: skip


class ClearPoints:
    """Anchor points clear of the lasting obstacles (module docstring), for one spec."""

    def __init__(self, spec: Spec, need: float, margin: float) -> None:
        self.need, self.ask = need, need + (CLEAR_MARGINS - 1.0) * margin
        self.obs = Obstacles.from_task(spec.task)
        self.keep = lasting_indices(spec, self.obs)

    def clearance(self, x: np.ndarray) -> np.ndarray:
        """Signed distances (P,) of the points x (P, n) to the nearest lasting obstacle."""
        if not self.keep:
            return np.full(len(x), np.inf)
        sd = self.obs.signed_distance(x, np.zeros(len(x)))
        return sd[:, self.keep].min(axis=1)

    def point(self, reg: Region, er: Region, x: np.ndarray) -> np.ndarray:
        """``x`` (the eroded region ``er``'s projected centre) when it is at least ``need``
        from every lasting obstacle, else a clearer grid point of ``er`` (module docstring)."""
        if not self.keep or self.clearance(x[None])[0] >= self.need:
            return x
        n = GRID if len(x) == 2 else GRID_3D
        axes = [np.linspace(lo, hi, n) for lo, hi in zip(er.lower, er.upper, strict=True)]
        grid = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, len(x))
        if er.kind == "ball":
            grid = grid[np.linalg.norm(grid - er.center, axis=1) <= er.radius]
        if not len(grid):
            return x
        sd = self.clearance(grid)
        ok = sd >= self.ask
        if ok.any():
            cand = grid[ok]
            return cand[np.argmin(np.linalg.norm(cand - x, axis=1))]
        best = int(np.argmax(sd))
        return grid[best] if sd[best] > self.clearance(x[None])[0] else x
