"""The rollout log: one MCAP file (JSON messages) that Foxglove plays back in its 3D panel.

Channels (message encoding ``json``, schemas in JSON Schema):

* ``/pinstt/state`` (schema ``pinstt.State``): one message per recorded sample per rollout at
  log time t (ns): ``{"t", "rollout", "x", "y", "u", "center", "radius", "e1", "clearance"}``
  (``clearance`` is null without obstacles). A stopped rollout has no messages after it stopped.
* ``/pinstt/scene`` (schema ``foxglove.SceneUpdate``) at ``scene_rate`` Hz: the workspace, start
  and target balls, the tube ball B(c(t), r(t)), the obstacles at their positions at t, the robot
  of the first ``scene_rollouts`` rollouts and rollout 0's trail; all in frame ``world`` with
  every entity's ``timestamp`` equal to the message's log time. A SpherePrimitive's ``size`` is
  its diameter. 2-D tasks lie in the plane z = 0.
* ``/pinstt/map`` (schema ``foxglove.Grid``), only for a task with ``task.map``: one message
  at log time 0, the map's occupied cells (field ``occupancy``: 100 occupied, 0 free) in frame
  ``world``, so Foxglove's 3D panel shows the map under the tube. The scene leaves the map's
  boxes out (the user's obstacles only).
* ``/pinstt/summary`` (schema ``pinstt.Summary``): one message at t_c with
  ``Rollouts.summary()`` and every rollout's metrics.

The foxglove channels' schema data are Foxglove's official JSON Schemas, vendored unchanged in
``pinstt_cli/outputs/foxglove_schemas/`` (the release in its VERSION), written compactly.

A metadata record ``pinstt`` holds spec_sha256, tube_sha256, pinstt_version, plant, rollouts,
seed, dt, state_stride, scene_rate, certified ("true"/"false") and certificate_status, plus
``warning`` when the tube is not certified. ``tube_sha256`` is the tube's content hash
(:func:`pinstt_cli.tube.tube_sha256`, what certificates name; schema_version 2); in a
schema_version 1 log it was the sha256 of the checkpoint file. ``certified`` is "true" only
when the caller checked that the certificate names this tube and its spec. Since
schema_version 3 it also holds ``input_limits`` (JSON: a list, or null), ``saturated_rollouts``
and, when the tube is faster than the limits allow, ``speed_check``; the summary's per-rollout
metrics add effort_l1, u_max_inputs and saturated_share (older logs read as unlimited).
Since schema_version 4 the metadata holds ``visits`` (JSON: per visit of ``task.visits`` its
name, mode, window and recorded tau, or null), the summary's run its ``visits`` and each
rollout's metrics ``visited``, ``visit_margin`` and the ``visits`` lines ("visited pick during
[3, 4]: yes"); the scene draws each visit region only while its window is open
(:mod:`.visit_scene`). Older logs read with no visits. Since schema_version 5 the metadata
holds ``agents`` (JSON: null for one robot, a fleet's names). Since schema_version 6 the log
has an attachment ``pinstt-states``: the state messages' content as arrays
(:mod:`.state_arrays`), which a reader takes instead of decoding every message; older logs
are read from their messages.

One path for A >= 1 agents (``rollouts.agent_rollouts``; one robot is one agent, unnamed): every
agent's states, scene entities and trail, written alike. A fleet's (``task.agents``) differ only
in its agents' names and pairs:

* ``/pinstt/state``: one message per agent per rollout per logged step, with the field ``agent``
  (the agent's name); ``center`` and ``radius`` are that agent's tube. Foxglove's plots and Raw
  Messages panel filter on it, e.g. ``/pinstt/state{agent=="a0"}.y[0]``.
* ``/pinstt/scene``: the workspace and the obstacles once (the first agent's), and per agent its
  start, target, tube ball, robots and rollout 0's trail, as entities named
  ``agent/<name>/start``, ``agent/<name>/target``, ``agent/<name>/tube``,
  ``agent/<name>/robot/<rollout>``, ``agent/<name>/trail/0``; each agent's tube and robots in
  its own colour (:data:`.foxglove_scene.AGENT_RGB`, the report's).
* ``/pinstt/summary``: ``summary`` and ``rollouts`` are the fleet's
  (:meth:`~pinstt_cli.sim.rollout_metrics.FleetRollouts.summary` and ``metrics``); the pairs
  add ``fleet``, the separation arrays (``FleetRollouts.fleet_dict``), and ``agents``, one
  entry per agent: ``agent``, ``summary``, ``rollouts`` and ``run``, as one robot's log has them.
* The metadata adds ``separation_m`` and ``agent_seeds`` (JSON list); ``tube_sha256`` is the
  fleet's content hash.

The file is written atomically (pinstt_cli.atomic). :func:`~.mcap_read.read_rollouts` (in
:mod:`.mcap_read`, also importable from here) refuses files that are not MCAP, are truncated,
fail a CRC (chunks, data section, summary: every byte is covered), or lack the pinstt channels.
"""

