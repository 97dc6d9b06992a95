"""Foxglove ``foxglove.SceneUpdate`` messages (JSON layout) for the rollout log's 3D scene,
and a task's occupancy-grid map as one ``foxglove.Grid``.

The messages follow Foxglove's official JSON Schemas of foxglove.SceneUpdate and foxglove.Grid,
vendored unchanged in ``foxglove_schemas/`` (the release is in its VERSION); the log embeds
those files as its channels' schemas, and a test validates every message against them.
Conventions: one frame ``world``; every entity's ``timestamp`` equals the message's log time; a
SpherePrimitive's ``size`` is its diameter; a 2-D task lies in the plane z = 0 (3-D shows the
first 3 axes). The scene shows the user's obstacles only: a map's thousands of boxes are the
Grid, sent once (:func:`map_grid`), not cubes in every scene.
"""

from __future__ import annotations

import json
import math
from typing import Any, NamedTuple

import numpy as np

FRAME = "world"
SCHEMA_DIR = "foxglove_schemas"  # Foxglove's official JSON Schemas, vendored (its README.md)


def foxglove_schema_text(name: str) -> str:
    """The vendored official JSON Schema of ``foxglove.<name>`` (e.g. "SceneUpdate", "Grid"),
    as the file's text: ``pinstt_cli/outputs/foxglove_schemas/<name>.json``, copied unchanged
    from the @foxglove/schemas release named in that folder's VERSION."""
    from importlib.resources import files

    return files(__package__).joinpath(SCHEMA_DIR, f"{name}.json").read_text(encoding="utf-8")


def scene_update_schema() -> dict[str, Any]:
    """Foxglove's official JSON Schema of foxglove.SceneUpdate (vendored)."""
    return json.loads(foxglove_schema_text("SceneUpdate"))


# ----------------------------------------------------------------------------------------
# Scene building blocks (Foxglove JSON layout)
def _stamp(ns: int) -> dict[str, int]:
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def vec3(p: Any) -> dict[str, float]:
    p = [float(v) for v in p][:3]
    p += [0.0] * (3 - len(p))
    return {"x": p[0], "y": p[1], "z": p[2]}


_IDENTITY = {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}


def _color(r: float, g: float, b: float, a: float) -> dict[str, float]:
    return {"r": r, "g": g, "b": b, "a": a}


def _pose(p: Any, orientation: dict[str, float] | None = None) -> dict[str, Any]:
    return {"position": vec3(p), "orientation": orientation or _IDENTITY}


def _sphere(center: Any, radius: float, color: dict[str, float]) -> dict[str, Any]:
    return _sphere_at(vec3(center), 2.0 * float(radius), color)  # Foxglove's size: diameter


def _sphere_at(pos: dict[str, float], d: float, color: dict[str, float]) -> dict[str, Any]:
    """A sphere at position ``pos`` (a Point3) of diameter ``d``: the numbers as given."""
    return {"pose": {"position": pos, "orientation": _IDENTITY}, "size": {"x": d, "y": d, "z": d},
            "color": color}  # fmt: skip


def _point(v: Any) -> dict[str, float]:
    return {"x": v[0], "y": v[1], "z": v[2]}


def _cube(center: Any, size: Any, color: dict[str, float]) -> dict[str, Any]:
    return {"pose": _pose(center), "size": vec3(size), "color": color}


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
TRAIL = _color(0.1, 0.1, 0.1, 0.9)


class Palette(NamedTuple):
    """An agent's colours in the scene: its tube ball, its robots (a failed one is red) and
    rollout 0's trail."""

    tube: dict[str, float] = TUBE
    robot: dict[str, float] = ROBOT
    trail: dict[str, float] = TRAIL


