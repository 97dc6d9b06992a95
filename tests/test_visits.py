"""task.visits: missions of regions within time windows, trained and proved over continuous time.

* the spec: parsed, empty visits mean none (same hash as without), windows outside [0, t_c]
  and overlapping windows of disjoint regions refused with the reason;
* the STL_STT five-stage spec certifies; every visit's proved margin is a lower bound of the
  brute-force margin over its window (dense sampling), and the enclosure itself is checked
  against brute force on random tubes;
* `within` visits: τ inside its window, recorded in the checkpoint and the certificate;
* windows too close for L_c: proved infeasible before training;
* a tampered τ in a (re-signed) checkpoint is caught by verify.
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
import torch
from bench_helpers import load_benchmark

from pinstt_cli import train, verify
from pinstt_cli.errors import SpecError, TaskInfeasible
from pinstt_cli.learn.checkpoint import _digest, load_tube, save_tube, tube_to_dict
from pinstt_cli.proof.certificate import Certificate
from pinstt_cli.proof.visits import prove_visit
from pinstt_cli.spec import load_spec_text, spec_sha256
from pinstt_cli.spec.visits import Region
from pinstt_cli.tube import BaseCurve, Tube

ROOT = Path(__file__).resolve().parents[1]

WITHIN = """
task:
  horizon: 10
  workspace: {box: {lower: [0, 0], upper: [10, 10]}}
  start: {center: [1, 1], radius: 0.4}
  target: {center: [9, 9], radius: 0.4}
  min_radius: 0.1
  obstacles:
    - {name: post, ball: {center: [5, 5], radius: 0.8}}
  visits:
    - {name: check, ball: {center: [2, 8], radius: 0.6}, within: [3, 6]}
    - {name: pick, box: {lower: [7, 1], upper: [8, 2]}, within: [6, 8]}
