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
holds ``agents`` (JSON: null for one robot; a fleet's names, written by :mod:`.fleet_log`: one
state message per agent per rollout per logged step, each with the field ``agent``).

The file is written atomically (pinstt_cli.atomic). :func:`read_rollouts` refuses files that
are not MCAP, are truncated, fail a CRC (chunks, data section, summary: every byte is
covered), or lack the pinstt channels.
"""

from __future__ import annotations

import json
import math
import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._version import __version__
from ..atomic import atomic_open
from ..errors import ArtifactError
from ..sim.rollout_metrics import RUN_SCALARS
from .foxglove_scene import (
    grid_schema,
    map_grid,
    scene_update,
    scene_update_schema,
    trail_entity,
    vec3,
)
from .visit_scene import visit_parts, visit_schedule, visit_taus

DEFAULT_LOG_RATE = 50.0  # Hz of logged states for pinstt run (pinstt simulate --log-rate)
SCHEMA_VERSION = 5  # 5: agents (fleets, .fleet_log); 4: visits; 3: input_limits, saturation
READS = ("1", "2", "3", "4", "5")  # and effort_l1; 2: tube_sha256 is the tube's content hash
STATE_TOPIC, SCENE_TOPIC, SUMMARY_TOPIC = "/pinstt/state", "/pinstt/scene", "/pinstt/summary"
MAP_TOPIC = "/pinstt/map"  # a task's occupancy-grid map, one foxglove.Grid
METADATA_NAME = "pinstt"
RUN_FIELDS = RUN_SCALARS  # the run settings stored in the log's metadata
TRAIL_POINTS = 250  # the trail shows the last 250 scene samples (10 s at 25 Hz)
_POINTS = "@pinstt-trail-points@"  # placeholder replaced by the serialized trail
MCAP_MAGIC = b"\x89MCAP0\r\n"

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
    """Write ``rollouts`` (a :class:`~pinstt_cli.simulation.Rollouts`) as an MCAP log, atomically.

    ``spec`` defaults to ``tube.spec``. ``tube_sha256`` defaults to the tube's content hash
    (``tube.sha256``); empty without a tube.
    ``certificate_status`` is the tube's verification status ("certified", "violated",
    "inconclusive"; None: no certificate); anything but "certified" adds a ``warning``.
    ``log_rate`` (Hz): states only at the recorded samples nearest to 0, 1/rate, ... and t_c
    (None: every recorded sample). ``log_start_ns``: the log time of t = 0 (ns since the Unix
    epoch; 0 shows as 1970 in Foxglove). Messages are converted one time step at a time and
    streamed to the file, so memory does not grow with the number of messages.
    """
    spec = spec if spec is not None else tube.spec
    from .. import geometry

    ro = rollouts
    n = ro.n
    times = [float(v) for v in ro.t]
    scene_idx = _scene_indices(ro.t, scene_rate)
    scene_rows = list(range(min(scene_rollouts, ro.count)))
    taus = visit_taus(tube, spec)
    visits = json.dumps(
        [{"name": v["name"], "mode": v["mode"], "window": v["window"],
          "tau": None if taus is None else taus[q]} for q, v in enumerate(ro.visits)]
    )  # fmt: skip
    meta = log_metadata(
        spec,
        tube_sha256 or (tube.sha256 if tube is not None else ""),
        ro,
        ro,
        int(ro.saturated.sum()),
        scene_rate=scene_rate,
        log_rate=log_rate,
        log_start_ns=log_start_ns,
        certificate_status=certificate_status,
        speed_check=speed_check,
        extra={"agents": "null", "visits": visits},  # a fleet's agents: JSON list (.fleet_log)
        what="tube",
    )
    state_set = None if log_rate is None else set(_scene_indices(ro.t, log_rate))
    last = [int(v) for v in ro.last]
    ids = [int(v) for v in ro.rollout_ids]
    with atomic_open(path, "wb") as fh:
        w, c_state, c_scene, c_sum, seq = start_log(fh, spec, meta, log_start_ns)
        scale = max(float(spec.task.min_radius), 1e-3)
        scene_set = set(scene_idx)
        trail: list[str] = []
        obstacles = geometry.Obstacles.from_task(spec.task)
        schedule = visit_schedule([times[k] for k in scene_idx], spec.task)
        period = 1.0 / scene_rate if scene_rate > 0 else 0.0
        scene_no = {k: q for q, k in enumerate(scene_idx)}
        finite = bool(np.isfinite(ro.x).all() and np.isfinite(ro.u).all())
        vec = str if finite else (lambda row: f"[{_fmt_list(row)}]")  # str(list) is JSON
        for i, t in enumerate(times):
            ns = int(log_start_ns) + _ns(t)
            if state_set is None or i in state_set:
                seq = _write_states(w, c_state, ns, seq, ro, i, last, ids, vec)
            if i in scene_set:
                # the trail's points are serialized once each and spliced in (a 250-point
                # trail re-encoded in every scene message would dominate the writing time)
                x0 = ro.x[0, min(i, last[0]), :n].tolist()
                trail.append(json.dumps(vec3(x0), separators=(",", ":")))
                scene = scene_update(ns, t, ro, spec, i, scene_rows, obstacles)
                scene["entities"].append(trail_entity(ns, ro, 0, _POINTS, scale))
                ents, dels = visit_parts(ns, t, scene_no[i], spec.task, schedule, period, taus)
                scene["entities"].extend(ents)
                scene["deletions"].extend(dels)
                text = json.dumps(scene, separators=(",", ":"), allow_nan=False)
                points = "[" + ",".join(trail[-TRAIL_POINTS:]) + "]"
                w.add_message(c_scene, ns, text.replace(f'"{_POINTS}"', points).encode(), ns, seq)
                seq += 1
        summary = {
            "schema_version": SCHEMA_VERSION,
            "summary": ro.summary(),
            "rollouts": [ro.metrics(k) for k in range(ro.count)],
            "certificate_status": certificate_status,
            "run": {name: getattr(ro, name) for name in RUN_FIELDS},
        }
        end = int(log_start_ns) + _ns(times[-1])
        w.add_message(c_sum, end, _dump(summary), end, seq)
        w.finish()
    return Path(path)


def log_metadata(
    spec: Any,
    tube_sha256: str,
    ro: Any,
    whole: Any,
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
    """The ``pinstt`` metadata: ``ro``'s run settings (a fleet's: its first agent's), ``whole``'s
    counts (a FleetRollouts), then ``extra``, and the warning if ``what`` is not certified."""
    from ..spec import spec_sha256

    certified = certificate_status == "certified"
    meta = {
        "schema_version": str(SCHEMA_VERSION),
        "spec_sha256": spec_sha256(spec),
        "tube_sha256": tube_sha256,
        "pinstt_version": __version__,
        "plant": ro.plant,
        "rollouts": str(whole.count),
        "seed": str(whole.seed),
        "dt": repr(ro.dt),
        "state_stride": str(max(ro.record_every, 0)),
        "start_fraction": repr(float(ro.start_fraction)),
        "scene_rate": repr(float(scene_rate)),
        "log_rate": "all" if log_rate is None else repr(float(log_rate)),
        "log_start_ns": str(int(log_start_ns)),
        "certified": "true" if certified else "false",
        "certificate_status": certificate_status or "absent",
        "all_satisfied": "true" if whole.all_satisfied else "false",
        "input_limits": json.dumps(ro.input_limits),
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
    s_state = w.register_schema("pinstt.State", "jsonschema", _dump(STATE_SCHEMA))
    s_scene = w.register_schema("foxglove.SceneUpdate", "jsonschema", _dump(scene_update_schema()))
    s_sum = w.register_schema("pinstt.Summary", "jsonschema", _dump(SUMMARY_SCHEMA))
    c_state = w.register_channel(STATE_TOPIC, "json", s_state)
    c_scene = w.register_channel(SCENE_TOPIC, "json", s_scene)
    c_sum = w.register_channel(SUMMARY_TOPIC, "json", s_sum)
    w.add_metadata(METADATA_NAME, meta)
    seq = 0
    if spec.task.grid_map is not None:
        s_map = w.register_schema("foxglove.Grid", "jsonschema", _dump(grid_schema()))
        c_map = w.register_channel(MAP_TOPIC, "json", s_map)
        start = int(log_start_ns)
        w.add_message(c_map, start, _dump(map_grid(start, spec.task.grid_map)), start, seq)
        seq += 1
    return w, c_state, c_scene, c_sum, seq


def _write_states(
    w: Any,
    channel: int,
    ns: int,
    seq: int,
    ro: Any,
    i: int,
    last: list[int],
    ids: list[int],
    vec: Any,
    agent: str | None = None,
) -> int:
    """The state messages of recorded sample ``i`` (one per rollout still running; with the
    field ``agent`` when given); the next sequence number. Only this sample's rows become
    Python lists."""
    t = float(ro.t[i])
    xs, us = ro.x[:, i].tolist(), ro.u[:, i].tolist()
    e1s, cls = ro.e1[:, i].tolist(), ro.clearance[:, i].tolist()
    cpart = f'"center":{vec(ro.center[i].tolist())},"radius":{_fmt(float(ro.radius[i]))}'
    tpart = f'{{"t":{_fmt(t)},' + ("" if agent is None else f'"agent":{json.dumps(agent)},')
    tpart += '"rollout":'
    n = ro.n
    for row in range(ro.count):
        if i > last[row]:
            continue
        x = xs[row]
        msg = (
            f'{tpart}{ids[row]},"x":{vec(x)},"y":{vec(x[:n])},"u":{vec(us[row])},'
            f'{cpart},"e1":{_fmt(e1s[row])},"clearance":{_fmt(cls[row])}}}'
        )
        w.add_message(channel, ns, msg.encode(), ns, seq)
        seq += 1
    return seq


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


# ----------------------------------------------------------------------------------------
# Reading
@dataclass(frozen=True)
class RolloutLog:
    """A rollout log read back: metadata, the states as arrays, scenes and the summary.

    States (M messages, in log-time order): ``t`` (M,), ``rollout`` (M,), ``x`` (M, D), ``y``,
    ``u``, ``center`` (M, n), ``radius``, ``e1``, ``clearance`` (M,) (inf for null), ``agent``
    (M,) the agent's name ("" outside a fleet). ``scenes`` is a list of (log_time_ns,
    SceneUpdate dict). A fleet's log (``agents`` in the metadata) is read as a
    :class:`~pinstt_cli.sim.rollout_metrics.FleetRollouts` by
    :func:`pinstt_cli.outputs.fleet_log.fleet_rollouts`; :attr:`rollouts` refuses it.
    """

    metadata: dict[str, str]
    schemas: dict[str, str]  # topic -> schema name
    t: np.ndarray
    log_time: np.ndarray
    rollout: np.ndarray
    x: np.ndarray
    y: np.ndarray
    u: np.ndarray
    center: np.ndarray
    radius: np.ndarray
    e1: np.ndarray
    clearance: np.ndarray
    scenes: list[tuple[int, dict[str, Any]]] = field(default_factory=list)
    summary: dict[str, Any] = field(default_factory=dict)
    agent: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=str))

    @property
    def agents(self) -> list[str] | None:
        """A fleet log's agents (its metadata's ``agents``), None for one robot's."""
        names = json.loads(self.metadata.get("agents", "null"))
        return None if names is None else [str(a) for a in names]

    @property
    def rollouts(self) -> Any:
        """The run as a :class:`~pinstt_cli.simulation.Rollouts` (trajectories at the logged
        samples; a stopped rollout repeats its last logged state, as in simulate)."""
        from ..sim.simulation import METRIC_FIELDS, Rollouts

        if self.agents is not None:
            raise ValueError("a fleet's log: read it with outputs.fleet_log.fleet_rollouts")
        run = self.summary["run"]
        per = self.summary["rollouts"]
        ids = np.asarray([m["rollout"] for m in per], dtype=np.int64)
        times, first = np.unique(self.t, return_index=True)  # first message at each time
        last = np.zeros(ids.size, dtype=np.int64)
        rows = []
        for r in range(ids.size):
            sel = np.flatnonzero(self.rollout == ids[r])
            pos = np.searchsorted(times, self.t[sel])
            last[r] = pos.max() if pos.size else 0
            rows.append((sel, pos))

        def grid(values: np.ndarray) -> np.ndarray:
            out = np.zeros((ids.size, times.size, *values.shape[1:]))
            for r, (sel, pos) in enumerate(rows):
                out[r, pos] = values[sel]
                out[r, last[r] + 1 :] = out[r, last[r]]
            return out

        if "input_limits" not in run:  # before schema_version 3: no limits, nothing saturated
            run = {**run, "input_limits": None}
            old = {"effort_l1": math.nan, "u_max_inputs": [], "saturated_share": 0.0}
            per = [{**old, **m} for m in per]
        if "visits" not in run:  # before schema_version 4: no visits judged
            run = {**run, "visits": []}
            per = [{"visited": [], "visit_margin": [], **m} for m in per]
        kw: dict[str, Any] = {name: run[name] for name in RUN_FIELDS}
        for name in METRIC_FIELDS:
            vals = [m[name] for m in per]
            if name == "reason":
                kw[name] = tuple(vals)
            elif name == "visited":  # (K, V)
                kw[name] = np.asarray(vals, dtype=bool).reshape(len(vals), -1)
            elif vals and isinstance(vals[0], bool):
                kw[name] = np.asarray(vals, dtype=bool)
            else:
                kw[name] = np.asarray([math.inf if v is None else v for v in vals], dtype=float)
        return Rollouts(
            rollout_ids=ids,
            t=times,
            x=grid(self.x),
            u=grid(self.u),
            e1=grid(self.e1),
            clearance=grid(self.clearance),
            center=self.center[first],
            radius=self.radius[first],
            last=last,
            metadata=dict(self.metadata),
            **kw,
        )


