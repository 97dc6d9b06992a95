"""task.visits in simulate, the MCAP log and the report (no training: tubes of known form).

* the visit judgement against closed forms on hand-made trajectories (y(t) = (t, 0) through a
  box and a ball), and the chunked accumulator against the reference on recorded samples;
* simulate: every rollout's metrics say "visited NAME MODE [a, b]: yes/no", a missed visit is a
  T-RAS violation with its reason, the summary counts the rollouts that met each visit, and the
  record round-trips (older records read with no visits);
* the log: each region is in the scene messages of its window only (lifetime up to b, deleted
  outside), the metadata names the visits;
* the report: the visit table (mode, window, τ, proved margin, rollouts k/K).
"""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest
from sim_helpers import sim_dict, straight_tube

from pinstt_cli.outputs.mcap_log import read_rollouts, write_rollouts
from pinstt_cli.sim.rollout_metrics import Rollouts
from pinstt_cli.sim.simulation import simulate
from pinstt_cli.sim.visits import VisitAccumulator, visit_outcomes
from pinstt_cli.spec import spec_from_dict

# the straight tube runs from (1, 1) at t = 0 to (3, 2) at t = 2: c(t) = (1 + t, 1 + t / 2)
PICK = {"name": "pick", "box": {"lower": [1.6, 1.2], "upper": [2.4, 1.8]}, "during": [0.8, 1.2]}
FAR = {"name": "far", "ball": {"center": [3.2, 3.2], "radius": 0.4}, "within": [0.5, 0.6]}


def _spec(*visits, **sim):
    d = sim_dict(**({"rollouts": 3} | sim))
    d["task"]["visits"] = [copy.deepcopy(v) for v in visits]
    return spec_from_dict(d)


class _Task:
    """A task with visits only (what the judgement reads)."""

    def __init__(self, visits):
        self.visit_list = visits

    def visit_name(self, i):
        return self.visit_list[i].name


def _line_task(*visits):
    d = sim_dict()
    d["task"]["workspace"] = {"box": {"lower": [-5, -5], "upper": [5, 5]}}
    d["task"]["start"] = {"center": [0.0, 0.0], "radius": 0.3}
    d["task"]["target"] = {"center": [3.0, 0.0], "radius": 0.3}
    d["task"]["horizon"] = 3.0
    d["task"]["obstacles"] = []
    d["task"]["visits"] = list(visits)
    return spec_from_dict(d).task


BOX = {
    "box": {"lower": [1.0, -1.0], "upper": [2.0, 1.0]}
}  # y(t) = (t, 0) is inside for t in [1, 2]


def test_the_judgement_matches_closed_forms_on_a_straight_line():
    t = np.linspace(0.0, 3.0, 301)  # steps of 0.01
    y = np.stack([t, np.zeros_like(t)], axis=1)[None]  # (1, T, 2): y(t) = (t, 0)
    task = _line_task(
        {"name": "in", **BOX, "during": [1.2, 1.8]},  # inside all along: yes, margin 0.2
        {"name": "early", **BOX, "during": [0.5, 1.5]},  # outside before t = 1: no, -0.5
        {"name": "late", **BOX, "within": [2.5, 3.0]},  # never inside: no, best -0.5 at 2.5
        {"name": "some", **BOX, "within": [1.5, 3.0]},  # inside at 1.5: yes, best 0.5 at 1.5
        {"name": "ball", "ball": {"center": [1.5, 0.0], "radius": 0.5}, "within": [0.0, 3.0]},
        {"name": "instant", **BOX, "during": [1.005, 1.005]},  # no step: judged at t = 1.0
    )
    want = [True, False, False, True, True, True]
    margins = [0.2, -0.5, -0.5, 0.5, 0.5, 0.0]
    # closed forms: box margin of (t, 0) is min(t - 1, 2 - t, 1); ball 0.5 - |t - 1.5|
    out = visit_outcomes(t, y, np.array([300]), task)
    assert [o["visited"] for o in out] == [[w] for w in want]
    assert out[0]["text"] == "visited in during [1.2, 1.8]"
    acc = VisitAccumulator(task, t, 1)
    for a in range(0, t.size, 7):  # chunks of 7 steps
        b = min(a + 7, t.size)
        acc.fold(a, y[:, a:b].transpose(1, 0, 2), np.ones((b - a, 1), bool))
    res = acc.finish(t, np.array([300]), y[:, -1])
    assert res["visited"][0].tolist() == want
    np.testing.assert_allclose(res["visit_margin"][0], margins, atol=1e-9)
    texts = [e[1] for e in res["events"][0]]
    assert texts[0].startswith("missed visit early during [0.5, 1.5]: outside the region at t=0.5")
    assert "missed visit late within [2.5, 3]" in texts[1] and len(texts) == 2
    # a rollout that stopped at t = 1.5 misses "in" (its window ends at 1.8) but met "some"
    out = visit_outcomes(t, y, np.array([150]), task)
    assert out[0]["visited"] == [False] and out[3]["visited"] == [True]