system: {plant: single_integrator}
tube: {collocation_points: 300}
"""
# 300 collocation points, not auto's 567: the same τ and a certificate in 86 epochs instead of
# 215 (shared by this file and tests/test_visit_outputs.py); the proof covers every t anyway


def _with(text: str, old: str, new: str) -> str:
    assert old in text
    return text.replace(old, new)


@pytest.fixture(scope="module")
def stl(trained):
    """specs/stl-five-stage.yaml and its tube (trained once per session: conftest.py)."""
    return trained("stl-five-stage").spec, trained("stl-five-stage").tube


@pytest.fixture(scope="module")
def within_tube(trained):
    return trained(WITHIN).tube


def test_empty_visits_keep_the_hash():
    base = _with(WITHIN, "  visits:\n", "  old_visits:\n").split("  old_visits:")[0]
    base += "system: {plant: single_integrator}\n"
    a = load_spec_text(base)
    b = load_spec_text(_with(base, "system:", "  visits: []\nsystem:"))
    assert a.task.visits is None and b.task.visits is None
    assert spec_sha256(a) == spec_sha256(b)
    assert spec_sha256(load_spec_text(WITHIN)) != spec_sha256(a)


@pytest.mark.parametrize(
    ("old", "new", "reason"),
    [
        ("within: [6, 8]", "within: [6, 11]", r"outside \[0, t_c\]"),
        (
            "within: [3, 6]}",
            "during: [3, 6]}\n    - {name: far, box: {lower: [8, 8], "
            "upper: [9, 9]}, during: [5, 7]}",
            "no ball of radius r_d",
        ),
        ("radius: 0.6}", "radius: 0.05}", "holds no ball"),
        ("within: [3, 6]", "within: [6, 3]", "a <= b"),
    ],
)
def test_bad_visits_are_refused_with_the_reason(old, new, reason):
    with pytest.raises(SpecError, match=reason):
        load_spec_text(_with(WITHIN, old, new))


def test_stl_five_stage_is_certified(trained):
    cert = trained("stl-five-stage").certificate  # verify(tube), shared with other tests
    assert cert.status == "certified", cert.counterexample
    visits = [c for c in cert.constraints if c.kind == "visit"]
    assert len(visits) == 6 and all(c.status == "proved" and c.min_margin >= 0 for c in visits)
    data = cert.to_dict()
    assert data["schema_version"] == 6  # every certificate now: visits, speed limits, no clock
    assert Certificate.from_dict(data).to_dict() == data


def test_proved_margins_are_below_brute_force(stl):
    spec, tube = stl
    for i, v in enumerate(spec.task.visit_list):
        res = prove_visit(tube, i)
        a, b = v.window
        t = np.linspace(a, b, 20_001)
        c, r = tube.evaluate(t)
        brute = Region.of(v).margin(c, r)
        assert res.status == "proved"
        assert 0.0 <= res.min_margin <= brute.min() + 1e-12


def test_enclosure_against_brute_force_on_random_tubes(stl):
    spec, tube = stl
    rng = np.random.default_rng(3)
    for seed in range(4):
        w = [x + 0.2 * rng.standard_normal(x.shape) for x in tube.weights]
        t2 = Tube(spec, tuple(w), tube.biases, tube.activation, {}, tube.base)
        for i, v in enumerate(spec.task.visit_list):
            res = prove_visit(t2, i)
            a, b = v.window
            tt = np.linspace(a, b, 4001)
            c, r = t2.evaluate(tt)
            brute = Region.of(v).margin(c, r).min()
            if res.status == "proved":
                assert res.min_margin <= brute + 1e-12
            elif res.status == "violated":
                assert res.violation[1] < 0 and brute < 0
        del seed


def test_within_times_lie_in_their_windows(trained, tmp_path):
    tube = trained(WITHIN).tube
    spec = tube.spec
    taus = tube.base.visit_times
    assert len(taus) == 2
    for tau, v in zip(taus, spec.task.visit_list, strict=True):
        a, b = v.window
        assert a <= tau <= b
    cert = trained(WITHIN).certificate  # verify(tube)
    assert cert.status == "certified", cert.counterexample
    rec = {c.name: c for c in cert.constraints if c.kind == "visit"}
    assert rec["visit check"].worst_time == taus[0]
    assert rec["visit pick"].worst_time == taus[1]
    back = load_tube(save_tube(tube, tmp_path / "tube.pt"))
    assert back.base.visit_times == taus
    assert back.sha256 == tube.sha256
    assert back.metadata["checkpoint"]["schema_version"] == 3


def _tamper(tube: Tube, path: Path, taus: list) -> Tube:
    obj = tube_to_dict(tube)
    obj["base_curve"]["visit_times"] = taus
    obj["payload_sha256"] = _digest(obj)
    torch.save(obj, path)
    return load_tube(path)


def test_a_tampered_tau_is_caught_by_verify(trained, tmp_path):
    tube = trained(WITHIN).tube
    taus = list(tube.base.visit_times)
    good = trained(WITHIN).certificate  # verify(tube)
    assert good.certified
    outside = _tamper(tube, tmp_path / "a.pt", [taus[0], 9.5])  # outside [6, 8]
    cert = verify(outside)
    assert cert.status == "violated" and cert.counterexample.constraint == "visit pick"
    assert outside.sha256 != tube.sha256  # and the old certificate no longer matches
    inside = _tamper(tube, tmp_path / "b.pt", [3.0 if taus[0] > 4.5 else 6.0, taus[1]])
    cert = verify(inside)
    assert cert.status == "violated" and cert.counterexample.constraint == "visit check"


def test_windows_too_close_for_the_speed_bound_are_infeasible():
    text = _with(WITHIN, "within: [6, 8]", "during: [6.2, 6.5]")
    text = _with(text, "within: [3, 6]", "during: [5.5, 6]")  # 8.5 m in 0.2 s at L_c = 5
    with pytest.raises(TaskInfeasible, match="speed of at least"):
        train(load_spec_text(text))


def test_visit_kinds_need_schema_3(trained):
    data = copy.deepcopy(trained("stl-five-stage").certificate.to_dict())
    data["schema_version"] = 2
    data.pop("payload_sha256", None)
    data.pop("speed_limits")  # not a field of version 2
    with pytest.raises(Exception, match="schema_version 3"):
        Certificate.from_dict(data)


def test_base_curve_without_visits_keeps_its_digest():
    k, v, m = np.array([0.0, 1.0]), np.zeros((2, 3)), np.zeros((2, 3))
    assert len(BaseCurve.from_arrays(k, v, m).digest_parts()) == 3
    assert "visit_times" not in BaseCurve.from_arrays(k, v, m).to_dict()


def test_rollouts_visit_the_regions(within_tube):
    from pinstt_cli import simulate
    from pinstt_cli.sim.visits import visit_outcomes

    tube = within_tube
    ro = simulate(tube, tube.spec)
    out = visit_outcomes(ro.t, ro.output(), ro.last, tube.spec.task)
    assert [o["text"] for o in out] == ["visited check within [3, 6]", "visited pick within [6, 8]"]
    assert all(all(o["visited"]) for o in out)
    far = ro.output() + 100.0  # nowhere near the regions
    assert not any(any(o["visited"]) for o in visit_outcomes(ro.t, far, ro.last, tube.spec.task))


def test_generated_family_gives_valid_missions():
    from pinstt_cli.spec import spec_from_dict

    mod = load_benchmark("visits")

    missions = mod.family(12, seed=5)
    kinds = set()
    for data in missions:
        s = spec_from_dict(data)
        kinds.add((s.dim, any(o.motion for o in s.task.obstacles)))
        kinds |= {v.mode for v in s.task.visit_list}
    assert {(2, False), (3, False), (2, True), (3, True), "during", "within"} <= kinds
    assert mod.family(3, seed=5) == missions[:3]  # seeded
    res = train(spec_from_dict(missions[1]))
    assert verify(res.tube).certified


OVERLAP = """
task:
  horizon: 12
  workspace: {box: {lower: [0, 0], upper: [10, 10]}}
  start: {center: [1, 1], radius: 0.4}
  target: {center: [9, 9], radius: 0.4}
  min_radius: 0.1
  obstacles:
    - {name: post, box: {lower: [3, 3], upper: [5, 5]}}
    - {name: mover, ball: {center: [7, 4], radius: 0.5},
       motion: {oscillate: {axis: 1, amplitude: 1.0, period: 4}}}
  visits:
    - {name: a, box: {lower: [5.5, 1], upper: [7, 2.5]}, during: [2, 4]}
    - {name: b, ball: {center: [6.5, 2.2], radius: 0.7}, during: [3, 5]}
    - {name: c, ball: {center: [2, 7], radius: 0.6}, within: [4, 9]}
    - {name: d, box: {lower: [8, 6], upper: [9, 7]}, within: [0, 12]}
    - {name: a2, box: {lower: [5.5, 1], upper: [7, 2.5]}, within: [3, 3]}
system: {plant: single_integrator}
"""


def test_overlapping_windows_and_a_within_inside_a_hold():
    """Windows of meeting regions overlap (one anchor in both), a `within` instant falls inside
    that hold, a moving obstacle: the base curve stays within L_c and the mission certifies.
    The tube is trained on 200 collocation points (the task's own: the windows, the hold, the
    obstacle are the same; "auto" gives this task 1038, 421 epochs of 5 s of CPU instead of
    202 epochs of 2 s): the proof covers the whole horizon whatever the points."""
    from pinstt_cli.learn.visits import visit_base_curve

    spec = load_spec_text(OVERLAP + "tube: {collocation_points: 200}\n")
    base, _ = visit_base_curve(spec)
    _, d = base.evaluate(np.linspace(0.0, 1.0, 100_001))
    assert (np.linalg.norm(d[:, :-1], axis=1) / spec.task.horizon).max() <= 5.0
    res = train(spec)
    cert = verify(res.tube)
    assert cert.status == "certified", cert.counterexample
    assert res.tube.base.visit_times[4] == 3.0