def _crc_problem(fh: Any) -> str | None:
    """Why an MCAP file fails its data-section or summary CRC (None when both hold).

    The seeking reader checks only the chunks' CRCs; without this, the records outside the
    chunks (the ``pinstt`` metadata record: certified, warning, tube_sha256) and the summary
    would be read unchecked. A CRC of 0 means "not computed" (MCAP spec).
    """
    fh.seek(0, 2)
    size = fh.tell()
    foot = size - len(MCAP_MAGIC) - 29  # Footer: opcode, length, 2 x u64, u32 summary_crc
    if foot < len(MCAP_MAGIC):
        return "too short"
    fh.seek(foot)
    tail = fh.read(29 + len(MCAP_MAGIC))
    if tail[0] != 0x02 or tail[29:] != MCAP_MAGIC:
        return "no footer at the end"
    length, summary_start, _offset, summary_crc = struct.unpack_from("<QQQI", tail, 1)
    if length != 20 or summary_start > foot:
        return "damaged footer"
    end = summary_start or foot  # the data section ends with DataEnd just before this
    data_end = end - 13  # DataEnd: opcode, length (4), u32 data_section_crc
    if data_end < len(MCAP_MAGIC):
        return "no DataEnd record"
    fh.seek(data_end)
    rec = fh.read(13)
    if rec[0] != 0x0F or struct.unpack_from("<Q", rec, 1)[0] != 4:
        return "no DataEnd record before the summary"
    (data_crc,) = struct.unpack_from("<I", rec, 9)
    if data_crc and _crc32(fh, 0, data_end) != data_crc:
        return "data section CRC mismatch"
    if summary_crc and _crc32(fh, end, foot + 25) != summary_crc:
        return "summary CRC mismatch"
    return None


