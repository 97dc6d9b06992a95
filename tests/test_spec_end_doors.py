"""Validation at the two ends of a door's life and of a dwell (the soundness review's F2, F3, F6).

* F2: a door (``until: K``) over the target is refused only when it is present at t_c for every
  admissible τ_K (K's window starts at t_c); a key that may come earlier takes it away first;
* F6: a ``hold`` that ends at t_c for every τ (a + hold >= t_c) needs the end ball (the target,
  or one ``any_of`` member) inside the region; a τ that ends the hold before t_c asks nothing;
* F3: a key each of whose members, eroded by r_d, lies inside a door until it cannot be made
  (the centre of Γ(τ_K) is in the door, present on [0, τ_K]); a sliver outside the door that
  holds a ball of radius r_d clear of it is no contradiction. Random boxes check the claim
  against exact rational arithmetic.

Validation only: no training.
"""

from __future__ import annotations

import random
from fractions import Fraction

import pytest

from pinstt_cli.errors import SpecError
from pinstt_cli.spec import load_spec_text

DOOR = """
task:
  horizon: 20.0
  workspace: {box: {lower: [0, 0], upper: [10, 8]}}
  start: {center: [1, 1], radius: 0.15}
  target: {center: [9, 1], radius: 0.15}
  min_radius: 0.1
  visits:
    - {name: key, box: {lower: [5, 5], upper: [6, 6]}, within: [0, 15]}
  obstacles:
    - {name: door, box: {lower: [8.5, 0.5], upper: [9.5, 1.5]}, until: key}
system: {plant: single_integrator}
"""

HOLD = """
task:
  horizon: 10.0
  workspace: {box: {lower: [0, 0], upper: [10, 8]}}
  start: {center: [1, 1], radius: 0.15}
  target: {center: [8.0, 6], radius: 0.3}
  min_radius: 0.1
  visits:
    - {name: dwell, box: {lower: [7, 5], upper: [8.1, 7]}, within: [8, 8], hold: 2.0}
system: {plant: single_integrator}
"""

KEY = """
task:
  horizon: 20.0
  workspace: {box: {lower: [0, 0], upper: [10, 8]}}
  start: {center: [1, 1], radius: 0.15}
  target: {center: [9, 1], radius: 0.15}
  min_radius: 0.1
  visits:
    - {name: key, box: {lower: [5, 3], upper: [6, 4]}, within: [0, 15]}
  obstacles:
    - {name: door, box: {lower: [4.9, 2.9], upper: [6.1, 4.1]}, until: key}
system: {plant: single_integrator}
"""


def _with(text: str, old: str, new: str) -> str:
    assert old in text
    return text.replace(old, new)


def _refused(text: str, reason: str) -> None:
    with pytest.raises(SpecError, match=reason):
        load_spec_text(text)


@pytest.mark.parametrize(
    "window", ["within: [0, 15]", "within: [0, 20]", "within: [19.999, 20]", "during: [3, 5]"]
)
def test_a_door_over_the_target_that_a_key_may_take_away_is_valid(window):
    load_spec_text(_with(DOOR, "within: [0, 15]", window))


def test_a_door_over_the_target_present_at_t_c_is_refused():
    # K within [20, 20]: τ_K = t_c for every choice, the door is there at t_c (closed interval)
    text = _with(DOOR, "within: [0, 15]", "within: [20, 20]")
    _refused(text, r"task\.target: ball touches obstacle 'door' at t=20")
    # a lasting obstacle over the target is refused as before, and a door over the start too
    _refused(_with(DOOR, ", until: key}", "}"), "touches obstacle 'door'")
    _refused(_with(DOOR, "[8.5, 0.5], upper: [9.5, 1.5]", "[0.5, 0.5], upper: [1.5, 1.5]"),
             r"task\.start: ball touches obstacle 'door' at t=0")  # fmt: skip


def test_a_hold_that_ends_at_t_c_needs_the_target_inside():
    _refused(HOLD, r"visits\[0\]\.box: the target ball T is not inside the region "
             r"\(margin -0\.2 m\), but the hold ends at t_c = 10")  # fmt: skip
    # near misses: a τ earlier than t_c - hold (the hold ends at 9.9), the target inside
    load_spec_text(_with(HOLD, "within: [8, 8]", "within: [7.9, 8]"))
    load_spec_text(_with(HOLD, "upper: [8.1, 7]", "upper: [8.3, 7]"))
    # a ball region; an any_of region with one member that holds the target
    ball = "ball: {center: [7.8, 6], radius: 0.45}"
    _refused(_with(HOLD, "box: {lower: [7, 5], upper: [8.1, 7]}", ball), "hold ends at t_c")
    load_spec_text(
        _with(HOLD, "box: {lower: [7, 5], upper: [8.1, 7]}", ball.replace("0.45", "0.55"))
    )
    two = "any_of: [{box: {lower: [7, 5], upper: [8.1, 7]}}, "
    two += "{box: {lower: [7.5, 5], upper: [9, 7]}}]"
    load_spec_text(_with(HOLD, "box: {lower: [7, 5], upper: [8.1, 7]}", two))


