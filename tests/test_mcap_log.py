"""The MCAP rollout log: round trip through mcap.reader, schemas, scene layout, refusals."""

from __future__ import annotations

import json

import jsonschema
import numpy as np
import pytest
from mcap.reader import make_reader
from sim_helpers import sim_spec, straight_tube, wavy_tube

from pinstt_cli.errors import ArtifactError
from pinstt_cli.outputs import mcap_log
from pinstt_cli.outputs.mcap_log import read_rollouts, write_rollouts
from pinstt_cli.sim.simulation import simulate
from pinstt_cli.spec import spec_sha256

# Foxglove's foxglove.SceneEntity requires every one of these fields (its JSON schema)
FOXGLOVE_ENTITY_FIELDS = {
    "timestamp",
    "frame_id",
    "id",
    "lifetime",
    "frame_locked",
    "metadata",
    "arrows",
    "cubes",
    "spheres",
    "cylinders",
    "lines",
    "triangles",
    "texts",
    "models",
}


@pytest.fixture(scope="module")
def logged(tmp_path_factory):
    spec = sim_spec("omnidirectional_robot", disturbance={"kind": "sinusoid", "bound": 0.1})
    tube = wavy_tube(spec, amplitude=0.3)
    ro = simulate(tube, rollouts=3, seed=2)
    path = tmp_path_factory.mktemp("log") / "rollout.mcap"
    write_rollouts(path, ro, tube, tube_sha256="ab" * 32, certificate_status="inconclusive")
    return spec, tube, ro, path


def _decode_all(path):
    out: dict[str, list] = {}
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        meta = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        for schema, channel, message in reader.iter_messages():
            assert channel.message_encoding == "json" and schema.encoding == "jsonschema"
            out.setdefault(channel.topic, []).append(
                (schema.name, json.loads(schema.data), message.log_time, json.loads(message.data))
            )
    return meta, out


def test_round_trip_with_mcap_reader(logged):
    spec, tube, ro, path = logged
    meta, topics = _decode_all(path)
    assert set(topics) == {"/pinstt/state", "/pinstt/scene", "/pinstt/summary"}
    states = topics["/pinstt/state"]
    assert len(states) == (ro.steps + 1) * ro.count  # every step of every rollout
    schema = states[0][1]
    assert states[0][0] == "pinstt.State"
    t = np.array([m[3]["t"] for m in states])
    # what jsonschema.validate(msg, schema) does, with the schema checked once for the 100
    # messages (validate checks it again on every call: most of this test's CPU)
    cls = jsonschema.validators.validator_for(schema)
    cls.check_schema(schema)
    validator = cls(schema)
    for _name, _schema, log_time, msg in states[:50] + states[-50:]:
        validator.validate(msg)
        assert log_time == round(msg["t"] * 1e9)
        assert msg["y"] == msg["x"][:2]
    c, r = tube.evaluate(t)  # the logged tube is the tube at the logged times
    np.testing.assert_allclose(np.array([m[3]["center"] for m in states]), c, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.array([m[3]["radius"] for m in states]), r, rtol=0, atol=1e-12)
    ids = sorted({m[3]["rollout"] for m in states})
    assert ids == [0, 1, 2]
    pinstt = meta["pinstt"]
    assert pinstt["spec_sha256"] == spec_sha256(spec) and pinstt["tube_sha256"] == "ab" * 32
    assert pinstt["plant"] == "omnidirectional_robot" and pinstt["rollouts"] == "3"
    assert pinstt["certified"] == "false" and "not certified" in pinstt["warning"]
    assert pinstt["pinstt_version"]
    (summary,) = topics["/pinstt/summary"]
    assert summary[0] == "pinstt.Summary"
    jsonschema.validate(summary[3], summary[1])
    assert summary[3]["summary"]["rollouts"] == 3 and len(summary[3]["rollouts"]) == 3


