"""task.target.any_of and a free end (issue 27): the spec forms, their hash, training's choice,
the checkpoint and certificate that record it, the proof that checks it, and infeasibility
(an any_of only when every member is; a free end never)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from pinstt_cli import load_spec, load_tube, save_tube, train, verify
from pinstt_cli.errors import ArtifactError, SpecError, TaskInfeasible, TaskUndecided
from pinstt_cli.learn.checkpoint import tube_to_dict
from pinstt_cli.learn.target_end import end_candidates
from pinstt_cli.learn.training import prove_no_tube
from pinstt_cli.spec import spec_sha256, spec_to_dict

HEAD = """\
version: 1
task:
  horizon: {horizon}
  workspace: {{box: {{lower: [0, 0], upper: [20, 7]}}}}
  start: {{center: [1.5, 1.5], radius: 0.25}}
  min_radius: 0.1
"""
SYSTEM = "system:\n  plant: omnidirectional_robot\n"
ANY_OF = """\
  target:
    any_of:
      - {center: [18.5, 5.5], radius: 0.25}
      - {center: [1.5, 5.5], radius: 0.3}
"""
VISIT = """\
  visits:
    - {name: a, ball: {center: [5, 5], radius: 0.8}, within: [2, 8]}
"""


def _spec(tmp_path: Path, body: str, horizon: float = 10.0, name: str = "s") -> Path:
    p = tmp_path / f"{name}.yaml"
    p.write_text(HEAD.format(horizon=horizon) + body + SYSTEM)
    return p


@pytest.fixture(scope="module")
def any_of_run(tmp_path_factory: pytest.TempPathFactory) -> tuple:
    tmp = tmp_path_factory.mktemp("any_of")
    spec = load_spec(_spec(tmp, ANY_OF))
    res = train(spec)
    return spec, res, verify(res.tube), tmp


@pytest.mark.parametrize(
    ("body", "field", "words"),
    [
        ("  target: {any_of: []}\n", "task.target.any_of", "at least one ball"),
        ("  target:\n    any_of:\n      - box: {lower: [1, 1], upper: [2, 2]}\n",
         "task.target.any_of[0].box", "unknown key"),
        ("  target:\n    center: [1, 1]\n    radius: 0.2\n    any_of:\n"
         "      - {center: [1.5, 5.5], radius: 0.3}\n", "task.target.any_of", "not both"),
        ("  target:\n    any_of:\n      - {center: [25, 5.5], radius: 0.3}\n",
         "task.target.any_of[0]", "not inside the workspace"),
        ("", "task.target", "only with task.visits"),
    ],
)  # fmt: skip
def test_bad_target_forms_are_refused_at_their_line(
    tmp_path: Path, body: str, field: str, words: str
) -> None:
    path = _spec(tmp_path, body)
    with pytest.raises(SpecError) as exc:
        load_spec(path)
    hits = [p for p in exc.value.problems if p[2] == field]
    assert hits and any(words in p[3] for p in hits), exc.value.problems
    assert all(p[0] == str(path) and p[1] is not None for p in hits)


def test_a_ball_target_keeps_its_canonical_form(tmp_path: Path) -> None:
    spec = load_spec(_spec(tmp_path, "  target: {center: [5, 5], radius: 0.25}\n"))
    assert spec_to_dict(spec)["task"]["target"] == {"center": [5.0, 5.0], "radius": 0.25}
    assert not spec.task.end_open and spec.task.end_choice is None
    # a choice is recorded only where the spec leaves one: never over its own target ball,
    # never twice (a "free end" there would let another ball pass for the spec's target)
    with pytest.raises(ValueError, match="not training's choice"):
        spec.with_end([1.5, 5.5], 0.3, None)
    chosen = load_spec(_spec(tmp_path, ANY_OF, name="any")).with_end(None, 0.0, 1)
    with pytest.raises(ValueError, match="not training's choice"):
        chosen.with_end([1.5, 5.5], 0.3, None)


def test_the_chosen_end_keeps_the_users_hash(tmp_path: Path) -> None:
    spec = load_spec(_spec(tmp_path, ANY_OF))
    free = load_spec(_spec(tmp_path, VISIT, name="free"))
    assert spec.task.end_open and free.task.end_open
    assert "target" not in spec_to_dict(free)["task"]
    for s in (spec, free):
        for cand, member in end_candidates(s):
            assert spec_sha256(cand) == spec_sha256(s)
            assert spec_to_dict(cand) == spec_to_dict(s)
            assert not cand.task.end_open
            if member is not None:  # the member itself, exactly
                m = s.task.target.any_of[member]
                assert tuple(cand.task.target.center) == tuple(m.center)
                assert cand.task.target.radius == m.radius


def test_any_of_certifies_in_a_member_recorded_everywhere(any_of_run: tuple) -> None:
    spec, res, cert, tmp = any_of_run
    assert res.converged and cert.status == "certified"
    member = res.tube.spec.task.end_choice[1]
    assert member == 1  # the nearer member (4 m from the start, the other 17 m)
    m = spec.task.target.any_of[member]
    c, r = res.tube.evaluate(np.array([spec.task.horizon]))
    assert np.array_equal(c[0], m.center) and r[0] == m.radius  # the exact ansatz
    d = cert.to_dict()
    assert d["schema_version"] == 8
    assert d["target_end"] == {"member": 1, "center": [1.5, 5.5], "radius": 0.3}
    assert cert.constraint("target").status == "proved"
    path = save_tube(res.tube, tmp / "tube.pt")
    back = load_tube(path, spec)  # the user's spec is accepted for it
    assert back.sha256 == res.tube.sha256 and back.spec.task.end_choice == ("any_of", 1)
    assert tube_to_dict(res.tube)["schema_version"] == 6


def test_a_checkpoint_with_another_end_is_refused(any_of_run: tuple) -> None:
    import io

    import torch

    from pinstt_cli.learn.checkpoint import _digest, tube_from_bytes

    _, res, _, _ = any_of_run
    obj = tube_to_dict(res.tube)
    obj["target_end"] = {"member": 0, "center": [1.5, 5.5], "radius": 0.3}  # not member 0
    obj["payload_sha256"] = _digest(obj)
    buf = io.BytesIO()
    torch.save(obj, buf)
    with pytest.raises(ArtifactError, match="is not task.target.any_of"):
        tube_from_bytes(buf.getvalue())


def test_a_tube_ending_outside_the_members_is_not_certified(any_of_run: tuple) -> None:
    from dataclasses import replace

    spec, res, _, _ = any_of_run
    # the same tube, its end called a free end: the spec has members, so no end is allowed
    wrong = replace(res.tube, spec=spec.with_end([1.5, 5.5], 0.3, None))
    cert = verify(wrong)
    assert cert.status != "certified"
    assert cert.constraint("target").status == "violated"


def test_a_free_end_certifies_inside_the_last_visit(tmp_path: Path) -> None:
    spec = load_spec(_spec(tmp_path, VISIT))
    res = train(spec)
    cert = verify(res.tube)
    assert res.converged and cert.status == "certified"
    assert cert.to_dict()["target_end"]["member"] is None
    c, r = res.tube.evaluate(np.array([spec.task.horizon]))
    assert np.linalg.norm(c[0] - np.array([5.0, 5.0])) + r[0] <= 0.8  # in the visit's ball
    assert json.loads(cert.to_json())["schema_version"] == 8


def test_any_of_is_infeasible_only_when_every_member_is(tmp_path: Path) -> None:
    # horizon 1 s at L_c = 5 m/s: the member 17 m away cannot be reached, the one 4 m away can
    spec = load_spec(_spec(tmp_path, ANY_OF, horizon=1.0))
    assert prove_no_tube(spec) is None
    both_far = ANY_OF.replace("[1.5, 5.5]", "[12.5, 5.5]")
    far = load_spec(_spec(tmp_path, both_far, horizon=1.0, name="far"))
    exc = prove_no_tube(far)
    assert isinstance(exc, TaskInfeasible)
    assert "every member" in exc.reason and "member 0" in exc.reason and "member 1" in exc.reason
    with pytest.raises(TaskInfeasible, match="every member"):
        train(far)


def test_a_free_end_is_never_proved_infeasible(tmp_path: Path) -> None:
    # the visit is 5 m from the start with 0.5 s to get there: no tube, but the claim is not
    # the end's to make (train says undecided, the prover nothing)
    body = VISIT.replace("within: [2, 8]", "within: [0.5, 0.5]")
    spec = load_spec(_spec(tmp_path, body))
    assert prove_no_tube(spec) is None
    with pytest.raises((TaskUndecided,)):
        train(spec)


# visit a and the either-or b of the free-end ordering tests below
FREE_AB = """\
    - {name: a, ball: {center: [5, 5], radius: 0.8}, within: [0, 10]}
    - name: b
      any_of:
        - {box: {lower: [10, 1], upper: [11, 2]}}
        - {box: {lower: [2, 5], upper: [3, 6]}}
      within: [0, 10]
