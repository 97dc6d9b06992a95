"""Fleets (issue 17): the separation proof against closed forms and brute force, joint training,
the fleet checkpoint and certificate, and the train / verify commands."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from train_helpers import train_and_prove
from typer.testing import CliRunner

from pinstt_cli.cli import app
from pinstt_cli.errors import ArtifactError
from pinstt_cli.learn.checkpoint import fleet_to_dict, load_tube, save_tube
from pinstt_cli.learn.training import train
from pinstt_cli.proof.certificate import Certificate, FleetCertificate
from pinstt_cli.proof.separation import prove_separation
from pinstt_cli.proof.verification import verify as verify_fleet  # the one path, A >= 1
from pinstt_cli.spec import agent_spec, load_spec_text, spec_from_dict
from pinstt_cli.tube import FleetTube, Tube, layer_shapes

HORIZON = 12.0


def _fleet_yaml(agents: list[tuple[list[float], list[float], float]], sep: float = 0.0,
                extra: str = "") -> str:  # fmt: skip
    rows = "\n".join(
        f"    - {{name: a{k}, start: {{center: {s}, radius: {r}}}, target: {{center: {t}, "
        f"radius: {r}}}}}"
        for k, (s, t, r) in enumerate(agents)
    )
    sep_line = f"  separation: {sep}\n" if sep else ""
    ws = "{box: {lower: [-10, -10], upper: [10, 10]}}"
    return (
        f"task:\n  horizon: {HORIZON}\n  workspace: {ws}\n  min_radius: 0.1\n{sep_line}"
        f"  agents:\n{rows}\n{extra}system: {{plant: single_integrator}}\n"
    )


def _straight_fleet(spec) -> FleetTube:
    """Every agent's tube on its straight line (the network's last layer zero)."""
    tubes = []
    for i in range(len(spec.task.agents)):
        sub = agent_spec(spec, i)
        shapes = layer_shapes(sub)
        ws = tuple(np.zeros(s) if k == len(shapes) - 1 else np.full(s, 0.1)
                   for k, s in enumerate(shapes))  # fmt: skip
        bs = tuple(np.zeros(s[0]) for s in shapes)
        tubes.append(Tube(sub, ws, bs, "tanh", {"training": {"converged": True}}))
    return FleetTube(spec, tuple(tubes), {"training": {"converged": True}})


def _passing(sep: float) -> FleetTube:
    """Two agents on parallel opposite lines 2 m apart: the margin is 2 - 0.6 - sep at t_c/2."""
    spec = load_spec_text(_fleet_yaml([([-5, 1], [5, 1], 0.3), ([5, -1], [-5, -1], 0.3)], sep))
    return _straight_fleet(spec)


def test_separation_proof_against_the_closed_form() -> None:
    fleet = _passing(0.0)
    proof = prove_separation(list(fleet.tubes), 0.0)
    assert proof.status == "certified"
    (pair,) = proof.pairs
    assert pair.sampled_margin == pytest.approx(1.4, abs=1e-12)  # s = 1/2 is a sample
    assert 1.0 <= pair.min_margin <= 1.4 + 1e-12  # a proved lower bound of the true 1.4


def test_a_tight_pair_is_proved_and_a_violated_one_refuted() -> None:
    tight = prove_separation(list(_passing(1.39).tubes), 1.39)
    assert tight.status == "certified"
    assert 0.0 <= tight.pairs[0].min_margin <= 0.01 + 1e-12
    bad = prove_separation(list(_passing(1.5).tubes), 1.5)
    assert bad.status == "violated"
    i, j, t, m = bad.counterexample
    assert (i, j) == (0, 1)
    # the true margin at t: 2 sqrt(1 + (5 - 10 s)^2 ... ) from the closed form
    s = t / HORIZON
    true = math.hypot(-10 + 20 * s, 2.0) - 0.6 - 1.5
    assert true < 0 and m >= true - 1e-9  # an upper bound of the real (negative) margin
    assert abs(t - HORIZON / 2) < 0.7


@settings(max_examples=25, deadline=None)
@given(
    st.lists(st.floats(-6, 6, allow_nan=False), min_size=8, max_size=8),
    st.floats(0.0, 0.5),
)
def test_separation_proof_is_sound_against_brute_force(xs: list[float], sep: float) -> None:
    a = ([xs[0], xs[1]], [xs[2], xs[3]], 0.3)
    b = ([xs[4], xs[5]], [xs[6], xs[7]], 0.3)
    try:  # validated as data (the spec's YAML reading is not what this checks)
        spec = spec_from_dict(yaml.safe_load(_fleet_yaml([a, b], sep)))
    except Exception:  # noqa: BLE001 - overlapping starts or targets: not a fleet
        return
    fleet = _straight_fleet(spec)
    proof = prove_separation(list(fleet.tubes), sep, time_budget=10.0)
    # brute force: the tubes are straight (the network's last layer zero), so c_0 - c_1 is
    # affine in t and its norm is convex, smallest at the closest approach t*; the samples are
    # a grid plus t* itself, so their minimum is the true minimum (a 20001-point grid alone
    # missed it by up to 1e-7 and cost ten times as much; 401 points and t* find the same
    # minimum, t* being the minimizer)
    ends, _ = fleet.evaluate(np.array([0.0, HORIZON]))
    d0, dv = ends[0, 0] - ends[0, 1], (ends[1, 0] - ends[1, 1]) - (ends[0, 0] - ends[0, 1])
    closest = HORIZON * np.clip(-(d0 @ dv) / max(dv @ dv, 1e-300), 0.0, 1.0)
    t = np.sort(np.append(np.linspace(0.0, HORIZON, 401), closest))
    c, r = fleet.evaluate(t)
    true = np.linalg.norm(c[:, 0] - c[:, 1], axis=1) - r[:, 0] - r[:, 1] - sep
    if proof.status == "certified":
        assert true.min() >= proof.pairs[0].min_margin - 1e-9
        assert true.min() >= -1e-12
    elif proof.status == "violated":
        assert true.min() < 0


def _two_crossing() -> str:
    # straight lines cross at the origin at t_c / 2: the plan must steer them apart
    return _fleet_yaml([([-6, 0], [6, 0], 0.3), ([0, -6], [0, 6], 0.3)])


def _train_and_prove(spec, **kw):
    """train(spec) and the certificate of its tube from the training loop's own proof
    (tests/train_helpers.train_and_prove: checked to be of the tube returned)."""
    result, cert = train_and_prove(spec, **kw)
    return result.tube, cert


@pytest.fixture(scope="module")
def crossing() -> tuple[FleetTube, FleetCertificate]:
    return _train_and_prove(load_spec_text(_two_crossing()))


@pytest.fixture(scope="module")
def crossing_fleet(crossing) -> FleetTube:
    return crossing[0]


def test_joint_training_separates_crossing_agents(crossing) -> None:
    crossing_fleet, cert = crossing
    tr = crossing_fleet.metadata["training"]
    assert tr["converged"] and tr["verified"] == "certified"
    assert crossing_fleet.agents == ("a0", "a1")
    t = np.linspace(0.0, HORIZON, 101)
    c, r = crossing_fleet.evaluate(t)
    assert c.shape == (101, 2, 2) and r.shape == (101, 2)
    dc, dr = crossing_fleet.derivative(t)
    assert dc.shape == (101, 2, 2) and dr.shape == (101, 2)
    assert np.linalg.norm(c[:, 0] - c[:, 1], axis=1).min() > (r[:, 0] + r[:, 1]).max() * 0.5
    assert cert.certified and cert.weakest_pair.agents == ("a0", "a1")
    assert cert.weakest_pair.min_margin >= 0
    # the training loop's proof, which other tests take in place of a second verify
    # (train_helpers.train_and_prove), is what verify gives the returned tube again: one
    # fresh proof here, the same JSON (the certificate holds no time)
    from pinstt_cli.proof.verification import verify

    assert verify(crossing_fleet).to_json() == cert.to_json()


def test_fleet_checkpoint_round_trip_and_tamper(crossing_fleet: FleetTube, tmp_path) -> None:
    import torch

    path = save_tube(crossing_fleet, tmp_path / "fleet.pt")
    back = load_tube(path)
    assert isinstance(back, FleetTube) and back.sha256 == crossing_fleet.sha256
    t = np.linspace(0.0, HORIZON, 33)
    np.testing.assert_array_equal(back.evaluate(t)[0], crossing_fleet.evaluate(t)[0])
    obj = fleet_to_dict(crossing_fleet)
    obj["agents"][1]["weights"][0] = obj["agents"][1]["weights"][0] + 1e-9
    torch.save(obj, tmp_path / "tampered.pt")
    with pytest.raises(ArtifactError, match="checksum mismatch"):
        load_tube(tmp_path / "tampered.pt")
    obj = fleet_to_dict(crossing_fleet)
    obj["agent_names"] = ["a1", "a0"]
    from pinstt_cli.learn.checkpoint import _fleet_digest

    obj["payload_sha256"] = _fleet_digest(obj)
    torch.save(obj, tmp_path / "renamed.pt")
    with pytest.raises(ArtifactError, match="agents do not match"):
        load_tube(tmp_path / "renamed.pt")


def test_fleet_certificate_round_trip(crossing) -> None:
    cert = crossing[1]
    data = json.loads(cert.to_json())
    assert data["schema_version"] == 4
    assert [c["kind"] for c in data["constraints"]] == ["separation"]
    assert data["weakest_pair"]["agents"] == ["a0", "a1"]
    back = FleetCertificate._from_dict(data, Certificate._from_dict, require_payload=True)
    assert back.status == cert.status and back.weakest_pair == cert.weakest_pair
    data["constraints"][0]["min_margin"] = 99.0
    from pinstt_cli.proof.certificate import _Bad

    with pytest.raises(_Bad, match="checksum"):
        FleetCertificate._from_dict(data, Certificate._from_dict, require_payload=True)


def test_cli_train_and_verify_a_fleet(tmp_path) -> None:
    spec_file = tmp_path / "two.yaml"
    spec_file.write_text(_two_crossing())
    runner = CliRunner()
    res = runner.invoke(app, ["train", str(spec_file), "-o", str(tmp_path / "t.pt"), "-q"])
    assert res.exit_code == 0, res.output
    assert "2 agents" in res.output
    # what was met where is said truly: a count of points trained on, or the warm start kept
    m = re.search(r"(\d+) epochs .*?(met at the (\d+) collocation points|warm start kept)",
                  res.output.replace("\n", " "))  # fmt: skip
    assert m, res.output
    assert (m[1] == "0") == (m[2] == "warm start kept") and m[3] != "0"
    res = runner.invoke(app, ["verify", str(tmp_path / "t.pt"), "--json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert doc["status"] == "certified"
    assert doc["certificate"]["weakest_pair"]["agents"] == ["a0", "a1"]


def test_cli_verify_names_the_colliding_pair(tmp_path) -> None:
    spec = load_spec_text(_two_crossing())
    path = save_tube(_straight_fleet(spec), tmp_path / "straight.pt")
    res = CliRunner().invoke(app, ["verify", str(path)])
    assert res.exit_code == 1, res.output
    assert "violated" in res.output and "separation a0 a1" in res.output
    cert = json.loads((tmp_path / "certificate.json").read_text())
    assert cert["counterexample"]["agents"] == ["a0", "a1"]
    assert abs(cert["counterexample"]["time"] - HORIZON / 2) < 1.0


def test_library_train_and_verify_dispatch_on_a_fleet() -> None:
    from pinstt_cli import train, verify

    spec = load_spec_text(_fleet_yaml([([-6, 2], [6, 2], 0.3), ([6, -2], [-6, -2], 0.3)]))
    result = train(spec)
    assert isinstance(result.tube, FleetTube) and result.converged
    assert result.final_terms["separation"] == 0.0
    cert = verify(result.tube)
    assert isinstance(cert, FleetCertificate) and cert.certified


def test_load_certificate_reads_a_fleet_certificate(crossing, tmp_path) -> None:
    from pinstt_cli.proof.certificate import certificate_mismatch, load_certificate

    crossing_fleet, cert = crossing
    path = tmp_path / "certificate.json"
    path.write_text(cert.to_json())
    back = load_certificate(path)
    assert isinstance(back, FleetCertificate) and back.certified
    assert certificate_mismatch(back, crossing_fleet) is None
    other = _passing(0.0)
    assert "not this fleet" in (certificate_mismatch(back, other) or "") or certificate_mismatch(
        back, other
    )
    path.write_text(cert.to_json().replace('"certified"', '"violated"', 1))
    with pytest.raises(ArtifactError, match="checksum"):
        load_certificate(path)


def test_an_impossible_swap_stops_on_a_stall_not_converged(monkeypatch) -> None:
    from pinstt_cli.learn import training

    # the test's patience: 20 epochs without progress (the product's is 1000); the stall
    # detector fires the same way at any patience, and the swap stops near epoch 77 (97 with
    # 40, 240 with 100); a detector that never fires runs the 4000 epochs and fails below
    monkeypatch.setattr(training, "FLEET_STALL_EPOCHS", 20)
    # a corridor 0.36 m wide: two balls of radius >= 0.1 cannot pass each other in it, so the
    # swap is impossible for any horizon; training says "not converged" (exit 1), early
    yaml = (
        "task:\n  horizon: 6.0\n  workspace: {box: {lower: [0, 0], upper: [8, 0.36]}}\n"
        "  min_radius: 0.1\n  agents:\n"
        "    - {name: a0, start: {center: [0.5, 0.18], radius: 0.15}, target: {center: [7.5, 0.18], radius: 0.15}}\n"  # noqa: E501
        "    - {name: a1, start: {center: [7.5, 0.18], radius: 0.15}, target: {center: [0.5, 0.18], radius: 0.15}}\n"  # noqa: E501
        "system: {plant: single_integrator}\n"
    )
    spec = load_spec_text(yaml)
    fleet = train(spec, epochs=4000).tube
    tr = fleet.metadata["training"]
    assert not tr["converged"] and tr["stalled"] and tr["epochs"] < 4000
    assert verify_fleet(fleet).status != "certified"


@pytest.mark.parametrize("name", ["office-fleet", "omni-fleet"])
def test_fleets_with_a_map_and_moving_obstacles_are_certified(name: str) -> None:
    # a map with a visitor walking the corridor; three omnibots crossing oscillating obstacles
    from pathlib import Path

    texts = {
        "office-fleet": (
            "task:\n  horizon: 20.0\n  map: {file: maps/office.yaml}\n  min_radius: 0.1\n"
            "  obstacles:\n    - name: visitor\n      ball: {center: [9.2, 3.2], radius: 0.25}\n"
            "      motion: {waypoints: {times: [0.0, 20.0], offsets: [[0, 0], [-8.4, 0]]}}\n"
            "  agents:\n"
            "    - {name: a0, start: {center: [1.8, 4.9], radius: 0.3}, target: {center: [8.3, 1.1], radius: 0.3}}\n"  # noqa: E501
            "    - {name: a1, start: {center: [8.3, 4.9], radius: 0.3}, target: {center: [1.8, 1.1], radius: 0.3}}\n"  # noqa: E501
            "system: {plant: single_integrator}\n"
        ),
        "omni-fleet": (
            "task:\n  horizon: 10.0\n  workspace: {box: {lower: [0, 0], upper: [7, 7]}}\n"
            "  min_radius: 0.1\n  obstacles:\n"
            "    - {name: h1, ball: {center: [2.6, 2.6], radius: 0.45}, motion: {oscillate: {axis: 0, amplitude: 1.0, period: 6.0}}}\n"  # noqa: E501
            "    - {name: v1, ball: {center: [3.6, 3.6], radius: 0.45}, motion: {oscillate: {axis: 1, amplitude: 1.0, period: 5.0, phase: 1.0}}}\n"  # noqa: E501
            "  agents:\n"
            "    - {name: a0, start: {center: [1.5, 1.5], radius: 0.25}, target: {center: [5.5, 5.5], radius: 0.25}}\n"  # noqa: E501
            "    - {name: a1, start: {center: [5.5, 1.5], radius: 0.25}, target: {center: [1.5, 5.5], radius: 0.25}}\n"  # noqa: E501
            "    - {name: a2, start: {center: [1.5, 5.5], radius: 0.25}, target: {center: [5.5, 1.5], radius: 0.25}}\n"  # noqa: E501
            "system: {plant: omnidirectional_robot}\n"
        ),
    }
    specs_dir = Path(__file__).resolve().parents[1] / "specs"
    spec = load_spec_text(texts[name], base=specs_dir)
    fleet, cert = _train_and_prove(spec)
    assert fleet.metadata["training"]["converged"]
    assert cert.certified, (cert.reason, cert.counterexample)
    # every agent's own certificate covers the map's boxes and the moving obstacles
    assert all(c.certified for c in cert.agent_certificates)


def _diagonal(sep: float) -> FleetTube:
    """Two agents whose difference is (-6 + 12 s, 2): far apart near the ends, closest at
    t_c / 2 (margin 2 - 0.6 - sep); the pieces near the ends are proved at once, those
    near t_c / 2 only when short (t_c / 2^10 for sep = 1.39)."""
    spec = load_spec_text(_fleet_yaml([([0, -5], [0, 5], 0.3), ([-6, -3], [6, 7], 0.3)], sep))
    return _straight_fleet(spec)


@pytest.mark.parametrize("max_depth", [3, 6, 8])
def test_a_pair_left_unproved_is_never_certified(max_depth: int) -> None:
    # a shallow proof must stop inconclusive with the pair "unproved", never "certified"
    # from the pieces it did prove
    tubes = list(_diagonal(1.39).tubes)
    proof = prove_separation(tubes, 1.39, max_depth=max_depth,
                             initial_depth=min(max_depth, 6))  # fmt: skip
    assert proof.status == "inconclusive" and proof.reason == "max_depth"
    assert proof.pairs[0].status == "unproved" and proof.pairs[0].min_margin == -math.inf
    assert proof.unproved_pieces
    deep = prove_separation(tubes, 1.39)
    assert deep.status == "certified" and 0 <= deep.pairs[0].min_margin <= 0.01 + 1e-12
    assert deep.max_depth_reached >= 10


def test_separation_refuses_non_finite_weights() -> None:
    fleet = _passing(0.0)
    bad = fleet.tubes[1]
    w = [np.array(x, copy=True) for x in bad.weights]
    w[0][0, 0] = np.nan
    from dataclasses import replace

    tubes = [fleet.tubes[0], replace(bad, weights=tuple(w))]
    with pytest.raises(ValueError, match="non-finite"):
        prove_separation(tubes, 0.0)


def test_a_fleet_with_an_agent_sealed_off_is_proved_infeasible(tmp_path) -> None:
    # agent a1's target lies in a closed room: no tube reaches it even without the others
    walls = "\n".join(
        f"    - {{name: w{k}, box: {{lower: {lo}, upper: {hi}}}}}"
        for k, (lo, hi) in enumerate([([6.8, 6.8], [7.0, 9.2]), ([9.0, 6.8], [9.2, 9.2]),
                                      ([6.8, 6.8], [9.2, 7.0]), ([6.8, 9.0], [9.2, 9.2])])
    )  # fmt: skip
    yaml = (
        "task:\n  horizon: 10.0\n  workspace: {box: {lower: [0, 0], upper: [10, 10]}}\n"
        f"  min_radius: 0.1\n  obstacles:\n{walls}\n  agents:\n"
        "    - {name: a0, start: {center: [1, 9], radius: 0.3}, target: {center: [5, 1], radius: 0.3}}\n"  # noqa: E501
        "    - {name: a1, start: {center: [1, 1], radius: 0.3}, target: {center: [8, 8], radius: 0.3}}\n"  # noqa: E501
        "system: {plant: single_integrator}\n"
    )
    from pinstt_cli.errors import TaskInfeasible

    with pytest.raises(TaskInfeasible, match="agent a1, even alone"):
        train(load_spec_text(yaml))
    spec_file = tmp_path / "sealed.yaml"
    spec_file.write_text(yaml)
    res = CliRunner().invoke(app, ["train", str(spec_file), "-o", str(tmp_path / "t.pt"), "-q"])
    assert res.exit_code == 1 and "infeasible (proved)" in res.output
    assert not (tmp_path / "t.pt").exists()
    # pinstt run: status infeasible, and the report shows why (the agent's blocked cells)
    out = tmp_path / "run"
    res = CliRunner().invoke(app, ["run", str(spec_file), "--out", str(out)])
    assert res.exit_code == 1, res.output
    assert json.loads((out / "run.json").read_text())["status"] == "infeasible"
    md = (out / "report.md").read_text()
    assert "## Feasibility" in md and "agent a1" in md
    assert (out / "figures" / "feasibility.png").stat().st_size > 1000


def test_a_one_lane_corridor_is_shared_by_waiting() -> None:
    # the corridor (0.32 m) holds one robot at a time: one agent must leave first and clear
    # it, the other wait (the "asap" pass of the planner: leave at once and arrive early,
    # then wait before starting)
    yaml = (
        "task:\n  horizon: 12.0\n  workspace: {box: {lower: [0, 0], upper: [8, 3]}}\n"
        "  min_radius: 0.1\n  obstacles:\n"
        "    - {name: low, box: {lower: [2, 0], upper: [6, 1.34]}}\n"
        "    - {name: high, box: {lower: [2, 1.66], upper: [6, 3]}}\n  agents:\n"
        "    - {name: east, start: {center: [0.8, 1.5], radius: 0.13}, target: {center: [7.2, 1.5], radius: 0.13}}\n"  # noqa: E501
        "    - {name: west, start: {center: [7.2, 2.4], radius: 0.13}, target: {center: [0.8, 2.4], radius: 0.13}}\n"  # noqa: E501
        "system: {plant: single_integrator}\n"
    )
    fleet, cert = _train_and_prove(load_spec_text(yaml))
    tr = fleet.metadata["training"]
    assert tr["converged"] and tr["verified"] == "certified", tr["route"]
    assert cert.certified
    # they really take turns: never both inside the corridor at once
    t = np.linspace(0.0, 12.0, 4001)
    c, _ = fleet.evaluate(t)
    inside = (c[:, :, 0] > 2.0) & (c[:, :, 0] < 6.0)
    assert inside.any(axis=0).all() and not (inside[:, 0] & inside[:, 1]).any()
