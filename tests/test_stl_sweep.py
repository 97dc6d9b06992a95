"""What issue 27's held-out sweep (benchmarks/stlpy_sweep.py) found, each as a tiny spec.

* a dwell whose region cannot be reached by the window's end b is proved infeasible (the
  speed test used to allow the whole [a, b + hold]); the closed form: the start is 7.85 m from
  the region's ball centres at L_c = 1, so b = 7.84 is refused and b = 7.86 is not;
* the diagnosis of a tube that did not converge does not name a door as blocking after its
  key's τ (DoorPuzzle-3 at 60 s was told 'blocked: obstacle door-1' at 57.3 s, 43 s after the
  door was gone);
* a key inside a closed ring of walls (a leg with no route) is proved out of reach by the
  sound prover (learn/visit_reach.py), and the same ring with a side open proves nothing;
* an either-or whose nearer member (straight distances) is walled in chooses the other
  member once the prover has put the walled one out of reach;
* a run through three keys timed for the acceleration bound keeps it on its spline (stlpy's
  DoorPuzzle with three pairs at 60 s: 0.69 m/s² at key 2's τ with A = 0.5, where a uniform
  knot fell 0.08 s from the instant's knot), by second differences of dense samples.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
import test_stl_forms
import yaml
from bench_helpers import load_benchmark

from pinstt_cli.errors import TaskInfeasible
from pinstt_cli.learn.diagnosis import diagnose
from pinstt_cli.learn.planning import deadline_check, robot_candidates
from pinstt_cli.learn.visit_reach import NO_ROUTE, unreachable_visit
from pinstt_cli.learn.visits import visit_base_curve
from pinstt_cli.spec import load_spec_text
from pinstt_cli.spec.visits import speed_conflicts

LATE_DWELL = """
task:
  horizon: 20
  workspace: {box: {lower: [0, 0], upper: [10, 4]}}
  start: {center: [1, 2], radius: 0.1}
  target: {center: [9.3, 2], radius: 0.3}
  min_radius: 0.05
  visits:
    - {name: far, box: {lower: [8.8, 1.5], upper: [9.8, 2.5]}, within: [0, B], hold: 8}
tube: {lipschitz: {center: 1.0}}
system: {plant: single_integrator}
"""


@pytest.mark.parametrize(("end", "refused"), [(7.84, True), (7.86, False), (6.0, True)])
def test_a_dwell_that_cannot_begin_by_the_windows_end_is_refused(end, refused) -> None:
    # the region's ball centres begin at x = 8.85: 7.85 m from the start at speed 1;
    # the old window [0, b + 8] would allow every b here (7.85 / (b + 8) < 1)
    spec = load_spec_text(LATE_DWELL.replace("B]", f"{end}]"))
    reason = speed_conflicts(spec)
    assert (reason is not None) == refused
    if refused:
        assert "visit far (t in [0, " in reason and "7.85 m apart" in reason
        with pytest.raises(TaskInfeasible):
            deadline_check(spec)
    else:
        deadline_check(spec)  # nothing proved: a tube may exist


def test_the_end_of_a_hold_is_a_condition_too() -> None:
    # reached late enough (τ >= 11.9: 7.85 m at speed 1 needs 7.85 s from t = 0) the dwell's
    # end τ + 8 >= 19.9 leaves no time to reach a target 5 m away: refused by the hold's end
    # (not [12, 12]: a hold that ends at t_c for every τ, the target outside, is refused by
    # validate: spec/visits.py)
    text = LATE_DWELL.replace("within: [0, B]", "within: [11.9, 12]").replace(
        "target: {center: [9.3, 2], radius: 0.3}", "target: {center: [4.3, 2], radius: 0.3}"
    )
    reason = speed_conflicts(load_spec_text(text))
    assert reason is not None and "at the end of its hold" in reason


# test_stl_forms' key-and-door task, its key's window the whole horizon
DOOR = test_stl_forms.DOOR.replace("within: [0, 6]", "within: [0, 12]")
assert DOOR != test_stl_forms.DOOR


class _Line:
    """c(t) from (1, 2) to (9, 2) over [0, 12] (through the door at t = 6 to 6.75), r = 0.2;
    its base curve's τ of the key given."""

    def __init__(self, tau: float) -> None:
        self.base = SimpleNamespace(visit_times=(tau,))
        self.agent_tubes = (self,)

    def evaluate(self, t):
        t = np.asarray(t, float)
        return np.stack([1 + 8 * t / 12, 2 + 0 * t], -1), np.full(t.shape, 0.2)

    def derivative(self, t):
        t = np.asarray(t, float)
        return np.stack([8 / 12 + 0 * t, 0 * t], -1), np.zeros(t.shape)


