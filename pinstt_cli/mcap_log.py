"""The rollout log: one MCAP file (JSON messages) that Foxglove plays back in its 3D panel.

Channels (message encoding ``json``, schemas in JSON Schema):

* ``/pinstt/state`` (schema ``pinstt.State``): one message per recorded sample per rollout at
  log time t (ns): ``{"t", "rollout", "x", "y", "u", "center", "radius", "e1", "clearance"}``
  (``clearance`` is null without obstacles). A stopped rollout has no messages after it stopped.
* ``/pinstt/scene`` (schema ``foxglove.SceneUpdate``, Foxglove's JSON layout) at ``scene_rate``
  Hz: the workspace, start and target balls, the tube ball B(c(t), r(t)), the obstacles at their
  positions at t, the robot of the first ``scene_rollouts`` rollouts and rollout 0's trail; all
  in frame ``world`` with every entity's ``timestamp`` equal to the message's log time. A
  SpherePrimitive's ``size`` is its diameter. 2-D tasks lie in the plane z = 0.
* ``/pinstt/summary`` (schema ``pinstt.Summary``): one message at t_c with
  ``Rollouts.summary()`` and every rollout's metrics.

A metadata record ``pinstt`` holds spec_sha256, tube_sha256, pinstt_version, plant, rollouts,
seed, dt, state_stride, scene_rate, certified ("true"/"false") and certificate_status, plus
``warning`` when the tube is not certified.

The file is written atomically (pinstt_cli.atomic). :func:`read_rollout_log` refuses files
that are not MCAP, are truncated, fail their CRCs, or lack the pinstt channels.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ._version import __version__
from .atomic import atomic_open
from .errors import ArtifactError

SCHEMA_VERSION = 1
STATE_TOPIC, SCENE_TOPIC, SUMMARY_TOPIC = "/pinstt/state", "/pinstt/scene", "/pinstt/summary"
METADATA_NAME = "pinstt"
RUN_FIELDS = (
    "plant",
    "n",
    "order",
    "dt",
    "horizon",
    "seed",
    "steps",
    "record_every",
    "disturbance",
    "start_fraction",
)
TRAIL_POINTS = 250  # the trail shows the last 250 scene samples (10 s at 25 Hz)
FRAME = "world"
MCAP_MAGIC = b"\x89MCAP0\r\n"

_NUM = {"type": "number"}
_NUM_OR_NULL = {"type": ["number", "null"]}
_VEC = {"type": "array", "items": _NUM}
STATE_SCHEMA: dict[str, Any] = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "pinstt.State",
    "description": "One rollout's state at time t (s): plant state x, output y = x_1, input u "
    "held until the next sample, tube center/radius at t, normalized error e1 = ||y - c||/r, "
    "and the signed distance to the nearest obstacle (null without obstacles).",
    "type": "object",
    "properties": {
        "t": _NUM,
        "rollout": {"type": "integer", "minimum": 0},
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


def _obj(title: str, props: dict[str, Any]) -> dict[str, Any]:
    return {"title": title, "type": "object", "properties": props, "required": list(props)}


def scene_update_schema() -> dict[str, Any]:
    """JSON Schema of the foxglove.SceneUpdate fields pinstt writes (Foxglove's field names)."""
    time_ = _obj("time", {"sec": {"type": "integer", "minimum": 0}, "nsec": {"type": "integer"}})
    dur = _obj("duration", {"sec": {"type": "integer"}, "nsec": {"type": "integer"}})
    vec3 = _obj("foxglove.Vector3", {"x": _NUM, "y": _NUM, "z": _NUM})
    point = _obj("foxglove.Point3", {"x": _NUM, "y": _NUM, "z": _NUM})
    quat = _obj("foxglove.Quaternion", {"x": _NUM, "y": _NUM, "z": _NUM, "w": _NUM})
    color = _obj("foxglove.Color", {"r": _NUM, "g": _NUM, "b": _NUM, "a": _NUM})
    pose = _obj("foxglove.Pose", {"position": vec3, "orientation": quat})
    arr = lambda item: {"type": "array", "items": item}  # noqa: E731
    sphere = _obj("foxglove.SpherePrimitive", {"pose": pose, "size": vec3, "color": color})
    cube = _obj("foxglove.CubePrimitive", {"pose": pose, "size": vec3, "color": color})
    line = _obj(
        "foxglove.LinePrimitive",
        {
            "type": {"type": "integer", "enum": [0, 1, 2]},
            "pose": pose,
            "thickness": _NUM,
            "scale_invariant": {"type": "boolean"},
            "points": arr(point),
            "color": color,
            "colors": arr(color),
            "indices": arr({"type": "integer", "minimum": 0}),
        },
    )
    arrow = _obj(
        "foxglove.ArrowPrimitive",
        {
            "pose": pose,
            "shaft_length": _NUM,
            "shaft_diameter": _NUM,
            "head_length": _NUM,
            "head_diameter": _NUM,
            "color": color,
        },
    )
    entity = _obj(
        "foxglove.SceneEntity",
        {
            "timestamp": time_,
            "frame_id": {"type": "string"},
            "id": {"type": "string"},
            "lifetime": dur,
            "frame_locked": {"type": "boolean"},
            "metadata": arr(
                _obj(
                    "foxglove.KeyValuePair",
                    {"key": {"type": "string"}, "value": {"type": "string"}},
                )
            ),
            "arrows": arr(arrow),
            "cubes": arr(cube),
            "spheres": arr(sphere),
            "cylinders": arr({"type": "object"}),
            "lines": arr(line),
            "triangles": arr({"type": "object"}),
            "texts": arr({"type": "object"}),
            "models": arr({"type": "object"}),
        },
    )
    deletion = {"type": "object"}
    schema = _obj("foxglove.SceneUpdate", {"deletions": arr(deletion), "entities": arr(entity)})
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["description"] = "An update to the entities displayed in a 3D scene"
    return schema


# ----------------------------------------------------------------------------------------
# Scene building blocks (Foxglove JSON layout)
def _stamp(ns: int) -> dict[str, int]:
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def _v3(p: Any) -> dict[str, float]:
    p = [float(v) for v in p][:3]
    p += [0.0] * (3 - len(p))
    return {"x": p[0], "y": p[1], "z": p[2]}


_IDENTITY = {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}


def _color(r: float, g: float, b: float, a: float) -> dict[str, float]:
    return {"r": r, "g": g, "b": b, "a": a}


def _pose(p: Any, orientation: dict[str, float] | None = None) -> dict[str, Any]:
    return {"position": _v3(p), "orientation": orientation or _IDENTITY}


def _sphere(center: Any, radius: float, color: dict[str, float]) -> dict[str, Any]:
    d = 2.0 * float(radius)  # Foxglove's size is the diameter
    return {"pose": _pose(center), "size": {"x": d, "y": d, "z": d}, "color": color}


def _cube(center: Any, size: Any, color: dict[str, float]) -> dict[str, Any]:
    return {"pose": _pose(center), "size": _v3(size), "color": color}


def _entity(ns: int, eid: str, **prims: list[dict[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {
        "timestamp": _stamp(ns),
        "frame_id": FRAME,
        "id": eid,
        "lifetime": {"sec": 0, "nsec": 0},
        "frame_locked": False,
        "metadata": [],
    }
    for key in ("arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts", "models"):
        out[key] = prims.get(key, [])
    return out


GREEN, BLUE, TUBE = (
    _color(0.1, 0.8, 0.2, 0.35),
    _color(0.1, 0.4, 0.9, 0.35),
    _color(1, 0.8, 0, 0.25),
)
RED, GREY, ROBOT = _color(0.9, 0.15, 0.1, 0.8), _color(0.6, 0.6, 0.6, 0.08), _color(0, 0, 0, 1)


def _flat_size(size: list[float], n: int, thickness: float) -> list[float]:
    return [*size[:3], *([thickness] * max(0, 3 - n))]


def scene_update(
    ns: int, t: float, ro: Any, spec: Any, i: int, rows: list[int], obs: Any = None
) -> dict:
    """The SceneUpdate at recorded sample i (time t, log time ns) for rollout rows ``rows``."""
    from . import geometry

    task = spec.task
    obs = geometry.Obstacles.from_task(task) if obs is None else obs
    n = task.dim
    ws = task.workspace
    scale = max(float(task.min_radius), 1e-3)
    thin = 0.1 * scale
    ents = []
    if ws.box is not None:
        lo, hi = np.asarray(ws.box.lower), np.asarray(ws.box.upper)
        size = _flat_size(list(hi - lo), n, thin)
        ents.append(_entity(ns, "workspace", cubes=[_cube((lo + hi) / 2, size, GREY)]))
    else:
        ents.append(
            _entity(ns, "workspace", spheres=[_sphere(ws.ball.center, ws.ball.radius, GREY)])
        )
    ents.append(
        _entity(ns, "start", spheres=[_sphere(task.start.center, task.start.radius, GREEN)])
    )
    ents.append(
        _entity(ns, "target", spheres=[_sphere(task.target.center, task.target.radius, BLUE)])
    )
    ents.append(_entity(ns, "tube", spheres=[_sphere(ro.center[i], ro.radius[i], TUBE)]))
    if obs.count:
        pos = obs.position(np.asarray([t]))[0]
        for j in range(obs.count):
            if obs.is_box[j]:
                size = _flat_size(list(2.0 * obs.half[j]), n, thin)
                prim = {"cubes": [_cube(pos[j], size, RED)]}
            else:
                prim = {"spheres": [_sphere(pos[j], obs.radius[j], RED)]}
            ents.append(_entity(ns, f"obstacle/{obs.names[j]}", **prim))
    for row in rows:
        k = min(i, int(ro.last[row]))
        y = ro.x[row, k, :n]
        color = ROBOT if (ro.satisfied[row] or i <= ro.last[row]) else RED
        prims: dict[str, list] = {"spheres": [_sphere(y, 0.25 * scale, color)]}
        if ro.plant == "omnidirectional_robot":
            th = float(ro.x[row, k, 2])
            quat = {"x": 0.0, "y": 0.0, "z": math.sin(th / 2), "w": math.cos(th / 2)}
            prims["arrows"] = [
                {
                    "pose": _pose(y, quat),
                    "shaft_length": 1.0 * scale,
                    "shaft_diameter": 0.15 * scale,
                    "head_length": 0.4 * scale,
                    "head_diameter": 0.35 * scale,
                    "color": color,
                }
            ]
        ents.append(_entity(ns, f"robot/{int(ro.rollout_ids[row])}", **prims))
    return {"deletions": [], "entities": ents}


def _trail(ns: int, ro: Any, row: int, points: list[dict[str, float]], scale: float) -> dict:
    line = {
        "type": 0,  # LINE_STRIP
        "pose": _pose([0.0, 0.0, 0.0]),
        "thickness": 0.05 * scale,
        "scale_invariant": False,
        "points": points,
        "color": _color(0.1, 0.1, 0.1, 0.9),
        "colors": [],
        "indices": [],
    }
    return _entity(ns, f"trail/{int(ro.rollout_ids[row])}", lines=[line])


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
    scene_rate: float = 25.0,
    scene_rollouts: int = 3,
) -> Path:
    """Write ``rollouts`` (a :class:`~pinstt_cli.simulation.Rollouts`) as an MCAP log, atomically.

    ``spec`` defaults to ``tube.spec``. ``tube_sha256`` is the checkpoint file's sha256.
    ``certificate_status`` is the tube's verification status ("certified", "violated",
    "inconclusive"; None: no certificate); anything but "certified" adds a ``warning``.
    """
    from .spec import spec_sha256 as _spec_sha

    spec = spec if spec is not None else tube.spec
    from mcap.writer import CompressionType, Writer

    from . import geometry

    ro = rollouts
    n = ro.n
    times = [float(v) for v in ro.t]
    scene_idx = _scene_indices(ro.t, scene_rate)
    scene_rows = list(range(min(scene_rollouts, ro.count)))
    certified = certificate_status == "certified"
    meta = {
        "schema_version": str(SCHEMA_VERSION),
        "spec_sha256": _spec_sha(spec),
        "tube_sha256": tube_sha256 or "",
        "pinstt_version": __version__,
        "plant": ro.plant,
        "rollouts": str(ro.count),
        "seed": str(ro.seed),
        "dt": repr(ro.dt),
        "state_stride": str(max(ro.record_every, 0)),
        "start_fraction": repr(float(ro.start_fraction)),
        "scene_rate": repr(float(scene_rate)),
        "certified": "true" if certified else "false",
        "certificate_status": certificate_status or "absent",
        "all_satisfied": "true" if ro.all_satisfied else "false",
    }
    if not certified:
        meta["warning"] = (
            "the tube is not certified (certificate "
            f"{certificate_status or 'absent'}): the rollouts are evidence, not a proof"
        )
    xs, us = ro.x.tolist(), ro.u.tolist()
    e1s, cls = ro.e1.tolist(), ro.clearance.tolist()
    centers, radii = ro.center.tolist(), ro.radius.tolist()
    last = [int(v) for v in ro.last]
    ids = [int(v) for v in ro.rollout_ids]
    with atomic_open(path, "wb") as fh:
        w = Writer(fh, compression=CompressionType.ZSTD)
        w.start(profile="", library=f"pinstt {__version__}")
        s_state = w.register_schema("pinstt.State", "jsonschema", _dump(STATE_SCHEMA))
        s_scene = w.register_schema(
            "foxglove.SceneUpdate", "jsonschema", _dump(scene_update_schema())
        )
        s_sum = w.register_schema("pinstt.Summary", "jsonschema", _dump(SUMMARY_SCHEMA))
        c_state = w.register_channel(STATE_TOPIC, "json", s_state)
        c_scene = w.register_channel(SCENE_TOPIC, "json", s_scene)
        c_sum = w.register_channel(SUMMARY_TOPIC, "json", s_sum)
        w.add_metadata(METADATA_NAME, meta)
        scale = max(float(spec.task.min_radius), 1e-3)
        scene_set = set(scene_idx)
        trail: list[dict[str, float]] = []
        obstacles = geometry.Obstacles.from_task(spec.task)
        finite = bool(np.isfinite(ro.x).all() and np.isfinite(ro.u).all())
        vec = str if finite else (lambda row: f"[{_fmt_list(row)}]")  # str(list) is JSON
        seq = 0
        for i, t in enumerate(times):
            ns = _ns(t)
            cpart = f'"center":{vec(centers[i])},"radius":{_fmt(radii[i])}'
            tpart = f'{{"t":{_fmt(t)},"rollout":'
            for row in range(ro.count):
                if i > last[row]:
                    continue
                x = xs[row][i]
                msg = (
                    f'{tpart}{ids[row]},"x":{vec(x)},"y":{vec(x[:n])},"u":{vec(us[row][i])},'
                    f'{cpart},"e1":{_fmt(e1s[row][i])},"clearance":{_fmt(cls[row][i])}}}'
                )
                w.add_message(c_state, ns, msg.encode(), ns, seq)
                seq += 1
            if i in scene_set:
                trail.append(_v3(xs[0][min(i, last[0])][:n]))
                scene = scene_update(ns, t, ro, spec, i, scene_rows, obstacles)
                scene["entities"].append(_trail(ns, ro, 0, trail[-TRAIL_POINTS:], scale))
                w.add_message(c_scene, ns, _dump(scene), ns, seq)
                seq += 1
        summary = {
            "schema_version": SCHEMA_VERSION,
            "summary": ro.summary(),
            "rollouts": [ro.metrics(k) for k in range(ro.count)],
            "certificate_status": certificate_status,
            "run": {name: getattr(ro, name) for name in RUN_FIELDS},
        }
        end = _ns(times[-1])
        w.add_message(c_sum, end, _dump(summary), end, seq)
        w.finish()
    return Path(path)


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
    ``u``, ``center`` (M, n), ``radius``, ``e1``, ``clearance`` (M,) (inf for null).
    ``scenes`` is a list of (log_time_ns, SceneUpdate dict).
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

    @property
    def rollouts(self) -> Any:
        """The run as a :class:`~pinstt_cli.simulation.Rollouts` (trajectories at the logged
        samples; a stopped rollout repeats its last logged state, as in simulate)."""
        from .simulation import METRIC_FIELDS, Rollouts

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

        kw: dict[str, Any] = {name: run[name] for name in RUN_FIELDS}
        for name in METRIC_FIELDS:
            vals = [m[name] for m in per]
            if name == "reason":
                kw[name] = tuple(vals)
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


def read_rollouts(path: str | Path) -> RolloutLog:
    """Read and check an MCAP rollout log; raises ArtifactError for anything else."""
    from mcap.reader import make_reader

    p = Path(path)
    try:
        with open(p, "rb") as fh:
            head = fh.read(len(MCAP_MAGIC))
            if head != MCAP_MAGIC:
                raise ArtifactError(f"{p}: not an MCAP file")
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
    if metadata.get("schema_version") != str(SCHEMA_VERSION):
        raise ArtifactError(
            f"{p}: rollout log schema_version {metadata.get('schema_version')!r} is not "
            f"supported (this pinstt reads {SCHEMA_VERSION})"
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
        )
    except (KeyError, TypeError, ValueError) as exc:
        raise ArtifactError(f"{p}: malformed state message ({type(exc).__name__}: {exc})") from None
