"""A fleet's rollout log (``task.agents``): the same MCAP channels as one robot's
(:mod:`.mcap_log`), with every agent in them.

* ``/pinstt/state`` (``pinstt.State``): one message per agent per rollout per logged step, with
  the field ``agent`` (the agent's name); ``center`` and ``radius`` are that agent's tube.
  Foxglove's plots and Raw Messages panel filter on it, e.g. ``/pinstt/state{agent=="a0"}.y[0]``.
* ``/pinstt/scene`` (``foxglove.SceneUpdate``): the workspace and the obstacles once, and per
  agent its start, target, tube ball, robots and rollout 0's trail, as entities named
  ``agent/<name>/start``, ``agent/<name>/target``, ``agent/<name>/tube``,
  ``agent/<name>/robot/<rollout>``, ``agent/<name>/trail/0``; each agent's tube and robots in
  its own colour (:data:`AGENT_COLOURS`, the report's).
* ``/pinstt/summary`` (``pinstt.Summary``): ``summary`` and ``rollouts`` are the fleet's
  (:meth:`~pinstt_cli.sim.rollout_metrics.FleetRollouts.summary` and ``metrics``), ``fleet`` its
  separation arrays (``FleetRollouts.fleet_dict``), ``agents`` one entry per agent: ``agent``,
  ``summary``, ``rollouts`` and ``run``, as one robot's log has them.
* The ``pinstt`` metadata as one robot's, with ``agents`` (JSON list), ``separation_m`` and
  ``agent_seeds`` (JSON list); ``tube_sha256`` is the fleet's content hash.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from ..atomic import atomic_open
from ..sim.rollout_metrics import RUN_SCALARS
from . import mcap_log as L
from .foxglove_scene import RED, _color, scene_update, trail_entity, vec3

# the report's agent colours (figures.style.AGENT_COLOURS), as RGB in [0, 1]
AGENT_COLOURS = (
    (0.12, 0.47, 0.71),
    (1.0, 0.5, 0.05),
    (0.17, 0.63, 0.17),
    (0.84, 0.15, 0.16),
    (0.58, 0.4, 0.74),
    (0.55, 0.34, 0.29),
    (0.89, 0.47, 0.76),
    (0.5, 0.5, 0.5),
    (0.74, 0.74, 0.13),
    (0.09, 0.75, 0.81),
)
_SHARED = ("workspace",)  # drawn once, from the first agent


def agent_colour(a: int, alpha: float) -> dict[str, float]:
    r, g, b = AGENT_COLOURS[a % len(AGENT_COLOURS)]
    return _color(r, g, b, alpha)


def write_fleet_rollouts(
    path: str | Path,
    fleet_ro: Any,
    fleet: Any = None,
    *,
    spec: Any = None,
    certificate_status: str | None = None,
    speed_check: str | None = None,
    scene_rate: float = 25.0,
    scene_rollouts: int = 3,
    log_rate: float | None = None,
    log_start_ns: int = 0,
) -> Path:
    """Write a :class:`~pinstt_cli.sim.rollout_metrics.FleetRollouts` as an MCAP log,
    atomically (the arguments as :func:`.mcap_log.write_rollouts`'s; see the module doc)."""
    from .. import geometry
    from ..spec import agent_specs

    spec = spec if spec is not None else fleet.spec
    subs = agent_specs(spec)
    fr = fleet_ro
    ros = fr.agent_rollouts
    first = ros[0]
    times = [float(v) for v in first.t]
    scene_idx = L._scene_indices(first.t, scene_rate)
    scene_rows = list(range(min(scene_rollouts, fr.count)))
    meta = L.log_metadata(
        spec,
        fleet.sha256 if fleet is not None else "",
        first,
        fr,
        fr.summary()["saturated_rollouts"],
        scene_rate=scene_rate,
        log_rate=log_rate,
        log_start_ns=log_start_ns,
        certificate_status=certificate_status,
        speed_check=speed_check,
        extra={
            "visits": "[]",
            "agents": json.dumps(list(fr.agents)),
            "separation_m": repr(float(fr.separation_m)),
            "agent_seeds": json.dumps(list(fr.agent_seeds)),
        },
        what="fleet",
    )
    state_set = None if log_rate is None else set(L._scene_indices(first.t, log_rate))
    lasts = [[int(v) for v in r.last] for r in ros]
    ids = [int(v) for v in first.rollout_ids]
    n = first.n
    with atomic_open(path, "wb") as fh:
        w, c_state, c_scene, c_sum, seq = L.start_log(fh, spec, meta, log_start_ns)
        scale = max(float(spec.task.min_radius), 1e-3)
        scene_set = set(scene_idx)
        trails: list[list[str]] = [[] for _ in ros]
        obstacles = geometry.Obstacles.from_task(spec.task)
        finite = all(bool(np.isfinite(r.x).all() and np.isfinite(r.u).all()) for r in ros)
        vec = str if finite else (lambda row: f"[{L._fmt_list(row)}]")
        for i, t in enumerate(times):
            ns = int(log_start_ns) + L._ns(t)
            if state_set is None or i in state_set:
                for a, r in enumerate(ros):
                    seq = L._write_states(
                        w, c_state, ns, seq, r, i, lasts[a], ids, vec, fr.agents[a]
                    )
            if i not in scene_set:
                continue
            ents: list[dict[str, Any]] = []
            points = []
            for a, (r, sub) in enumerate(zip(ros, subs, strict=True)):
                x0 = r.x[0, min(i, lasts[a][0]), :n].tolist()
                trails[a].append(json.dumps(vec3(x0), separators=(",", ":")))
                part = scene_update(ns, t, r, sub, i, scene_rows, obstacles)["entities"]
                marker = f"@pinstt-trail-{a}@"
                part.append(trail_entity(ns, r, 0, marker, scale))
                points.append((marker, "[" + ",".join(trails[a][-L.TRAIL_POINTS :]) + "]"))
                ents.extend(_agent_entities(part, fr.agents[a], a, first_agent=a == 0))
            text = json.dumps(
                {"deletions": [], "entities": ents}, separators=(",", ":"), allow_nan=False
            )
            for marker, pts in points:
                text = text.replace(f'"{marker}"', pts)
            w.add_message(c_scene, ns, text.encode(), ns, seq)
            seq += 1
        summary = {
            "schema_version": L.SCHEMA_VERSION,
            "summary": fr.summary(),
            "rollouts": [fr.metrics(k) for k in range(fr.count)],
            "certificate_status": certificate_status,
            "run": {name: getattr(first, name) for name in RUN_SCALARS},
            "fleet": fr.fleet_dict(),
            "agents": [
                {
                    "agent": name,
                    "summary": r.summary(),
                    "rollouts": [r.metrics(k) for k in range(r.count)],
                    "run": {f: getattr(r, f) for f in RUN_SCALARS},
                }
                for name, r in zip(fr.agents, ros, strict=True)
            ],
        }
        end = int(log_start_ns) + L._ns(times[-1])
        w.add_message(c_sum, end, L._dump(summary), end, seq)
        w.finish()
    return Path(path)


def _agent_entities(ents: list[dict], name: str, a: int, first_agent: bool) -> list[dict]:
    """One agent's entities of a one-robot scene, renamed ``agent/<name>/...`` and coloured;
    the shared ones (workspace, obstacles) only from the first agent."""
    out = []
    for e in ents:
        eid = e["id"]
        if eid in _SHARED or eid.startswith("obstacle/"):
            if first_agent:
                out.append(e)
            continue
        e = {**e, "id": f"agent/{name}/{eid}"}
        if eid == "tube":
            for s in e["spheres"]:
                s["color"] = agent_colour(a, 0.25)
        elif eid.startswith("robot/"):
            failed = any(p["color"] == RED for p in e["spheres"])
            for key in ("spheres", "arrows"):
                for p in e[key]:
                    p["color"] = p["color"] if failed else agent_colour(a, 1.0)
        elif eid.startswith("trail/"):
            for p in e["lines"]:
                p["color"] = agent_colour(a, 0.9)
        out.append(e)
    return out


def fleet_rollouts(log: Any) -> Any:
    """A fleet's log (:class:`.mcap_log.RolloutLog` with ``agents``) as a
    :class:`~pinstt_cli.sim.rollout_metrics.FleetRollouts`; ValueError/KeyError when malformed."""
    from ..sim.rollout_metrics import FleetRollouts

    names = log.agents
    if names is None:
        raise ValueError("not a fleet's log (no agents in its metadata)")
    sections = log.summary["agents"]
    if [s["agent"] for s in sections] != names:
        raise ValueError("the summary's agents differ from the metadata's")
    meta = {**log.metadata, "agents": "null"}
    agent_ros = []
    for name, sec in zip(names, sections, strict=True):
        sel = log.agent == name
        sub = replace(
            log,
            metadata=meta,
            t=log.t[sel],
            log_time=log.log_time[sel],
            rollout=log.rollout[sel],
            x=log.x[sel],
            y=log.y[sel],
            u=log.u[sel],
            center=log.center[sel],
            radius=log.radius[sel],
            e1=log.e1[sel],
            clearance=log.clearance[sel],
            agent=log.agent[sel],
            summary={"summary": sec["summary"], "rollouts": sec["rollouts"], "run": sec["run"]},
        )
        ro = sub.rollouts
        agent_ros.append(replace(ro, metadata=dict(log.metadata)))
    return FleetRollouts.from_parts(log.summary["fleet"], tuple(agent_ros), dict(log.metadata))
