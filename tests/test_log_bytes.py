"""The rollout log's messages, byte for byte, against an independent route (issue 30: the log
made in blocks of samples and scenes): each state message built field by field from the
arrays as the per-message writer built it, each scene message as ``json.dumps`` of the dicts
:func:`~pinstt_cli.outputs.foxglove_scene.scene_update` and ``trail_entity`` build (agents
prefixed), in the writer's order, with its log times and sequence numbers. Cases: stopped and
failed robots with a heading and a moving obstacle (every sample logged, and at 50 Hz), values
that are not finite in the states, and a fleet of two; over more scenes than one block."""

from __future__ import annotations

import json
import math

import numpy as np
from mcap.reader import make_reader
from sim_helpers import sim_dict, sim_spec, straight_tube
from test_fleet import _fleet_yaml, _straight_fleet

from pinstt_cli import geometry
from pinstt_cli.outputs import mcap_log, scene_text
from pinstt_cli.outputs.foxglove_scene import (
    SCENE_PALETTE,
    agent_palette,
    scene_update,
    trail_entity,
    vec3,
)
from pinstt_cli.outputs.mcap_log import _scene_indices, write_rollouts
from pinstt_cli.outputs.scene_text import BLOCK_SCENES, agent_entities
from pinstt_cli.sim.simulation import simulate
from pinstt_cli.spec import agent_specs, load_spec_text, spec_from_dict


def _fmt(v: float) -> str:
    return repr(v) if math.isfinite(v) else "null"


def _state(ro, i: int, row: int, finite: bool, agent: str) -> bytes:
    def vec(v: list) -> str:
        return str(v) if finite else "[" + ",".join(map(_fmt, v)) + "]"

    x = ro.x[row, i].tolist()
    return (
        f'{{"t":{_fmt(float(ro.t[i]))},{agent}"rollout":{int(ro.rollout_ids[row])},'
        f'"x":{vec(x)},"y":{vec(x[: ro.n])},"u":{vec(ro.u[row, i].tolist())},'
        f'"center":{vec(ro.center[i].tolist())},"radius":{_fmt(float(ro.radius[i]))},'
        f'"e1":{_fmt(float(ro.e1[row, i]))},"clearance":{_fmt(float(ro.clearance[row, i]))}}}'
    ).encode()


def _scene(ns: int, t: float, i: int, q: int, ros, spec, scene_idx, rows) -> bytes:
    obs = geometry.Obstacles.from_task(spec.task)
    fleet = len(ros) > 1
    ents = []
    for a, (r, sub) in enumerate(zip(ros, agent_specs(spec), strict=True)):
        pal = agent_palette(a) if fleet else SCENE_PALETTE
        part = scene_update(ns, t, r, sub, i, rows, obs, pal)
        pts = [vec3(r.x[0, min(k, int(r.last[0])), : r.n].tolist()) for k in scene_idx[: q + 1]]
        scale = max(float(spec.task.min_radius), 1e-3)
        part["entities"].append(
            trail_entity(ns, r, 0, pts[-mcap_log.TRAIL_POINTS :], scale, pal.trail)
        )
        prefix = f"agent/{spec.task.agents[a].name}/" if fleet else ""
        ents.extend(agent_entities(part["entities"], prefix, first=a == 0))
    scene = {"deletions": [], "entities": ents}
    return json.dumps(scene, separators=(",", ":"), allow_nan=False).encode()


def _expected(ro, spec, log_rate, scene_rate):
    """(topic, log time, data) of every state and scene message, in the writer's order."""
    ros = ro.agent_rollouts
    first = ros[0]
    finite = all(bool(np.isfinite(r.x).all() and np.isfinite(r.u).all()) for r in ros)
    scene_idx = _scene_indices(first.t, scene_rate)
    logged = set(range(first.t.size) if log_rate is None else _scene_indices(first.t, log_rate))
    rows = list(range(min(3, ro.count)))
    names = [f'"agent":{json.dumps(n)},' for n in ro.agents] if len(ros) > 1 else [""]
    out = []
    for i in sorted(logged | set(scene_idx)):
        t = float(first.t[i])
        ns = int(round(t * 1e9))
        if i in logged:
            for r, agent in zip(ros, names, strict=True):
                out += [("/pinstt/state", ns, _state(r, i, row, finite, agent))
                        for row in range(r.count) if i <= r.last[row]]  # fmt: skip
        if i in scene_idx:
            q = scene_idx.index(i)
            out.append(("/pinstt/scene", ns, _scene(ns, t, i, q, ros, spec, scene_idx, rows)))
    return out


