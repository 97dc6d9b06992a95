"""``pinstt export --to ros2``: an MCAP file in ROS 2 message types that ``ros2 bag play``
and Foxglove read.

Written with mcap-ros2-support (Foxglove's ROS 2 profile of MCAP: the ``ros2msg`` schema
encoding and CDR serialization from the schema text), the message definitions vendored in
:mod:`.ros2_msgs`. Topics (a fleet's per agent under ``/pinstt/<agent>/``; one robot's
under ``/pinstt/``):

* ``tube/path`` (nav_msgs/msg/Path), one message at t = 0: the centre c(t_k) at every
  sample (``--rate``), each pose stamped t_k, frame ``--frame``; the orientation is the
  yaw of dc/dt (the direction of travel; the tube constrains the position only).
* ``tube/radius`` (std_msgs/msg/Float64MultiArray), one message at t = 0: r(t_k), aligned
  with the path's poses (layout: one dimension "sample").
* ``/pinstt/tube/markers`` (visualization_msgs/msg/MarkerArray), at every t_k: the tube's
  ball B(c, r) of every agent (namespace ``pinstt/tube``, id = agent index; a sphere in 3-D, a
  flat cylinder in 1-D and 2-D).
* ``/pinstt/obstacles`` (visualization_msgs/msg/MarkerArray): the static obstacles (a map's
  boxes too) once at t = 0, the moving ones at every t_k (namespace ``pinstt/obstacles``).

Times: log time and stamps are t (ns since the epoch 0, as pinstt simulate's logs). A
``pinstt`` metadata record holds the provenance. Positions are 3-D: a task with n > 3 is
refused.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ..atomic import atomic_open
from ..errors import InputError
from ..geometry import Obstacles
from .provenance import Provenance
from .ros2_msgs import CUBE, CYLINDER, FLOAT64_ARRAY, MARKER_ARRAY, PATH, SPHERE, msgdef
from .sampling import Samples

FLAT = 0.05  # m: the height of a 1-D / 2-D task's discs and boxes
TUBE_COLOR = {"r": 0.2, "g": 0.6, "b": 1.0, "a": 0.35}
OBSTACLE_COLOR = {"r": 0.9, "g": 0.3, "b": 0.2, "a": 0.8}


def _writer_class() -> Any:
    try:
        from mcap_ros2.writer import Writer
    except ImportError:
        raise InputError(
            "--to ros2 needs the optional dependency mcap-ros2-support: "
            "pip install 'pinstt[export]'"
        ) from None
    return Writer


def check_dim(n: int) -> None:
    if n > 3:
        raise InputError(f"--to ros2 writes 3-D poses, but the task has dimension {n}")


def _stamp(ns: int) -> dict[str, int]:
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def _ns(t: float) -> int:
    return int(round(t * 1e9))


def _point(v: np.ndarray) -> dict[str, float]:
    p = [float(x) for x in v[:3]] + [0.0] * (3 - min(3, v.size))
    return {"x": p[0], "y": p[1], "z": p[2]}


def _yaw_quaternions(dc: np.ndarray) -> list[dict[str, float]]:
    """The heading of the tube's velocity (x-y plane), held where it stops."""
    out, yaw = [], 0.0
    for v in dc:
        vx = float(v[0])
        vy = float(v[1]) if v.size > 1 else 0.0
        if math.hypot(vx, vy) > 1e-12:
            yaw = math.atan2(vy, vx)
        out.append({"x": 0.0, "y": 0.0, "z": math.sin(yaw / 2), "w": math.cos(yaw / 2)})
    return out


