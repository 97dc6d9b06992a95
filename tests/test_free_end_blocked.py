"""A free end's candidate end ball inside an obstacle is refused before training (issue 27).

The held-out sweep's RandomMultitarget seed 1 (3 groups) put its first free-end candidate at
a visit region's eroded centre that lay 0.19 m inside an obstacle; training spent its whole
budget (5000 epochs, 47 s of CPU) on a tube that cannot end there before the next candidate
certified. ``learn/planning.chosen_end_blocked`` (run by ``deadline_check``) now refuses such a
concrete spec: the closed form of its test (the exact ansatz ends in B(c_T, r_T), which
meets a box iff sd(c_T) < r_T), a user's own target never read, and the candidate passed
over without a claim on the free end.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from pinstt_cli.errors import TaskInfeasible, TaskUndecided
from pinstt_cli.learn.planning import chosen_end_blocked, deadline_check
from pinstt_cli.learn.target_end import end_candidates, train_open_end
from pinstt_cli.spec import load_spec_text

FREE = """
task:
  horizon: 20
  workspace: {box: {lower: [0, 0], upper: [10, 10]}}
  start: {center: [5, 2], radius: 0.1}
  min_radius: 0.05
  obstacles:
    - {name: slab, box: {lower: [3.9, LOW], upper: [6, 8]}}
  visits:
    - {name: v, box: {lower: [4, 6], upper: [5, 7]}, within: [0, 20]}
    - {name: w, box: {lower: [6.5, 2.5], upper: [7.5, 3.5]}, within: [0, 20]}
