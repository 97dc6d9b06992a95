"""The STL forms of issue 27: any_of (∨), hold (F G), until (doors), a union workspace.

* the spec: each form parses, is absent from the canonical form when unset (the pinned hashes
  of tests/test_spec.py hold), and nonsense is refused at its field (exit-2 messages);
* a union's gaps tile the bounding box outside the union exactly (brute force on points),
  its components and narrowest crossing (SteppingStones seed 1: 1.16 m, as issue 27 says),
  and an infeasibility claim only where a flood fill of the union's points agrees;
* an either-or dwell and a door, trained and proved: the recorded member and dwell are in the
  certificate (schema 6), the dense samples agree, a door opened late is caught;
* certificate schema 6 fields need 6; a dwell that does not start at τ contradicts itself.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

from pinstt_cli.errors import SpecError, TaskInfeasible
from pinstt_cli.spec import load_spec_text, spec_sha256
from pinstt_cli.spec.union import components, gap_boxes
from pinstt_cli.spec.union_reach import bottleneck, disconnected_reason
from pinstt_cli.spec.visits import Region, region_gap

EITHER_OR = """
task:
  horizon: 12
  workspace: {box: {lower: [0, 0], upper: [10, 10]}}
  start: {center: [2, 2], radius: 0.3}
  target: {center: [8, 8], radius: 0.4}
  min_radius: 0.1
  obstacles:
    - {name: block, box: {lower: [4, 4], upper: [6, 6]}}
  visits:
    - name: either
      any_of:
        - box: {lower: [1, 7], upper: [2.5, 8.5]}
        - box: {lower: [7, 1.5], upper: [8.5, 3]}
      within: [0, 6]
      hold: 2
tube: {lipschitz: {center: 3.0}}
system: {plant: single_integrator}
"""

DOOR = """
task:
  horizon: 12
  workspace: {box: {lower: [0, 0], upper: [10, 4]}}
  start: {center: [1, 2], radius: 0.3}
  target: {center: [9, 2], radius: 0.3}
  min_radius: 0.1
  obstacles:
    - {name: wall-low, box: {lower: [5, 0], upper: [5.5, 1.4]}}
    - {name: wall-high, box: {lower: [5, 2.6], upper: [5.5, 4]}}
    - {name: door, box: {lower: [5, 1.4], upper: [5.5, 2.6]}, until: key}
  visits:
    - {name: key, box: {lower: [2, 3], upper: [3, 4]}, within: [0, 6]}
tube: {lipschitz: {center: 3.0}}
system: {plant: single_integrator}
"""

ELL = """
task:
  horizon: 8
  workspace:
    union:
      - box: {lower: [0, 0], upper: [6, 1.5]}
      - box: {lower: [4.5, 0], upper: [6, 6]}
  start: {center: [0.8, 0.75], radius: 0.3}
  target: {center: [5.25, 5.2], radius: 0.3}
  min_radius: 0.1