def _marker(
    ns: str,
    ident: int,
    kind: int,
    pos: np.ndarray,
    scale: tuple[float, float, float],
    color: dict[str, float],
    stamp: dict[str, int],
    frame: str,
) -> dict[str, Any]:
    header = {"stamp": stamp, "frame_id": frame}
    return {
        "header": header,
        "ns": ns,
        "id": int(ident),
        "type": int(kind),
        "action": 0,
        "pose": {"position": _point(pos), "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}},
        "scale": {"x": float(scale[0]), "y": float(scale[1]), "z": float(scale[2])},
        "color": color,
        "lifetime": {"sec": 0, "nanosec": 0},
        "frame_locked": False,
        "points": [],
        "colors": [],
        "texture_resource": "",
        "texture": {"header": header, "format": "", "data": b""},
        "uv_coordinates": [],
        "text": "",
        "mesh_resource": "",
        "mesh_file": {"filename": "", "data": b""},
        "mesh_use_embedded_materials": False,
    }


def _ball(n: int, radius: float) -> tuple[int, tuple[float, float, float]]:
    """A ball's marker: a sphere in 3-D, a flat disc (cylinder) in 1-D and 2-D."""
    d = 2.0 * float(radius)
    return (SPHERE, (d, d, d)) if n == 3 else (CYLINDER, (d, d, FLAT))


def _obstacle_markers(
    obs: Obstacles, idx: np.ndarray, pos: np.ndarray, n: int, stamp: dict[str, int], frame: str
) -> list[dict[str, Any]]:
    out = []
    for j in idx:
        if obs.is_box[j]:
            size = [2.0 * float(h) for h in obs.half[j]] + [FLAT] * (3 - n)
            kind, scale = CUBE, (size[0], size[1], size[2])
        else:
            kind, scale = _ball(n, obs.radius[j])
        out.append(
            _marker("pinstt/obstacles", int(j), kind, pos[j], scale, OBSTACLE_COLOR, stamp, frame)
        )
    return out


def topic_names(names: list[str | None], idents: list[str]) -> list[str]:
    """The per-agent topic prefix: /pinstt (one robot) or /pinstt/<agent>."""
    return [
        "/pinstt" if name is None else f"/pinstt/{ident}"
        for name, ident in zip(names, idents, strict=True)
    ]


def write_ros2(
    path: Path,
    samples: list[Samples],
    names: list[str | None],
    idents: list[str],
    prov: Provenance,
    task: Any,
    frame: str,
) -> Path:
    """Write the log (see the module doc) atomically to ``path``."""
    writer_cls = _writer_class()
    n = samples[0].c.shape[1]
    check_dim(n)
    t = samples[0].t
    obs = Obstacles.from_task(task)
    moving = np.flatnonzero(
        (obs.omega != 0)
        | np.any(obs.velocity != 0, axis=1)
        | np.isin(np.arange(obs.count), obs.wp_index)
    )
    static = np.setdiff1d(np.arange(obs.count), moving)
    prefixes = topic_names(names, idents)
    with atomic_open(path, "wb") as fh:
        w = writer_cls(fh)
        sch_path = w.register_msgdef(PATH, msgdef(PATH))
        sch_arr = w.register_msgdef(FLOAT64_ARRAY, msgdef(FLOAT64_ARRAY))
        sch_mark = w.register_msgdef(MARKER_ARRAY, msgdef(MARKER_ARRAY))
        meta = {k: "" if v is None else str(v) for k, v in prov.to_dict().items()}
        meta["frame"] = frame
        meta["rate_hz"] = repr(float(1.0 / (t[1] - t[0]))) if t.size > 2 else ""
        meta["agents"] = ",".join("" if x is None else str(x) for x in names)
        meta["topics"] = ",".join(f"{p}/tube/path,{p}/tube/radius" for p in prefixes)
        w.add_metadata("pinstt", meta)
        start = _stamp(0)
        for pre, s in zip(prefixes, samples, strict=True):
            quats = _yaw_quaternions(s.dc)
            poses = [
                {
                    "header": {"stamp": _stamp(_ns(tk)), "frame_id": frame},
                    "pose": {"position": _point(ck), "orientation": q},
                }
                for tk, ck, q in zip(s.t, s.c, quats, strict=True)
            ]
            w.write_message(
                f"{pre}/tube/path",
                sch_path,
                {"header": {"stamp": start, "frame_id": frame}, "poses": poses},
                log_time=0,
                publish_time=0,
            )
            layout = {
                "dim": [{"label": "sample", "size": int(s.r.size), "stride": int(s.r.size)}],
                "data_offset": 0,
            }
            w.write_message(
                f"{pre}/tube/radius",
                sch_arr,
                {"layout": layout, "data": [float(v) for v in s.r]},
                log_time=0,
                publish_time=0,
            )
        pos0 = obs.position(np.array([0.0]))[0] if obs.count else None
        if static.size:
            w.write_message(
                "/pinstt/obstacles",
                sch_mark,
                {"markers": _obstacle_markers(obs, static, pos0, n, start, frame)},
                log_time=0,
                publish_time=0,
            )
        pos = obs.position(t) if moving.size else None
        for k, tk in enumerate(t):
            ns = _ns(float(tk))
            stamp = _stamp(ns)
            balls = []
            for a, s in enumerate(samples):
                kind, scale = _ball(n, s.r[k])
                balls.append(
                    _marker("pinstt/tube", a, kind, s.c[k], scale, TUBE_COLOR, stamp, frame)
                )
            w.write_message(
                "/pinstt/tube/markers", sch_mark, {"markers": balls}, log_time=ns, publish_time=ns
            )
            if moving.size:
                w.write_message(
                    "/pinstt/obstacles",
                    sch_mark,
                    {"markers": _obstacle_markers(obs, moving, pos[k], n, stamp, frame)},
                    log_time=ns,
                    publish_time=ns,
                )
        w.finish()
    return path
