"""benchmarks/fleet_tasks.py: fleet task generators, feasible by a witness or infeasible by
argument.

* every feasible family over a few seeds carries a witness that passes the dense check, and
  its YAML is a fleet spec the real loader accepts;
* the check can fail: a shifted, a sped-up or a colliding witness is refused;
* the infeasible corridor tasks are infeasible for the stated reason (and, for the deadline
  variant, each agent alone is not);
* the same seed gives the same text; the generator's defaults are the spec's.
"""

from __future__ import annotations

import copy
import functools

import numpy as np
import pytest
from bench_helpers import load_benchmark

from pinstt_cli.spec import load_spec_text
from pinstt_cli.spec.model import LipschitzSpec, TubeConfig

ft = load_benchmark("fleet_tasks")
SEEDS = (0, 1, 2)
FEASIBLE = [
    ("swap", {}),
    ("swap", {"agents": 4}),
    ("quad_corners", {}),
    ("hall", {}),
    ("scale", {"agents": 4}),
    ("scale", {"agents": 16, "obstacles": 3}),
    ("corridor", {"feasible": True}),
]
INFEASIBLE = [("corridor", {"variant": "lane"}), ("corridor", {"variant": "deadline"})]


@functools.cache
def _generated(family: str, seed: int, **kw) -> tuple[str, dict]:
    """``ft.generate(family, seed, **kw)`` once per process: the tests below only read it
    (a test that breaks a witness or a spec breaks a deep copy). A generator is
    deterministic (test_deterministic_and_defaults compares a fresh call with this one)."""
    return ft.generate(family, seed, **kw)


def _ids(cases):
    return [f"{f}-{'-'.join(f'{k}{v}' for k, v in kw.items())}" for f, kw in cases]


@pytest.mark.parametrize(("family", "kw"), FEASIBLE, ids=_ids(FEASIBLE))
def test_witness_passes_and_spec_loads(family, kw):
    for seed in SEEDS if family not in ("hall", "scale") else SEEDS[:2]:
        text, info = _generated(family, seed, **kw)
        assert info["feasible"] and info["witness"] is not None
        # the generator's own dense check of its witness, check_witness(spec, witness) at the
        # default samples and clearance (a feasible task whose witness fails is never given)
        rep = info["report"]
        assert rep is not None and rep["ok"], rep and rep["problems"]
        assert rep["pair"][0] >= ft.CLEARANCE
        if seed == 0:  # a finer check agrees
            assert ft.check_witness(info["spec"], info["witness"], samples=16001)["ok"]
        spec = load_spec_text(text)
        assert spec.task.agents is not None
        assert len(spec.task.agents) == len(info["spec"]["task"]["agents"])
        assert spec.name == info["name"]


@pytest.mark.parametrize(("family", "kw"), INFEASIBLE, ids=_ids(INFEASIBLE))
def test_infeasible_specs_load(family, kw):
    for seed in SEEDS:
        text, info = ft.generate(family, seed, **kw)
        assert not info["feasible"] and info["reason"]
        spec = load_spec_text(text)
        assert len(spec.task.agents) == 2


def test_targets_of_the_issue():
    _, info = _generated("swap", 0)
    t = info["spec"]["task"]
    assert len(t["agents"]) == 8 and t["horizon"] == 12.0
    assert {a["start"]["radius"] for a in t["agents"]} == {0.3}
    assert {a["target"]["radius"] for a in t["agents"]} == {1.2}
    c = np.array([a["start"]["center"] for a in t["agents"]])
    g = np.array([a["target"]["center"] for a in t["agents"]])
    assert np.allclose(c, -g, atol=1e-3)  # antipodal
    _, info = _generated("quad_corners", 0)
    t = info["spec"]["task"]
    assert info["spec"]["system"]["plant"] == "double_integrator"
    assert t["workspace"]["box"] == {"lower": [-1.0] * 3, "upper": [9.0] * 3}
    assert t["min_radius"] == 0.1 and t["horizon"] == 20.0
    c = np.array([a["start"]["center"] for a in t["agents"]])
    g = np.array([a["target"]["center"] for a in t["agents"]])
    centre = c.mean(axis=0)
    assert np.allclose(c + g, 2 * centre, atol=1e-3)  # opposite corners
    _, info = _generated("hall", 0)
    t = info["spec"]["task"]
    assert t["workspace"]["box"]["upper"] == [20.0, 9.5]
    assert len(t["agents"]) == 16 and len(t["obstacles"]) == 3
    assert "tube" not in info["spec"]  # the issue's targets use the defaults


def _shifted(info, i, dx):
    w = copy.deepcopy(info["witness"])
    w.paths[i].points = w.paths[i].points + np.asarray(dx, float)
    return w


