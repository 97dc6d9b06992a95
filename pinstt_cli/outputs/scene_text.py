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
from typing import Any

import numpy as np

from .foxglove_scene import (
    RED,
    _stamp,
    fixed_entities,
    obstacle_entities,
    obstacle_layout,
    obstacle_numbers,
    robot_layout,
    robot_numbers,
    still_obstacles,
    trail_entity,
    tube_layout,
    tube_numbers,
)

_SHARED = ("workspace",)  # with the obstacles: drawn once, from the first agent


# json.dumps's, made once; no check for circular references (the scene's dicts are fresh
# trees: the same bytes, a tenth less time per entity)
_ENCODER = json.JSONEncoder(separators=(",", ":"), allow_nan=False, check_circular=False)


def dumps(obj: Any) -> str:
    """The log's compact JSON (no NaN): ``json.dumps(obj, separators=(",", ":"),
    allow_nan=False)`` without building an encoder per call."""
    return _ENCODER.encode(obj)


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


class SceneText:
    """One log's scene messages as text. ``agents``: per agent (rollouts, one-robot spec,
    id prefix, palette); ``obs``: the task's obstacles (geometry.Obstacles); ``rows``: the
    rollout rows drawn as robots; ``scale``: the trail's thickness unit."""

    def __init__(self, agents: list[tuple[Any, Any, str, Any]], obs: Any, rows: list[int],
                 scale: float, times: Any) -> None:  # fmt: skip
        """``times``: the scenes' times (the q-th scene is at ``times[q]``)."""
        self.agents, self.obs, self.rows, self.scale = agents, obs, rows, scale
        self.still = still_obstacles(obs)
        self.times = np.asarray(times, dtype=float)
        self._pos: Any = None  # the obstacles at every scene time, (Q, K, n), when some move
        # per agent, in scene order: a still entity's text after its timestamp (str), or
        # what is drawn anew each time: "tube", or a moving obstacle's index (int)
        self._plan: list[list[str | int]] | None = None
        self._templates: dict[tuple, Template] = {}  # the moving entities' (tube, robot, trail)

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

    def _tube(self, ns: int, a: int, ro: Any, i: int, prefix: str, pal: Any) -> str:
        nums = tube_numbers(ro, i)
        tpl = self._templates.get(("tube", a)) or self._template(
            ("tube", a), lambda v: {**tube_layout(ns, v, pal), "id": prefix + "tube"},
            len(nums), ns,
        )  # fmt: skip
        return tpl.fill(nums)

    def _robots(self, ns: int, a: int, ro: Any, task: Any, i: int, prefix: str, pal: Any,
                first: bool) -> list[str]:  # fmt: skip
        scale = max(float(task.min_radius), 1e-3)
        out = []
        for row in self.rows:
            nums, failed = robot_numbers(ro, task, i, row)
            key = ("robot", a, row, failed)
            if key not in self._templates:
                eid, colour = f"robot/{int(ro.rollout_ids[row])}", RED if failed else pal.robot

                def build(v: list[Any], eid: str = eid, colour: dict = colour) -> dict:
                    ent = robot_layout(ns, eid, v, scale, colour)
                    return agent_entities([ent], prefix, first)[0]

                self._template(key, build, len(nums), ns)
            out.append(self._templates[key].fill(nums))
        return out

    def _trail(self, ns: int, a: int, ro: Any, prefix: str, pal: Any, first: bool) -> Template:
        """The trail's template: its one value is the list of points."""
        return self._templates.get(("trail", a)) or self._template(
            ("trail", a),
            lambda v: agent_entities([trail_entity(ns, ro, 0, v[0], self.scale, pal.trail)],
                                     prefix, first)[0],
            1, ns,
        )  # fmt: skip

    def _obstacle(self, ns: int, task: Any, j: int, pos: Any) -> str:
        nums = obstacle_numbers(pos, j)
        tpl = self._templates.get(("obstacle", j)) or self._template(
            ("obstacle", j), lambda v: obstacle_layout(ns, task, self.obs, j, v), len(nums), ns
        )
        return tpl.fill(nums)

    def _positions(self, q: int) -> Any:
        """The obstacles at the q-th scene's time: every scene's at once (each obstacle's
        offset is elementwise in t, so the same numbers as one time at a time)."""
        if self._pos is None:
            self._pos = self.obs.position(self.times)
        return self._pos[q]

    def message(self, ns: int, q: int, i: int, trails: list[str],
                visit_ents: list[dict], deletions: list[dict]) -> str:  # fmt: skip
        """The q-th scene, at recorded sample i (log time ns); ``trails``: per agent, the
        JSON text of rollout 0's trail points."""
        t = float(self.times[q])
        head = _stamp_text(ns)
        parts: list[str] = []
        for a, plan in enumerate(self._plans(ns, t)):
            ro, sub, prefix, pal = self.agents[a]
            task, first = sub.task, a == 0
            pos = self._positions(q) if any(isinstance(j, int) for j in plan) else None
            for step in plan:
                if isinstance(step, int):  # a moving obstacle: shared, never prefixed
                    parts.append(head + self._obstacle(ns, task, step, pos))
                elif step == "tube":
                    parts.append(head + self._tube(ns, a, ro, i, prefix, pal))
                else:
                    parts.append(head + step)
            parts.extend(head + r for r in self._robots(ns, a, ro, task, i, prefix, pal, first))
            trail = self._trail(ns, a, ro, prefix, pal, first)  # the points: spliced text
            if trail.exact:
                parts.append(head + trail.splice([trails[a]]))
            else:  # a prefix holding a stand-in's text: the points decoded and encoded again
                parts.append(head + trail.tail_of([json.loads(trails[a])]))
        parts.extend(dumps(e) for e in visit_ents)
        return '{"deletions":' + dumps(deletions) + ',"entities":[' + ",".join(parts) + "]}"
