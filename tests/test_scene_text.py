"""outputs/scene_text: the scene messages with still entities encoded once are byte for byte
what encoding scene_update's dicts (plus the trail, agents prefixed) gives, for one robot with
still and moving obstacles interleaved and for a fleet of two (issue 30: per-spec cost)."""

from __future__ import annotations

import copy
import json
import math

from sim_helpers import BASE, straight_tube
from test_fleet import _fleet_yaml, _straight_fleet

from pinstt_cli import geometry
from pinstt_cli.outputs.foxglove_scene import (
    SCENE_PALETTE,
    agent_palette,
    scene_update,
    trail_entity,
    vec3,
)
from pinstt_cli.outputs.scene_text import SceneText, agent_entities
from pinstt_cli.sim.simulation import simulate
from pinstt_cli.spec import agent_specs, load_spec_text, spec_from_dict


def _old_scene(ns, t, i, ros, subs, prefixes, palettes, obs, trails) -> str:
    """What write_rollouts encoded before scene_text: each agent's scene_update dicts with
    its trail, prefixed, the whole scene encoded at once."""
    ents = []
    for a, (r, sub) in enumerate(zip(ros, subs, strict=True)):
        part = scene_update(ns, t, r, sub, i, [0, 1], obs, palettes[a])
        part["entities"].append(trail_entity(ns, r, 0, trails[a], 0.1, palettes[a].trail))
        ents.extend(agent_entities(part["entities"], prefixes[a], first=a == 0))
    return json.dumps({"deletions": [], "entities": ents}, separators=(",", ":"))


def _check(ros, subs, prefixes, palettes, obs) -> str:
    idx = list(range(0, len(ros[0].t), 7))
    times = [float(ros[0].t[i]) for i in idx]
    scenes = SceneText(list(zip(ros, subs, prefixes, palettes, strict=True)), obs, [0, 1], 0.1,
                       times, idx)  # fmt: skip
    for q, i in enumerate(idx):
        t, ns = times[q], 10**9 + int(round(times[q] * 1e9))
        pts = [[vec3(r.x[0, k, :2]) for k in range(0, i + 1, 5)] for r in ros]
        text = [[json.dumps(v, separators=(",", ":")) for v in p] for p in pts]
        got = scenes.message(ns, q, text, [], [])
        assert got == _old_scene(ns, t, i, ros, subs, prefixes, palettes, obs, pts)
    return got


def test_one_robot_with_still_and_moving_obstacles() -> None:
    data = copy.deepcopy(BASE)
    moving = {"name": "cart", "ball": {"center": [2.5, 0.6], "radius": 0.2},
              "motion": {"oscillate": {"axis": 0, "amplitude": 0.5, "period": 1.0}}}  # fmt: skip
    still = {"name": "crate", "box": {"lower": [0.2, 3.0], "upper": [0.6, 3.5]}}
    sliding = {"name": "door", "box": {"lower": [3.6, 3.6], "upper": [3.9, 4.4]},
               "motion": {"linear": {"velocity": [0.0, -0.3]}}}  # fmt: skip
    # rock (still), cart (moving ball), crate (still), door (moving box)
    data["task"]["obstacles"] += [moving, still, sliding]
    spec = spec_from_dict(data)
    ro = simulate(straight_tube(spec), rollouts=2, record_every=10)
    obs = geometry.Obstacles.from_task(spec.task)
    last = _check([ro], [spec], [""], [SCENE_PALETTE], obs)
    assert [e["id"] for e in json.loads(last)["entities"]][3:8] == [
        "tube", "obstacle/rock", "obstacle/cart", "obstacle/crate", "obstacle/door"]  # fmt: skip


def test_obstacle_entities_are_the_boxes_and_balls_at_their_positions() -> None:
    """obstacle_entities (what the moving obstacles' templates are made from) against the
    entity written out by hand: a red cube of the box's size (a thin one in 2-D) or a red ball
    of the obstacle's diameter, at its centre at time t."""
    from pinstt_cli.outputs.foxglove_scene import RED, obstacle_entities

    data = copy.deepcopy(BASE)
    data["task"]["obstacles"] += [
        {"name": "cart", "ball": {"center": [2.5, 0.6], "radius": 0.2},
         "motion": {"oscillate": {"axis": 0, "amplitude": 0.5, "period": 1.0}}},
        {"name": "door", "box": {"lower": [3.6, 3.6], "upper": [3.9, 4.4]},
         "motion": {"linear": {"velocity": [0.0, -0.3]}}},
    ]  # fmt: skip
    spec = spec_from_dict(data)
    obs = geometry.Obstacles.from_task(spec.task)
    t, ns, thin = 0.3, 1_300_000_007, 0.1 * float(spec.task.min_radius)
    cart, door = obs.count - 2, obs.count - 1
    got = obstacle_entities(ns, t, spec.task, obs, [cart, door])
    x = 2.5 + 0.5 * math.sin(2 * math.pi * t / 1.0)  # the oscillation's closed form
    ident = {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}
    assert got[0]["id"] == "obstacle/cart" and got[1]["id"] == "obstacle/door"
    (ball,) = got[0]["spheres"]
    assert abs(ball["pose"]["position"]["x"] - x) < 1e-12 and ball["pose"]["position"]["y"] == 0.6
    assert ball["pose"]["orientation"] == ident and ball["color"] == RED
    assert ball["size"] == {"x": 0.4, "y": 0.4, "z": 0.4} and got[0]["cubes"] == []
    (cube,) = got[1]["cubes"]
    pos = cube["pose"]["position"]
    assert abs(pos["x"] - 3.75) < 1e-12 and abs(pos["y"] - (4.0 - 0.3 * t)) < 1e-12
    assert pos["z"] == 0.0 and cube["pose"]["orientation"] == ident and cube["color"] == RED
    assert abs(cube["size"]["x"] - 0.3) < 1e-12 and abs(cube["size"]["y"] - 0.8) < 1e-12
    assert cube["size"]["z"] == thin and got[1]["spheres"] == []
    assert got[0]["timestamp"] == {"sec": 1, "nsec": 300_000_007}