from __future__ import annotations

import functools
import json
import math
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from .._version import __version__
from ..atomic import atomic_open
from ..sim.rollout_metrics import RUN_SCALARS
from . import state_arrays
from .foxglove_scene import (
    SCENE_PALETTE,
    agent_palette,
    grid_schema,
    map_grid,
    scene_update_schema,
)
from .mcap_read import (
    MAP_TOPIC,
    MCAP_MAGIC,
    METADATA_NAME,
    READS,
    SCENE_TOPIC,
    STATE_TOPIC,
    SUMMARY_TOPIC,
    RolloutLog,
    read_rollouts,
)
from .scene_text import SceneText, texts, xyz_columns
from .visit_scene import visit_branches, visit_parts, visit_schedule, visit_taus

DEFAULT_LOG_RATE = 50.0  # Hz of logged states for pinstt run (pinstt simulate --log-rate)
SCHEMA_VERSION = 6  # 6: the states attachment; 5: agents (fleets); 4: visits; 3: input_limits,
# saturation, effort_l1; 2: tube_sha256 is the tube's content hash (READS: the versions read)
RUN_FIELDS = RUN_SCALARS  # the run settings stored in the log's metadata
TRAIL_POINTS = 250  # the trail shows the last 250 scene samples (10 s at 25 Hz)

__all__ = [
    "DEFAULT_LOG_RATE",
    "MAP_TOPIC",
    "MCAP_MAGIC",
    "METADATA_NAME",
    "READS",
    "SCENE_TOPIC",
    "SCHEMA_VERSION",
    "STATE_SCHEMA",
    "STATE_TOPIC",
    "SUMMARY_SCHEMA",
    "SUMMARY_TOPIC",
    "RolloutLog",
    "log_metadata",
    "read_rollouts",
    "start_log",
    "write_rollouts",
]

_NUM = {"type": "number"}
_NUM_OR_NULL = {"type": ["number", "null"]}
_VEC = {"type": "array", "items": _NUM}
STATE_SCHEMA: dict[str, Any] = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "pinstt.State",
    "description": "One rollout's state at time t (s) (of agent `agent` in a fleet): plant "
    "state x, output y = x_1, input u held until the next sample, tube center/radius at t, "
    "normalized error e1 = ||y - c||/r, "
    "and the signed distance to the nearest obstacle (null without obstacles).",
    "type": "object",
    "properties": {
        "t": _NUM,
        "rollout": {"type": "integer", "minimum": 0},
        "agent": {"type": "string", "description": "the agent's name (fleets only)"},
        "x": _VEC,
        "y": _VEC,
        "u": _VEC,
        "center": _VEC,
        "radius": _NUM,
        "e1": _NUM_OR_NULL,
        "clearance": _NUM_OR_NULL,
    },
    "required": ["t", "rollout", "x", "y", "u", "center", "radius", "e1", "clearance"],
}
SUMMARY_SCHEMA: dict[str, Any] = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "pinstt.Summary",
    "description": "Aggregate and per-rollout T-RAS metrics of a simulate run.",
    "type": "object",
    "properties": {
        "schema_version": {"type": "integer"},
        "summary": {"type": "object"},
        "rollouts": {"type": "array", "items": {"type": "object"}},
        "certificate_status": {"type": ["string", "null"]},
        "run": {"type": "object", "description": "plant, n, order, dt, horizon, seed, ..."},
        "replans": {
            "type": "object",
            "description": "with simulation.surprises (docs/replan.md): every tube version "
            "(start time, certificate status, tube hash), the sensing and replan events with "
            "their switch times and latencies, where protection ended",
        },
    },
    "required": ["schema_version", "summary", "rollouts"],
}