"""


def test_the_free_tour_is_the_shortest_order_by_brute_force(tmp_path: Path) -> None:
    """free_tour_costs (Held-Karp) against every order and member choice, by brute force."""
    import itertools

    from pinstt_cli.learn.target_end import free_end_balls, free_tour_costs
    from pinstt_cli.learn.visits import _project
    from pinstt_cli.spec.visits import Region, eroded

    body = (
        "  visits:\n"
        + FREE_AB
        + "    - {name: c, box: {lower: [15, 3], upper: [16, 4]}, within: [0, 10]}\n"
    )
    spec = load_spec(_spec(tmp_path, body, horizon=30.0))
    costs = free_tour_costs(spec)
    r = float(spec.task.min_radius) + float(spec.tube.margin)

    def point(i: int, k: int | None) -> np.ndarray:
        reg = Region.of(spec.task.visit_list[i], k)
        return _project(reg.center, [eroded(reg, r)])

    brute: dict[tuple[int, int], float] = {}
    for order in itertools.permutations(range(3)):
        for b in (0, 1):
            pts = [point(i, b if i == 1 else None) for i in order]
            way = [np.asarray(spec.task.start.center, float), *pts]
            length = sum(float(np.linalg.norm(q - p)) for p, q in zip(way, way[1:], strict=False))
            key = (order[-1], b if order[-1] == 1 else 0)
            brute[key] = min(brute.get(key, np.inf), length)
    assert costs.keys() == brute.keys()
    assert all(costs[k] == pytest.approx(brute[k]) for k in brute)
    best = min(brute, key=brute.get)  # the first end ball tried is where that way ends
    c0, _ = free_end_balls(spec)[0]
    assert np.allclose(c0, point(best[0], best[1] if best[0] == 1 else None))


@pytest.mark.parametrize("walled", [False, True])
def test_a_free_end_tries_a_member_in_an_obstacle_last(tmp_path: Path, walled: bool) -> None:
    """A wall over b's near member (issue 27, RandomMultitarget seed 15, 4 groups): the ways
    through the clear member are ranked first, the walled member's own end ball last; without
    the wall the order is that of the shortest ways (6.67 m to a through b's near member)."""
    from pinstt_cli.learn.target_end import free_end_balls, free_tour_costs

    wall = "  obstacles:\n    - {name: wall, box: {lower: [2.3, 5.3], upper: [2.7, 5.7]}}\n"
    body = (wall if walled else "") + "  visits:\n" + FREE_AB
    spec = load_spec(_spec(tmp_path, body, horizon=30.0))
    tiers: dict[tuple[int, int], int] = {}
    costs = free_tour_costs(spec, tiers)
    ends = [tuple(np.round(c, 6)) for c, _ in free_end_balls(spec)]
    start, b0 = np.array([1.5, 1.5]), np.array([10.5, 1.5])
    to_a = (np.linalg.norm(b0 - start) + np.linalg.norm(np.array([5, 5]) - b0) if walled
            else np.hypot(1, 4) + np.hypot(2.5, 0.5))  # fmt: skip
    assert costs[(0, 0)] == pytest.approx(to_a)
    assert tiers == {(0, 0): 0, (1, 0): 0, (1, 1): int(walled)}
    # walled: b's near member last, its end ball at the clear point of its box nearest the
    # centre (learn/visit_points; issue 27: a ball at the centre met the wall at t_c), clear
    # of the wall by a margin
    assert ends == ([(10.5, 1.5), (5.0, 5.0), (2.12, 5.5)] if walled
                    else [(5.0, 5.0), (2.5, 5.5), (10.5, 1.5)])  # fmt: skip
    if walled:
        c, r = free_end_balls(spec)[2]
        gap = 2.3 - c[0]  # to the wall's west face, the nearest
        assert gap - r >= float(spec.tube.margin) - 1e-12
