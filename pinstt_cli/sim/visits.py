"""Did each rollout visit the mission's regions (``task.visits``) in their windows?

A visit is judged on the output y = x_1 (the robot's position) at the simulation's steps in its
window [a, b] (a window with no step, e.g. an instant between two steps, is judged at the step
nearest its middle). Its margin at one step is the region's containment margin of the point
(:meth:`~pinstt_cli.spec.visits.Region.margin` with r = 0: >= 0 iff y is inside):

* ``during``: met when y is inside at *every* step of the window; the rollout's margin is the
  least over the window, and a rollout that stopped before the window's last step did not visit;
* ``within``: met when y is inside at *some* step of the window it reached; its margin is the
  greatest over those steps.

A rollout that reached no step of the window has the margin of its last state. Sampled at the
steps: evidence for people, not a proof (the tube's containment over the whole window, or at
the recorded τ, is proved by ``pinstt verify``).

:class:`VisitAccumulator` folds these in chunk by chunk of steps (bounded memory, every step);
:func:`visit_outcomes` judges recorded trajectories the same way (the reference: with
``record_every = 1`` both give the same answers).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..spec.visits import Region


def visit_label(name: str, mode: str, window: Any) -> str:
    """'pick during [3, 4]': how outputs name a visit."""
    a, b = window
    return f"{name} {mode} [{float(a):g}, {float(b):g}]"


def visit_info(task: Any) -> list[dict[str, Any]]:
    """The task's visits as JSON data: name, mode, window [a, b] and the region (kind, with
    center and radius, or lower and upper)."""
    out = []
    for i, v in enumerate(task.visit_list):
        reg = Region.of(v)
        shape: dict[str, Any] = (
            {"kind": "ball", "center": reg.center.tolist(), "radius": reg.radius}
            if reg.kind == "ball"
            else {"kind": "box", "lower": reg.lower.tolist(), "upper": reg.upper.tolist()}
        )
        a, b = v.window
        out.append({"name": task.visit_name(i), "mode": v.mode, "window": [float(a), float(b)],
                    "region": shape})  # fmt: skip
    return out


def window_steps(times: np.ndarray, window: Any) -> tuple[int, int]:
    """The step indices [lo, hi) of ``times`` inside the window (the nearest to its middle
    when none is)."""
    a, b = float(window[0]), float(window[1])
    lo = int(np.searchsorted(times, a, side="left"))
    hi = int(np.searchsorted(times, b, side="right"))
    if hi <= lo:
        j = int(np.argmin(np.abs(times - 0.5 * (a + b))))
        return j, j + 1
    return lo, hi


class VisitAccumulator:
    """Per rollout and visit: the running margin over the window's steps, folded chunk by chunk
    (see the module doc). ``times`` are the simulation's step times (S + 1,)."""

    def __init__(self, task: Any, times: np.ndarray, k: int):
        self.visits = list(task.visit_list)
        self.names = [task.visit_name(i) for i in range(len(self.visits))]
        self.regions = [Region.of(v) for v in self.visits]
        self.ranges = [window_steps(times, v.window) for v in self.visits]
        v = len(self.visits)
        self.margin = np.full((k, v), np.nan)  # nan: no step of the window reached yet
        self.first_out = np.full((k, v), -1)  # during: first step outside
        self.first_in = np.full((k, v), -1)  # within: first step inside

    def fold(self, a: int, y: np.ndarray, valid: np.ndarray) -> None:
        """Steps a .. a + m - 1: outputs y (m, K, n), valid (m, K) (the rollout still ran)."""
        m, k, n = y.shape
        for q, (lo, hi) in enumerate(self.ranges):
            s0, s1 = max(lo, a), min(hi, a + m)
            if s1 <= s0:
                continue
            pts = y[s0 - a : s1 - a].reshape(-1, n)
            mar = self.regions[q].margin(pts, np.zeros(pts.shape[0])).reshape(s1 - s0, k)
            ok = valid[s0 - a : s1 - a]
            during = self.visits[q].mode == "during"
            fill = np.inf if during else -np.inf
            mm = np.where(ok, mar, fill)
            best = mm.min(axis=0) if during else mm.max(axis=0)
            reached = ok.any(axis=0)
            old = self.margin[:, q]
            new = np.where(np.isnan(old), best, np.minimum(old, best) if during else
                           np.maximum(old, best))  # fmt: skip
            self.margin[:, q] = np.where(reached, new, old)
            if during:
                flag, first = ok & (mar < 0), self.first_out
            else:
                flag, first = ok & (mar >= 0), self.first_in
            for i in np.flatnonzero(flag.any(axis=0) & (first[:, q] < 0)):
                first[i, q] = s0 + int(np.argmax(flag[:, i]))

    def finish(self, times: np.ndarray, stop: np.ndarray, final_y: np.ndarray) -> dict:
        """``visited`` (K, V) bool, ``visit_margin`` (K, V) m and per rollout the visits it
        missed as (time, reason) events: a ``during`` visit at its first step outside (or the
        window's start, when it stopped before), a ``within`` visit at its window's end."""
        k, v = self.margin.shape
        visited = np.zeros((k, v), bool)
        margin = self.margin.copy()
        events: list[list[tuple[float, str]]] = [[] for _ in range(k)]
        for q, (lo, hi) in enumerate(self.ranges):
            vis = self.visits[q]
            label = visit_label(self.names[q], vis.mode, vis.window)
            none = np.isnan(margin[:, q])
            if none.any():
                margin[none, q] = self.regions[q].margin(final_y[none], np.zeros(int(none.sum())))
            if vis.mode == "during":
                visited[:, q] = (stop >= hi - 1) & ~none & (margin[:, q] >= 0)
            else:
                visited[:, q] = self.first_in[:, q] >= 0
            for i in np.flatnonzero(~visited[:, q]):
                if vis.mode == "during" and self.first_out[i, q] >= 0:
                    j = int(self.first_out[i, q])
                    events[i].append((float(times[j]), f"missed visit {label}: outside the "
                                      f"region at t={times[j]:.4g}s"))  # fmt: skip
                elif vis.mode == "during":
                    events[i].append((float(times[lo]), f"missed visit {label}: stopped before "
                                      "the window ended"))  # fmt: skip
                else:
                    t_end = float(times[min(hi, times.size) - 1])
                    events[i].append((t_end, f"missed visit {label}: never inside the region "
                                      f"(closest margin {margin[i, q]:.4g} m)"))  # fmt: skip
        return {"visited": visited, "visit_margin": margin, "events": events}


def visit_outcomes(t: np.ndarray, y: np.ndarray, last: np.ndarray, task: Any) -> list[dict]:
    """Per visit, from recorded samples t (T,), outputs y (K, T, n) and the last valid index
    ``last`` (K,): name, mode, window, the text "visited NAME MODE [a, b]" and ``visited`` (K,)."""
    out = []
    k = y.shape[0]
    for i, v in enumerate(task.visit_list):
        a, b = v.window
        reg = Region.of(v)
        lo, hi = window_steps(t, v.window)
        idx = np.arange(lo, hi)
        visited = np.zeros(k, bool)
        for j in range(k):
            ok = idx[idx <= last[j]]
            if (ok.size < idx.size and v.mode == "during") or ok.size == 0:
                continue
            inside = reg.margin(y[j, ok], np.zeros(ok.size)) >= 0
            visited[j] = bool(inside.all() if v.mode == "during" else inside.any())
        name = task.visit_name(i)
        out.append({
            "name": name, "mode": v.mode, "window": [a, b],
            "text": f"visited {visit_label(name, v.mode, (a, b))}", "visited": visited.tolist(),
        })  # fmt: skip
    return out