@pytest.mark.parametrize(("tau", "blocked"), [(3.0, False), (8.0, True)])
def test_a_door_blocks_in_the_diagnosis_only_until_its_keys_tau(tau, blocked) -> None:
    text = diagnose(load_spec_text(DOOR), _Line(tau)).text()
    assert ("obstacle 'door'" in text) == blocked, text


RING = """
task:
  horizon: 12
  workspace: {box: {lower: [0, 0], upper: [10, 4]}}
  start: {center: [1, 2], radius: 0.3}
  target: {center: [1, 3.4], radius: 0.3}
  min_radius: 0.1
  obstacles:
    - {name: south, box: {lower: [6.5, 1.0], upper: [8.5, 1.2]}}
    - {name: north, box: {lower: [6.5, 2.8], upper: [8.5, 3.0]}}
    - {name: west, box: {lower: [6.5, 1.0], upper: [6.7, 3.0]}}
    - {name: east, box: {lower: [8.3, 1.0], upper: [8.5, 3.0]}}
  visits:
    - {name: key, box: {lower: [7, 1.5], upper: [8, 2.5]}, within: [0, 10]}
tube: {lipschitz: {center: 3.0}}
system: {plant: single_integrator}
"""


def test_a_key_inside_closed_walls_is_proved_out_of_reach() -> None:
    spec = load_spec_text(RING)
    unreachable_visit(spec, {"legs": ["taut"]})  # every leg routed: nothing is asked
    with pytest.raises(TaskInfeasible) as err:
        unreachable_visit(spec, {"legs": [NO_ROUTE]})
    assert "visit key: no centre path from the start reaches its region by t = 10 s" in str(
        err.value
    )
    opened = load_spec_text(RING.replace("    - {name: west, box: {lower: [6.5, 1.0], upper: "
                                         "[6.7, 3.0]}}\n", ""))  # fmt: skip
    assert len(opened.task.obstacles) == 3
    unreachable_visit(opened, {"legs": [NO_ROUTE]})  # a way in: nothing proved


def test_a_run_through_three_keys_keeps_its_acceleration_bound() -> None:
    sb = load_benchmark("stlpy")
    spec = load_spec_text(yaml.safe_dump(sb.door_puzzle(pairs=3, T=60.0), sort_keys=False))
    base, rec = visit_base_curve(spec)
    assert "pulled taut" in rec["method"]
    t = np.linspace(0.0, 60.0, 60001)
    c = base.evaluate(t / 60.0)[0][:, :2]
    acc = np.linalg.norm(c[2:] - 2 * c[1:-1] + c[:-2], axis=1) / (t[1] - t[0]) ** 2
    assert acc.max() <= float(spec.tube.lipschitz.acceleration)


def test_an_either_or_member_out_of_reach_is_not_chosen() -> None:
    text = RING.replace(
        "    - {name: key, box: {lower: [7, 1.5], upper: [8, 2.5]}, within: [0, 10]}",
        "    - name: key\n      within: [0, 10]\n      any_of:\n"
        "        - box: {lower: [7, 1.5], upper: [8, 2.5]}\n"
        "        - box: {lower: [9.1, 0.1], upper: [9.9, 0.9]}",
    )
    spec = load_spec_text(text)
    _, rec, _ = robot_candidates(spec, [spec], True, False)
    assert rec["visit_branches"] == [1]  # the walled member 0 is nearer: 6.5 m against 8.3 m


