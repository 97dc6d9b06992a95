"""A double integrator with input limits end to end (issue 24): trained to start at rest with
its acceleration bounded, certified with the acceleration row (schema 7), every guarantee
condition checked before simulating, and every rollout in the tube without saturating; tighter
limits fail a named condition; a demanded acceleration that the tube exceeds is a proved
violation; the new certificate round-trips and refuses what contradicts it."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pinstt_cli.errors import ArtifactError
from pinstt_cli.proof.certificate import Certificate
from pinstt_cli.proof.verification import verify
from pinstt_cli.sim.guarantee import task_guarantees
from pinstt_cli.sim.simulation import simulate
from pinstt_cli.spec import spec_from_dict, spec_sha256
from pinstt_cli.tube_acceleration import tube_acceleration


def _spec(limits=(2.0, 2.0), **tube):
    return spec_from_dict({
        "version": 1,
        "task": {
            "horizon": 5.0,
            "workspace": {"box": {"lower": [0, 0], "upper": [4, 3]}},
            "start": {"center": [0.6, 0.6], "radius": 0.4},
            "target": {"center": [3.3, 2.3], "radius": 0.4},
            "min_radius": 0.2,
        },
        "tube": {"epochs": 1500, **tube},
        "system": {"plant": "double_integrator", "input_limits": list(limits),
                   "disturbance": {"kind": "sinusoid", "bound": 0.05}},
        "simulation": {"rollouts": 12, "dt": 0.004},
    })  # fmt: skip


@pytest.fixture(scope="module")
def tracked(trained):
    """``_spec()`` trained and verified. Its task, tube and system are those of
    tests/test_review_24.py's TRACKED, whose tube the session trains once (conftest.py's
    ``trained``); only the simulation section differs, which training does not read (the same
    weights and sha256 as ``train(_spec())``, the training record the same but for its
    timings, when this was written), so the tube is that one with ``_spec()`` embedded."""
    from test_review_24 import TRACKED

    got, spec = trained(TRACKED), _spec()
    assert (got.spec.task, got.spec.tube, got.spec.system) == (spec.task, spec.tube, spec.system)
    assert got.result.converged
    assert spec_sha256(got.tube.spec) == spec_sha256(got.spec)  # the user's spec, as written
    tube = got.tube.with_spec(spec)
    return tube, verify(tube)


def test_the_tube_starts_at_rest_within_its_acceleration(tracked):
    tube, cert = tracked
    dc0, _ = tube.derivative(np.array([0.0]))
    assert np.linalg.norm(dc0) <= 0.01 + 1e-9  # the robot starts at rest
    t = np.linspace(0, tube.spec.task.horizon, 20_001)
    ac, _ = tube_acceleration(tube, t)
    dense = float(np.linalg.norm(ac, axis=1).max())
    row = cert.acceleration
    assert cert.certified and row is not None and row.limit is None
    assert dense <= row.center_bound <= 1.05 * dense  # proved, and tight
    assert dense <= 0.5 * 2.0 * 1.001  # trained for A = 0.5 U (collocation points)
    lo, hi = (np.array(v) for v in row.start_velocity)
    assert np.all(lo <= dc0[0]) and np.all(dc0[0] <= hi)
    assert tube.metadata["training"]["speed_choice"]["acceleration"] == 1.0


def test_every_condition_holds_and_every_rollout_stays_unsaturated_in_the_tube(tracked):
    tube, cert = tracked
    ((_, conds),) = task_guarantees(tube.spec, cert)
    assert [c.name for c in conds] == [
        "certificate",
        "acceleration",
        "start",
        "error",
        "inputs",
        "sampling",
    ]
    assert all(c.holds for c in conds), [c.line() for c in conds if not c.holds]
    ro = simulate(tube, rollouts=12)
    s = ro.summary()
    assert s["satisfied"] == 12 and s["saturated_rollouts"] == 0
    assert float(ro.e1.max()) < 1.0


def test_tight_limits_fail_a_named_condition_and_the_rollouts_say_so(tracked):
    tube, cert = tracked
    slow = tube.spec.model_copy(update={"system": tube.spec.system.model_copy(
        update={"input_limits": (0.3, 0.3)})})  # fmt: skip
    ((_, conds),) = task_guarantees(slow, cert)
    bad = {c.name: c for c in conds if not c.holds}
    assert "inputs" in bad and "fix:" in bad["inputs"].line()
    assert "U = 0.3 m/s²" in bad["inputs"].text


def test_a_demanded_acceleration_the_tube_exceeds_is_a_proved_violation(tracked):
    tube, cert = tracked
    low = 0.5 * cert.acceleration.sampled_center
    from dataclasses import replace

    demanding = _spec(lipschitz={"acceleration": low})
    c2 = verify(replace(tube, spec=demanding))
    assert c2.status == "violated"
    assert c2.counterexample.constraint == "acceleration:center"
    assert c2.counterexample.margin < 0
    ac, _ = tube_acceleration(tube, np.array([c2.counterexample.time]))
    assert np.linalg.norm(ac) > low  # the violation is real at that time
    loose_spec = _spec(lipschitz={"acceleration": 2 * cert.acceleration.center_bound})
    loose = verify(replace(tube, spec=loose_spec))
    assert loose.certified and loose.acceleration.status == "proved"


def test_the_schema_7_certificate_round_trips_and_refuses_contradictions(tracked):
    _, cert = tracked
    d = json.loads(cert.to_json())
    assert d["schema_version"] == 7 and d["acceleration"]["limit"] is None
    assert Certificate.from_dict(d) == cert
    bad = json.loads(cert.to_json())
    bad["acceleration"]["limit"] = 0.5 * bad["acceleration"]["center_bound"]
    bad["acceleration"]["status"] = "proved"  # a proved bound above its limit
    bad.pop("payload_sha256")
    with pytest.raises(ArtifactError, match="acceleration"):
        Certificate.from_dict(bad)
    old = json.loads(cert.to_json())
    old.pop("acceleration")
    old["schema_version"] = 6
    old.pop("payload_sha256")
    assert Certificate.from_dict(old).acceleration is None  # a 6 still loads
    old["acceleration"] = d["acceleration"]
    with pytest.raises(ArtifactError):
        Certificate.from_dict(old)  # ... but holds no acceleration row


def test_export_refuses_the_law_it_cannot_write_in_c_yet():
    from pinstt_cli.errors import InputError
    from pinstt_cli.export.control import controller_setup

    with pytest.raises(InputError, match="tracking law"):
        controller_setup(_spec())
    untracked = _spec().model_copy(update={"system": _spec().system.model_copy(
        update={"parameters": {"bandwidth": 0.0}})})  # fmt: skip
    assert controller_setup(untracked).order == 2  # the paper's law, as before


def test_a_chain_of_order_2_is_tracked_and_a_longer_one_is_not():
    from pinstt_cli.errors import SpecError
    from pinstt_cli.spec.robot_speed import uses_tracking

    def chain(**params):
        d = _spec().model_dump(mode="json")
        d["system"].update(plant="chain_integrator", parameters=params)
        d["tube"]["lipschitz"].pop("acceleration", None)
        return spec_from_dict(d)

    assert uses_tracking(chain(order=2)) and not uses_tracking(chain(order=3))
    with pytest.raises(SpecError, match="order 2"):
        chain(order=3, bandwidth=2.0)


def test_a_bandwidth_too_fast_for_the_control_period_fails_the_sampling_line(tracked):
    tube, cert = tracked
    fast = tube.spec.model_copy(update={"system": tube.spec.system.model_copy(
        update={"parameters": {"bandwidth": 40.0}})})  # fmt: skip
    ((_, conds),) = task_guarantees(fast, cert)
    line = {c.name: c for c in conds}["sampling"]
    assert not line.holds and "simulation.dt <= 0.0025 s" in line.line()  # 0.1 / 40
    from pinstt_cli.sim.tracking import choose_bandwidth, tube_bounds

    b = tube_bounds(tube.spec, tube)
    assert choose_bandwidth(b, dt=0.004).omega * 0.004 <= 0.1  # the law's own choice fits


def test_a_saturated_rollout_of_the_tracking_law_is_never_claimed():
    from pinstt_cli.sim.limits import saturation_text

    summary = {"saturated_rollouts": 3, "rollouts": 10, "input_limits": [2.0, 2.0],
               "saturated_satisfied": 3, "max_saturated_share": 0.01,
               "unsaturated_left_tube": 0}  # fmt: skip
    text = saturation_text(summary, "double_integrator", True, _spec())
    assert "claimed for 7 of 10 rollouts" in text
