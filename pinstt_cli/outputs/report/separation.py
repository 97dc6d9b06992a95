"""The pairs of a task's agents in the report (a fleet's, ``task.agents``; one robot has none,
and no Separation section): the tubes' least pair margin and the robots' least pairwise distance
over time, and the weakest pairs of the certificate beside the robots' closest approach.

:func:`separation_sections` is called on the report's one path with the pairs (P, 2) of the
spec's agents; the inputs are a fleet's (:class:`~pinstt_cli.tube.FleetTube`, the fleet
certificate's JSON data, :class:`~pinstt_cli.sim.rollout_metrics.FleetRollouts`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .assemble import Inputs, why
from .model import Section, Table
from .tables import NOT_FOR_THIS_TUBE, fmt

WEAKEST_PAIRS = 10  # rows of the weakest-pairs table


def separation_sections(inp: Inputs, pairs: np.ndarray) -> list[Section]:
    """The Separation section of the ``pairs`` of agents: none without pairs."""
    if not len(pairs):
        return []
    from .. import figures as F

    own, fr, tube = inp.own, inp.rollouts, inp.tube
    proved = None
    if own is not None and own.get("weakest_pair"):
        proved = own["weakest_pair"].get("min_margin")
    figs = []
    if tube is not None or fr is not None:
        figs = inp.fig(
            "separation",
            "Separation over time",
            "Black: the least margin over all pairs of the tubes, ‖c_i − c_j‖ − r_i − "
            "r_j − separation (≥ 0: the tubes are apart by the separation); dashed: "
            "the certificate's proved lower bound. Orange: the robots' least "
            "pairwise distance per rollout at the recorded samples; dotted red: the "
            "separation. Robots inside their own tubes are always more than the "
            "separation apart.",
            lambda: F.separation_plot(inp.spec, tube, fr, proved),
        )
    # only this fleet's certificate gives proved pair margins (another's: none, a warning)
    table = pair_table(own, fr) if own is not None or fr is not None else None
    foreign = "" if inp.problem is None else f"{NOT_FOR_THIS_TUBE}: no proved margins"
    return [
        Section(
            "Separation",
            (table,) if table else (),
            tuple(figs),
            missing="" if table else why(inp.missing, "certificate"),
            warning=foreign,
        )
    ]


def closest_approach(fr: Any) -> dict[tuple[str, str], tuple[float, float]]:
    """Per pair of agents (names): the robots' least distance over every step of every
    rollout and when (s)."""
    closest: dict[tuple[str, str], tuple[float, float]] = {}
    if fr is not None and fr.count:
        for p in range(fr.pairs.shape[0]):
            k = int(np.argmin(fr.pair_min_distance[:, p]))
            a, b = fr.pair_names(p)
            closest[(a, b)] = (float(fr.pair_min_distance[k, p]), float(fr.pair_min_time[k, p]))
    return closest


def pair_table(cert: dict[str, Any] | None, fr: Any) -> Table | None:
    """The weakest pairs of the certificate (proved margin, where, status) and the robots'
    closest approach per pair over all rollouts; without a certificate, the closest pairs."""
    closest = closest_approach(fr)
    rows = []
    if cert is not None and cert.get("constraints"):
        cons = sorted(
            cert["constraints"],
            key=lambda c: -math.inf if c.get("min_margin") is None else c["min_margin"],
        )
        for c in cons[:WEAKEST_PAIRS]:
            key = (c["agents"][0], c["agents"][1])
            d, t = closest.get(key, (None, None))
            rows.append(
                (
                    " / ".join(key),
                    fmt(c.get("min_margin")),
                    fmt(c.get("worst_time")),
                    str(c.get("status")),
                    fmt(c.get("sampled_margin")),
                    fmt(d),
                    fmt(t),
                )
            )
        title = f"The {len(rows)} weakest of {len(cons)} pairs"
        head = (
            "pair",
            "proved min margin [m]",
            "weakest piece, mid t [s]",
            "status",
            "sampled margin [m]",
            "robots' closest [m]",
            "at t [s]",
        )
        note = (
            "margin = ‖c_i − c_j‖ − r_i − r_j − separation, proved over [0, t_c]; the "
            "robots' closest approach is over every simulation step of every rollout."
        )
        return Table(title, head, tuple(rows), note)
    if not closest:
        return None
    for key, (d, t) in sorted(closest.items(), key=lambda kv: kv[1][0])[:WEAKEST_PAIRS]:
        rows.append((" / ".join(key), fmt(d), fmt(t)))
    return Table(
        "The closest pairs of robots",
        ("pair", "closest [m]", "at t [s]"),
        tuple(rows),
        "No certificate: the robots' closest approach over every step of every rollout.",
    )