def _without_target(text: str, target: str | None) -> str:
    line = "  target: {center: [1, 3.4], radius: 0.3}\n"
    assert line in text
    return text.replace(line, "" if target is None else f"  target: {target}\n")


TWO_ENDS = "{any_of: [{center: [1, 3.4], radius: 0.3}, {center: [2, 3.4], radius: 0.3}]}"


@pytest.mark.parametrize("target", [None, TWO_ENDS])
def test_a_visit_out_of_reach_is_proved_whatever_the_end(target) -> None:
    """The ring's claim reads no end ball, so a free end or an any_of target gives it too
    (a free end used to turn it into "undecided"), and the report's proof run again
    (prove_no_tube, which used to skip a mission's plan and dropped the claim as "not
    reproduced") gives the same claim as training."""
    from pinstt_cli.learn.training import prove_no_tube, train

    spec = load_spec_text(_without_target(RING, target))
    with pytest.raises(TaskInfeasible) as err:
        train(spec, epochs=5)
    assert err.value.record.get("end_independent") is True
    assert "visit key: no centre path" in err.value.reason
    assert "time_s" in err.value.record  # the planning's time, printed by train (was 0.00 s)
    again = prove_no_tube(spec)
    assert again is not None and again.reason == err.value.reason
    fixed = load_spec_text(RING)  # the spec's own target ball: the same claim, reproduced
    assert prove_no_tube(fixed).reason == err.value.reason


def test_the_report_shows_an_open_end_before_training_chose_one() -> None:
    """A failed or infeasible run has no tube, so its spec's target is the user's form: the
    report's table says it (an any_of target crashed the report stage with exit 70)."""
    from pinstt_cli.outputs.report.tables import _target

    free = load_spec_text(_without_target(RING, None))
    assert _target(free.task).startswith("none: a free end")
    two = load_spec_text(_without_target(RING, TWO_ENDS))
    assert (
        _target(two.task) == "any of B([1, 3.4], 0.3), B([2, 3.4], 0.3) (one, chosen by training)"
    )
    assert _target(load_spec_text(RING).task) == "B([1, 3.4], 0.3)"


def test_the_farthest_point_of_a_box_is_bounded_from_its_rounded_centre() -> None:
    """_reach_hi bounds the distance from E's centre, (lo + hi) / 2 rounded to nearest, to
    every corner (exact rationals): both halves of each axis, not only hi - c."""
    from fractions import Fraction

    from pinstt_cli.learn.visit_reach import _reach_hi
    from pinstt_cli.spec.visits import Region

    rng = np.random.default_rng(3)
    for _ in range(300):
        lo = rng.uniform(-10, 10, 2)
        hi = lo + rng.uniform(1e-9, 5, 2) * rng.choice([1e-12, 1.0], 2)
        e = Region("box", (lo + hi) / 2, 0.0, lo, hi)
        far = sum(max(abs(Fraction(float(c)) - Fraction(float(x))) for x in (a, b)) ** 2
                  for a, b, c in zip(lo, hi, e.center, strict=True))  # fmt: skip
        assert Fraction(_reach_hi(e)) ** 2 >= far


