"""system.input_limits: the spec field (an addition to v1 that keeps every hash), saturation in
simulate, the honest per-rollout record, the speed check before simulating, effort with units,
and the artifacts that carry it (rollout records, MCAP logs, run.json) with their older
versions still read."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from sim_helpers import sim_dict, straight_tube
from typer.testing import CliRunner

from pinstt_cli import plants
from pinstt_cli.cli import app
from pinstt_cli.errors import SpecError
from pinstt_cli.learn.checkpoint import save_tube
from pinstt_cli.outputs import mcap_log
from pinstt_cli.outputs.mcap_log import read_rollouts, write_rollouts
from pinstt_cli.sim.limits import saturation_text, speed_check
from pinstt_cli.sim.rollout_metrics import Rollouts
from pinstt_cli.sim.simulation import simulate
from pinstt_cli.spec import load_spec, load_spec_text, spec_from_dict, spec_sha256, spec_to_dict

ROOT = Path(__file__).resolve().parent.parent

# the example specs' hashes before input_limits (and the unicycle) existed, recorded with
# `pinstt validate specs/*.yaml` at the time: a spec that does not use the field keeps its hash
HASHES = {
    "omnibot-dynamic": "9bb0ae402ac5c339dbb1c97b7bf4fb39935f8acd8a25848fda88dfa8272d2c3a",
    "patrol-waypoints": "e8e173c27355b5851ca51f660e7ae95ef3dc4a7153f7d8fbcbd3331c7b006c35",
    "quadrotor-static": "68b88d072ccde252944732c0f1ad9533785e4b724ccfe7fbb3048150eac74792",
    "warehouse-boxes": "13141a61985f556b0fbb5d228fa6a43bcdd35042bd176f36483bce9e9924dd8c",
    "slam-office": "25a9179f1494f84c54a2dab3939c90ae8e6ae9e163d02888928459442ce66d62",
}


def limited(limits: list[float] | None, plant: str = "single_integrator", **kw) -> object:
    data = sim_dict(plant, **kw)
    if limits is not None:
        data["system"]["input_limits"] = limits
    return spec_from_dict(data)


# ----------------------------------------------------------------------------------------
# The spec field
@pytest.mark.parametrize("name", sorted(HASHES))
def test_existing_specs_keep_their_hash_and_canonical_form(name: str) -> None:
    spec = load_spec(ROOT / "specs" / f"{name}.yaml")
    assert spec_sha256(spec) == HASHES[name]
    assert "input_limits" not in spec_to_dict(spec)["system"]


def test_input_limits_are_part_of_the_hash_and_round_trip() -> None:
    plain, lim = limited(None), limited([0.5, 0.7])
    assert spec_sha256(plain) != spec_sha256(lim)
    assert spec_to_dict(lim)["system"]["input_limits"] == [0.5, 0.7]
    again = spec_from_dict(spec_to_dict(lim))
    assert again == lim and spec_sha256(again) == spec_sha256(lim)
    written_null = sim_dict()
    written_null["system"]["input_limits"] = None  # null written out: the same spec
    assert spec_sha256(spec_from_dict(written_null)) == spec_sha256(plain)


def test_input_limits_need_one_positive_bound_per_input(tmp_path: Path) -> None:
    base = (ROOT / "specs" / "unicycle-crossing.yaml").read_text()
    bad = base.replace("input_limits: [1.0, 3.0]", "input_limits: [1.0, 3.0, 2.0]")
    with pytest.raises(SpecError) as err:
        load_spec_text(bad, "u.yaml")
    msg = str(err.value)
    assert "system.input_limits: has 3 entries, but plant unicycle has 2 input(s)" in msg
    assert "v [m/s], omega [rad/s]" in msg
    with pytest.raises(SpecError, match=r"system.input_limits\[1\]: must be > 0 \(got 0\)"):
        load_spec_text(base.replace("input_limits: [1.0, 3.0]", "input_limits: [1.0, 0]"))


# ----------------------------------------------------------------------------------------
# Saturation in simulate
def test_no_limits_no_saturation_and_effort_both_ways() -> None:
    spec = limited(None)
    ro = simulate(straight_tube(spec), spec, rollouts=2)
    assert ro.input_limits is None and not ro.saturated.any()
    s = ro.summary()
    assert s["saturated_rollouts"] == 0 and s["input_limits"] is None
    # effort_l1 = ∫||u|| dt, effort = ∫||u||² dt over the applied (held) inputs
    h = np.diff(ro.t)
    norm = np.sqrt((ro.u[:, :-1] ** 2).sum(axis=2))
    assert np.allclose(ro.effort_l1, (norm * h).sum(axis=1), rtol=1e-9)
    assert np.allclose(ro.effort, (norm**2 * h).sum(axis=1), rtol=1e-9)
    assert ro.u_max_inputs.shape == (2, 2)
    assert np.allclose(ro.u_max, ro.u_max_inputs.max(axis=1))
    assert "no input limits" in saturation_text(s)


def test_limits_saturate_the_inputs_and_are_reported() -> None:
    free = limited(None)
    tight = limited([0.6, 0.6])  # the straight tube moves at 1.12 m/s
    tube = straight_tube(free)
    ro = simulate(tube, tight, rollouts=3)
    assert (np.abs(ro.u) <= 0.6 + 1e-12).all()
    assert (ro.u_max_inputs <= 0.6 + 1e-12).all()
    assert ro.saturated.all() and (ro.saturated_share > 0).all()
    assert not ro.all_satisfied  # too slow to keep up: it leaves the tube, and says so
    assert all("left the tube" in r for r in ro.reason)
    s = ro.summary()
    assert s["saturated_rollouts"] == 3 and s["saturated_satisfied"] == 0
    text = saturation_text(s)
    assert text.startswith("saturated in 3 of 3 rollouts")
    assert "claimed only for the 0 unsaturated rollout(s) that stayed in the tube" in text
    # generous limits: the same run as without any
    roomy = simulate(tube, limited([50.0, 50.0]), rollouts=3)
    plain = simulate(tube, free, rollouts=3)
    assert not roomy.saturated.any()
    assert np.array_equal(roomy.x, plain.x) and np.array_equal(roomy.u, plain.u)


def test_a_rollout_record_round_trips_and_version_1_still_reads() -> None:
    spec = limited([0.9, 0.9])
    ro = simulate(straight_tube(spec), spec, rollouts=2)
    data = json.loads(json.dumps(ro.to_dict(trajectories=False)))
    assert data["schema_version"] == 3
    back = Rollouts.from_dict(data)
    assert back.input_limits == [0.9, 0.9]
    assert np.array_equal(back.saturated_share, ro.saturated_share)
    assert np.allclose(back.u_max_inputs, ro.u_max_inputs)
    old = {k: v for k, v in data.items() if k not in ("input_limits", "effort_l1")}
    old = {k: v for k, v in old.items() if k not in ("u_max_inputs", "saturated_share")}
    old = {k: v for k, v in old.items() if k not in ("visits", "visited", "visit_margin")}
    old["schema_version"] = 1
    v1 = Rollouts.from_dict(old)
    assert v1.input_limits is None and not v1.saturated.any()
    assert np.isnan(v1.effort_l1).all() and v1.u_max_inputs.shape == (2, 0)
    assert v1.summary()["saturated_rollouts"] == 0
    assert v1.visits == [] and v1.visited.shape == (2, 0) and v1.summary()["visits"] == []


# ----------------------------------------------------------------------------------------
# The speed check before simulating
def test_speed_check_compares_the_proved_speed_with_the_top_speed() -> None:
    spec = limited([0.5, 0.8])
    slow = speed_check(spec, 0.3, 0.01)
    assert slow is not None and slow.level == "ok" and slow.top_speed == 0.5
    fast = speed_check(spec, 0.7, 0.01)
    assert fast.level == "warning" and fast.proved
    assert "0.7 m/s (proved by the certificate)" in fast.message
    assert "can hold only 0.5 m/s" in fast.message and "tube.lipschitz.center" in fast.message
    tight = speed_check(spec, 0.48, 0.05)  # faster than the plant once |dr/dt| is added
    assert tight.level == "note" and "no margin in the worst case" in tight.message
    unproved = speed_check(spec)  # no certificate: the demanded bound (default 5 m/s)
    assert unproved.level == "warning" and not unproved.proved
    assert "demanded by tube.lipschitz.center, not proved" in unproved.message
    assert speed_check(limited(None), 9.0) is None  # no limits: nothing to compare
    # an acceleration input does not bound the speed: no check
    assert speed_check(limited([1.0, 1.0], "double_integrator"), 9.0) is None


def test_top_speeds_of_the_built_in_plants() -> None:
    def top(plant: str, limits: tuple[float, ...], **params) -> float | None:
        return plants.plant_class(plant)(2, params).top_speed(limits)

    assert top("single_integrator", (0.5, 0.8)) == 0.5
    assert top("omnidirectional_robot", (0.7, 0.6, 9.0)) == 0.6
    assert top("unicycle", (1.0, 3.0)) == 1.0
    assert top("kinematic_bicycle", (1.2, 0.5)) == 1.2
    assert top("chain_integrator", (1.0, 1.0), order=1) == 1.0
    assert top("chain_integrator", (1.0, 1.0), order=2) is None
    assert top("double_integrator", (1.0, 1.0)) is None
    assert top("nonlinear_pure_feedback", (1.0, 1.0)) is None


def test_simulate_warns_before_simulating_and_logs_the_saturation(tmp_path: Path) -> None:
    """A spec whose tube is too fast for its limits: the warning, then honest saturation."""
    free = limited(None)
    tube_path = tmp_path / "tube.pt"
    save_tube(straight_tube(free), tube_path)
    spec_path = tmp_path / "slow.yaml"
    data = sim_dict()
    data["system"]["input_limits"] = [0.6, 0.6]
    spec_path.write_text(json.dumps(data))  # JSON is YAML
    out = tmp_path / "r.mcap"
    res = CliRunner().invoke(
        app,
        ["simulate", str(tube_path), "--spec", str(spec_path), "--rollouts", "3", "-o", str(out)],
    )
    text = " ".join(res.output.split())
    assert res.exit_code == 1, res.output  # some rollout violates the task
    assert "warning: the tube moves at up to 5 m/s (demanded by tube.lipschitz.center" in text
    assert "saturated in 3 of 3 rollouts" in text
    assert "claimed only for the 0 unsaturated rollout(s) that stayed in the tube" in text
    log = read_rollouts(out)
    assert json.loads(log.metadata["input_limits"]) == [0.6, 0.6]
    assert log.metadata["saturated_rollouts"] == "3" and "speed_check" in log.metadata
    ro = log.rollouts
    assert ro.input_limits == [0.6, 0.6] and ro.saturated.all() and not ro.all_satisfied


def test_older_logs_read_as_unlimited(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    spec = limited(None)
    tube = straight_tube(spec)
    ro = simulate(tube, spec, rollouts=2)
    path = write_rollouts(tmp_path / "new.mcap", ro, tube)
    assert read_rollouts(path).metadata["schema_version"] == "6"
    # what pinstt wrote before schema_version 3: no limits, no saturation, no effort_l1 (and,
    # before 4, no visits)
    old_fields = ("effort_l1", "u_max_inputs", "saturated_share", "visited", "visit_margin")
    old_fields += ("visits",)
    real_metrics = Rollouts.metrics

    def metrics(self, i):
        return {k: v for k, v in real_metrics(self, i).items() if k not in old_fields}

    monkeypatch.setattr(mcap_log, "SCHEMA_VERSION", 2)
    run_fields = tuple(f for f in mcap_log.RUN_FIELDS if f not in ("input_limits", "visits"))
    monkeypatch.setattr(mcap_log, "RUN_FIELDS", run_fields)
    monkeypatch.setattr(Rollouts, "metrics", metrics)
    old = write_rollouts(tmp_path / "old.mcap", ro, tube)
    monkeypatch.undo()
    log = read_rollouts(old)
    assert log.metadata["schema_version"] == "2"
    assert "input_limits" not in log.summary["run"]
    back = log.rollouts
    assert back.input_limits is None and not back.saturated.any()
    assert np.isnan(back.effort_l1).all()
    assert back.visits == [] and back.visited.shape == (2, 0)


def test_run_json_version_1_still_reads(tmp_path: Path) -> None:
    from pinstt_cli.pipeline.record import RUN_SCHEMA_VERSION, RunRecord

    rec = {
        "schema_version": 1,
        "spec_path": "s.yaml",
        "spec_sha256": "0" * 64,
        "out_dir": str(tmp_path),
        "status": "ok",
        "exit_code": 0,
        "started_at": "2026-01-01T00:00:00Z",
        "finished_at": "2026-01-01T00:00:01Z",
        "elapsed_s": 1.0,
        "stages": [],
    }
    assert RunRecord.from_dict(rec).status == "ok"
    assert RUN_SCHEMA_VERSION == 5
    assert RunRecord.from_dict({**rec, "schema_version": 2}).status == "ok"
    assert RunRecord.from_dict({**rec, "schema_version": 4}).spec_file is None
    with pytest.raises(Exception, match="unknown schema_version 6"):
        RunRecord.from_dict({**rec, "schema_version": 6})


# ----------------------------------------------------------------------------------------
# Units
def test_effort_units_follow_the_inputs() -> None:
    assert plants.effort_units(["m/s", "m/s"]) == ("m", "m²/s")
    assert plants.effort_units(["m/s²"] * 3) == ("m/s", "m²/s³")
    assert plants.effort_units(["m/s^5"]) == ("m/s^4", "m²/s^9")
    assert plants.effort_units(["m/s", "rad/s"]) == (plants.MIXED, plants.MIXED)
    assert plants.input_labels("unicycle", 2, 1, 2) == [("v", "m/s"), ("omega", "rad/s")]
    assert plants.input_labels("chain_integrator", 2, 3, 2) == [("u_x", "m/s³"), ("u_y", "m/s³")]
    assert plants.input_labels("no-such-plant", 2, 1, 2) == [("u_1", ""), ("u_2", "")]


def test_report_shows_units_limits_and_saturation(tmp_path: Path) -> None:
    from pinstt_cli.outputs import figures
    from pinstt_cli.outputs.report import RolloutData, build_report

    free = limited(None)
    tight = limited([0.6, 0.6])
    tube = straight_tube(free)
    data = RolloutData.from_rollouts(simulate(tube, tight, rollouts=2))
    rep = build_report(tight, tube=tube, rollouts=data, figures=False)
    md = rep.markdown()
    assert "∫\\|\\|u\\|\\| dt [m]" in md and "∫\\|\\|u\\|\\|² dt [m²/s]" in md
    assert "saturated in 2 of 2 rollouts" in md
    assert "\\|u_x\\| <= 0.6 m/s; \\|u_y\\| <= 0.6 m/s" in md
    fig = figures.controls(data, ["u_x [m/s]", "u_y [m/s]"], [0.6, 0.6])
    ax = fig.axes[0]
    assert ax.get_ylabel() == "u_x [m/s]"
    levels = sorted(line.get_ydata()[0] for line in ax.get_lines() if line.get_linestyle() == "--")
    assert levels == [-0.6, 0.6]