SCENE_PALETTE = Palette()  # one robot's (a one-robot task)
# each agent of a fleet in its own colour: the report's (figures.style.AGENT_COLOURS, tab10),
# as RGB in [0, 1]
AGENT_RGB = (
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


def agent_palette(a: int) -> Palette:
    """Agent ``a``'s colours (of :data:`AGENT_RGB`, cycling)."""
    r, g, b = AGENT_RGB[a % len(AGENT_RGB)]
    return Palette(_color(r, g, b, 0.25), _color(r, g, b, 1.0), _color(r, g, b, 0.9))


def _flat_size(size: list[float], n: int, thickness: float) -> list[float]:
    return [*size[:3], *([thickness] * max(0, 3 - n))]


def scene_update(
    ns: int,
    t: float,
    ro: Any,
    spec: Any,
    i: int,
    rows: list[int],
    obs: Any = None,
    palette: Palette = SCENE_PALETTE,
) -> dict:
    """The SceneUpdate at recorded sample i (time t, log time ns) for rollout rows ``rows`` of
    one robot's rollouts ``ro`` (an agent's, with its one-robot ``spec``), in ``palette``:
    :func:`fixed_entities`, :func:`tube_entity`, :func:`obstacle_entities` and
    :func:`robot_entities`, in that order."""
    from .. import geometry

    task = spec.task
    obs = geometry.Obstacles.from_task(task) if obs is None else obs
    own = range(min(obs.count, len(task.obstacles)))  # the user's come first; not the map's
    return {
        "deletions": [],
        "entities": [
            *fixed_entities(ns, task),
            tube_entity(ns, ro, i, palette),
            *obstacle_entities(ns, t, task, obs, own),
            *robot_entities(ns, ro, task, i, rows, palette),
        ],
    }


def _thin(task: Any) -> float:
    return 0.1 * max(float(task.min_radius), 1e-3)


def fixed_entities(ns: int, task: Any) -> list[dict]:
    """The workspace, start and target: the same at every time but for their timestamp."""
    ws = task.workspace
    if ws.box is not None:
        lo, hi = np.asarray(ws.box.lower), np.asarray(ws.box.upper)
        size = _flat_size(list(hi - lo), task.dim, _thin(task))
        space = _entity(ns, "workspace", cubes=[_cube((lo + hi) / 2, size, GREY)])
    else:
        space = _entity(ns, "workspace", spheres=[_sphere(ws.ball.center, ws.ball.radius, GREY)])
    target = _entity(ns, "target", spheres=[_sphere(task.target.center, task.target.radius, BLUE)])
    end = task.end_choice  # the end ball training chose (task.target.any_of, a free end)
    if end is not None:
        chosen = "free end" if end[0] == "free" else f"any_of member {end[1]}"
        target["metadata"] = [{"key": "chosen", "value": chosen}]
    return [
        space,
        _entity(ns, "start", spheres=[_sphere(task.start.center, task.start.radius, GREEN)]),
        target,
    ]


def tube_entity(ns: int, ro: Any, i: int, palette: Palette = SCENE_PALETTE) -> dict:
    """The tube ball B(c(t), r(t)) at recorded sample i."""
    return tube_layout(ns, tube_numbers(ro, i), palette)


def tube_numbers(ro: Any, i: int) -> list[float]:
    """The numbers the tube ball shows at recorded sample i: its centre's x, y, z, diameter."""
    return [*vec3(ro.center[i]).values(), 2.0 * float(ro.radius[i])]


def tube_layout(ns: int, nums: list[float], palette: Palette = SCENE_PALETTE) -> dict:
    """The tube ball's entity around :func:`tube_numbers`' numbers (put in as they are: the
    scene's text is made from this entity with stand-ins for them, outputs/scene_text.py)."""
    return _entity(ns, "tube", spheres=[_sphere_at(_point(nums), nums[3], palette.tube)])


def still_obstacles(obs: Any) -> set[int]:
    """The obstacles of ``obs`` that do not move (nor vanish): drawn the same at every time."""
    if obs.gone is not None:
        return set()
    osc, lin = obs._moving()
    return set(range(obs.count)) - {int(j) for j in (*osc, *lin, *obs.wp_index)}


def obstacle_entities(
    ns: int, t: float, task: Any, obs: Any, which: Any, pos: Any = None
) -> list[dict]:
    """The obstacles ``which`` (indices of ``obs``) at their positions at time t (``pos``:
    ``obs.position`` at t, (K, n), when the caller has it)."""
    which = list(which)
    if not which:
        return []
    pos = obs.position(np.asarray([t]))[0] if pos is None else pos
    return [obstacle_layout(ns, task, obs, j, obstacle_numbers(pos, j)) for j in which]


def obstacle_numbers(pos: Any, j: int) -> list[float]:
    """The numbers obstacle ``j`` shows at a time: its centre's x, y, z (``pos``: every
    obstacle's centre then, ``obs.position`` at that time, (K, n))."""
    return list(vec3(pos[j]).values())


def obstacle_layout(ns: int, task: Any, obs: Any, j: int, nums: list[float]) -> dict:
    """Obstacle ``j``'s entity around :func:`obstacle_numbers`' numbers (put in as they are:
    a moving obstacle's scene text is made from this entity with stand-ins for them,
    outputs/scene_text.py): a red box or ball of its size."""
    if obs.is_box[j]:
        size = _flat_size(list(2.0 * obs.half[j]), task.dim, _thin(task))
        pose = {"position": _point(nums), "orientation": _IDENTITY}
        prim = {"cubes": [{"pose": pose, "size": vec3(size), "color": RED}]}
    else:
        prim = {"spheres": [_sphere_at(_point(nums), 2.0 * float(obs.radius[j]), RED)]}
    return _entity(ns, f"obstacle/{obs.names[j]}", **prim)


def robot_entities(
    ns: int, ro: Any, task: Any, i: int, rows: list[int], palette: Palette = SCENE_PALETTE
) -> list[dict]:
    """The robots of rollout rows ``rows`` at recorded sample i (a stopped one where it
    stopped, red if it failed)."""
    scale = max(float(task.min_radius), 1e-3)
    ents = []
    for row in rows:
        nums, failed = robot_numbers(ro, task, i, row)
        eid = f"robot/{int(ro.rollout_ids[row])}"
        ents.append(robot_layout(ns, eid, nums, scale, RED if failed else palette.robot))
    return ents


def robot_numbers(ro: Any, task: Any, i: int, row: int) -> tuple[list[float], bool]:
    """The numbers rollout row ``row``'s robot shows at recorded sample i (its position's x,
    y, z and, for a plant with a heading, its heading quaternion's z and w), and whether it
    is drawn failed (red: stopped by a violation before sample i)."""
    k = min(i, int(ro.last[row]))
    nums = list(vec3(ro.x[row, k, : ro.n]).values())
    if ro.plant in HEADING_PLANTS:
        th = float(ro.x[row, k, 2])
        nums += [math.sin(th / 2), math.cos(th / 2)]
    return nums, not (ro.satisfied[row] or i <= ro.last[row])


def robot_layout(ns: int, eid: str, nums: list[float], scale: float,
                 color: dict[str, float]) -> dict:  # fmt: skip
    """A robot's entity around :func:`robot_numbers`' numbers (put in as they are): a ball
    and, with a heading, an arrow along it."""
    prims: dict[str, list] = {"spheres": [_sphere_at(_point(nums), 2.0 * (0.25 * scale), color)]}
    if len(nums) > 3:
        quat = {"x": 0.0, "y": 0.0, "z": nums[3], "w": nums[4]}
        prims["arrows"] = [
            {
                "pose": {"position": _point(nums), "orientation": quat},
                "shaft_length": 1.0 * scale,
                "shaft_diameter": 0.15 * scale,
                "head_length": 0.4 * scale,
                "head_diameter": 0.35 * scale,
                "color": color,
            }
        ]
    return _entity(ns, eid, **prims)


HEADING_PLANTS = ("omnidirectional_robot", "unicycle", "kinematic_bicycle")  # x[2] is theta


def trail_entity(
    ns: int, ro: Any, row: int, points: Any, scale: float, color: dict[str, float] = TRAIL
) -> dict:
    """Rollout ``row``'s trail: a LINE_STRIP through ``points`` (a list of Point3 dicts)."""
    line = {
        "type": 0,  # LINE_STRIP
        "pose": _pose([0.0, 0.0, 0.0]),
        "thickness": 0.05 * scale,
        "scale_invariant": False,
        "points": points,
        "color": color,
        "colors": [],
        "indices": [],
    }
    return _entity(ns, f"trail/{int(ro.rollout_ids[row])}", lines=[line])


# ----------------------------------------------------------------------------------------
# The map: one foxglove.Grid
OCCUPIED_VALUE = 100  # the Grid's "occupancy" field: 100 occupied, 0 free (as nav_msgs)


def grid_schema() -> dict[str, Any]:
    """Foxglove's official JSON Schema of foxglove.Grid (vendored; bytes as base64, Foxglove's
    JSON encoding)."""
    return json.loads(foxglove_schema_text("Grid"))


def map_grid(ns: int, grid: Any) -> dict[str, Any]:
    """The map (a :class:`~pinstt_cli.spec.occupancy.GridMap`) as a foxglove.Grid at log time
    ``ns``: one uint8 field ``occupancy`` (100 occupied, 0 free), rebuilt from the merged boxes.

    Grid rows run along +y from the pose (the map's lower-left corner), so the image's bottom
    row is the Grid's first.
    """
    import base64

    occ = grid.occupied()[::-1]  # image rows from the top -> Grid rows from the bottom
    data = np.where(occ, OCCUPIED_VALUE, 0).astype(np.uint8)
    h, w = data.shape
    return {
        "timestamp": _stamp(ns),
        "frame_id": FRAME,
        "pose": _pose([grid.origin[0], grid.origin[1], 0.0]),
        "column_count": int(w),
        "cell_size": {"x": float(grid.resolution), "y": float(grid.resolution)},
        "row_stride": int(w),
        "cell_stride": 1,
        "fields": [{"name": "occupancy", "offset": 0, "type": 1}],  # 1: UINT8
        "data": base64.b64encode(data.tobytes()).decode("ascii"),
    }
