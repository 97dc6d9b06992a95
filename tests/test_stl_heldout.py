"""What issue 27's held-out robustness pass found (benchmarks/stlpy_heldout.py), each as a tiny
spec, no training beyond a few dozen epochs:

* a target ``any_of`` is tried by the route search's way, not by straight distance: the member
  nearer in a straight line behind a wall comes second (NarrowPassage moved, seed 10: 5.3 m
  straight and 15.9 m of way against 6.9 m and 10.5 m), and without the wall the straight
  order is kept;
* a base curve whose start ball lies nearer an obstacle than the margin gets one knot just
  after t = 0, on the natural spline through the other knots (the centre's spline the same, at
  dense samples), the radius there 2 margins inside the clearance; with room, the same knots;
* the margin asked of training near such a start ball grows from the ball's own margin at
  0.5 m/s (trainer.END_CAP_RATE), and a start with room asks tube.margin everywhere;
* a free end's ball in a region whose centre a pillar covers is put at a clear point of the
  region, a margin from the pillar (it met the pillar at t_c: undecided), and a clear centre
  is kept; so is a ``during`` visit's anchor;
* a taut run turning back in a key keeps the visit margin at its τ;
* the benchmark's exact flood fill (room >= r_d + h / 2, exact) tells a neck narrower than
  2 r_d, where the lenient one (which keeps every true centre) cannot refute a claim.
"""

from __future__ import annotations

import numpy as np
import pytest
from bench_helpers import load_benchmark

from pinstt_cli.learn.base_curve import RADIUS_RATE_SHARE, base_curve, end_knots
from pinstt_cli.learn.target_end import end_candidates, route_lengths
from pinstt_cli.spec import load_spec_text
from pinstt_cli.tube import KNOT_QUANTUM, Boundary

TWO_GOALS = """
task:
  horizon: 30
  workspace: {box: {lower: [0, 0], upper: [10, 10]}}
  start: {center: [2, 5], radius: 0.1}
  target:
    any_of:
      - {center: [5, 5], radius: 0.2}
      - {center: [2, 9.5], radius: 0.2}
  min_radius: 0.05
  obstacles:
WALL
tube: {lipschitz: {center: 1.0}}
system: {plant: single_integrator}
"""
# a cup around member 0 (5, 5), open on its far side: 3 m straight, about 9 m of way
CUP = """    - {name: west, box: {lower: [3.5, 3], upper: [4, 7]}}
    - {name: south, box: {lower: [3.5, 3], upper: [7, 3.5]}}
    - {name: north, box: {lower: [3.5, 6.5], upper: [7, 7]}}"""
POST = "    - {name: post, box: {lower: [8, 8], upper: [8.5, 8.5]}}"  # in the way of neither


@pytest.mark.parametrize(("wall", "first"), [(CUP, 1), (POST, 0)])
def test_target_members_are_tried_by_the_way_not_the_straight_line(wall, first) -> None:
    spec = load_spec_text(TWO_GOALS.replace("WALL", wall))
    lengths = route_lengths(spec, np.array([2.0, 5.0]))
    assert [k for _, k in end_candidates(spec)] == [first, 1 - first]
    # member 1 is 4.5 m away in a straight line, clear of every wall: its way is that line
    assert lengths[1] == pytest.approx(4.5, abs=1e-9)
    if wall is CUP:  # around the cup: out past x = 7 and back, at least 2 * 2 + 3 m
        assert lengths[0] > 7.0 > lengths[1]
    else:
        assert lengths[0] == pytest.approx(3.0, abs=1e-9)


SHORT_START = """
task:
  horizon: 10
  workspace: {box: {lower: [0, 0], upper: [10, 4]}}
  start: {center: [1, 2], radius: 0.1}
  target: {center: [9, 1], radius: 0.1}
  min_radius: 0.05
  obstacles:
    - {name: lid, box: {lower: [0.5, LOW], upper: [1.5, 3]}}
tube: {lipschitz: {center: 1.0}, margin: 0.02}
system: {plant: single_integrator}
"""


def _route(spec):
    t = np.linspace(0.0, 10.0, 21)
    pts = np.stack([1 + 0.8 * t, 2 - 0.1 * t], axis=1)
    lid_low = float(spec.task.obstacles[0].box.lower[1])
    clear = np.minimum(lid_low - pts[:, 1], pts[:, 1])  # the lid above, the floor below
    return t, pts, clear