# ----------------------------------------------------------------------------------------
# Writing
def _ns(t: float) -> int:
    return int(round(float(t) * 1e9))


def _fmt(v: float) -> str:
    return repr(v) if math.isfinite(v) else "null"


def _fmt_list(row: list[float]) -> str:
    return ",".join(map(_fmt, row))


def write_rollouts(
    path: str | Path,
    rollouts: Any,
    tube: Any = None,
    *,
    spec: Any = None,
    tube_sha256: str | None = None,
    certificate_status: str | None = None,
    speed_check: str | None = None,
    scene_rate: float = 25.0,
    scene_rollouts: int = 3,
    log_rate: float | None = None,
    log_start_ns: int = 0,
) -> Path:
    """Write ``rollouts`` (a :class:`~pinstt_cli.sim.rollout_metrics.Rollouts`, or a fleet's
    :class:`~pinstt_cli.sim.rollout_metrics.FleetRollouts`) as an MCAP log, atomically.

    ``spec`` defaults to ``tube.spec``. ``tube_sha256`` defaults to the tube's (or fleet's)
    content hash (``tube.sha256``); empty without a tube.
    ``certificate_status`` is the tube's verification status ("certified", "violated",
    "inconclusive"; None: no certificate); anything but "certified" adds a ``warning``.
    ``log_rate`` (Hz): states only at the recorded samples nearest to 0, 1/rate, ... and t_c
    (None: every recorded sample). ``log_start_ns``: the log time of t = 0 (ns since the Unix
    epoch; 0 shows as 1970 in Foxglove). Messages are converted one time step at a time and
    streamed to the file, so memory does not grow with the number of messages.
    """
    spec = spec if spec is not None else tube.spec
    from .. import geometry
    from ..sim.separation import pair_indices
    from ..spec import agent_specs

    ros = rollouts.agent_rollouts  # A >= 1 agents: one robot's is (rollouts,)
    subs = agent_specs(spec)
    first = ros[0]
    times = [float(v) for v in first.t]
    scene_idx = _scene_indices(first.t, scene_rate)
    scene_rows = list(range(min(scene_rollouts, rollouts.count)))
    taus = visit_taus(tube, spec)
    visits = json.dumps(
        [{"name": v["name"], "mode": v["mode"], "window": v["window"],
          "tau": None if taus is None else taus[q]} for q, v in enumerate(first.visits)]
    )  # fmt: skip
    fleet = _fleet_parts(rollouts, pair_indices(len(ros)), visits)
    meta = log_metadata(
        spec,
        tube_sha256 or (tube.sha256 if tube is not None else ""),
        rollouts,
        int(np.any([r.saturated for r in ros], axis=0).sum()),
        scene_rate=scene_rate,
        log_rate=log_rate,
        log_start_ns=log_start_ns,
        certificate_status=certificate_status,
        speed_check=speed_check,
        extra=fleet.fields,
        what=fleet.what,
    )
    state_set = None if log_rate is None else set(_scene_indices(first.t, log_rate))
    lasts = [[int(v) for v in r.last] for r in ros]
    ids = [int(v) for v in first.rollout_ids]
    with atomic_open(path, "wb") as fh:
        w, c_state, c_scene, c_sum, seq = start_log(fh, spec, meta, log_start_ns)
        scale = max(float(spec.task.min_radius), 1e-3)
        obstacles = geometry.Obstacles.from_task(spec.task)
        schedule = visit_schedule([times[k] for k in scene_idx], spec.task)
        branches = visit_branches(tube)
        period = 1.0 / scene_rate if scene_rate > 0 else 0.0
        scene_no = {k: q for q, k in enumerate(scene_idx)}
        scenes = SceneText(
            [(r, sub, ag.prefix, ag.palette) for r, sub, ag in zip(ros, subs, fleet.agents,
                                                                   strict=True)],
            obstacles, scene_rows, scale, [times[k] for k in scene_idx], scene_idx,
        )  # fmt: skip
        # rollout 0's trail point at every scene, serialized once each and spliced in (a
        # 250-point trail re-encoded in every scene message would dominate the writing time)
        trails = [_trail_points(r, scene_idx, lasts[a][0]) for a, r in enumerate(ros)]
        finite = all(bool(np.isfinite(r.x).all() and np.isfinite(r.u).all()) for r in ros)
        vec = str if finite else (lambda row: f"[{_fmt_list(row)}]")  # str(list) is JSON
        # the samples logged or drawn, in time order; the states made a block at a time
        shown = range(len(times)) if state_set is None else sorted(state_set | set(scene_idx))
        per_block = max(1, STATE_BLOCK // max(1, len(ros) * rollouts.count))
        for b0 in range(0, len(shown), per_block):
            block = shown[b0 : b0 + per_block]
            logged = [i for i in block if state_set is None or i in state_set]
            msgs = [_state_texts(r, logged, lasts[a], ids, vec, fleet.agents[a].field)
                    for a, r in enumerate(ros)]  # fmt: skip
            at = {i: j for j, i in enumerate(logged)}
            for i in block:
                t = times[i]
                ns = int(log_start_ns) + _ns(t)
                if i in at:
                    for agent in msgs:
                        for msg in agent[at[i]]:
                            w.add_message(c_state, ns, msg, ns, seq)
                            seq += 1
                q = scene_no.get(i)
                if q is None:
                    continue
                start = max(0, q + 1 - TRAIL_POINTS)
                points = [p[start : q + 1] for p in trails]
                visit_ents, deletions = (
                    visit_parts(ns, t, q, spec.task, schedule, period, taus, branches)
                    if schedule else ([], [])
                )  # fmt: skip
                text = scenes.message(ns, q, points, visit_ents, deletions)
                w.add_message(c_scene, ns, text.encode(), ns, seq)
                seq += 1
        summary = {
            "schema_version": SCHEMA_VERSION,
            "summary": rollouts.summary(),
            "rollouts": [rollouts.metrics(k) for k in range(rollouts.count)],
            "certificate_status": certificate_status,
            "run": {name: getattr(first, name) for name in RUN_FIELDS},
            **fleet.summary,
        }
        if "replans" in first.metadata:  # the tube versions and switches (docs/replan.md)
            summary["replans"] = first.metadata["replans"]
        end = int(log_start_ns) + _ns(times[-1])
        w.add_message(c_sum, end, _dump(summary), end, seq)
        logged = sorted(state_set) if state_set is not None else list(range(len(times)))
        blocks = state_arrays.encode(
            ros, ids, logged, [int(log_start_ns) + _ns(times[i]) for i in logged]
        )
        for b, data in enumerate(blocks or ()):  # the states as arrays, for readers
            name = f"{state_arrays.NAME}/{b}"  # (Foxglove plays the messages)
            w.add_attachment(0, end, name, state_arrays.MEDIA_TYPE, data)
        w.finish()
    return Path(path)


class _Agent(NamedTuple):
    """How an agent's messages name and colour it: the state's ``agent`` field (a JSON
    fragment), the entities' id prefix and the scene palette."""

    field: str
    prefix: str
    palette: Any


class _Fleet(NamedTuple):
    """What a log's agents and pairs are written as (:func:`_fleet_parts`)."""

    agents: list[_Agent]
    fields: dict[str, str]  # the metadata's, after the run's
    what: str  # what the warning calls the artifact
    summary: dict[str, Any]  # the summary's, after the run's


def _fleet_parts(ro: Any, pairs: np.ndarray, visits: str) -> _Fleet:
    """The agents' names and what their pairs add. No pairs (one robot): one unnamed agent (no
    ``agent`` field, ids without a prefix, the scene's own colours), ``agents`` null and its
    ``visits`` in the metadata, nothing in the summary. Pairs (a fleet): each agent by its name
    in its colour; the metadata's ``visits``, ``agents``, ``separation_m`` and ``agent_seeds``
    (in the order its logs have them), the summary's ``fleet`` (the pairs' separation) and
    ``agents`` (each agent's own summary, rollouts and run)."""
    if not len(pairs):
        lone = _Agent("", "", SCENE_PALETTE)
        return _Fleet([lone], {"agents": "null", "visits": visits}, "tube", {})
    agents = [
        _Agent(f'"agent":{json.dumps(name)},', f"agent/{name}/", agent_palette(a))
        for a, name in enumerate(ro.agents)
    ]
    fields = {
        "visits": visits,
        "agents": json.dumps(list(ro.agents)),
        "separation_m": repr(float(ro.separation_m)),
        "agent_seeds": json.dumps(list(ro.agent_seeds)),
    }
    sections = [
        {
            "agent": name,
            "summary": r.summary(),
            "rollouts": [r.metrics(k) for k in range(r.count)],
            "run": {f: getattr(r, f) for f in RUN_FIELDS},
        }
        for name, r in zip(ro.agents, ro.agent_rollouts, strict=True)
    ]
    return _Fleet(agents, fields, "fleet", {"fleet": ro.fleet_dict(), "agents": sections})


def log_metadata(
    spec: Any,
    tube_sha256: str,
    ro: Any,
    saturated: int,
    *,
    scene_rate: float,
    log_rate: float | None,
    log_start_ns: int,
    certificate_status: str | None,
    speed_check: str | None,
    extra: dict[str, str],
    what: str,
) -> dict[str, str]:
    """The ``pinstt`` metadata: the run settings of ``ro``'s first agent, ``ro``'s counts,
    then ``extra``, and the warning if ``what`` is not certified."""
    from ..spec import spec_sha256

    first = ro.agent_rollouts[0]
    certified = certificate_status == "certified"
    meta = {
        "schema_version": str(SCHEMA_VERSION),
        "spec_sha256": spec_sha256(spec),
        "tube_sha256": tube_sha256,
        "pinstt_version": __version__,
        "plant": first.plant,
        "rollouts": str(ro.count),
        "seed": str(ro.seed),
        "dt": repr(first.dt),
        "state_stride": str(max(first.record_every, 0)),
        "start_fraction": repr(float(first.start_fraction)),
        "scene_rate": repr(float(scene_rate)),
        "log_rate": "all" if log_rate is None else repr(float(log_rate)),
        "log_start_ns": str(int(log_start_ns)),
        "certified": "true" if certified else "false",
        "certificate_status": certificate_status or "absent",
        "all_satisfied": "true" if ro.all_satisfied else "false",
        "input_limits": json.dumps(first.input_limits),
        "saturated_rollouts": str(saturated),
        **extra,
    }
    if speed_check:
        meta["speed_check"] = speed_check
    if not certified:
        meta["warning"] = (
            f"the {what} is not certified (certificate "
            f"{certificate_status or 'absent'}): the rollouts are evidence, not a proof"
        )
    return meta


def start_log(fh: Any, spec: Any, meta: dict[str, str], log_start_ns: int) -> tuple:
    """An MCAP writer on ``fh`` with the channels, ``meta`` and the task's map (if any):
    (writer, state channel, scene channel, summary channel, next sequence number)."""
    from mcap.writer import CompressionType, Writer

    w = Writer(fh, compression=CompressionType.ZSTD, enable_data_crcs=True)
    w.start(profile="", library=f"pinstt {__version__}")
    s_state = w.register_schema("pinstt.State", "jsonschema", _schema_data("state"))
    s_scene = w.register_schema("foxglove.SceneUpdate", "jsonschema", _schema_data("scene"))
    s_sum = w.register_schema("pinstt.Summary", "jsonschema", _schema_data("summary"))
    c_state = w.register_channel(STATE_TOPIC, "json", s_state)
    c_scene = w.register_channel(SCENE_TOPIC, "json", s_scene)
    c_sum = w.register_channel(SUMMARY_TOPIC, "json", s_sum)
    w.add_metadata(METADATA_NAME, meta)
    seq = 0
    if spec.task.grid_map is not None:
        s_map = w.register_schema("foxglove.Grid", "jsonschema", _schema_data("grid"))
        c_map = w.register_channel(MAP_TOPIC, "json", s_map)
        start = int(log_start_ns)
        w.add_message(c_map, start, _dump(map_grid(start, spec.task.grid_map)), start, seq)
        seq += 1
    return w, c_state, c_scene, c_sum, seq


STATE_BLOCK = 512  # state messages made at once (bounded memory: a block, not the log)


def _texts(values: Any) -> list[str]:
    """The JSON text of each of ``values`` (a float array) as :func:`_fmt` writes it: repr,
    "null" for a value that is not finite; one pass over the list's text
    (:func:`~.scene_text.texts`)."""
    vals = values.tolist()
    out = texts(vals)
    if not all(map(math.isfinite, vals)):
        out = [s if math.isfinite(v) else "null" for s, v in zip(out, vals, strict=True)]
    return out


def _state_texts(
    ro: Any, logged: list[int], last: list[int], ids: list[int], vec: Any, agent: str = ""
) -> list[list[bytes]]:
    """Per recorded sample of ``logged``, its state messages (one per rollout still running;
    ``agent``: the field that names the agent, a JSON fragment, "" for one robot's). Only the
    rollouts still running at the first of them are taken from the arrays."""
    if not logged:
        return []
    rows = [row for row in range(ro.count) if last[row] >= logged[0]]
    if not rows:
        return [[] for _ in logged]
    idx = np.asarray(logged, dtype=np.intp)
    at = np.ix_(np.asarray(rows, dtype=np.intp), idx)
    n = ro.n
    xs, us = ro.x[at].tolist(), ro.u[at].tolist()
    size = idx.size  # e1 and clearance of the p-th of rows at the j-th sample: [p * size + j]
    e1s, cls = _texts(ro.e1[at].reshape(-1)), _texts(ro.clearance[at].reshape(-1))
    ts, radii = _texts(ro.t[idx]), _texts(ro.radius[idx])
    centers = [vec(c) for c in ro.center[idx].tolist()]
    out = []
    for j, i in enumerate(logged):
        tpart = f'{{"t":{ts[j]},{agent}"rollout":'
        cpart = f',"center":{centers[j]},"radius":{radii[j]},"e1":'
        out.append([
            f'{tpart}{ids[row]},"x":{vec(x)},"y":{vec(x[:n])},"u":{vec(us[p][j])}'
            f'{cpart}{e1s[p * size + j]},"clearance":{cls[p * size + j]}}}'.encode()
            for p, row in enumerate(rows) if i <= last[row] for x in (xs[p][j],)
        ])  # fmt: skip
    return out


def _trail_points(ro: Any, scene_idx: list[int], last: int) -> list[str]:
    """Rollout row 0's position at each scene (where it stopped after ``last``) as the trail's
    JSON points, ``json.dumps(vec3(x), separators=(",", ":"))`` (NaN, Infinity as json writes
    them: the trail's template refuses them)."""
    at = np.minimum(np.asarray(scene_idx, dtype=np.intp), last)
    cols = [texts(c) if all(map(math.isfinite, c)) else [json.dumps(v) for v in c]
            for c in xyz_columns(ro.x[0, at, : ro.n])]  # fmt: skip
    return [f'{{"x":{x},"y":{y},"z":{z}}}' for x, y, z in zip(*cols, strict=True)]


_SCHEMAS = {  # a channel's schema, by what _schema_data is asked
    "state": lambda: STATE_SCHEMA,
    "summary": lambda: SUMMARY_SCHEMA,
    "scene": scene_update_schema,
    "grid": grid_schema,
}


@functools.cache
def _schema_data(which: str) -> bytes:
    """A channel's schema as the log embeds it (compact JSON), encoded once a process: the
    vendored Foxglove files are read and the schemas encoded once, not once per log."""
    return _dump(_SCHEMAS[which]())


def _dump(obj: Any) -> bytes:
    return json.dumps(obj, separators=(",", ":"), allow_nan=False).encode()


def _scene_indices(t: np.ndarray, rate: float) -> list[int]:
    """Recorded sample indices closest to the scene times 0, 1/rate, ..., and the last one."""
    if rate <= 0:
        return []
    want = np.arange(0.0, float(t[-1]) + 1e-12, 1.0 / rate)
    idx = np.unique(np.clip(np.searchsorted(t, want - 1e-12), 0, t.size - 1))
    out = [int(i) for i in idx]
    if out[-1] != t.size - 1:
        out.append(t.size - 1)
    return out