def test_broken_witnesses_fail():
    _, info = _generated("swap", 0)
    spec, w = info["spec"], info["witness"]
    # one agent shifted: it starts outside its start ball
    assert not ft.check_witness(spec, _shifted(info, 3, (0.5, 0.0)))["ok"]
    # one agent follows its neighbour's path: they collide
    bad = copy.deepcopy(w)
    bad.paths[1] = copy.deepcopy(w.paths[0])
    rep = ft.check_witness(spec, bad)
    assert not rep["ok"] and any("closer than separation" in p for p in rep["problems"])
    # the ring turns the other way for one agent: it meets its neighbours head on
    bad = copy.deepcopy(w)
    p = bad.paths[2]
    p.points[1:-1, 1] *= -1.0
    assert not ft.check_witness(spec, bad)["ok"]
    # too fast: the whole swap in a tenth of the horizon
    bad = copy.deepcopy(w)
    for p in bad.paths:
        p.times = p.times / 10.0
        p.times[-1] = spec["task"]["horizon"]
    rep = ft.check_witness(spec, bad)
    assert any("speed" in p for p in rep["problems"])
    # a hall robot through a rack
    _, info = _generated("hall", 1)
    rack = info["spec"]["task"]["obstacles"][0]["box"]
    bad = copy.deepcopy(info["witness"])
    mid = np.add(rack["lower"], rack["upper"]) / 2
    p = bad.paths[0]
    k = len(p.times) // 2
    p.points[k] = mid
    rep = ft.check_witness(info["spec"], bad)
    assert any("hits rack" in q for q in rep["problems"])
    # the separation makes a tight witness fail
    spec = copy.deepcopy(info["spec"])
    spec["task"]["separation"] = 1.0
    assert not ft.check_witness(spec, info["witness"])["ok"]


def test_sampling_slack_is_rigorous():
    """Two agents pass each other at the closest point between two samples: the sampled
    margins alone would miss it, the bound does not."""
    spec = {
        "task": {
            "horizon": 1.0,
            "min_radius": 0.1,
            "workspace": {"box": {"lower": [-10, -10], "upper": [10, 10]}},
            "agents": [
                {
                    "name": "a",
                    "start": {"center": [-4, 0.05], "radius": 0.1},
                    "target": {"center": [4, 0.05], "radius": 0.1},
                },
                {
                    "name": "b",
                    "start": {"center": [4, -0.05], "radius": 0.1},
                    "target": {"center": [-4, -0.05], "radius": 0.1},
                },
            ],  # fmt: skip
        }
    }
    w = ft.Witness(
        [
            ft.AgentPath(np.array([0.0, 1.0]), np.array([[-4, 0.05], [4, 0.05]]), 0.1),
            ft.AgentPath(np.array([0.0, 1.0]), np.array([[4, -0.05], [-4, -0.05]]), 0.1),
        ]
    )
    # 2 samples: t = 0 and 1 only; they cross at t = 0.5
    assert not ft.check_witness(spec, w, samples=2)["ok"]
    assert not ft.check_witness(spec, w, samples=4)["ok"]


def test_corridor_infeasible_for_the_stated_reason():
    for seed in SEEDS:
        _, info = ft.corridor(seed, variant="lane")
        t = info["spec"]["task"]
        width = t["workspace"]["box"]["upper"][1] - t["workspace"]["box"]["lower"][1]
        assert width < 4 * t["min_radius"] + t.get("separation", 0.0)
        xs = [a["start"]["center"][0] < a["target"]["center"][0] for a in t["agents"]]
        assert xs == [True, False]  # they must swap their x-order
        _, info = ft.corridor(seed, variant="deadline")
        t = info["spec"]["task"]
        walls = [o["box"] for o in t["obstacles"]]
        ell = walls[0]["upper"][0] - walls[0]["lower"][0]
        gap = walls[1]["lower"][1] - walls[0]["upper"][1]
        assert gap < 4 * t["min_radius"] + t.get("separation", 0.0)
        assert t["horizon"] < 2 * ell / ft.L_C_DEFAULT  # two disjoint traversals do not fit
        assert info["solo_ok"]  # but either agent alone makes it


def test_deterministic_and_defaults():
    # a fresh call against another call of the process (_generated's, made by the witness
    # tests or here): the same seed the same text, another seed another text
    for fam, kw in (("swap", {}), ("scale", {"agents": 4})):
        fresh = ft.generate(fam, 1, **kw)[0]
        assert fresh == _generated(fam, 1, **kw)[0]
        assert fresh != _generated(fam, 2, **kw)[0]
    assert LipschitzSpec().center == ft.L_C_DEFAULT
    assert TubeConfig().margin >= ft.CLEARANCE
