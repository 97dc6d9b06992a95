"""Why training did not converge, and the one or two changes to the spec most likely to help.

:func:`diagnose` reads the trained tube densely (numpy, no proof: this is advice, never a
verdict) and finds, per constraint family, the worst margin and where it is: the obstacle
and the time, the workspace face, the radius floor r_d, the speed limits L_c and L_r, each
visit's containment (at its τ and hold, or over its ``during`` window). The
changes it suggests are computed from the spec and those margins:

* the tube's centre is too fast (``||dc/dt|| > L_c``, or a route that needs more than L_c):
  a horizon long enough at the speed the tube (or the route) needs, ``t_c v / L_c``, rounded
  up; or ``tube.lipschitz.center`` raised to that speed (only above a robot's top speed when
  the spec has no ``system.input_limits``);
* the tube touches an obstacle or the workspace boundary at the radius floor: a smaller
  ``task.min_radius``, by the clearance missing (rounded down), when that stays > 0; and a
  longer horizon when the deadline also leaves little room (a slower tube can go around);
* the radius cannot shrink in time (``|dr/dt| > L_r`` or r < r_d): a higher
  ``tube.lipschitz.radius``, or a smaller ``task.min_radius``.

``pinstt train`` and ``pinstt run`` print the same :meth:`Diagnosis.text`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field, replace
from decimal import ROUND_CEILING, ROUND_FLOOR, Decimal
from typing import Any

import numpy as np

SAMPLES = 2001  # times per agent over [0, t_c]: advice, so a dense grid is enough


@dataclass(frozen=True)
class Blocker:
    """A constraint family's worst margin: what, where (t in s), by how much (in ``unit``)."""

    what: str  # "obstacle 'rock'", "workspace.upper[0]", "radius r >= task.min_radius", ...
    margin: float  # < 0: violated by -margin (m, or m/s for a speed)
    time: float
    unit: str = "m"
    quantity: str = "clearance"  # what the number is: clearance, r - r_d, ||dc/dt|| ...
    value: float | None = None  # the quantity's value, when it is not the margin itself

    def text(self) -> str:
        v = self.margin if self.value is None else self.value
        at = f"at t={_fmt(self.time)} s"
        return f"{self.what}: {self.quantity} {_fmt(v)} {self.unit} {at}"


@dataclass(frozen=True)
class Diagnosis:
    """What blocked training (worst first) and the changes to try (most likely first)."""

    blockers: tuple[Blocker, ...] = ()
    suggestions: tuple[str, ...] = ()
    notes: tuple[str, ...] = field(default=())

    def text(self) -> str:
        """One line: ``blocked: ...; try: ... or ...`` ('' when there is nothing to say)."""
        parts = []
        if self.blockers:
            parts.append("blocked: " + ", ".join(b.text() for b in self.blockers[:3]))
        parts += list(self.notes)
        if self.suggestions:
            parts.append("try: " + ", or ".join(self.suggestions[:2]))
        return "; ".join(parts)

    def to_dict(self) -> dict[str, Any]:
        return {
            "blocked": [
                {"constraint": b.what, "margin": b.margin, "unit": b.unit, "time_s": b.time}
                for b in self.blockers
            ],
            "suggestions": list(self.suggestions[:2]),
            "notes": list(self.notes),
        }


def _fmt(x: float) -> str:
    return f"{x:.3g}"


def round_up(x: float | Decimal, digits: int = 2) -> str:
    """``x`` rounded up to ``digits`` significant digits, as text (8.21 -> '8.3')."""
    return _round(x, digits, ROUND_CEILING)


def round_down(x: float | Decimal, digits: int = 2) -> str:
    """``x`` rounded down to ``digits`` significant digits, as text (8.29 -> '8.2')."""
    return _round(x, digits, ROUND_FLOOR)


def _round(x: float | Decimal, digits: int, mode: str) -> str:
    d = x if isinstance(x, Decimal) else Decimal(float(x))  # exact: a float's own value
    if d == 0:
        return "0"
    exp = d.adjusted() - digits + 1
    q = d.quantize(Decimal(1).scaleb(exp), rounding=mode)
    return f"{q.normalize():f}"