tube: {lipschitz: {center: 1.0}}
system: {plant: single_integrator}
"""


def _spec(low: float) -> object:
    return load_spec_text(FREE.replace("LOW", repr(low)))


def _first_end(spec: object) -> object:
    cand, member = end_candidates(spec)[0]
    assert member is None and cand.task.end_choice == ("free", None)
    return cand


def _inside_slab(cand: object) -> bool:
    (x, y), slab = cand.task.target.center, cand.task.obstacles[0].box
    return slab.lower[0] < x < slab.upper[0] and slab.lower[1] < y < slab.upper[1]


def test_an_end_ball_inside_an_obstacle_is_refused_before_training() -> None:
    """The slab from y = 6 covers the whole of region v: no clear point of v (learn/
    visit_points) takes the end ball out of it, so the candidate is refused. (From y = 6.4
    the slab covers v's eroded centre only, and the end ball goes to a clear point below it.)"""
    moved = _first_end(_spec(6.4))
    assert not _inside_slab(moved) and chosen_end_blocked(moved) is None
    cand = _first_end(_spec(6.0))
    assert _inside_slab(cand)  # in region v, and in the slab
    with pytest.raises(TaskInfeasible) as err:
        deadline_check(cand)
    assert "meets obstacle 'slab' at t_c" in err.value.reason
    assert err.value.blocking == ("slab",)
    assert not err.value.record.get("end_independent")  # a claim on this end ball only


@pytest.mark.parametrize(("dy", "blocked"), [(-1e-3, True), (1e-3, False)])
def test_the_exact_boundarys_test_is_sd_below_the_end_radius(dy, blocked) -> None:
    """The slab's lower face at c_y + r_T + dy: the end ball B(c_T, r_T) meets it iff dy < 0.
    The candidate of a slab clear of v (its ball at v's centre), with the slab then moved:
    a candidate made from the moved slab would keep its ball a margin from it."""
    cand = _first_end(_spec(7.5))
    c, r_t = cand.task.target.center, float(cand.task.target.radius)
    assert np.allclose(c, (4.5, 6.5))
    slab = cand.task.obstacles[0]
    box = slab.box.model_copy(update={"lower": (slab.box.lower[0], c[1] + r_t + dy)})
    obstacles = (slab.model_copy(update={"box": box}), *cand.task.obstacles[1:])
    cand = cand.model_copy(update={"task": cand.task.model_copy(update={"obstacles": obstacles})})
    assert (chosen_end_blocked(cand) is not None) == blocked


def test_a_users_own_target_is_never_read() -> None:
    spec = load_spec_text(
        FREE.replace("LOW", "6.4").replace(
            "  min_radius: 0.05\n", "  min_radius: 0.05\n  target: {center: [8, 2], radius: 0.1}\n"
        )
    )
    assert spec.task.end_choice is None
    assert chosen_end_blocked(spec) is None


def test_a_blocked_candidate_is_passed_over_and_a_free_end_is_never_infeasible(
    monkeypatch,
) -> None:
    """train_open_end with a stub in place of training: the blocked candidate costs its
    deadline test only, the next one is trained; when every one is blocked, undecided."""
    spec = _spec(6.0)
    trained = []

    def run(cand, **kw):
        deadline_check(cand)
        trained.append(tuple(cand.task.target.center))
        tube = SimpleNamespace(metadata={"training": {}})
        return SimpleNamespace(converged=True, verified="certified", tube=tube)

    from pinstt_cli.learn.result import TrainResult

    monkeypatch.setattr(TrainResult, "from_dict", staticmethod(lambda rec, tube: rec))
    assert len(end_candidates(spec)) >= 2
    rec = train_open_end(spec, run)
    tried = rec["target_end"]
    assert tried[0]["outcome"] == "infeasible" and "slab" in tried[0]["reason"]
    assert tried[1]["outcome"] == "certified" and len(trained) == 1

    def refuse(cand, **kw):
        deadline_check(cand)
        raise TaskInfeasible("every other end ball refused too", record={})

    with pytest.raises(TaskUndecided):
        train_open_end(spec, refuse)


class _Still:
    """A tube of the chosen end that sits at the start: c(t) = (5, 2), r = 0.05."""

    def __init__(self, spec) -> None:
        self.spec = spec
        self.base = SimpleNamespace(visit_times=(10.0, 5.0))
        self.agent_tubes = (self,)

    def evaluate(self, t):
        t = np.asarray(t, float)
        return np.stack([5 + 0 * t, 2 + 0 * t], -1), np.full(t.shape, 0.05)

    def derivative(self, t):
        t = np.asarray(t, float)
        return np.zeros((*t.shape, 2)), np.zeros(t.shape)


def test_a_free_end_that_did_not_converge_is_diagnosed() -> None:
    """``pinstt train`` diagnoses a tube that did not converge with the user's spec, whose free
    end has no target ball: it used to stop with an internal error (exit 70, held-out
    RandomMultitarget seed 15, 4 groups); the end ball chosen is read from the tube."""
    from pinstt_cli.learn.diagnosis import diagnose

    spec = _spec(7.5)
    cand = _first_end(spec)
    found = diagnose(spec, _Still(cand))
    # the tube never leaves (5, 2): it misses both visits at their τ by the box margins
    # (v: 2 - 6 - 0.05 at τ = 10; w: 2 - 2.5 ... 5 - 6.5 - 0.05 at τ = 5), nothing else broken
    got = [(b.what, b.margin, b.time) for b in found.blockers]
    assert got == [
        ("visit 'v'", pytest.approx(-4.05), 10.0),
        ("visit 'w'", pytest.approx(-1.55), 5.0),
    ]
    assert "every constraint holds" not in found.text()


def test_a_tube_that_holds_in_its_visits_is_told_so() -> None:
    """The diagnosis counts a visit only where the tube misses it: the still tube moved into
    v at its τ = 10 and into w at τ = 5 has no visit blocker (issue 27: the diagnosis of
    RandomMultitarget seed 15 said "every constraint holds" of a tube that missed a visit)."""
    from pinstt_cli.learn.diagnosis import diagnose

    spec = _spec(7.5)
    tube = _Still(_first_end(spec))
    tube.evaluate = lambda t: (np.where(np.asarray(t)[..., None] < 7.5, [7, 3], [4.5, 6.5]),
                               np.full(np.shape(t), 0.05))  # fmt: skip
    assert not [b for b in diagnose(spec, tube).blockers if b.what.startswith("visit")]


def test_two_visits_met_at_one_vertex_keep_both_anchors() -> None:
    """The taut path of held-out RandomMultitarget seed 16 (3 groups) met two overlapping
    regions at one vertex; the rounding kept one tag per point and lost the other (an
    internal error, exit 70). Both anchors now name the one point nearest their vertex."""
    from pinstt_cli.learn.visit_runs import rounded

    pts = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [2.0, 1.0]])
    _, _, at = rounded(pts, np.array([0, 1, 1, 2]), np.array([-1, 0, 1, -1]))
    assert set(at) == {0, 1} and at[0] == at[1]
    p, _, one = rounded(pts[[0, 1, 3]], np.array([0, 1, 2]), np.array([-1, 0, -1]))
    assert np.linalg.norm(p[one[0]] - [1.0, 0.0]) == np.linalg.norm(p - [1.0, 0.0], axis=1).min()