def test_a_fleet_of_two() -> None:
    extra = "  obstacles:\n    - {name: post, ball: {center: [0, 4], radius: 0.5}}\n"
    spec = load_spec_text(_fleet_yaml([([-5, 1], [5, 1], 0.3), ([5, -1], [-5, -1], 0.3)],
                                      extra=extra))  # fmt: skip
    # dt 0.01 and every 2nd step: the 601 recorded samples of dt 0.001 and every 20th, in a
    # tenth of the steps (the scenes compared do not depend on the step; issue 23)
    fro = simulate(_straight_fleet(spec), spec, rollouts=2, dt=0.01, record_every=2)
    ros, subs = fro.agent_rollouts, agent_specs(spec)
    prefixes = [f"agent/{n}/" for n in fro.agents]
    palettes = [agent_palette(a) for a in range(len(ros))]
    last = _check(ros, subs, prefixes, palettes, geometry.Obstacles.from_task(spec.task))
    ids = [e["id"] for e in json.loads(last)["entities"]]
    assert ids.count("obstacle/post") == 1 and "agent/a1/robot/1" in ids


def test_templates_with_a_heading_and_a_failed_robot() -> None:
    """The robots' templates (omnidirectional: ball and heading arrow; one rollout stopped by
    leaving the tube, drawn red after it stopped) give the builders' bytes at every scene."""
    from sim_helpers import sim_spec

    spec = sim_spec("omnidirectional_robot", disturbance={"kind": "uniform", "bound": 3.0},
                    gains=[0.5])  # fmt: skip
    ro = simulate(straight_tube(spec), rollouts=2, seed=3, record_every=5)
    assert (ro.last < ro.t.size - 1).any()  # some robot failed: its red template is used
    _check([ro], [spec], [""], [SCENE_PALETTE], geometry.Obstacles.from_task(spec.task))


def test_a_template_refuses_what_json_refuses() -> None:
    import pytest

    from pinstt_cli.outputs.scene_text import Template

    def tail_of(v: list) -> str:
        return json.dumps({"a": v[0], "b": [v[1], v[0]]}, separators=(",", ":"))

    tpl = Template(tail_of, 2)
    assert tpl.exact and tpl.fill([0.1, -2.5e-300]) == '{"a":0.1,"b":[-2.5e-300,0.1]}'
    with pytest.raises(ValueError):
        tpl.fill([math.nan, 1.0])


def test_names_that_hold_a_stand_in() -> None:
    """Review F3: a moving obstacle's name or an agent's id prefix (any string is a valid
    name) that holds a stand-in's text is not taken as a number's slot: the template is not
    used and the entity is encoded with json, the builders' bytes (the reviewer's names)."""
    from pinstt_cli.outputs.scene_text import Template, _stand_in

    s0, s2, t1 = repr(_stand_in(0)), repr(_stand_in(2)), repr(_stand_in(0, 1))
    names = ["cart", s0, "x" + s2, 'q"\\\u00e9', t1 + s0]
    data = copy.deepcopy(BASE)
    data["task"]["obstacles"] = list(data["task"].get("obstacles", [])) + [
        {"name": name, "ball": {"center": [0.5 + 1.2 * k, 4.2], "radius": 0.2},
         "motion": {"oscillate": {"axis": 0, "amplitude": 0.3, "period": 1.0}}}
        for k, name in enumerate(names)
    ]  # fmt: skip
    spec = spec_from_dict(data)
    ro = simulate(straight_tube(spec), rollouts=2, record_every=10)
    obs = geometry.Obstacles.from_task(spec.task)
    last = _check([ro], [spec], [""], [SCENE_PALETTE], obs)
    assert {"obstacle/" + n for n in names} <= {e["id"] for e in json.loads(last)["entities"]}
    for prefix in (f"agent/{s0}/", f"agent/x{t1}/", f"{s2}{t1}/"):  # the tube's, robots', trail's
        _check([ro], [spec], [prefix], [SCENE_PALETTE], obs)
    # a name holding a mark: the two families cut its text apart, so no template
    assert not Template(lambda v: json.dumps([s0, v[0]]), 1).exact
    assert not Template(lambda v: json.dumps([t1, v[0]]), 1).exact
    assert Template(lambda v: json.dumps(["cart", v[0], v[0]]), 1).exact  # one value twice