def _check(tmp_path, ro, spec, log_rate=None, scene_rate=25.0) -> int:
    path = write_rollouts(
        tmp_path / "r.mcap", ro, None, spec=spec, log_rate=log_rate, scene_rate=scene_rate
    )
    got, seqs = [], []
    with open(path, "rb") as fh:
        for _s, ch, m in make_reader(fh).iter_messages(log_time_order=False):
            seqs.append(m.sequence)
            if ch.topic in ("/pinstt/state", "/pinstt/scene"):
                got.append((ch.topic, m.log_time, m.data))
    want = _expected(ro, spec, log_rate, scene_rate)
    assert seqs == list(range(len(seqs)))  # the file's order is the writing order
    assert len(got) == len(want)
    for g, w in zip(got, want, strict=True):
        assert g == w
    return sum(topic == "/pinstt/scene" for topic, _, _ in want)


def test_stopped_robots_with_a_heading_and_a_moving_obstacle(tmp_path, monkeypatch) -> None:
    monkeypatch.setattr(mcap_log, "TRAIL_POINTS", 30)  # the trail's window moves (76 scenes)
    data = sim_dict("omnidirectional_robot", disturbance={"kind": "uniform", "bound": 3.0},
                    gains=[0.5])  # fmt: skip
    data["task"]["horizon"] = 3.0  # 76 scenes: more than one block
    data["task"]["obstacles"] += [
        {"name": "cart", "ball": {"center": [2.5, 0.6], "radius": 0.2},
         "motion": {"oscillate": {"axis": 0, "amplitude": 0.5, "period": 1.0}}}]  # fmt: skip
    spec = spec_from_dict(data)
    ro = simulate(straight_tube(spec), spec, rollouts=4, seed=3, record_every=2)
    stops = sorted(ro.last.tolist())  # stopped robots: drawn red after
    assert stops[-1] < ro.t.size - 1 and stops[0] < stops[-1] // 2, stops
    # blocks of stops[0] samples: a rollout stops at a block's first sample, the others inside
    # a block or before it (then left out of it)
    monkeypatch.setattr(mcap_log, "STATE_BLOCK", 4 * stops[0])
    assert _check(tmp_path, ro, spec) > BLOCK_SCENES  # every sample logged
    _check(tmp_path, ro, spec, log_rate=50.0)


def test_states_that_are_not_finite(tmp_path) -> None:
    spec = sim_spec()
    ro = simulate(straight_tube(spec), rollouts=2, record_every=20)
    ro.u[1, 3, 0] = math.nan  # the vectors then written with null
    ro.e1[0, 4], ro.clearance[1, 2] = math.inf, -math.inf
    _check(tmp_path, ro, spec)


def test_a_fleet_of_two(tmp_path, monkeypatch) -> None:
    monkeypatch.setattr(scene_text, "BLOCK_SCENES", 16)  # 61 scenes at 10 Hz: 4 blocks
    extra = "  obstacles:\n    - {name: post, ball: {center: [0, 4], radius: 0.5}}\n"
    spec = load_spec_text(_fleet_yaml([([-5, 1], [5, 1], 0.3), ([5, -1], [-5, -1], 0.3)],
                                      extra=extra))  # fmt: skip
    fro = simulate(_straight_fleet(spec), spec, rollouts=2, dt=0.01, record_every=2)
    assert _check(tmp_path, fro, spec, log_rate=50.0, scene_rate=10.0) > 3 * 16
