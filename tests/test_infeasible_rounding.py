"""A false "infeasible" must be impossible, and a stated reason must be true (issue 22).

* the deadline test never refuses a start/target/horizon/L_c whose exact (rational) speed is
  <= L_c, and still refuses one clearly above it;
* the visits' speed test at UTM-sized coordinates: a mission with an exact witness (a straight
  path meeting every region at <= L_c, checked in rational arithmetic) is never called
  infeasible, and a translated copy of a clearly infeasible mission still is;
* the prover names the opening between two obstacles only when gap < 2 r_d is proved (a slot
  2 r_d + 2.8e-16 wide, closed by a plug, is infeasible for another reason), and prints
  enough digits that the inequality reads true.
"""

from __future__ import annotations

import math
import random
import re
from decimal import Decimal
from fractions import Fraction as Q
from types import SimpleNamespace

import pytest
from obstacle_helpers import make_obstacles

from pinstt_cli.errors import TaskInfeasible
from pinstt_cli.learn.planning import deadline_check
from pinstt_cli.proof.infeasibility import prove_infeasible
from pinstt_cli.spec import spec_from_dict
from pinstt_cli.spec.visits import speed_conflicts, strict_pair


def _spec(cs, ct, horizon, speed, visits=None, r_d=0.1, radius=0.4, boundary="exact") -> object:
    lo = [min(a, b) - 50.0 for a, b in zip(cs, ct, strict=True)]
    hi = [max(a, b) + 50.0 for a, b in zip(cs, ct, strict=True)]
    task = {
        "horizon": horizon,
        "workspace": {"box": {"lower": lo, "upper": hi}},
        "start": {"center": list(cs), "radius": radius},
        "target": {"center": list(ct), "radius": radius},
        "min_radius": r_d,
    }
    if visits:
        task["visits"] = visits
    return spec_from_dict({
        "task": task,
        "system": {"plant": "single_integrator"},
        "tube": {"lipschitz": {"center": speed}, "boundary": boundary},
    })  # fmt: skip


def _with_speed(spec, speed: float):
    """``spec`` with tube.lipschitz.center = ``speed``, the rest as validated (a validation
    costs 200 times the deadline test; this test makes 2000 specs that differ in L_c only)."""
    lip = spec.tube.lipschitz.model_copy(update={"center": speed})
    return spec.model_copy(update={"tube": spec.tube.model_copy(update={"lipschitz": lip})})


def _dist2(a, b) -> Q:
    return sum(((Q(x) - Q(y)) ** 2 for x, y in zip(a, b, strict=True)), Q(0))


# ----------------------------------------------------------------------------------------
# (a) the deadline test
def test_deadline_check_never_refuses_an_exact_speed_within_l_c() -> None:
    rng = random.Random(22)
    refused, tried = [], 0
    for _ in range(500):
        n = rng.choice([2, 3])
        scale = 10.0 ** rng.uniform(0, 7)
        cs = [rng.uniform(-1, 1) * scale for _ in range(n)]
        spread = scale * rng.choice([1.0, 1e-3])
        ct = [c + rng.uniform(-1, 1) * spread for c in cs]
        horizon = 10.0 ** rng.uniform(-1, 3)
        d2 = _dist2(ct, cs)
        v = math.sqrt(float(d2)) / horizon
        spec = _spec(cs, ct, horizon, v)
        assert spec.tube.lipschitz.center == v
        for speed in (v, math.nextafter(v, math.inf), math.nextafter(v, 0.0)):
            if d2 > (Q(speed) * Q(horizon)) ** 2:
                continue  # exactly above L_c: either answer is right
            tried += 1
            try:
                deadline_check(_with_speed(spec, speed))
            except TaskInfeasible as exc:
                refused.append((cs, ct, horizon, speed, exc.reason))
        slow = v * (1.0 - 1e-6)  # clearly too slow: must be refused
        with pytest.raises(TaskInfeasible, match="needs a speed of at least") as err:
            deadline_check(_with_speed(spec, slow))
        m = re.search(r"at least (\S+) m/s, above L_c = [^=]*= (\S+) m/s", err.value.reason)
        assert m and Decimal(m.group(1)) > Decimal(m.group(2)), err.value.reason
    assert tried > 400
    assert not refused, refused[:3]


def test_a_penalty_boundary_lets_the_centres_start_and_end_inside_s_and_t() -> None:
    """With tube.boundary: penalty only Γ(0) ⊆ S and Γ(t_c) ⊆ T are asked (the verifier's
    test): centres 10 m apart, r_S = r_T = 3, r_d = 0.1 leave 4.2 m to cover, 5 m at L_c = 5
    in 1 s. The exact ansatz pins c(0) = c_S and c(t_c) = c_T: 10 m is too far."""
    deadline_check(_spec([0.0, 0.0], [10.0, 0.0], 1.0, 5.0, radius=3.0, boundary="penalty"))
    with pytest.raises(TaskInfeasible, match="needs a speed of at least 10 m/s"):
        deadline_check(_spec([0.0, 0.0], [10.0, 0.0], 1.0, 5.0, radius=3.0))
    with pytest.raises(TaskInfeasible, match="needs a speed of at least 6.2 m"):
        deadline_check(_spec([0.0, 0.0], [10.0, 0.0], 1.0, 5.7, radius=2.0, boundary="penalty"))