def test_an_any_of_target_needs_one_member_inside_at_t_c():
    members = "target: {any_of: [{center: [8.0, 6], radius: 0.3}, {center: [2, 6], radius: 0.3}]}"
    text = _with(HOLD, "target: {center: [8.0, 6], radius: 0.3}", members)
    _refused(text, r"no member of the target's any_of is inside the region \(best margin -0\.2 m\)")
    load_spec_text(_with(text, "[2, 6], radius: 0.3", "[7.5, 6], radius: 0.3"))
    # a free end (no target) asks nothing
    load_spec_text(_with(HOLD, "  target: {center: [8.0, 6], radius: 0.3}\n", ""))
    # an instant window at t_c with an any_of target: the same test
    inst = _with(_with(text, "within: [8, 8], hold: 2.0", "within: [10, 10]"), "[7, 5]", "[6, 5]")
    _refused(inst, "no member of the target's any_of is inside the region")


def test_a_key_inside_its_own_door_is_refused():
    _refused(KEY, r"task\.obstacles\[0\]\.until: the visit 'key' cannot be made")
    # a lasting obstacle (no until) over a key asks nothing here
    load_spec_text(_with(KEY, ", until: key}", "}"))
    # a sliver of the key outside the door wider than 2 r_d: a ball of radius r_d fits there
    load_spec_text(_with(KEY, "upper: [6, 4]}", "upper: [6.31, 4]}"))
    # r_d = 0.125, the door's face at 6.125 (exact binary numbers): a sliver of r_d puts the
    # erosion's face on the door's (closed: refused), one of 2 r_d or of 1.5 r_d does not
    # (1.5 r_d is infeasible too, but not claimed: the test asks the centre inside the door)
    dyadic = _with(_with(KEY, "min_radius: 0.1", "min_radius: 0.125"), "6.1, 4.1", "6.125, 4.1")
    _refused(_with(dyadic, "upper: [6, 4]}", "upper: [6.25, 4]}"), "cannot be made")
    for upper in ("6.375", "6.3125"):
        load_spec_text(_with(dyadic, "upper: [6, 4]}", f"upper: [{upper}, 4]}}"))


def test_every_member_of_an_any_of_key_must_be_covered():
    two = "any_of: [{box: {lower: [5, 3], upper: [6, 4]}}, {box: {lower: [7, 3], upper: [8, 4]}}]"
    text = _with(KEY, "box: {lower: [5, 3], upper: [6, 4]}", two)
    load_spec_text(text)  # the second member is clear of the door
    door2 = "    - {name: door2, box: {lower: [6.95, 2.95], upper: [8.05, 4.05]}, until: key}\n"
    _refused(_with(text, "system:", door2 + "system:"), "inside the obstacle 'door', 'door2'")


def test_ball_keys_and_ball_doors():
    ball_door = "ball: {center: [5.5, 3.5], radius: 0.62}"
    text = _with(KEY, "box: {lower: [4.9, 2.9], upper: [6.1, 4.1]}", ball_door)
    _refused(text, "cannot be made")  # the erosion's corners at 0.4 sqrt 2 = 0.566 < 0.62
    load_spec_text(_with(text, "radius: 0.62}", "radius: 0.56}"))
    ball_key = "ball: {center: [5.5, 3.5], radius: 0.6}"
    text = _with(text, "box: {lower: [5, 3], upper: [6, 4]}", ball_key)
    _refused(text, "cannot be made")  # erosion radius 0.5 inside 0.62
    load_spec_text(_with(text, ball_key, ball_key.replace("5.5", "5.7")))  # 0.2 + 0.5 > 0.62
    box_door = _with(KEY, "box: {lower: [5, 3], upper: [6, 4]}", ball_key)
    _refused(box_door, "cannot be made")  # erosion [5, 6] x [3, 4] inside [4.9, 6.1] x ...
    load_spec_text(_with(box_door, "radius: 0.6}", "radius: 0.75}"))  # 0.65 > 0.6


def test_random_boxes_against_exact_arithmetic():
    """Claimed => the exact erosion (rationals of the decimal inputs) lies in the door;
    inside by more than 1e-9 => claimed."""
    rng = random.Random(7)
    counts = {True: 0, False: 0}
    for _ in range(60):
        k = [Fraction(rng.randint(0, 40), 20) + 2 for _ in range(2)]
        size = [Fraction(rng.randint(5, 30), 20) for _ in range(2)]
        d_lo = [x - Fraction(rng.randint(-3, 3), 20) for x in k]
        d_hi = [x + s + Fraction(rng.randint(-3, 3), 20) for x, s in zip(k, size, strict=True)]
        rd = Fraction(1, 10)
        key = f"box: {{lower: [{float(k[0])}, {float(k[1])}], upper: " \
              f"[{float(k[0] + size[0])}, {float(k[1] + size[1])}]}}"  # fmt: skip
        door = f"box: {{lower: [{float(d_lo[0])}, {float(d_lo[1])}], upper: " \
               f"[{float(d_hi[0])}, {float(d_hi[1])}]}}"  # fmt: skip
        text = _with(_with(KEY, "box: {lower: [5, 3], upper: [6, 4]}", key),
                     "box: {lower: [4.9, 2.9], upper: [6.1, 4.1]}", door)  # fmt: skip
        exact = all(d_lo[i] <= k[i] + rd and k[i] + size[i] - rd <= d_hi[i] for i in range(2))
        try:
            load_spec_text(text)
            claimed = False
        except SpecError as e:
            claimed = "cannot be made" in str(e)
        assert not claimed or exact, text
        counts[claimed] += 1
        strict = all(d_lo[i] < k[i] + rd and k[i] + size[i] - rd < d_hi[i] for i in range(2))
        assert claimed or not strict, text
    assert min(counts.values()) >= 10, counts  # both answers drawn