def _judge(task, t, y, last, chunk):
    """visit_outcomes and the chunked accumulator on the same samples: both 'visited' lists."""
    k = y.shape[0]
    valid = np.arange(t.size)[:, None] <= last[None, :]
    acc = VisitAccumulator(task, t, k)
    for a in range(0, t.size, chunk):
        b = min(a + chunk, t.size)
        acc.fold(a, y[:, a:b].transpose(1, 0, 2), valid[a:b])
    res = acc.finish(t, last, y[np.arange(k), last])
    return [o["visited"] for o in visit_outcomes(t, y, last, task)], res


def test_a_dwell_is_judged_over_its_whole_hold_in_one_region():
    # y(t) = (t, 0) is inside BOX for t in [1, 2] (1 s), inside the union of two boxes that
    # overlap in x in [1.5, 1.6] for t in [1, 2.5], inside either one at most 1 s
    t = np.linspace(0.0, 3.0, 301)
    y = np.stack([t, np.zeros_like(t)], axis=1)[None]
    left = {"box": {"lower": [1.0, -1.0], "upper": [1.6, 1.0]}}
    right = {"box": {"lower": [1.5, -1.0], "upper": [2.5, 1.0]}}
    task = _line_task(
        {"name": "short", **BOX, "within": [0.5, 1.5], "hold": 0.8},  # [1, 1.8]: yes
        {"name": "long", **BOX, "within": [0.5, 1.5], "hold": 1.5},  # 1 s inside only: no
        {"name": "late", **BOX, "within": [1.5, 1.6], "hold": 0.6},  # [1.5, 2.1] leaves: no
        {"name": "either", "any_of": [left, right], "within": [0.0, 1.5], "hold": 1.2},  # no
        {"name": "one", "any_of": [left, right], "within": [0.0, 1.5], "hold": 0.9},  # right
    )
    want = [True, False, False, False, True]
    ref, res = _judge(task, t, y, np.array([300]), 7)
    assert ref == [[w] for w in want]
    assert res["visited"][0].tolist() == want
    # closed forms: the met dwells' least margins (min over the run from its first step)
    assert res["visit_margin"][0][0] == pytest.approx(0.0, abs=1e-9)  # the run starts at 1.0
    texts = [e[1] for e in res["events"][0]]
    assert any("missed visit long" in x and "at most 1 s" in x for x in texts)
    # a rollout that stopped at t = 1.5 is inside [1, 1.5] only: no dwell of 0.8 s
    ref, res = _judge(task, t, y, np.array([150]), 40)
    assert ref[0] == [False] and res["visited"][0, 0] == np.False_