@pytest.mark.parametrize(("low", "added"), [(2.104, True), (2.5, False)])
def test_a_start_ball_short_of_the_margin_gets_a_knot_on_the_same_spline(low, added) -> None:
    spec = load_spec_text(SHORT_START.replace("LOW", str(low)))
    bc = Boundary.from_spec(spec)
    t, pts, clear = _route(spec)
    s = t / 10.0
    s2, p2, c2 = end_knots(s, pts.copy(), clear, bc, 0.02, 2.0, None)
    assert (len(s2) == len(s) + 1) == added
    curve = base_curve(t, pts, clear, bc, 0.05, 0.02, 2.0)
    assert len(curve.knots) == len(s) + int(added)
    if not added:
        assert np.array_equal(curve.knots, np.round(s / KNOT_QUANTUM) * KNOT_QUANTUM)
        return
    # the knot: where the ramp at RADIUS_RATE_SHARE L_r leaves the ball 2 margins inside
    rate = RADIUS_RATE_SHARE * 2.0
    short = 0.1 + 0.02 - (low - 2.0)
    assert s2[1] * 10.0 == pytest.approx((short + 0.02) / rate, abs=1e-6)
    # the centre's spline is the one through the other knots (natural spline: unique)
    from scipy.interpolate import CubicSpline

    ss = np.linspace(0.0, 1.0, 2001)
    others = np.delete(curve.knots, 1), np.delete(curve.values[:, :2], 1, axis=0)
    want = CubicSpline(*others, bc_type="natural")(ss)
    got = curve.evaluate(ss)[0][:, :2]
    assert np.max(np.abs(got - want)) < 1e-9
    r_knot = curve.values[1, 2]
    assert r_knot <= c2[1] - 0.02  # the radius has the margin at the new knot


def test_the_margin_asked_near_a_short_start_grows_from_its_own() -> None:
    import torch

    from pinstt_cli.learn.trainer import END_CAP_RATE, Trainer

    for low, short in ((2.104, True), (2.5, False)):
        spec = load_spec_text(SHORT_START.replace("LOW", str(low)))
        tr = Trainer(spec, 0, torch.device("cpu"), torch.float64)
        cap = tr._end_caps(tr.times)
        if not short:
            assert np.all(np.isinf(cap))
            inner = (tr.times > 0) & (tr.times < 10)
            assert np.all(tr.margins[inner] == 0.02)
            continue
        m_s = low - 2.0 - 0.1  # the start ball's own margin, 0.004 m
        assert cap == pytest.approx(m_s + END_CAP_RATE * tr.times)
        assert np.all(tr.margins <= np.maximum(m_s + END_CAP_RATE * tr.times, 0.0) + 1e-15)
        late = tr.times > (0.02 - m_s) / END_CAP_RATE
        assert np.all(tr.margins[late & (tr.times < 10)] == 0.02)


PILLAR_FREE = """
task:
  horizon: 15
  workspace: {box: {lower: [0, 0], upper: [10, 10]}}
  start: {center: [1, 1], radius: 0.1}
  min_radius: 0.05
  obstacles:
    - {name: pillar, box: {lower: [LO, LO], upper: [HI, HI]}}
  visits:
    - {name: v, box: {lower: [4, 4], upper: [6, 6]}, within: [0, 12]}
tube: {lipschitz: {center: 1.0}}
system: {plant: single_integrator}
"""


@pytest.mark.parametrize(("lo", "hi", "moved"), [(4.6, 5.4, True), (8.0, 8.5, False)])
def test_a_free_end_ball_is_put_clear_of_a_pillar_over_its_regions_centre(lo, hi, moved) -> None:
    # the pillar over the box's centre: the end ball at (5, 5) met it at t_c and the task
    # ended undecided ("no tube for any end ball tried"); now a clear point of the box
    from pinstt_cli.geometry import Obstacles
    from pinstt_cli.learn.target_end import free_end_balls

    spec = load_spec_text(PILLAR_FREE.replace("LO", str(lo)).replace("HI", str(hi)))
    ((c, r),) = free_end_balls(spec)
    assert np.all(c - r >= 4.0) and np.all(c + r <= 6.0)  # inside the visit's box
    if not moved:
        assert np.array_equal(c, [5.0, 5.0])
        return
    sd = float(Obstacles.from_task(spec.task).signed_distance(c[None], np.zeros(1))[0, 0])
    assert sd - r >= 0.02  # clear of the pillar by the margin
    assert r >= 0.05


PILLAR_DURING = """
task:
  horizon: 15
  workspace: {box: {lower: [0, 0], upper: [10, 10]}}
  start: {center: [1, 1], radius: 0.1}
  target: {center: [9, 9], radius: 0.1}
  min_radius: 0.05
  obstacles:
    - {name: pillar, box: {lower: [LO, LO], upper: [HI, HI]}}
  visits:
    - {name: v, box: {lower: [4, 4], upper: [6, 6]}, during: [6, 8]}
tube: {lipschitz: {center: 1.0}}
system: {plant: single_integrator}
"""