# ----------------------------------------------------------------------------------------
# (b) the visits' speed test at UTM-sized coordinates
def _float_below(x: Q) -> float:
    """The largest float <= x."""
    f = float(x)
    while Q(f) > x:
        f = math.nextafter(f, -math.inf)
    return f


def _float_above(x: Q) -> float:
    f = float(x)
    while Q(f) < x:
        f = math.nextafter(f, math.inf)
    return f


def _tight_mission(rng: random.Random, offset: float):
    """A mission with an exact witness c(t) = c_S + v t, |v| <= L_c, whose regions hug it.

    Each region, eroded by r_d, just contains the witness over its window (``during``) or at a
    time of it (``within``): floats rounded outward from the exact positions, so every
    distance between regions is within rounding of what the witness covers at L_c.
    """
    n = rng.choice([2, 3])
    r_d, t_c = 0.1, float(rng.choice([10, 20, 7.3]))
    cs = [offset * rng.uniform(1, 10) + rng.uniform(0, 1) for _ in range(n)]
    ct = [c + rng.uniform(-40, 40) for c in cs]
    v = [(Q(b) - Q(a)) / Q(t_c) for a, b in zip(cs, ct, strict=True)]
    v2 = sum((x * x for x in v), Q(0))
    speed = float(math.sqrt(float(v2)))
    while Q(speed) ** 2 < v2:
        speed = math.nextafter(speed, math.inf)

    def at(t: Q) -> list[Q]:
        return [Q(a) + x * t for a, x in zip(cs, v, strict=True)]

    visits, cuts = [], sorted(rng.uniform(0.5, t_c - 0.5) for _ in range(6))
    for k in range(3):
        a, b = cuts[2 * k], cuts[2 * k + 1]
        mode = rng.choice(["during", "within"])
        if mode == "during":  # a box around the witness over [a, b]
            pa, pb = at(Q(a)), at(Q(b))
            lower = [_float_below(min(x, y) - Q(r_d)) for x, y in zip(pa, pb, strict=True)]
            upper = [_float_above(max(x, y) + Q(r_d)) for x, y in zip(pa, pb, strict=True)]
            visits.append({"name": f"v{k}", "box": {"lower": lower, "upper": upper},
                           "during": [a, b]})  # fmt: skip
        else:  # a ball whose eroded ball holds the witness at some tau in [a, b]
            p = at(Q(rng.uniform(a, b)))
            center = [float(x) for x in p]
            rho = math.sqrt(float(_dist2(center, p)))
            while Q(rho) ** 2 < _dist2(center, p):
                rho = math.nextafter(rho, math.inf)
            radius = _float_above(Q(rho) + Q(r_d))
            visits.append({"name": f"v{k}", "ball": {"center": center, "radius": radius},
                           "within": [a, b]})  # fmt: skip
    return cs, ct, t_c, speed, visits, r_d


@pytest.mark.parametrize("offset", [1e6, 1e7, 1e8])
def test_a_feasible_mission_at_utm_coordinates_is_not_called_infeasible(offset: float) -> None:
    rng = random.Random(int(math.log10(offset)))
    called = []
    for _ in range(40):
        cs, ct, t_c, speed, visits, r_d = _tight_mission(rng, offset)
        spec = _spec(cs, ct, t_c, speed, visits, r_d)
        reason = speed_conflicts(spec)
        if reason is not None:
            called.append(reason)
        deadline_check(spec)  # the deadline and the visits: neither may refuse it
    assert not called, called[:2]


WINDOWS = [  # during windows 8.5 m apart (eroded) 0.2 s apart, at L_c = 5: infeasible
    {"name": "check", "ball": {"center": [2.0, 8.0], "radius": 0.6}, "during": [5.5, 6.0]},
    {"name": "pick", "box": {"lower": [7.0, 1.0], "upper": [8.0, 2.0]}, "during": [6.2, 6.5]},
]


@pytest.mark.parametrize("offset", [0.0, 1e6, 1e7, 1e8])
def test_a_translated_infeasible_mission_stays_infeasible(offset: float) -> None:
    def moved(x):
        return [c + offset for c in x]

    visits = []
    for v in WINDOWS:
        v = {**v}
        if "ball" in v:
            v["ball"] = {**v["ball"], "center": moved(v["ball"]["center"])}
        else:
            v["box"] = {"lower": moved(v["box"]["lower"]), "upper": moved(v["box"]["upper"])}
        visits.append(v)
    spec = _spec(moved([1.0, 1.0]), moved([9.0, 9.0]), 10.0, 5.0, visits)
    reason = speed_conflicts(spec)
    assert reason is not None and "visit check" in reason and "visit pick" in reason
    need, lc = re.search(r"at least (\S+) m/s, above L_c = [^=]*= (\S+) m/s", reason).groups()
    assert Decimal(need) > Decimal(lc)
    with pytest.raises(TaskInfeasible, match="speed of at least"):
        deadline_check(spec)


