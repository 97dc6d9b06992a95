"""Tubes a robot can follow: the speed bounds chosen from ``system.input_limits`` (numpy-free).

The tube-following law's speed condition (docs/simulate.md, "Unicycle", and
:mod:`pinstt_cli.sim.guarantee`) is L_c + L_r + W < U: the tube's proved speed bounds plus the
disturbance's bound on the followed point's speed (W = sqrt(n) b) below the speed U the plant
can hold in every direction under its limits (``Plant.top_speed``: min(v_max, d omega_max) for
a look-ahead unicycle, v_max for a car, the least limit for per-axis velocity inputs).

When the limits are set and ``tube.lipschitz.center`` is not (pydantic's ``model_fields_set``:
a value the user wrote, even the default's, is theirs), :func:`choose_speeds` picks
L_c = CENTER_SHARE x (U - L_r - W), and, when ``tube.lipschitz.radius`` is not written either,
L_r = max(RADIUS_SHARE x (U - W), RADIUS_NEED x |r_T - r_S| / t_c) first (the default 2 m/s
would leave no room at all; the second term leaves the radius room to get from S's to T's);
never above the defaults. Training trains for the chosen bounds (:func:`with_speeds`); the
tube keeps the user's spec (its hash and canonical form unchanged), so the certificate proves
what the spec demands, and the guarantee's condition is checked against the certificate's
proved bounds.

:func:`speed_conflict` is validate's warning: both written and L_c + L_r + W >= U.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import SpecError
from ..plants import make_plant
from .messages import line_for
from .model import LipschitzSpec, Spec

CENTER_SHARE = 0.95  # of the room U - L_r - W: the speed condition with a 5 % margin
RADIUS_SHARE = 0.05  # of U - W, for |dr/dt| when tube.lipschitz.radius is not written
RADIUS_NEED = 2.0  # times the least mean |dr/dt| from the start ball's radius to the target's


@dataclass(frozen=True)
class SpeedChoice:
    """The speed bounds training uses in place of the unwritten defaults (m/s): ``center``
    (L_c), ``radius`` (L_r, None: the spec's), from ``top_speed`` U and ``disturbance`` W;
    ``text`` says which and why (one line)."""

    center: float
    radius: float | None
    top_speed: float
    disturbance: float
    text: str
    acceleration: float | None = None  # a tracked double integrator's A (m/s²)

    def to_dict(self) -> dict[str, Any]:
        out = {
            "center": self.center,
            "radius": self.radius,
            "top_speed": self.top_speed,
            "disturbance": self.disturbance,
            "text": self.text,
        }
        if self.acceleration is not None:
            out["acceleration"] = self.acceleration
        return out


def top_speed(spec: Spec) -> float | None:
    """U (m/s): the speed the plant can hold in every direction under ``system.input_limits``;
    None without limits or when the inputs do not bound the speed (accelerations)."""
    limits = spec.system.input_limits
    if limits is None:
        return None
    try:
        u = make_plant(spec).top_speed(tuple(float(v) for v in limits))
    except (KeyError, ValueError, TypeError, IndexError):
        return None
    return None if u is None or not math.isfinite(u) or u <= 0 else float(u)


def disturbance_speed(spec: Spec) -> float:
    """W (m/s): sqrt(n) b, the disturbance's bound on the speed of the followed point."""
    d = spec.system.disturbance
    return 0.0 if d.kind == "none" else math.sqrt(spec.task.dim) * float(d.bound)


def _written(spec: Spec) -> set[str]:
    return (
        set(spec.tube.lipschitz.model_fields_set)
        if "lipschitz" in (spec.tube.model_fields_set)
        else set()
    )


def _radius_need(spec: Spec) -> float:
    """RADIUS_NEED x the largest |r_T - r_S| / t_c of the task's agents (m/s)."""
    from .agents import agent_specs

    return max(
        RADIUS_NEED
        * abs(float(a.task.target.radius) - float(a.task.start.radius))
        / float(a.task.horizon)
        for a in agent_specs(spec)
    )


def choose_speeds(spec: Spec) -> SpeedChoice | None:
    """The bounds training should use (module doc), or None: no limits that bound the speed,
    ``tube.lipschitz.center`` written by the user, or no room (U <= L_r + W: nothing to choose;
    validate and simulate say so)."""
    u = top_speed(spec)
    if u is None or "center" in _written(spec):
        return None
    w = disturbance_speed(spec)
    default = LipschitzSpec()
    lr_written = "radius" in _written(spec)
    lr = float(spec.tube.lipschitz.radius)
    radius = None
    if not lr_written:
        radius = min(float(default.radius), max(RADIUS_SHARE * (u - w), _radius_need(spec)))
        if radius <= 0:
            return None
        lr = radius
    room = u - lr - w
    if room <= 0:
        return None
    lc = min(float(default.center), CENTER_SHARE * room)
    why = (
        f"{CENTER_SHARE:g} x (U {u:.4g} - L_r {lr:.4g} - disturbance {w:.4g}) m/s, U the top "
        f"speed of {spec.system.plant} under system.input_limits {list(spec.system.input_limits)}"
    )
    text = f"tube.lipschitz.center not set: training for L_c = {lc:.4g} m/s = {why}"
    if radius is not None:
        text += (
            f"; tube.lipschitz.radius not set: L_r = {radius:.4g} m/s (the larger of "
            f"{RADIUS_SHARE:g} x (U - disturbance) and {RADIUS_NEED:g} x |r_T - r_S| / t_c)"
        )
    text += " (so that L_c + L_r + disturbance < U, the guarantee's speed condition)"
    return SpeedChoice(lc, radius, u, w, text)


def with_speeds(spec: Spec, choice: SpeedChoice) -> Spec:
    """``spec`` with the chosen bounds in ``tube.lipschitz`` (for training only: the tube
    embeds the user's spec)."""
    upd: dict[str, float] = {"center": choice.center}
    if choice.radius is not None:
        upd["radius"] = choice.radius
    if choice.acceleration is not None:
        upd["acceleration"] = choice.acceleration
    lip = spec.tube.lipschitz.model_copy(update=upd)
    return spec.model_copy(update={"tube": spec.tube.model_copy(update={"lipschitz": lip})})


def speed_conflict(spec: Spec) -> tuple[str, float | None] | None:
    """When ``system.input_limits`` and ``tube.lipschitz.center`` are both written and the
    speed condition L_c + L_r + W < U cannot hold: (the warning, the L_c that would fit, or
    None when none does); else None. L_r is ``tube.lipschitz.radius`` when written (the
    certificate proves |dr/dt| <= it, and the tight bound may be lower: the warning then says
    it may still hold), else 0 (the least |dr/dt| can be: the condition surely fails). The L_c
    that fits is the one training would choose were the centre not written."""
    u = top_speed(spec)
    written = _written(spec)
    if u is None or "center" not in written:
        return None
    w = disturbance_speed(spec)
    lr = float(spec.tube.lipschitz.radius) if "radius" in written else 0.0
    lc = float(spec.tube.lipschitz.center)
    if lc + lr + w < u:
        return None
    lr_words = f"tube.lipschitz.radius {lr:g} m/s" if "radius" in written else "|dr/dt| >= 0 m/s"
    msg = (
        f"L_c {lc:g} m/s + {lr_words} + disturbance {w:.4g} m/s >= "
        f"{u:.4g} m/s, the top speed of {spec.system.plant} under system.input_limits "
        f"{list(spec.system.input_limits)}: the tube-following guarantee's speed condition "
        "L_c + L_r + W < U cannot hold"
        + (" unless the proved |dr/dt| is below tube.lipschitz.radius" if lr > 0 else "")
    )
    unset = spec.tube.lipschitz.model_copy()
    object.__setattr__(unset, "__pydantic_fields_set__", written - {"center"})
    alt = choose_speeds(
        spec.model_copy(update={"tube": spec.tube.model_copy(update={"lipschitz": unset})})
    )
    fit = None if alt is None else alt.center
    if fit is not None:
        msg += f"; tube.lipschitz.center: {math.floor(fit * 1e4) / 1e4:g} would fit"
        if alt.radius is not None:
            msg += f" (with |dr/dt| <= {alt.radius:.4g} m/s)"
        msg += ", or leave it out and training chooses it"
    else:
        msg += "; no centre speed fits: raise system.input_limits or lower the disturbance"
    return msg, fit


def speed_warnings(spec: Spec, path: str | Path) -> list[str]:
    """validate's warning of :func:`speed_conflict`, as 'FILE:LINE: tube.lipschitz.center:
    message' (the line of the field in ``path``), or none."""
    hit = speed_conflict(spec)
    if hit is None:
        return []
    from .yaml_reader import parse_yaml  # PyYAML: imported to read a file

    line = None
    try:
        _, lines = parse_yaml(Path(path).read_text(encoding="utf-8"), str(path))
        line = line_for(lines, ("tube", "lipschitz", "center"))
    except (OSError, UnicodeDecodeError, SpecError):
        pass
    return [SpecError.format_problem(str(path), line, "tube.lipschitz.center", hit[0])]


# --- a double integrator's tracking law (pinstt_cli/sim/tracking.py) ---------------------
TRACKING_PLANTS = ("double_integrator", "chain_integrator")  # the chain with order 2


def uses_tracking(spec: Spec) -> bool:
    """Whether the robot is followed by the tracking law of a double integrator (or a chain
    of order 2): its ``bandwidth`` > 0, or unset with ``system.input_limits`` given and no
    ``simulation.surprises`` (a replan's switch is not covered by the law's theorem: the
    funnel law follows; a bandwidth given with surprises is a spec error; docs/simulate.md)."""
    if spec.system.plant not in TRACKING_PLANTS:
        return False
    if spec.system.plant == "chain_integrator" and spec.system.parameters.get("order", 3) != 2:
        return False
    bw = spec.system.parameters.get("bandwidth")
    if bw is None and spec.simulation.surprises:
        return False  # replanning switches tubes, which the law's theorem does not cover
    return (bw is None and spec.system.input_limits is not None) or bool(bw)


def tracked_start_velocity(spec: Spec) -> tuple[float, ...] | None:
    """The velocity a tube must start with to be followed by the tracking law from rest or
    from ``system.initial_state``'s velocity (None: the robot is not tracked so): training
    demands dc/dt(0) = this, within START_VELOCITY_TOL (the guarantee reads what was proved)."""
    if not uses_tracking(spec):
        return None
    return initial_velocity(spec)


def initial_velocity(spec: Spec) -> tuple[float, ...]:
    """A second-order robot's velocity at t = 0: ``system.initial_state``'s entries n..2n - 1,
    those it leaves out 0 (a position-only initial_state starts at rest, as simulate does)."""
    n = spec.task.dim
    x0 = spec.system.initial_state
    v = [] if x0 is None else [float(x) for x in x0[n : 2 * n]]
    return tuple(v + [0.0] * (n - len(v)))


START_VELOCITY_TOL = 0.01  # m/s: how close training brings dc/dt(0) to the robot's velocity
ACCEL_SHARE = 0.5  # of the least input limit U, for ||d²c/dt²|| when it is not written


def choose_acceleration(spec: Spec) -> SpeedChoice | None:
    """For a double integrator the tracking law follows (:func:`uses_tracking`) with input
    limits and no ``tube.lipschitz.acceleration`` written: train for ||d²c/dt²|| <= A =
    ACCEL_SHARE x U (U the least limit; the rest is the feedback's, which the guarantee's
    input condition checks). None otherwise."""
    limits = spec.system.input_limits
    if not uses_tracking(spec) or limits is None:
        return None
    if spec.tube.lipschitz.acceleration is not None:
        return None
    u = float(min(limits))
    a = ACCEL_SHARE * u
    text = (
        f"tube.lipschitz.acceleration not set: training for ||d²c/dt²|| <= {a:.4g} m/s² = "
        f"{ACCEL_SHARE:g} x U, U = {u:.4g} m/s² the least of system.input_limits "
        f"{list(limits)}, and for dc/dt(0) = the robot's initial velocity (the tracking law's "
        "guarantee, docs/simulate.md)"
    )
    lc = float(spec.tube.lipschitz.center)
    return SpeedChoice(lc, None, u, disturbance_speed(spec), text, a)