@pytest.mark.parametrize(("lo", "hi", "moved"), [(4.6, 5.4, True), (8.0, 8.5, False)])
def test_a_during_anchor_holds_clear_of_a_pillar_over_its_regions_centre(lo, hi, moved) -> None:
    # the anchor at the box's centre held the base curve inside the pillar for [6, 8]
    # (double integrator, A = 0.5: 5000 epochs, 83 s of CPU, not converged); now a clear point
    from pinstt_cli.geometry import Obstacles
    from pinstt_cli.learn.visits import during_anchors

    spec = load_spec_text(PILLAR_DURING.replace("LO", str(lo)).replace("HI", str(hi)))
    (anchor,) = during_anchors(spec)
    x, r = np.asarray(anchor.point, float), float(anchor.rho)
    assert np.all(x - r >= 4.0) and np.all(x + r <= 6.0)
    if not moved:
        assert np.array_equal(x, [5.0, 5.0])
        return
    sd = float(Obstacles.from_task(spec.task).signed_distance(x[None], np.zeros(1))[0, 0])
    assert sd - r >= 0.02 and r >= 0.05


def test_a_taut_run_turning_back_in_a_key_keeps_the_margin_at_its_instant() -> None:
    # held-out Doors-ordered-2-4 (keys in rings, entered and left the way the run came): the
    # rounding cut each turn back, its point 0.097 m inside the key, and the radius held at
    # its floor r_d + 1.5 margins gave a visit margin of 0.014-0.018 at each τ, so training
    # had to find what the base curve lacked (3-key variants: up to 570 epochs, 14.5 s of CPU)
    import yaml

    from pinstt_cli.learn.visits import visit_base_curve
    from pinstt_cli.spec.visits import Region

    make, horizon, _ = load_benchmark("stlpy_heldout").ordered(4, 2)
    spec = load_spec_text(yaml.safe_dump(make(horizon)))
    base, rec = visit_base_curve(spec)
    assert "1 run(s) pulled taut" in rec["method"]
    t_c, margin = float(spec.task.horizon), float(spec.tube.margin)
    for i, v in enumerate(spec.task.visit_list):
        val, _ = base.evaluate(np.array([base.visit_times[i] / t_c]))
        assert float(Region.of(v, None).margin(val[:, :2], val[:, 2])[0]) >= margin
        assert val[0, 2] - float(spec.task.min_radius) >= margin  # the radius constraint


UNION_NECK = """
task:
  horizon: 10
  workspace:
    union:
      - box: {lower: [0, 0], upper: [2, 1]}
      - box: {lower: [1.9, 0.5], upper: [2.5, 0.5W]}
      - box: {lower: [2.4, 0], upper: [4.4, 1]}
  start: {center: [0.5, 0.5], radius: 0.1}
  target: {center: [3.9, 0.5], radius: 0.1}
  min_radius: 0.05
tube: {lipschitz: {center: 1.0}}
system: {plant: single_integrator}
"""


@pytest.mark.parametrize(("neck", "joined"), [(0.09, False), (0.12, True)])
def test_the_benchmarks_exact_flood_fill_tells_a_neck_too_narrow_for_r_d(
    neck, joined, tmp_path
) -> None:
    # a neck 0.09 m wide (< 2 r_d = 0.1 m) between two rooms: the lenient fill (room
    # >= r_d - 2h, which keeps every true centre) connects them, so it cannot refute a claim
    # of infeasibility (held-out SteppingStones-21-30-joined: an opening of 0.085 m); the exact
    # fill (room >= r_d + h / 2, exact distances) connects them only when the neck is wider
    sb = load_benchmark("stlpy")
    text = UNION_NECK.replace("0.5W", f"{0.5 + neck:.2f}")
    spec = load_spec_text(text)
    assert sb._flood(spec)
    assert sb._flood_exact(spec) == joined
    # a claim of infeasibility there (review F6): refuted by the exact fill, or neither
    # confirmed nor refuted: counted as unconfirmed, never among the claims that hold
    path = tmp_path / "neck.yaml"
    path.write_text(text, encoding="utf-8")
    row = {"name": "neck", "spec": str(path), "status": "infeasible (proved)"}
    row["check"] = sb.check_claim(row)
    assert bool(row["check"]) == joined and bool(row["unconfirmed"]) == (not joined)
    assert sb.unconfirmed([row]) == ([] if joined else ["neck"])
