"""The rollout log's scene messages as JSON text, with what does not move serialized once.

A scene at 25 Hz repeats the workspace, each agent's start and target and every still obstacle
with only their ``timestamp`` changed; building those dicts and encoding them again was most of
the scene's cost in a log of one rollout (docs/scaling.md, "Per-spec cost"). :class:`SceneText`
encodes each such entity once, at the first scene, keeps the text after its timestamp and
splices a new timestamp in front of it for every later scene. The bytes are exactly those of
``json.dumps(scene, separators=(",", ":"), allow_nan=False)`` of the dicts
:func:`~.foxglove_scene.scene_update` builds (a test compares them): a list of dicts encodes as
its members' encodings joined by commas, and an entity's ``timestamp`` is its first key. The
moving obstacles' positions are computed for every scene time at once (elementwise in t: the
same numbers), and one encoder serves every entity.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from itertools import chain
from typing import Any

import numpy as np

from .foxglove_scene import (
    HEADING_PLANTS,
    RED,
    _stamp,
    fixed_entities,
    obstacle_entities,
    obstacle_layout,
    robot_layout,
    still_obstacles,
    trail_entity,
    tube_layout,
)

_SHARED = ("workspace",)  # with the obstacles: drawn once, from the first agent


# json.dumps's, made once; no check for circular references (the scene's dicts are fresh
# trees: the same bytes, a tenth less time per entity)
_ENCODER = json.JSONEncoder(separators=(",", ":"), allow_nan=False, check_circular=False)


def dumps(obj: Any) -> str:
    """The log's compact JSON (no NaN): ``json.dumps(obj, separators=(",", ":"),
    allow_nan=False)`` without building an encoder per call."""
    return _ENCODER.encode(obj)


def texts(values: list[float]) -> list[str]:
    """Each float's ``repr`` (json's text of a finite float), in one pass: the text of the
    list cut at its separators (a float's repr holds no ", "). ``values`` must be Python
    floats (an array's ``.tolist()``, as every caller passes): a numpy scalar's str is
    ``np.float64(...)``, not JSON."""
    return str(values)[1:-1].split(", ") if values else []


def _stamp_text(ns: int) -> str:
    """``'{"timestamp":' + dumps(_stamp(ns))``: two ints, which JSON writes as Python does."""
    stamp = _stamp(int(ns))
    return f'{{"timestamp":{{"sec":{stamp["sec"]},"nsec":{stamp["nsec"]}}}'


_FAMILIES = ("7.{k:03d}5319642087e+301", "6.{k:03d}8427193051e+301")  # as repr writes them


def _stand_in(k: int, family: int = 0) -> float:
    """The k-th number stand-in of a template (of two families, whose texts are of one length):
    a float whose text (repr) is unlike any number an entity holds of its own (its sizes and
    colours)."""
    return float(_FAMILIES[family].format(k=k))


def _split(text: str, marks: dict[str, int]) -> tuple[list[str], list[int]]:
    """``text`` cut at every occurrence of a mark: the pieces between and each mark's slot."""
    pieces: list[str] = []
    slots: list[int] = []
    rest = text
    while True:
        at = [(rest.find(m), m) for m in marks if m in rest]
        if not at:
            break
        pos, mark = min(at)
        pieces.append(rest[:pos])
        slots.append(marks[mark])
        rest = rest[pos + len(mark) :]
    pieces.append(rest)
    return pieces, slots


class Template:
    """An entity's JSON text after its timestamp with its numbers left out, made once from
    ``tail_of`` (the text after the timestamp of the entity its layout function builds around
    given values) and filled with each scene's numbers as ``json`` writes them
    (``float.__repr__``; a number that is not finite raises ValueError, as
    ``json.dumps(..., allow_nan=False)`` does).

    The entity is built around two families of stand-ins (:func:`_stand_in`); the template is
    used only when both cut its text into the same pieces at the same slots, and every one of
    the ``count`` values has a slot: the marks are then exactly where the values go. A name
    or id prefix that holds a stand-in's text (any string is a valid name) would cut one text
    where the other is not cut; then every scene's entity is encoded with json from
    ``tail_of`` (the same bytes, slower)."""

    def __init__(self, tail_of: Callable[[list[Any]], str], count: int) -> None:
        self.tail_of = tail_of
        cuts = []
        for family in range(len(_FAMILIES)):
            stand = [_stand_in(k, family) for k in range(count)]
            cuts.append(_split(tail_of(stand), {repr(v): k for k, v in enumerate(stand)}))
        (pieces, slots), other = cuts[0], cuts[1:]
        self.exact = all(c == cuts[0] for c in other) and set(slots) == set(range(count))
        self.pieces, self.slots = pieces, slots
        self._format: str | None = None  # the pieces joined by %s (fill_all)

    def fill_all(self, cols: list[list[float]]) -> list[str]:
        """:meth:`fill` of each scene's numbers (``cols[k][q]``: value k at scene q; floats),
        all at once: every value's text by one ``repr`` of its column (:func:`texts`) and each
        scene's text by one ``%`` of the template. A template that is not exact, or a value
        that is not finite, is filled scene by scene (the same text, or the same error)."""
        if not self.exact or not all(map(math.isfinite, chain.from_iterable(cols))):
            return [self.fill(list(nums)) for nums in zip(*cols, strict=True)]
        if self._format is None:
            self._format = "%s".join(p.replace("%", "%%") for p in self.pieces)
        fmt, by_slot = self._format, [texts(cols[s]) for s in self.slots]
        return [fmt % vals for vals in zip(*by_slot, strict=True)]

    def fill(self, nums: list[float]) -> str:
        if not all(map(math.isfinite, nums)):
            raise ValueError(f"Out of range float values are not JSON compliant: {nums!r}")
        if not self.exact:
            return self.tail_of(nums)
        return self.splice([repr(float(v)) for v in nums])

    def splice(self, texts: list[str]) -> str:
        """The text with each slot's value's JSON text put in (a template that is exact)."""
        out = [self.pieces[0]]
        for slot, piece in zip(self.slots, self.pieces[1:], strict=True):
            out.append(texts[slot])
            out.append(piece)
        return "".join(out)


def agent_entities(ents: list[dict], prefix: str, first: bool) -> list[dict]:
    """An agent's entities of its one-robot scene with ids ``prefix``-ed; the shared ones
    (workspace, obstacles) as they are, and only from the first agent."""
    out = []
    for e in ents:
        if e["id"] in _SHARED or e["id"].startswith("obstacle/"):
            if first:
                out.append(e)
            continue
        out.append({**e, "id": prefix + e["id"]})
    return out


BLOCK_SCENES = 64  # scenes whose moving entities' texts are made at once (bounded memory)


def xyz_columns(a: Any) -> list[list[float]]:
    """The x, y, z columns of points ``a`` (S, n) as :func:`~.foxglove_scene.vec3` gives them
    (the first three coordinates, 0.0 for those a lower dimension lacks): Python floats."""
    cols = [a[:, d].tolist() for d in range(min(3, a.shape[1]))]
    return cols + [[0.0] * a.shape[0]] * (3 - len(cols))


class SceneText:
    """One log's scene messages as text. ``agents``: per agent (rollouts, one-robot spec,
    id prefix, palette); ``obs``: the task's obstacles (geometry.Obstacles); ``rows``: the
    rollout rows drawn as robots; ``scale``: the trail's thickness unit; ``times`` and
    ``samples``: the q-th scene is at time ``times[q]``, recorded sample ``samples[q]``.

    The moving entities (tube, obstacles, robots) are filled in for :data:`BLOCK_SCENES`
    scenes at once: their numbers taken from the arrays as whole columns (the numbers
    :func:`~.foxglove_scene.tube_numbers`, ``robot_numbers`` and ``obstacle_numbers`` give,
    elementwise the same) and written by :meth:`Template.fill_all`."""

    def __init__(self, agents: list[tuple[Any, Any, str, Any]], obs: Any, rows: list[int],
                 scale: float, times: Any, samples: Any) -> None:  # fmt: skip
        self.agents, self.obs, self.rows, self.scale = agents, obs, rows, scale
        self.still = still_obstacles(obs)
        self.times = np.asarray(times, dtype=float)
        self.samples = np.asarray(samples, dtype=np.intp)
        self._pos: Any = None  # the obstacles at every scene time, (Q, K, n), when some move
        # per agent, in scene order: a still entity's text after its timestamp (str), or
        # what is drawn anew each time: "tube", or a moving obstacle's index (int)
        self._plan: list[list[str | int]] | None = None
        self._templates: dict[tuple, Template] = {}  # the moving entities' (tube, robot, trail)
        self._block: tuple[int, list[list[list[str]]]] = (-1, [])  # (first scene, texts)

    def _tail(self, ent: dict, ns: int) -> str:
        text, head = dumps(ent), _stamp_text(ns)
        assert text.startswith(head)  # the timestamp is an entity's first key (_entity)
        return text[len(head) :]

    def _plans(self, ns: int, t: float) -> list[list[str | int]]:
        if self._plan is None:
            self._plan = []
            for a, (_ro, sub, prefix, _pal) in enumerate(self.agents):
                task, first = sub.task, a == 0
                own = range(min(self.obs.count, len(task.obstacles)))
                plan: list[str | int] = [
                    self._tail(e, ns)
                    for e in agent_entities(fixed_entities(ns, task), prefix, first)
                ]
                plan.append("tube")
                for j in own if first else ():  # the obstacles are the first agent's only
                    if j in self.still:
                        (e,) = obstacle_entities(ns, t, task, self.obs, [j])
                        plan.append(self._tail(e, ns))
                    else:
                        plan.append(j)
                self._plan.append(plan)
        return self._plan

    def _template(self, key: tuple, build: Callable[[list[Any]], dict], count: int,
                  ns: int) -> Template:  # fmt: skip
        """The template of ``key``: ``build`` makes its entity around ``count`` values."""
        if key not in self._templates:
            self._templates[key] = Template(lambda vals: self._tail(build(vals), ns), count)
        return self._templates[key]

    def _tubes(self, ns: int, a: int, ro: Any, idx: Any, prefix: str, pal: Any) -> list[str]:
        """The tube's texts at recorded samples ``idx``: centre x, y, z and diameter."""
        cols = [*xyz_columns(ro.center[idx]), (2.0 * ro.radius[idx]).tolist()]
        tpl = self._templates.get(("tube", a)) or self._template(
            ("tube", a), lambda v: {**tube_layout(ns, v, pal), "id": prefix + "tube"}, 4, ns
        )
        return tpl.fill_all(cols)

    def _robots(self, ns: int, a: int, ro: Any, task: Any, idx: Any, prefix: str, pal: Any,
                first: bool) -> list[list[str]]:  # fmt: skip
        """Per scene of ``idx`` (recorded samples), the robots' texts: per row its position
        (where it stopped after its last sample) and, with a heading, the heading
        quaternion's z and w; red after a violation stopped it."""
        scale = max(float(task.min_radius), 1e-3)
        out: list[list[str]] = [[] for _ in idx]
        for row in self.rows:
            last = int(ro.last[row])
            at = np.minimum(idx, last)
            cols = xyz_columns(ro.x[row, at, : ro.n])
            if ro.plant in HEADING_PLANTS:
                th = ro.x[row, at, 2].tolist()
                cols += [[math.sin(v / 2) for v in th], [math.cos(v / 2) for v in th]]
            failed = (idx > last) & (not ro.satisfied[row])
            for red in (False, True):
                which = np.flatnonzero(failed == red).tolist()
                if not which:
                    continue
                key = ("robot", a, row, red)
                if key not in self._templates:
                    eid, colour = f"robot/{int(ro.rollout_ids[row])}", RED if red else pal.robot

                    def build(v: list[Any], eid: str = eid, colour: dict = colour) -> dict:
                        ent = robot_layout(ns, eid, v, scale, colour)
                        return agent_entities([ent], prefix, first)[0]

                    self._template(key, build, len(cols), ns)
                filled = self._templates[key].fill_all([[c[q] for q in which] for c in cols])
                for q, text in zip(which, filled, strict=True):
                    out[q].append(text)
        return out

    def _trail(self, ns: int, a: int, ro: Any, prefix: str, pal: Any, first: bool) -> Template:
        """The trail's template: its one value is the list of points."""
        return self._templates.get(("trail", a)) or self._template(
            ("trail", a),
            lambda v: agent_entities([trail_entity(ns, ro, 0, v[0], self.scale, pal.trail)],
                                     prefix, first)[0],
            1, ns,
        )  # fmt: skip

    def _obstacles(self, ns: int, task: Any, j: int, qs: slice) -> list[str]:
        """Obstacle ``j``'s texts at the scenes ``qs``: its centre x, y, z."""
        if self._pos is None:  # every scene's positions at once (each obstacle's offset is
            self._pos = self.obs.position(self.times)  # elementwise in t: the same numbers)
        tpl = self._templates.get(("obstacle", j)) or self._template(
            ("obstacle", j), lambda v: obstacle_layout(ns, task, self.obs, j, v), 3, ns
        )
        return tpl.fill_all(xyz_columns(self._pos[qs, j]))

    def _texts(self, ns: int, q: int) -> list[list[str]]:
        """Per agent, the q-th scene's entity texts after their timestamps, in scene order
        (those of its block of scenes made at once)."""
        q0, done = self._block
        if not q0 <= q < q0 + len(done):
            q0 = q - q % BLOCK_SCENES
            qs = slice(q0, min(q0 + BLOCK_SCENES, self.samples.size))
            idx, count = self.samples[qs], qs.stop - q0
            done = [[] for _ in range(count)]
            for a, plan in enumerate(self._plans(ns, float(self.times[q]))):
                ro, sub, prefix, pal = self.agents[a]
                task, first = sub.task, a == 0
                cols = []  # per entity in scene order: its texts at every scene of the block
                for step in plan:
                    if isinstance(step, int):  # a moving obstacle: shared, never prefixed
                        cols.append(self._obstacles(ns, task, step, qs))
                    elif step == "tube":
                        cols.append(self._tubes(ns, a, ro, idx, prefix, pal))
                    else:
                        cols.append([step] * count)
                robots = self._robots(ns, a, ro, task, idx, prefix, pal, first)
                for k in range(count):
                    done[k].append([c[k] for c in cols] + robots[k])
            self._block = (q0, done)
        return done[q - q0]

    def message(self, ns: int, q: int, trails: list[list[str]], visit_ents: list[dict],
                deletions: list[dict]) -> str:  # fmt: skip
        """The q-th scene (log time ns); ``trails``: per agent, the JSON texts of rollout 0's
        trail points. Made by one join: a trail's points (most of a scene's bytes) are copied
        once into the message."""
        head = _stamp_text(ns)
        out = ['{"deletions":', dumps(deletions) if deletions else "[]", ',"entities":[']
        for a, ents in enumerate(self._texts(ns, q)):
            ro, _sub, prefix, pal = self.agents[a]
            if a:
                out.append(",")
            out.append(head + ("," + head).join(ents))  # each entity's text after its timestamp
            trail = self._trail(ns, a, ro, prefix, pal, a == 0)  # the points: spliced text
            if trail.exact and len(trail.pieces) == 2:  # one slot: the points' list
                out += ["," + head + trail.pieces[0] + "[", ",".join(trails[a]),
                        "]" + trail.pieces[1]]  # fmt: skip
            else:  # a prefix holding a stand-in's text: the points decoded and encoded again
                points = json.loads("[" + ",".join(trails[a]) + "]")
                out.append("," + head + trail.tail_of([points]))
        out.extend("," + dumps(e) for e in visit_ents)
        out.append("]}")
        return "".join(out)