# ----------------------------------------------------------------------------------------
# (c), (d) the prover's opening reason
def _slot(gap_above: float, r: float):
    """A wall across [0, 3]^2 at x in [1.4, 1.6] with a slot around y = 1.5 of width
    2 r + gap_above (exactly, in real arithmetic), and a plug that closes the slot's far end."""
    a = 1.5 - r
    b = _float_above(Q(a) + 2 * Q(r) + Q(gap_above))  # width >= 2 r + gap_above
    width = Q(b) - Q(a)
    items = [
        {"name": "wall-lo", "box": ([1.4, 0.0], [1.6, a])},
        {"name": "wall-hi", "box": ([1.4, b], [1.6, 3.0])},
        {"name": "plug", "box": ([1.6, a - 0.2], [1.8, b + 0.2])},
    ]
    ws = SimpleNamespace(box=SimpleNamespace(lower=[0.0, 0.0], upper=[3.0, 3.0]), ball=None)
    return make_obstacles(items, 2), ws, width


def test_a_slot_just_wider_than_2_rd_is_not_named_the_reason() -> None:
    r = 0.15
    obs, ws, width = _slot(2.8e-16, r)
    assert Q(2) * Q(r) < width < Q(2) * Q(r) + Q(1e-15)  # the slot: 2 r_d + ~2.8e-16
    res = prove_infeasible(obs, ws, [0.5, 1.5], [2.5, 1.5], 20.0, r, 2.0)
    assert res.status == "infeasible", res.reason  # the plug closes it
    assert "opening between wall-lo and wall-hi" not in res.reason, res.reason
    assert "plug" in res.reason


def test_an_opening_just_below_2_rd_prints_digits_that_show_it() -> None:
    r = 0.125  # 2 r_d = 0.25 exactly
    obs, ws, width = _slot(-1e-7, r)
    res = prove_infeasible(obs, ws, [0.5, 1.5], [2.5, 1.5], 20.0, r, 2.0)
    assert res.status == "infeasible", res.reason
    m = re.search(r"opening between wall-lo and wall-hi is (\S+) m < 2 r_d = (\S+) m", res.reason)
    assert m, res.reason
    gap, two_rd = (Decimal(s) for s in m.groups())
    assert gap < two_rd and two_rd == Decimal("0.25"), res.reason


def test_strict_pair_prints_the_fewest_digits_that_keep_the_inequality() -> None:
    assert strict_pair(0.19, 0.2) == ("0.19", "0.2")
    assert strict_pair(0.25 - 1e-7, 0.25) == ("0.2499999", "0.25")
    a, b = strict_pair(0.3, math.nextafter(0.3, 1.0))
    assert Decimal(a) < Decimal(b)
    assert strict_pair(1.0, math.inf) == ("1", "inf")


def _utm_door(offset: float, door: float):
    """A wall with one door of width ``door`` across a 4 m square at ``offset`` (r_d 0.125 m)."""
    a = offset + 2.523266125
    x0, x1 = offset + 1.555250974, offset + 1.753214875
    items = [{"name": "lo", "box": ([x0, offset], [x1, a])},
             {"name": "hi", "box": ([x0, a + door], [x1, offset + 4.0])}]  # fmt: skip
    ws = SimpleNamespace(
        box=SimpleNamespace(lower=[offset, offset], upper=[offset + 4.0, offset + 4.0]), ball=None
    )
    return prove_infeasible(make_obstacles(items, 2), ws, [offset + 0.5, offset + 0.884885747],
                            [offset + 3.5, offset + 1.489104489], 20.0, 0.125, 5.0)  # fmt: skip


@pytest.mark.parametrize("offset", [3e6, 1e7])
def test_a_door_at_utm_coordinates_is_not_called_infeasible(offset: float) -> None:
    """At offsets of 3e6 m and more the lattice is at its finest level D at once; leaves there
    were still split (children of size 0, no longer tiling the square: 87 % of it was left),
    and doors of 0.26-0.45 m (2 r_d = 0.25 m) were "infeasible (proved)" while a tube through
    them is certified (review of issue 22). Feasible doors are never infeasible; one narrower
    than 2 r_d still is (or undecided), never with a false reason."""
    for door in (0.26, 0.3, 0.45):
        assert _utm_door(offset, door).status != "infeasible", door
    sealed = _utm_door(offset, 0.2)
    assert sealed.status in ("infeasible", "undecided")