def _crc32(fh: Any, start: int, stop: int) -> int:
    fh.seek(start)
    crc, left = 0, stop - start
    while left > 0:
        block = fh.read(min(left, 1 << 20))
        if not block:
            break
        crc = zlib.crc32(block, crc)
        left -= len(block)
    return crc


def read_rollouts(path: str | Path) -> RolloutLog:
    """Read and check an MCAP rollout log; raises ArtifactError for anything else."""
    from mcap.reader import make_reader

    p = Path(path)
    try:
        with open(p, "rb") as fh:
            head = fh.read(len(MCAP_MAGIC))
            if head != MCAP_MAGIC:
                raise ArtifactError(f"{p}: not an MCAP file")
            why = _crc_problem(fh)
            if why is not None:
                raise ArtifactError(f"{p}: corrupt or truncated MCAP log ({why})")
            fh.seek(0)
            reader = make_reader(fh, validate_crcs=True)
            summary = reader.get_summary()
            if summary is None:
                raise ArtifactError(f"{p}: truncated MCAP log (no summary section)")
            metadata = {}
            for rec in reader.iter_metadata():
                if rec.name == METADATA_NAME:
                    metadata = dict(rec.metadata)
            schemas = {
                ch.topic: summary.schemas[ch.schema_id].name
                for ch in summary.channels.values()
                if ch.schema_id in summary.schemas
            }
            states: list[dict[str, Any]] = []
            log_times: list[int] = []
            scenes: list[tuple[int, dict[str, Any]]] = []
            result: dict[str, Any] = {}
            for _schema, channel, message in reader.iter_messages(log_time_order=False):
                data = json.loads(message.data)
                if channel.topic == STATE_TOPIC:
                    states.append(data)
                    log_times.append(message.log_time)
                elif channel.topic == SCENE_TOPIC:
                    scenes.append((message.log_time, data))
                elif channel.topic == SUMMARY_TOPIC:
                    result = data
    except ArtifactError:
        raise
    except OSError as exc:
        raise ArtifactError(f"{p}: cannot read: {exc.strerror or exc}") from None
    except Exception as exc:  # noqa: BLE001 - mcap raises many types on corrupt input
        raise ArtifactError(
            f"{p}: corrupt or truncated MCAP log ({type(exc).__name__}: {exc})"
        ) from None
    if not metadata:
        raise ArtifactError(f"{p}: no '{METADATA_NAME}' metadata record: not a pinstt rollout log")
    if metadata.get("schema_version") not in READS:
        raise ArtifactError(
            f"{p}: rollout log schema_version {metadata.get('schema_version')!r} is not "
            f"supported (this pinstt reads {' and '.join(READS)})"
        )
    for topic, name in (
        (STATE_TOPIC, "pinstt.State"),
        (SCENE_TOPIC, "foxglove.SceneUpdate"),
        (SUMMARY_TOPIC, "pinstt.Summary"),
    ):
        if schemas.get(topic) != name:
            raise ArtifactError(f"{p}: channel {topic} with schema {name} is missing")
    if not result:
        raise ArtifactError(f"{p}: no /pinstt/summary message")
    try:
        order = np.argsort(np.asarray(log_times, dtype=np.int64), kind="stable")
        states = [states[i] for i in order]

        def col(key: str, dtype: Any = float) -> np.ndarray:
            return np.asarray([math.inf if s[key] is None else s[key] for s in states], dtype=dtype)

        def mat(key: str) -> np.ndarray:
            return np.asarray([s[key] for s in states], dtype=float).reshape(len(states), -1)

        return RolloutLog(
            metadata=metadata,
            schemas=schemas,
            t=col("t"),
            log_time=np.asarray(log_times, dtype=np.int64)[order],
            rollout=col("rollout", np.int64),
            x=mat("x"),
            y=mat("y"),
            u=mat("u"),
            center=mat("center"),
            radius=col("radius"),
            e1=col("e1"),
            clearance=col("clearance"),
            scenes=sorted(scenes, key=lambda s: s[0]),
            summary=result,
            agent=np.asarray([str(s.get("agent", "")) for s in states], dtype=str),
        )
    except (KeyError, TypeError, ValueError) as exc:
        raise ArtifactError(f"{p}: malformed state message ({type(exc).__name__}: {exc})") from None