# review F4: the bytes before the scene templates (bdd36c0's obstacle_entities), written out:
# a ball of radius 0.25 oscillating along x (2.5 + 0.5 sin(2 pi t), at t = 0.25: x = 3) and a
# box [3.5, 4] x [3.5, 4.5] sliding at -0.5 m/s in y (at t = 0.25: centre (3.75, 3.875)), in 2-D
# (the box's z: 0.1 min_radius)
_HEAD = '{"timestamp":{"sec":1,"nsec":250000007},"frame_id":"world","id":"obstacle/'
_REST = '"lifetime":{"sec":0,"nsec":0},"frame_locked":false,"metadata":[],"arrows":[],'
_POSE = '"orientation":{"x":0.0,"y":0.0,"z":0.0,"w":1.0}}'
_RED = '"color":{"r":0.9,"g":0.15,"b":0.1,"a":0.8}}]'
_TAIL = '"cylinders":[],"lines":[],"triangles":[],"texts":[],"models":[]}'
PINNED = [
    _HEAD + 'cart",' + _REST + '"cubes":[],"spheres":[{"pose":{"position":{"x":3.0,"y":0.6,'
    '"z":0.0},' + _POSE + ',"size":{"x":0.5,"y":0.5,"z":0.5},' + _RED + "," + _TAIL,
    _HEAD + 'door",' + _REST + '"cubes":[{"pose":{"position":{"x":3.75,"y":3.875,"z":0.0},'
    + _POSE + ',"size":{"x":0.5,"y":1.0,"z":0.010000000000000002},' + _RED + ',"spheres":[],'
    + _TAIL,
]  # fmt: skip


def test_moving_obstacles_bytes_pinned() -> None:
    """The moving box's and ball's entities, from obstacle_entities and in SceneText's
    message, are the bytes written above (key order included: json.loads would ignore it)."""
    from pinstt_cli.outputs.foxglove_scene import obstacle_entities
    from pinstt_cli.outputs.scene_text import dumps

    data = copy.deepcopy(BASE)
    data["task"]["obstacles"] = [
        {"name": "cart", "ball": {"center": [2.5, 0.6], "radius": 0.25},
         "motion": {"oscillate": {"axis": 0, "amplitude": 0.5, "period": 1.0}}},
        {"name": "door", "box": {"lower": [3.5, 3.5], "upper": [4.0, 4.5]},
         "motion": {"linear": {"velocity": [0.0, -0.5]}}},
    ]  # fmt: skip
    spec = spec_from_dict(data)
    obs = geometry.Obstacles.from_task(spec.task)
    ns = 1_250_000_007
    assert (
        dumps(obstacle_entities(ns, 0.25, spec.task, obs, [0, 1])) == "[" + ",".join(PINNED) + "]"
    )
    ro = simulate(straight_tube(spec), rollouts=1, record_every=50)
    scenes = SceneText([(ro, spec, "", SCENE_PALETTE)], obs, [0], 0.1, [0.25], [0])
    text = scenes.message(ns, 0, [[]], [], [])
    assert PINNED[0] + "," + PINNED[1] in text


def test_texts_and_fill_all_are_repr_and_fill() -> None:
    """texts: each float's repr (the awkward ones: -0.0, subnormal, huge, 1e16, 0.1 + 0.2);
    fill_all: fill of each scene's numbers, an exact template's and an inexact one's alike,
    and the same error for a value that is not finite."""
    import pytest

    from pinstt_cli.outputs.scene_text import Template, _stand_in, texts

    vals = [-0.0, 5e-324, 1.7976931348623157e308, 1e16, 0.1 + 0.2, -2.5, 3.0, 1e-07]
    assert texts(vals) == [repr(v) for v in vals] and texts([]) == []
    cols = [vals, vals[::-1]]
    exact = Template(lambda v: json.dumps({"a": v[1], "b": [v[0], v[1]]}), 2)
    inexact = Template(lambda v: json.dumps([repr(_stand_in(0)), v[0], v[1]]), 2)
    assert exact.exact and not inexact.exact
    for tpl in (exact, inexact):
        assert tpl.fill_all(cols) == [tpl.fill(list(nums)) for nums in zip(*cols, strict=True)]
        with pytest.raises(ValueError):
            tpl.fill_all([[1.0, math.inf], [2.0, 3.0]])