tube: {lipschitz: {center: 3.0}}
system: {plant: single_integrator}
"""


def _with(text: str, old: str, new: str) -> str:
    assert old in text
    return text.replace(old, new)


def _problems(text: str) -> str:
    with pytest.raises(SpecError) as err:
        load_spec_text(text)
    return str(err.value)


# ----------------------------------------------------------------------------------------
# The spec
def test_forms_parse_and_unset_forms_leave_the_canonical_form() -> None:
    spec = load_spec_text(EITHER_OR)
    v = spec.task.visit_list[0]
    assert v.any_of is not None and len(v.regions) == 2 and v.hold_s == 2.0
    assert load_spec_text(DOOR).task.obstacles[2].until == "key"
    ws = load_spec_text(ELL).task.workspace
    assert ws.box.lower == (0, 0) and ws.box.upper == (6, 6)  # the bounding box, filled in
    plain = _with(DOOR, ", until: key}", "}")
    data = load_spec_text(plain)
    from pinstt_cli.spec import spec_to_dict

    d = spec_to_dict(data)
    assert all("until" not in ob for ob in d["task"]["obstacles"])
    assert all("any_of" not in v and "hold" not in v for v in d["task"]["visits"])
    assert "union" not in d["task"]["workspace"]
    # the union's box written out is the same workspace: one hash
    boxed = _with(ELL, "    union:", "    box: {lower: [0, 0], upper: [6, 6]}\n    union:")
    assert spec_sha256(load_spec_text(boxed)) == spec_sha256(load_spec_text(ELL))


@pytest.mark.parametrize(
    ("text", "old", "new", "field", "words"),
    [
        (EITHER_OR, "hold: 2", "hold: 7", "task.visits[0].hold", "past t_c"),
        (EITHER_OR, "hold: 2", "hold: 13", "task.visits[0].hold", "longer than the horizon"),
        (EITHER_OR, "within: [0, 6]", "during: [0, 6]", "task.visits[0]", "hold goes with"),
        (DOOR, "until: key", "until: kee", "task.obstacles[2].until", "names no visit"),
        (ELL, "center: [0.8, 0.75]", "center: [3, 3]", "task.start", "inside no member"),
        (ELL, "- box: {lower: [0, 0], upper: [6, 1.5]}", "- ball: {center: [1, 1], radius: 1}",
         "task.workspace", "must be boxes"),
        (EITHER_OR, "upper: [2.5, 8.5]", "upper: [1.1, 8.5]", "task.visits[0].any_of[0].box",
         "holds no ball"),
        (ELL, "  min_radius: 0.1", "  min_radius: 0.1\n  obstacles:\n    - {name: gap-0, ball: "
         "{center: [3, 5], radius: 0.2}}", "task.obstacles[0].name", "name of a gap"),
    ],
)  # fmt: skip
def test_nonsense_is_refused_at_its_field(text, old, new, field, words) -> None:
    msg = _problems(_with(text, old, new))
    assert field in msg and words in msg, msg


# ----------------------------------------------------------------------------------------
# Union geometry: brute force
def _random_union(rng: np.random.Generator, m: int) -> object:
    lo = np.round(rng.uniform(0, 6, (m, 2)), 1)
    hi = lo + np.round(rng.uniform(0.5, 3, (m, 2)), 1)
    members = "\n".join(
        f"      - box: {{lower: [{a[0]}, {a[1]}], upper: [{b[0]}, {b[1]}]}}"
        for a, b in zip(lo, hi, strict=True)
    )
    c = (lo[0] + hi[0]) / 2
    text = _with(ELL, ELL[ELL.index("      - box") : ELL.index("  start")], members + "\n")
    text = _with(text, "center: [0.8, 0.75], radius: 0.3", f"center: [{c[0]}, {c[1]}], radius: 0.2")
    text = _with(text, "center: [5.25, 5.2], radius: 0.3", f"center: [{c[0]}, {c[1]}], radius: 0.2")
    return load_spec_text(text)


@pytest.mark.parametrize("seed", range(6))
def test_gaps_tile_the_bounding_box_outside_the_union(seed: int) -> None:
    rng = np.random.default_rng(seed)
    spec = _random_union(rng, int(rng.integers(2, 6)))
    ws = spec.task.workspace
    glo, ghi = gap_boxes(ws)
    lo = np.array([m.box.lower for m in ws.union])
    hi = np.array([m.box.upper for m in ws.union])
    x = rng.uniform(ws.box.lower, ws.box.upper, (4000, 2))
    in_union = np.any(np.all((x[:, None] >= lo) & (x[:, None] <= hi), axis=2), axis=1)
    in_gap_open = np.any(np.all((x[:, None] > glo) & (x[:, None] < ghi), axis=2), axis=1)
    in_gap = np.any(np.all((x[:, None] >= glo) & (x[:, None] <= ghi), axis=2), axis=1)
    assert not np.any(in_union & in_gap_open)  # no gap reaches into the union
    assert np.all(in_union | in_gap)  # and the gaps cover the rest
    area = np.prod(ghi - glo, axis=1).sum()  # the gaps do not overlap each other
    x_area = np.prod(np.subtract(ws.box.upper, ws.box.lower)) * (1 - in_union.mean())
    assert area == pytest.approx(x_area, abs=0.1 * np.prod(np.subtract(ws.box.upper, ws.box.lower)))


def _flood_connected(ws: object, a: np.ndarray, b: np.ndarray, h: float = 0.01) -> bool:
    """Brute force: are the grid points of the union near a and b 4-connected? (a fine grid,
    with closed boxes: a touching pair of boxes shares grid points on its common face.)"""
    from scipy.ndimage import label

    lo = np.array([m.box.lower for m in ws.union])
    hi = np.array([m.box.upper for m in ws.union])
    xs = np.arange(ws.box.lower[0], ws.box.upper[0] + h / 2, h)
    ys = np.arange(ws.box.lower[1], ws.box.upper[1] + h / 2, h)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    P = np.stack([X, Y], -1)
    inside = np.any(np.all((P[..., None, :] >= lo - 1e-9) & (P[..., None, :] <= hi + 1e-9),
                           axis=-1), axis=-1)  # fmt: skip
    lab, _ = label(inside)
    ia = tuple(np.round((a - np.asarray(ws.box.lower)) / h).astype(int))
    ib = tuple(np.round((b - np.asarray(ws.box.lower)) / h).astype(int))
    return bool(lab[ia] and lab[ia] == lab[ib])


@pytest.mark.parametrize("seed", range(8))
def test_disconnected_claims_agree_with_a_flood_fill(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    spec = _random_union(rng, 4)
    ws = spec.task.workspace
    lo = np.array([m.box.lower for m in ws.union])
    hi = np.array([m.box.upper for m in ws.union])
    a, b = (lo[0] + hi[0]) / 2, (lo[-1] + hi[-1]) / 2
    text_spec = spec.model_copy(
        update={"task": spec.task.model_copy(update={
            "target": spec.task.target.model_copy(update={"center": tuple(map(float, b))})})}
    )  # fmt: skip
    reason = disconnected_reason(text_spec)
    flood = _flood_connected(ws, a, b)
    label = components(ws)
    assert (label[0] == label[-1]) == flood  # the components are the union's pieces
    assert (reason is not None) == (not flood)


def test_stepping_stones_seed_1_crossing_is_1_16_m() -> None:
    """stlpy's SteppingStones(15, T=15, seed=1), its x0 = (2, 1.3): the start's stones never
    meet the goal stone, and every way there crosses at least 1.16 m in one stretch."""
    rs = np.random.RandomState(1)
    stones = [(x, y) for x, y in ((rs.uniform(0, 9), rs.uniform(0, 9)) for _ in range(15))]
    members = "\n".join(f"      - box: {{lower: [{x!r}, {y!r}], upper: [{x + 1!r}, {y + 1!r}]}}"
                        for x, y in stones)  # fmt: skip
    gx, gy = stones[-1][0] + 0.5, stones[-1][1] + 0.5
    text = _with(ELL, ELL[ELL.index("      - box") : ELL.index("  start")], members + "\n")
    text = _with(text, "center: [0.8, 0.75], radius: 0.3", "center: [2.0, 1.3], radius: 0.1")
    text = _with(text, "center: [5.25, 5.2], radius: 0.3", f"center: [{gx!r}, {gy!r}], radius: 0.4")
    text = _with(text, "horizon: 8", "horizon: 15")
    spec = load_spec_text(text)
    reason = disconnected_reason(spec)
    assert reason is not None and "1.161 m" in reason
    # the bottleneck against a plain recomputation of the members' distances
    regs = [Region.of(m) for m in spec.task.workspace.union]
    gap = np.array([[region_gap(p, q) for q in regs] for p in regs])
    assert bottleneck(gap, [2], [14]) == pytest.approx(1.1605, abs=1e-3)
    from pinstt_cli import train

    with pytest.raises(TaskInfeasible, match="narrowest crossing"):
        train(spec)


# ----------------------------------------------------------------------------------------
# Trained and proved
def _dense(tube, t0: float, t1: float, k: int = 801) -> tuple[np.ndarray, np.ndarray]:
    return tube.evaluate(np.linspace(t0, t1, k))


def test_either_or_dwell_is_certified_with_its_choices(trained) -> None:
    got = trained(EITHER_OR)
    cert = got.certificate
    assert cert.status == "certified"
    row = next(c for c in cert.constraints if c.name == "visit either")
    spec = got.spec
    v = spec.task.visit_list[0]
    assert row.branch == got.tube.base.visit_branches[0] in (0, 1)
    tau = got.tube.base.visit_times[0]
    assert row.hold[0] == tau and row.hold[1] >= tau + 2.0 and 0 <= tau <= 6
    c, r = _dense(got.tube, tau, tau + 2.0)
    margin = Region.of(v, row.branch).margin(c, r)
    assert margin.min() >= row.min_margin  # the proved bound is below the brute-force one
    assert cert.to_dict()["schema_version"] == 6
    from pinstt_cli.proof.certificate import Certificate

    again = Certificate.from_dict(copy.deepcopy(cert.to_dict()))
    assert again.constraints == cert.constraints
    # a schema 5 file may not name choices; a dwell that starts off τ contradicts itself
    d = cert.to_dict()
    d["schema_version"] = 5
    with pytest.raises(Exception, match="schema_version 6"):
        Certificate.from_dict(d)
    d = cert.to_dict()
    k = next(i for i, c in enumerate(d["constraints"]) if c["name"] == "visit either")
    d["constraints"][k]["hold"] = [tau + 0.5, tau + 2.5]
    with pytest.raises(Exception, match="does not start"):
        Certificate.from_dict(d)


def test_checkpoint_records_the_member_schema_5(trained, tmp_path) -> None:
    from pinstt_cli.learn.checkpoint import load_tube, save_tube, tube_to_dict

    tube = trained(EITHER_OR).tube
    assert tube_to_dict(tube)["schema_version"] == 5
    save_tube(tube, tmp_path / "t.pt")
    back = load_tube(tmp_path / "t.pt")
    assert back.base.visit_branches == tube.base.visit_branches


def test_door_is_proved_until_its_key_and_a_late_key_is_caught(trained) -> None:
    from dataclasses import replace

    from pinstt_cli.proof.verification import verify

    got = trained(DOOR)
    assert got.certificate.status == "certified"
    tau = got.tube.base.visit_times[0]
    c, r = _dense(got.tube, 0.0, tau)
    lo, hi = np.array([5, 1.4]), np.array([5.5, 2.6])
    d = np.linalg.norm(np.maximum(np.maximum(lo - c, c - hi), 0.0), axis=1)
    assert np.all(d - r >= 0)  # clear of the closed door up to the key's τ
    c, _ = _dense(got.tube, 0.0, 12.0)
    through = np.flatnonzero((c[:, 0] > 5) & (c[:, 0] < 5.5))
    assert through.size  # the tube goes through the doorway, after τ
    # the same tube with the key's τ recorded after the crossing: the door row is violated
    late = replace(got.tube, base=replace(got.tube.base, visit_times=(11.5,)))
    cert = verify(late)
    row = next(c for c in cert.constraints if c.name == "obstacle:door")
    assert cert.status != "certified" and row.status == "violated"


def test_union_workspace_is_certified_inside_the_union(trained) -> None:
    got = trained(ELL)
    assert got.certificate.status == "certified"
    c, r = _dense(got.tube, 0.0, 8.0, 2001)
    ws = got.spec.task.workspace
    # brute force: points of each ball's boundary lie in the union
    ang = np.linspace(0, 2 * np.pi, 48, endpoint=False)
    pts = c[:, None, :] + r[:, None, None] * np.stack([np.cos(ang), np.sin(ang)], -1)
    lo = np.array([m.box.lower for m in ws.union])
    hi = np.array([m.box.upper for m in ws.union])
    inside = np.any(np.all((pts[..., None, :] >= lo - 1e-12) & (pts[..., None, :] <= hi + 1e-12),
                           axis=-1), axis=-1)  # fmt: skip
    assert inside.all()


def test_the_scene_and_the_report_show_the_choices(trained) -> None:
    from pinstt_cli.outputs.report.visit_table import visit_table
    from pinstt_cli.outputs.visit_scene import visit_branches, visit_parts, visit_taus

    got = trained(EITHER_OR)
    tube, spec = got.tube, got.spec
    taus, branches = visit_taus(tube, spec), visit_branches(tube)
    ents, _ = visit_parts(0, taus[0], 0, spec.task, [{0}], 0.1, taus, branches)
    (ent,) = ents
    assert len(ent["cubes"]) == 2  # both members drawn
    text = ent["texts"][0]["text"]
    assert f"member {branches[0]}" in text and "held to" in text
    assert {"key": "branch", "value": str(branches[0])} in ent["metadata"]
    table = visit_table(spec, tube, got.certificate.to_dict())
    assert f"member {branches[0]} of 2" in table.rows[0][1] and "held 2 s" in table.rows[0][1]


# visit a and the either-or b of the tour tests below (b's far member a detour)
TOUR_AB = """\
    - {name: a, box: {lower: [2.5, 1.5], upper: [3.5, 2.5]}, within: [0, 12]}
    - name: b
      any_of:
        - box: {lower: [4.5, 8], upper: [5.5, 9]}
        - box: {lower: [4.5, 1.5], upper: [5.5, 2.5]}
      within: [0, 12]