def _frozen_walks(seed, k, step):
    """k random walks in the plane from (1.5, 0) over t in [0, 3] (151 steps), each stopped
    at its last step (the first runs to the end) and held there: (t, walks (k, T, 2), last,
    valid (T, k))."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 3.0, 151)
    y = np.cumsum(rng.normal(0, step, (k, t.size, 2)), axis=1) + [1.5, 0.0]
    last = rng.integers(20, t.size, k)
    last[0] = t.size - 1
    valid = np.arange(t.size)[:, None] <= last[None, :]
    frozen = np.where(valid.T[:, :, None], y, y[np.arange(k), last][:, None])
    return t, frozen, last, valid


def test_the_accumulator_equals_the_reference_on_dwells_of_random_walks():
    t, frozen, last, _ = _frozen_walks(5, 12, 0.05)
    ball = {"ball": {"center": [1.5, 0.0], "radius": 0.3}}
    task = _line_task(
        {"name": "a", **BOX, "within": [0.0, 2.0], "hold": 0.5},
        {"name": "b", **ball, "within": [0.5, 1.5], "hold": 0.3},
        {"name": "c", "any_of": [ball, BOX], "within": [0.0, 1.0], "hold": 1.0},
    )
    ref, res = _judge(task, t, frozen, last, 33)
    assert res["visited"].T.tolist() == ref
    assert 0 < res["visited"].sum() < res["visited"].size  # both answers occur


def test_the_accumulator_equals_the_reference_on_random_walks():
    k = 9
    t, frozen, last, valid = _frozen_walks(4, k, 0.15)
    task = _line_task(
        {"name": "a", **BOX, "during": [0.2, 0.4]},
        {"name": "b", **BOX, "within": [1.0, 2.5]},
        {"name": "c", "ball": {"center": [1.5, 0.3], "radius": 0.6}, "within": [0.0, 1.0]},
        {"name": "d", "ball": {"center": [1.5, 0.0], "radius": 1.0}, "during": [2.0, 2.9]},
    )
    acc = VisitAccumulator(task, t, k)
    for a in range(0, t.size, 40):
        b = min(a + 40, t.size)
        acc.fold(a, frozen[:, a:b].transpose(1, 0, 2), valid[a:b])
    res = acc.finish(t, last, frozen[np.arange(k), last])
    ref = visit_outcomes(t, frozen, last, task)
    got = res["visited"].T.tolist()
    assert got == [o["visited"] for o in ref]
    assert 0 < res["visited"].sum() < res["visited"].size  # both answers occur


def test_simulate_judges_every_visit_and_a_miss_violates_the_task():
    spec = _spec(PICK, FAR)
    ro = simulate(straight_tube(spec), spec)
    m = ro.metrics(0)
    assert m["visits"] == [
        "visited pick during [0.8, 1.2]: yes",
        "visited far within [0.5, 0.6]: no",
    ]
    assert m["visited"] == [True, False] and m["satisfied"] is False
    assert m["reason"].startswith("missed visit far within [0.5, 0.6]: never inside")
    # the margins are those of the recorded outputs (every step recorded)
    y = ro.output()
    sel = (ro.t >= 0.8) & (ro.t <= 1.2)
    box = np.minimum(y[:, sel] - [1.6, 1.2], [2.4, 1.8] - y[:, sel]).min(axis=(1, 2))
    np.testing.assert_allclose(ro.visit_margin[:, 0], box, atol=1e-12)
    ref = visit_outcomes(ro.t, y, ro.last, spec.task)
    assert ro.visited.T.tolist() == [o["visited"] for o in ref]
    s = ro.summary()
    assert [(v["label"], v["visited"], v["rollouts"]) for v in s["visits"]] == [
        ("pick during [0.8, 1.2]", 3, 3),
        ("far within [0.5, 0.6]", 0, 3),
    ]
    assert s["satisfied"] == 0 and not ro.all_satisfied
    ok = _spec(PICK)
    good = simulate(straight_tube(ok), ok)
    assert good.all_satisfied and good.summary()["visits"][0]["visited"] == 3


def test_the_record_round_trips_and_older_ones_read_without_visits():
    spec = _spec(PICK, FAR)
    ro = simulate(straight_tube(spec), spec, rollouts=2)
    data = json.loads(json.dumps(ro.to_dict(trajectories=False)))
    assert data["schema_version"] == 3
    back = Rollouts.from_dict(data)
    assert np.array_equal(back.visited, ro.visited) and back.visits == ro.visits
    assert back.summary()["visits"] == ro.summary()["visits"]
    old = {k: v for k, v in data.items() if k not in ("visits", "visited", "visit_margin")}
    v2 = Rollouts.from_dict({**old, "schema_version": 2})
    assert v2.visited.shape == (2, 0) and v2.metrics(0)["visits"] == []


@pytest.fixture(scope="module")
def logged(tmp_path_factory):
    spec = _spec(PICK, FAR, {**PICK, "name": "blink", "during": [1.51, 1.51]}, dt=0.02)
    tube = straight_tube(spec)
    ro = simulate(tube, spec, rollouts=2)
    path = write_rollouts(tmp_path_factory.mktemp("log") / "r.mcap", ro, tube, scene_rate=10.0)
    return spec, ro, path


def test_the_log_shows_each_region_only_in_its_window(logged):
    spec, ro, path = logged
    log = read_rollouts(path)
    assert log.metadata["schema_version"] == "6"
    meta = json.loads(log.metadata["visits"])
    assert [(v["name"], v["mode"], v["window"]) for v in meta] == [
        ("pick", "during", [0.8, 1.2]),
        ("far", "within", [0.5, 0.6]),
        ("blink", "during", [1.51, 1.51]),
    ]
    windows = {"visit/pick": (0.8, 1.2), "visit/far": (0.5, 0.6)}
    shown: dict[str, list[float]] = {"visit/pick": [], "visit/far": [], "visit/blink": []}
    t0 = log.scenes[0][0]
    for ns, scene in log.scenes:
        t = (ns - t0) / 1e9
        ids = {e["id"]: e for e in scene["entities"]}
        gone = {d["id"] for d in scene["deletions"]}
        for eid in shown:
            assert (eid in ids) != (eid in gone)  # shown or deleted, never both, never neither
            if eid in ids:
                shown[eid].append(round(t, 9))
                e = ids[eid]
                life = e["lifetime"]["sec"] + e["lifetime"]["nsec"] / 1e9
                if eid in windows:
                    a, b = windows[eid]
                    assert a - 1e-9 <= t <= b + 1e-9 and life == pytest.approx(b - t, abs=1e-9)
                    assert {kv["key"]: kv["value"] for kv in e["metadata"]}["a"] == f"{a:g}"
    assert shown["visit/pick"] == [0.8, 0.9, 1.0, 1.1, 1.2]  # the scene times in [0.8, 1.2]
    assert shown["visit/far"] == [0.5, 0.6]
    assert shown["visit/blink"] == [1.5]  # an instant between scenes: the nearest one
    pick = next(e for _, s in log.scenes for e in s["entities"] if e["id"] == "visit/pick")
    cube = pick["cubes"][0]
    assert cube["pose"]["position"]["x"] == pytest.approx(2.0)
    assert cube["size"]["x"] == pytest.approx(0.8) and cube["size"]["y"] == pytest.approx(0.6)
    assert pick["texts"][0]["text"] == "pick during [0.8, 1.2]"
    back = log.rollouts
    assert np.array_equal(back.visited, ro.visited)
    assert back.metrics(0)["visits"] == ro.metrics(0)["visits"]


def test_the_report_has_the_visit_table_and_draws_the_regions(trained, monkeypatch):
    """The visit table, and a report with visits builds every figure; the overview, which
    draws the regions in space-time and in the top view, is rendered to PNG here, the others
    are given their digests (figure_helpers.stand_in_png: they are rendered for real in the
    reports of tasks without visits)."""
    from figure_helpers import SIGNATURE, figure_digest, stand_in_png
    from test_visits import WITHIN

    from pinstt_cli.outputs import figures as F
    from pinstt_cli.outputs.report import RolloutData, build_report

    tube = trained(WITHIN).tube  # train, then verify: once per session (conftest.py)
    cert = trained(WITHIN).certificate.to_dict()
    ro = simulate(tube, rollouts=2)
    data = RolloutData.from_rollouts(ro)
    real_png = F.png
    overview = real_png(F.overview(tube.spec, tube, data))
    assert overview.startswith(SIGNATURE) and len(overview) > 10_000
    stand_in_png(monkeypatch)
    rep = build_report(tube.spec, tube=tube, certificate=cert, rollouts=data, animate=False)
    (table,) = next(s for s in rep.sections if s.title == "Visits").tables
    assert table.headers[:4] == ("visit", "mode", "window [s]", "τ [s]")
    proved = {c["name"]: c for c in cert["constraints"] if c["kind"] == "visit"}
    taus = tube.base.visit_times
    for row, name, window, tau, seen in zip(
        table.rows, ("check", "pick"), ("[3, 6]", "[6, 8]"), taus, ro.summary()["visits"],
        strict=True,
    ):  # fmt: skip
        assert row[:3] == (name, "within", window)
        assert float(row[3]) == pytest.approx(tau, rel=1e-3)
        assert float(row[4]) == pytest.approx(proved[f"visit {name}"]["min_margin"], rel=1e-3)
        assert row[5] == "proved" and row[6] == f"{seen['visited']}/2"
    assert ro.summary()["visits"][0]["visited"] == 2  # the trained tube's rollouts visit
    per = next(s for s in rep.sections if s.title == "Rollouts").tables[1]
    assert per.headers[-2] == "visits met" and per.rows[0][-2] == f"{sum(ro.visited[0])}/2"
    md = rep.markdown()
    assert "| check | within | [3, 6] |" in md and "## Visits" in md
    assert {"overview", "tube"} <= {f.key for f in rep.figures}
    # the report's overview is the figure rendered above
    drawn = next(f.png for f in rep.figures if f.key == "overview")
    assert drawn == figure_digest(F.overview(tube.spec, tube, data))
    # a certificate of another tube proves nothing here: no margins in the table
    other = build_report(tube.spec, tube=tube, certificate=cert, certificate_problem="other",
                         rollouts=data, figures=False)  # fmt: skip
    (table,) = next(s for s in other.sections if s.title == "Visits").tables
    assert all(r[4] == "—" for r in table.rows)


def test_the_figures_draw_each_region_with_its_window():
    """The regions' artists: a slab from a to b in the space-time view, a labelled outline in
    the top view, the rectangle [a, b] x [lower_i, upper_i] in the series."""
    from pinstt_cli.outputs.figures.style import new_figure
    from pinstt_cli.outputs.figures.visit_regions import (
        visits_in_plane,
        visits_over_time,
        visits_space_time,
    )

    spec = _spec(PICK, FAR)
    fig = new_figure(6, 4)
    ax = fig.add_subplot(1, 1, 1)
    visits_over_time(ax, spec, 1)
    rects = sorted((p.get_x(), p.get_width(), p.get_y(), p.get_height()) for p in ax.patches)
    np.testing.assert_allclose(rects, [(0.5, 0.1, 2.8, 0.8), (0.8, 0.4, 1.2, 0.6)], atol=1e-12)
    ax = fig.add_subplot(1, 2, 1)
    visits_in_plane(ax, spec, 0, 1, t=1.0)  # a frame at t = 1: only pick's window is open
    assert [a.get_text() for a in ax.texts] == ["pick during [0.8, 1.2]"]
    ax3 = fig.add_subplot(1, 2, 2, projection="3d")
    visits_space_time(ax3, spec)
    z = sorted({round(float(v), 9) for line in ax3.lines for v in line.get_data_3d()[2]})
    assert z == [0.5, 0.6, 0.8, 1.2]