def test_scene_is_foxglove_scene_update(logged):
    spec, tube, ro, path = logged
    _meta, topics = _decode_all(path)
    scenes = topics["/pinstt/scene"]
    assert scenes[0][0] == "foxglove.SceneUpdate"
    assert 40 <= len(scenes) <= 60  # 25 Hz over 2 s, not one per step
    jsonschema.validate(scenes[0][3], scenes[0][1])
    for _name, _schema, log_time, msg in scenes:
        ids = {e["id"] for e in msg["entities"]}
        assert {"tube", "start", "target", "workspace", "obstacle/rock", "robot/0"} <= ids
        assert "trail/0" in ids
        for ent in msg["entities"]:
            assert set(ent) == FOXGLOVE_ENTITY_FIELDS
            assert ent["frame_id"] == "world"
            stamp = ent["timestamp"]["sec"] * 10**9 + ent["timestamp"]["nsec"]
            assert stamp == log_time
    name, _schema, log_time, msg = scenes[10]
    t = log_time / 1e9
    (tube_ent,) = [e for e in msg["entities"] if e["id"] == "tube"]
    (sphere,) = tube_ent["spheres"]
    c, r = tube.evaluate(np.array([t]))
    assert sphere["size"]["x"] == pytest.approx(2 * r[0])  # size is the diameter
    assert sphere["pose"]["position"]["x"] == pytest.approx(c[0, 0])
    (robot,) = [e for e in msg["entities"] if e["id"] == "robot/0"]
    assert robot["arrows"]  # the omnidirectional robot's heading
    for k, (_n, _s, _lt, m) in enumerate(scenes):  # rollout 0's trail grows by one point
        (trail,) = [e for e in m["entities"] if e["id"] == "trail/0"]
        points = trail["lines"][0]["points"]
        assert len(points) == k + 1 and set(points[-1]) == {"x", "y", "z"}
    last = [e for e in scenes[-1][3]["entities"] if e["id"] == "trail/0"][0]["lines"][0]
    assert last["points"][-1]["x"] == pytest.approx(ro.x[0, -1, 0])


def test_read_rollouts_rebuilds_the_run(logged):
    _spec, _tube, ro, path = logged
    log = read_rollouts(path)
    assert log.t.size == (ro.steps + 1) * ro.count
    back = log.rollouts
    for name in ("t", "x", "u", "e1", "clearance", "center", "radius", "last", "satisfied"):
        np.testing.assert_array_equal(getattr(back, name), getattr(ro, name))
    assert back.reason == ro.reason and back.summary() == ro.summary()
    assert log.metadata["certificate_status"] == "inconclusive"
    # one robot's log is one agent's: the run is that agent's rollouts (no pairs, no fleet)
    (agent,) = log.agent_rollouts()
    run = log.run
    assert log.agents is None and "fleet" not in log.summary and set(log.agent) == {""}
    for got in (agent, run):
        np.testing.assert_array_equal(got.x, ro.x)
        assert got.summary() == ro.summary()


def test_stopped_rollouts_log_until_they_stop(tmp_path):
    spec = sim_spec(
        "single_integrator", disturbance={"kind": "constant", "bound": 9.0}, gains=[0.1]
    )
    tube = straight_tube(spec)
    ro = simulate(tube, rollouts=2)
    assert (ro.last < ro.steps).all()
    path = write_rollouts(tmp_path / "r.mcap", ro, tube, certificate_status="certified")
    log = read_rollouts(path)
    assert log.t.size == int((ro.last + 1).sum())
    assert log.metadata["certified"] == "true" and "warning" not in log.metadata
    assert log.metadata["all_satisfied"] == "false"
    assert log.summary["summary"]["failures"][0]["reason"].startswith("left the tube")


def test_state_stride_is_recorded(tmp_path):
    spec = sim_spec()
    tube = straight_tube(spec)
    ro = simulate(tube, rollouts=2, record_every=10)
    log = read_rollouts(write_rollouts(tmp_path / "r.mcap", ro, tube))
    assert log.metadata["state_stride"] == "10"
    assert log.t.size == 2 * 21 and log.metadata["certificate_status"] == "absent"


def test_refuses_random_truncated_and_foreign_files(logged, tmp_path):
    _spec, _tube, _ro, path = logged
    raw = path.read_bytes()
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(np.random.default_rng(0).bytes(5000))
    with pytest.raises(ArtifactError, match="not an MCAP file"):
        read_rollouts(junk)
    for cut in (len(raw) // 3, len(raw) - 40, len(raw) - 1):
        part = tmp_path / f"cut{cut}.mcap"
        part.write_bytes(raw[:cut])
        with pytest.raises(ArtifactError):
            read_rollouts(part)
    flipped = bytearray(raw)
    flipped[len(raw) // 2] ^= 0xFF
    bad = tmp_path / "flipped.mcap"
    bad.write_bytes(bytes(flipped))
    with pytest.raises(ArtifactError):
        read_rollouts(bad)
    with pytest.raises(ArtifactError, match="cannot read|no such"):
        read_rollouts(tmp_path / "missing.mcap")
    from mcap.writer import Writer

    foreign = tmp_path / "foreign.mcap"
    with open(foreign, "wb") as fh:
        w = Writer(fh)
        w.start()
        w.finish()
    with pytest.raises(ArtifactError, match="not a pinstt rollout log"):
        read_rollouts(foreign)


def test_a_failed_write_leaves_no_file(tmp_path, monkeypatch):
    spec = sim_spec()
    tube = straight_tube(spec)
    ro = simulate(tube, rollouts=1, record_every=50)

    def boom(*a, **k):
        raise RuntimeError("disk on fire")

    monkeypatch.setattr(mcap_log, "SceneText", boom)
    with pytest.raises(RuntimeError):
        write_rollouts(tmp_path / "r.mcap", ro, tube)
    assert list(tmp_path.iterdir()) == []