"""


def test_tour_orders_the_visits_and_members_by_the_shortest_way() -> None:
    """Three wide-window visits listed out of order on a line, one an either-or whose far
    member is a detour: the shortest way visits them left to right through the near member,
    each τ in proportion to the distance (a closed form: equal gaps give equal times)."""
    from pinstt_cli.learn.visits import tour

    text = _with(EITHER_OR, EITHER_OR[EITHER_OR.index("  obstacles:") : EITHER_OR.index("tube:")],
                 "  visits:\n"
                 "    - {name: c, box: {lower: [6.5, 1.5], upper: [7.5, 2.5]}, within: [0, 12]}\n"
                 + TOUR_AB)  # fmt: skip
    text = _with(text, "center: [8, 8], radius: 0.4", "center: [9, 2], radius: 0.4")
    spec = load_spec_text(text)
    order = tour(spec, [0, 1, 2])
    assert [i for i, _, _ in order] == [1, 2, 0]  # a, b, c
    assert order[1][1] == 1  # b's near member
    taus = [t for _, _, t in order]  # start 2, a 3, b 5, c 7, target 9: 1, 2, 2, 2 of 7 m
    assert taus == pytest.approx([12 / 7, 36 / 7, 60 / 7], abs=1e-6)


WHOLE = "{lower: [4.4, 1.4], upper: [5.6, 2.6]}"  # the near member and more
CENTRE = "{lower: [4.8, 1.8], upper: [5.2, 2.2]}"  # its centre only


@pytest.mark.parametrize(("wall", "member"), [(WHOLE, 0), (f"{WHOLE}, until: a", 1),
                                              ("-", 1), (CENTRE, 1)])  # fmt: skip
def test_tour_puts_a_member_in_a_lasting_obstacle_after_the_clear_one(wall, member) -> None:
    """The tour above with a wall over the near member (issue 27, RandomMultitarget seed 15,
    4 groups): the far, clear member is chosen though the way is longer; a door (``until``)
    there, or no wall, leaves the near one (the closed form of the test above). A wall over
    its centre only leaves the near one too: its anchor moves to a clear point of it
    (learn/visit_points.py), so it is not blocked."""
    from pinstt_cli.learn.visits import tour

    ob = (
        ""
        if wall == "-"
        else f"""  obstacles:
    - {{name: wall, box: {wall}}}
"""
    )
    text = _with(EITHER_OR, EITHER_OR[EITHER_OR.index("  obstacles:") : EITHER_OR.index("tube:")],
                 ob + "  visits:\n" + TOUR_AB)  # fmt: skip
    text = _with(text, "center: [8, 8], radius: 0.4", "center: [9, 2], radius: 0.4")
    order = tour(load_spec_text(text), [0, 1])
    assert [(i, k) for i, k, _ in order] == [(0, 0), (1, member)]


def test_rollouts_see_the_door_open_at_its_keys_time(trained) -> None:
    """The simulation's obstacles follow ``until`` too: the rollouts go through the doorway
    after the key's τ and are not counted as collisions (geometry.Obstacles.gone)."""
    from pinstt_cli.sim.simulation import simulate

    got = trained(DOOR)
    ro = simulate(got.tube, rollouts=4, dt=0.005, record_every=10)
    assert ro.satisfied.all() and ro.collision_free.all()
    y = ro.x[..., :2]  # the single integrator's state is its position
    assert np.any((y[..., 0] > 5) & (y[..., 0] < 5.5))  # through the doorway