def _agent_blockers(spec: Any, tube: Any) -> list[Blocker]:
    from ..geometry import Obstacles, workspace_margin_names, workspace_margins

    task = spec.task
    t = np.linspace(0.0, float(task.horizon), SAMPLES)
    c, r = tube.evaluate(t)
    dc, dr = tube.derivative(t)
    c, r = np.asarray(c, float).reshape(t.size, -1), np.asarray(r, float).reshape(t.size)
    dc, dr = np.asarray(dc, float).reshape(t.size, -1), np.asarray(dr, float).reshape(t.size)
    out: list[Blocker] = []

    def worst(what: str, margin: np.ndarray, quantity: str = "clearance",
              limit: float | None = None, unit: str = "m") -> None:  # fmt: skip
        k = int(np.argmin(margin))
        if margin[k] < 0:
            value = None if limit is None else limit - float(margin[k])
            out.append(Blocker(what, float(margin[k]), float(t[k]), unit, quantity, value))

    obs = Obstacles.from_task(task)
    if obs.count:
        d = obs.signed_distance(c, t) - r[:, None]  # (T, K)
        d = np.where(t[:, None] > _gone_after(task, tube, obs.count)[None, :], np.inf, d)
        j = int(np.unravel_index(np.argmin(d), d.shape)[1])
        worst(f"obstacle '{task.obstacle_name(j)}'", d[:, j])
    ws = workspace_margins(c, r, task.workspace)
    j = int(np.unravel_index(np.argmin(ws), ws.shape)[1])
    worst(workspace_margin_names(task.workspace)[j], ws[:, j])
    worst("radius r >= task.min_radius", r - float(task.min_radius), "r - r_d")
    lip = spec.tube.lipschitz
    l_c, l_r = float(lip.center), float(lip.radius)
    worst(f"speed <= L_c = {_fmt(l_c)} m/s", l_c - np.linalg.norm(dc, axis=1), "||dc/dt||",
          l_c, "m/s")  # fmt: skip
    worst(f"radius rate <= L_r = {_fmt(l_r)} m/s", l_r - np.abs(dr), "|dr/dt|", l_r, "m/s")
    out += _visit_blockers(task, tube, t)
    return sorted(out, key=lambda b: b.margin)


def _visit_blockers(task: Any, tube: Any, grid: np.ndarray) -> list[Blocker]:
    """Each visit's worst containment margin over the times it applies (a ``within`` visit's
    [τ, τ + hold] as the base curve chose τ, a ``during`` window: the grid's times there and
    both ends), in the member the base curve chose; none for a τ not recorded."""
    from ..spec.visits import Region

    visits = getattr(task, "visit_list", None) or ()
    base = getattr(tube, "base", None)
    taus = getattr(base, "visit_times", None)
    branches = getattr(base, "visit_branches", None)
    out: list[Blocker] = []
    for i, v in enumerate(visits):
        if v.mode == "during":
            a, b = (float(x) for x in v.window)
        elif taus is None or i >= len(taus) or taus[i] is None:
            continue
        else:
            a = float(taus[i])
            b = a + float(v.hold_s)
        t = np.unique(np.concatenate([[a, b], grid[(grid > a) & (grid < b)]]))
        c, r = tube.evaluate(t)
        c, r = np.asarray(c, float).reshape(t.size, -1), np.asarray(r, float).reshape(t.size)
        k = None if branches is None or i >= len(branches) else branches[i]
        if v.any_of is not None and k is None:
            k = 0  # as the loss and the proof read it
        m = Region.of(v, k).margin(c, r)
        j = int(np.argmin(m))
        if m[j] < 0:
            member = "" if v.any_of is None else f" (member {k})"
            out.append(Blocker(f"visit '{task.visit_name(i)}'{member}", float(m[j]),
                               float(t[j]), quantity="containment margin"))  # fmt: skip
    return out


def _gone_after(task: Any, tube: Any, count: int) -> np.ndarray:
    """(K,): the time after which each obstacle is gone — a door's (``until``) τ of its key,
    as the tube's base curve chose it; +inf for every other obstacle (a union's gaps, a map's
    boxes after the user's obstacles) and while no τ is known."""
    from ..spec.visits import until_times

    out = np.full(count, np.inf)
    if not getattr(task, "obstacles", None):
        return out
    gone = until_times(task, getattr(getattr(tube, "base", None), "visit_times", None))
    k = min(count, len(gone))
    out[:k] = gone[:k]
    return out


def _route_speed(route: dict[str, Any]) -> float | None:
    """The speed the route search said its shortest route needs (None when it did not say)."""
    m = re.search(r"needs speed ([0-9.eE+-]+) m/s", str(route.get("message", "")))
    return float(m.group(1)) if m else None


def _pair_blockers(spec: Any, tubes: Any, names: Any) -> list[tuple[float, int, Blocker]]:
    """Each pair of a fleet whose sampled gap ||c_i - c_j|| - r_i - r_j falls below the
    separation (``task.separation_m``, the footprints included) somewhere on the dense grid:
    (relative margin, i, blocker) with the pair's least margin and its time. A fleet whose
    agents each keep their constraints while two of them meet is not "every constraint
    holds" (a held-out corridor pass was told so)."""
    from ..proof.separation import pair_gaps  # one robot: no pairs, an empty loop

    t = np.linspace(0.0, float(spec.task.horizon), SAMPLES)
    out = [tb.evaluate(t) for tb in tubes]
    c = np.stack([np.asarray(o[0], float).reshape(t.size, -1) for o in out], axis=1)
    r = np.stack([np.asarray(o[1], float).reshape(t.size) for o in out], axis=1)
    gaps = pair_gaps(c, r, float(spec.task.separation_m))
    scale = max(float(spec.task.min_radius), 1e-12)
    found = []
    for p, (i, j) in enumerate(zip(*np.triu_indices(len(tubes), 1), strict=True)):
        k = int(np.argmin(gaps[:, p]))
        if gaps[k, p] < 0:
            what = f"separation of '{names[i]}' and '{names[j]}'"
            b = Blocker(what, float(gaps[k, p]), float(t[k]), quantity="margin")
            found.append((b.margin / scale, int(i), b))
    return found