def test_a_run_that_turns_back_at_an_instant_stops_there() -> None:
    """A run out to a region and back the way it came (held-out RandomMultitarget seed 39, 6
    groups): the profile passed the turn at a few cm/s and one C² spline through it asked
    0.62 m/s² here (0.545 there) of A = 0.5; the run now stops at the instant (the profile at
    rest, the spline cut there), under the profile's 0.9 A. The spline's own second
    derivative, densely on both sides of every knot."""
    from scipy.interpolate import CubicHermiteSpline

    from pinstt_cli.learn.accel_timing import ACCEL_SHARE, run_knots, turn_angle
    from pinstt_cli.learn.visit_runs import anchor_positions, rounded

    poly = np.array([[0.0, 0.0], [3.0, 0.0], [0.5, 0.4]])  # the instant at the far vertex
    path, _, at = rounded(poly, np.array([0, 1, 1]), np.array([-1, 0, -1]))
    arc, s_at = anchor_positions(path, np.array([at[0]]))
    assert turn_angle(path, arc, float(s_at[0])) > 2.5
    t_c, accel = 20.0, 0.5
    sk, pts, sl, marks = run_knots(path, arc, s_at, 0.0, 14.0, t_c, 1.0, accel)
    assert np.all(sl[np.isin(sk, marks[1:2])] == 0.0)  # at rest at the instant
    h = CubicHermiteSpline(sk * t_c, pts, sl / t_c)
    t = np.linspace(0.0, 14.0, 28001)
    assert np.linalg.norm(h(t, 2), axis=1).max() <= ACCEL_SHARE * accel


def _room(name: str, x0: float, until: str) -> str:
    """Four walls around the key box [x0 + 0.5, x0 + 1.5] x [1.5, 2.5]; the west one a door."""
    walls = [("s", (x0, 1.0), (x0 + 2.0, 1.2)), ("n", (x0, 2.8), (x0 + 2.0, 3.0)),
             ("w", (x0, 1.0), (x0 + 0.2, 3.0)),
             ("e", (x0 + 1.8, 1.0), (x0 + 2.0, 3.0))]  # fmt: skip
    return "".join(
        f"    - {{name: {name}-{w}, box: {{lower: {list(lo)}, upper: {list(hi)}}}"
        + (f", until: {until}}}\n" if w == "w" else "}\n")
        for w, lo, hi in walls
    )


KEYS = """
task:
  horizon: 20
  workspace: {box: {lower: [0, 0], upper: [10, 4]}}
  start: {center: [0.5, 2], radius: 0.1}
  target: {center: [0.5, 3.5], radius: 0.3}
  min_radius: 0.1
  obstacles:
OBSTACLES  visits:
    - {name: key-1, box: {lower: [FIRST, 1.5], upper: [FIRST1, 2.5]}, within: [0, 18]}
    - {name: key-2, box: {lower: [6.5, 1.5], upper: [7.5, 2.5]}, within: [0, 18]}
tube: {lipschitz: {center: 3.0}}
system: {plant: single_integrator}
"""


def _keys(first_walled: bool) -> str:
    """key 2 in a room whose door waits for key 1; key 1 open (a chain: feasible) or in a
    room whose door waits for key 2 (a deadlock: whichever key comes first, its door is
    still there)."""
    x0 = 2.0 if first_walled else 3.0
    rooms = _room("room-2", 6.0, "key-1") + (_room("room-1", 2.0, "key-2") if first_walled else "")
    return (KEYS.replace("OBSTACLES", rooms).replace("FIRST1", f"{x0 + 1.5}")
            .replace("FIRST", f"{x0 + 0.5}"))  # fmt: skip


def test_two_keys_behind_each_others_doors_are_proved_infeasible() -> None:
    deadlock = load_spec_text(_keys(True))
    with pytest.raises(TaskInfeasible) as err:
        unreachable_visit(deadlock, {"legs": [NO_ROUTE]})
    assert "no key can be reached first: whichever of key-1, key-2" in err.value.reason
    chain = load_spec_text(_keys(False))  # key 1 open: its door opens key 2's room
    assert unreachable_visit(chain, {"legs": [NO_ROUTE]}) == frozenset()