def _suggestions(spec: Any, blockers: list[Blocker], need: float | None) -> list[str]:
    task, lip = spec.task, spec.tube.lipschitz
    horizon, l_c, r_d = float(task.horizon), float(lip.center), float(task.min_radius)
    end = task.target  # None only for an open end not chosen (diagnose passes the chosen)
    dist = 0.0 if end is None else float(np.linalg.norm(np.subtract(end.center, task.start.center)))
    speed = next((b for b in blockers if b.what.startswith("speed")), None)
    fast = max(need or 0.0, (l_c - speed.margin) if speed else 0.0)
    out: list[str] = []
    if fast > l_c:  # the tube (or the route) needs more than L_c
        out.append(f"task.horizon: {round_up(horizon * fast / l_c)} (the speed "
                   f"{_fmt(fast)} m/s needed within L_c = {_fmt(l_c)} m/s)")  # fmt: skip
        if spec.system.input_limits is None:
            out.append(f"tube.lipschitz.center: {round_up(fast * 1.05)}")
    clear = [b for b in blockers if b.what.startswith(("obstacle", "workspace"))]
    if clear:
        smaller = r_d + clear[0].margin  # the radius floor that leaves room for the clearance
        if smaller > 0.05 * r_d:
            out.append(f"task.min_radius: {round_down(smaller)} (now {_fmt(r_d)} m, "
                       f"{_fmt(-clear[0].margin)} m short of clear)")  # fmt: skip
        if dist / horizon > 0.5 * l_c:  # little time to go around: a slower, longer tube
            out.append(f"task.horizon: {round_up(1.5 * horizon)} (the straight line alone "
                       f"takes {_fmt(100 * dist / (horizon * l_c))} % of L_c)")  # fmt: skip
        elif not out:
            out.append(f"tube.lipschitz.center: {round_up(1.5 * l_c)} (room to go around)")
    if any(b.what.startswith(("radius rate", "radius r")) for b in blockers):
        rate = next((b for b in blockers if b.what.startswith("radius rate")), None)
        need_r = float(lip.radius) - rate.margin if rate else 1.5 * float(lip.radius)
        out.append(f"tube.lipschitz.radius: {round_up(max(need_r, float(lip.radius)) * 1.2)}")
        if r_d > 0:
            out.append(f"task.min_radius: {round_down(0.5 * r_d)}")
    seen: list[str] = []
    for s in out:  # one suggestion per field, the first (most likely) kept
        if s.split(":", 1)[0] not in {x.split(":", 1)[0] for x in seen}:
            seen.append(s)
    return seen


def diagnose(spec: Any, tube: Any, route: dict[str, Any] | None = None) -> Diagnosis:
    """The diagnosis of a tube that did not converge (one robot or a fleet: every agent's
    constraints, the agent named in a fleet, the suggestions from the worst agent's spec;
    a fleet's pairs too: a pair closer than ``separation`` is a blocker, named by both)."""
    from ..spec.agents import agent_specs

    trained = getattr(tube, "spec", None)  # an open end: the end ball training chose
    if trained is not None and spec.task.end_open:
        spec = spec.with_end_of(trained)
    specs = agent_specs(spec)
    names = spec.task.agent_names or ("",)
    found: list[tuple[float, int, Blocker]] = []
    for k, (sub, agent) in enumerate(zip(specs, tube.agent_tubes, strict=True)):
        for b in _agent_blockers(sub, agent):
            scale = (
                float(sub.task.min_radius) if b.unit == "m" else float(sub.tube.lipschitz.center)
            )
            found.append((b.margin / max(scale, 1e-12), k, b))  # relative: worst first
    who = [f"{nm}: " if nm else "" for nm in names]  # an agent's words (one robot: unnamed)
    found = [(m, k, replace(b, what=who[k] + b.what)) for m, k, b in found]
    found.extend(_pair_blockers(spec, tube.agent_tubes, names))
    found.sort(key=lambda x: x[0])
    worst_agent = found[0][1] if found else 0
    blockers = tuple(b for _, _, b in found)
    own = [b for _, k, b in found if k == worst_agent]
    suggestions = _suggestions(specs[worst_agent], own, _route_speed(route or {}))
    notes: list[str] = []
    if not blockers:
        notes.append("every constraint holds on a dense grid of times, not yet with the margin "
                     "at the collocation points: more tube.epochs may do")  # fmt: skip
        suggestions = suggestions or [f"tube.epochs: {2 * int(spec.tube.epochs)}"]
    return Diagnosis(blockers, tuple(suggestions), tuple(notes))