PILLAR = """
task:
  horizon: 20
  min_radius: 0.05
  workspace: {box: {lower: [0, 0], upper: [10, 10]}}
  start: {center: [1, 2], radius: 0.1}
  target: {center: [9, 1], radius: 0.3}
  obstacles:
    - {name: pillar, box: {lower: [5.5, 5.5], upper: [6.5, 6.5]}}
  visits:
    - {name: ring, box: {lower: [5, 5], upper: [7, 7]}, within: [0, 15]}
tube: {lipschitz: {center: 1.0, acceleration: 0.5}}
system: {plant: double_integrator}
"""


def test_an_anchor_whose_centre_is_in_a_pillar_holds_at_a_clear_point() -> None:
    """The region's eroded centre (6, 6) lies inside the pillar: the base curve held there
    (0.74 m inside it, both legs 'straight (no route)'; training took 5 attempts, 2396
    epochs); now it holds at the clear point of the region nearest the centre, its ball
    inside the region and clear of the pillar, and the legs find their way."""
    from pinstt_cli.geometry import Obstacles
    from pinstt_cli.spec.visits import Region

    spec = load_spec_text(PILLAR)
    base, rec = visit_base_curve(spec)
    assert NO_ROUTE not in rec["legs"]
    tau = base.visit_times[0]
    c = base.evaluate(np.array([tau / 20.0]))[0][:, :2]
    r = base.evaluate(np.array([tau / 20.0]))[0][:, 2]
    sd = Obstacles.from_task(spec.task).signed_distance(c, np.zeros(1))[0, 0]
    assert sd - r[0] >= spec.task.min_radius
    assert Region.of(spec.task.visit_list[0]).margin(c, r)[0] >= 0.0


def test_a_key_that_its_walls_touch_is_proved_out_of_reach() -> None:
    """The ring's key box fitted inside the walls (touching them from inside): the region
    shrunk by r_d, rounded outward, lies nearer than r_d to the walls, so no claim was made
    (the key was trained for a whole budget); the exact erosion keeps r_d from walls that
    only touch the region, so the claim holds; one wall taken away, nothing is proved."""
    key = "    - {name: key, box: {lower: [7, 1.5], upper: [8, 2.5]}, within: [0, 10]}"
    touching = "    - {name: key, box: {lower: [6.7, 1.2], upper: [8.3, 2.8]}, within: [0, 10]}"
    spec = load_spec_text(RING.replace(key, touching))
    with pytest.raises(TaskInfeasible) as err:
        unreachable_visit(spec, {"legs": [NO_ROUTE]})
    assert "visit key: no centre path from the start reaches its region" in err.value.reason
    west = "    - {name: west, box: {lower: [6.5, 1.0], upper: [6.7, 3.0]}}\n"
    opened = load_spec_text(RING.replace(key, touching).replace(west, ""))
    assert unreachable_visit(opened, {"legs": [NO_ROUTE]}) == frozenset()


def test_a_tour_under_an_acceleration_bound_times_its_legs_by_their_least_times() -> None:
    """The free time is shared by each leg's least time from rest to rest at 0.95 L_c and
    0.9 A (closed forms: 2 sqrt(L / a) for a leg too short to reach v, L / v + v / a else),
    not by length: a hold placed by length left held-out EitherOr moved by seed 8 a last leg
    of 2.43 m in 3.75 s (1.03 m/s² with A = 0.5; failed after 66 s of CPU)."""
    from pinstt_cli.learn.visits import _accel_shares

    spec = load_spec_text(PILLAR)  # L_c = 1, A = 0.5
    v, a = 0.95, 0.45
    stops = [np.zeros(2), np.array([1.0, 0.0]), np.array([1.0, 4.0])]  # legs of 1 and 4 m
    short, long_ = 2.0 * np.sqrt(1.0 / a), 4.0 / v + v / a
    assert _accel_shares(spec, stops) == pytest.approx([short / (short + long_)], rel=1e-12)
    assert _accel_shares(load_spec_text(PILLAR.replace(", acceleration: 0.5", "")), stops) is None
