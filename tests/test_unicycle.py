"""The differential-drive robot (plant ``unicycle``) and the car (``kinematic_bicycle``): their
equations, the velocity-projection law (``lookahead: 0``) and its distance lemma of
docs/simulate.md, and the example scene of specs/unicycle-crossing.yaml end to end (train,
verify, 200 disturbed rollouts with the default look-ahead law). The look-ahead law's theorem
and its conditions: tests/test_guarantee.py."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from sim_helpers import sim_dict, straight_tube

from pinstt_cli.errors import SpecError
from pinstt_cli.plants import KinematicBicycle, Unicycle, plant_class
from pinstt_cli.sim.controller import ControllerConfig
from pinstt_cli.sim.guarantee import guarantee_conditions
from pinstt_cli.sim.limits import speed_check
from pinstt_cli.sim.simulation import simulate
from pinstt_cli.spec import load_spec, load_spec_text, spec_from_dict

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE = ROOT / "specs" / "unicycle-crossing.yaml"


def test_unicycle_equations_and_inputs() -> None:
    p = Unicycle(2, {"lookahead": 0.0})  # the axle
    assert (p.state_dim, p.input_dim, p.order) == (3, 2, 1)
    x = np.array([[1.0, 2.0, 0.3]])
    dx = p.rhs(0.0, x, np.array([[0.8, -1.5]]), np.zeros((1, 3)))
    assert np.allclose(dx, [[0.8 * math.cos(0.3), 0.8 * math.sin(0.3), -1.5]])
    q = Unicycle(2, {"lookahead": 0.4})  # the point p = axle + 0.4 h: dp/dt = v h + d omega h_perp
    dq = q.rhs(0.0, x, np.array([[0.8, -1.5]]), np.zeros((1, 3)))
    side = 0.4 * -1.5
    want = [0.8 * math.cos(0.3) - side * math.sin(0.3), 0.8 * math.sin(0.3) + side * math.cos(0.3)]
    assert np.allclose(dq, [[*want, -1.5]])
    assert np.allclose(p.output(x), [[1.0, 2.0]])
    assert p.input_labels(2) == [("v", "m/s"), ("omega", "rad/s")]


def test_actuate_projects_the_command_and_turns_towards_it() -> None:
    p = Unicycle(2, {"heading_gain": 4.0, "lookahead": 0.0})
    th = np.array([0.0, 0.0, 0.0, math.pi / 2])
    x = np.stack([np.zeros(4), np.zeros(4), th], axis=1)
    cmd = np.array([[1.0, 0.0], [1.0, 1.0], [0.0, 2.0], [1.0, 0.0]])
    u = p.actuate(x, cmd)
    # v = u* . h
    assert np.allclose(u[:, 0], [1.0, 1.0, 0.0, 0.0])
    # omega = heading_gain sin(alpha), alpha the angle from h to u*
    assert np.allclose(u[:, 1], [0.0, 4.0 * math.sin(math.pi / 4), 4.0, -4.0])
    rng = np.random.default_rng(0)
    many = p.actuate(np.c_[np.zeros((500, 2)), rng.uniform(-4, 4, 500)], rng.normal(0, 3, (500, 2)))
    assert (np.abs(many[:, 1]) <= 4.0 + 1e-12).all()  # |omega| <= heading_gain, by design
    still = p.actuate(np.zeros((1, 3)), np.zeros((1, 2)))
    assert np.array_equal(still, [[0.0, 0.0]])  # no command: stand still, no NaN


def test_distance_lemma_holds_along_a_disturbed_run() -> None:
    """d rho/dt = -kappa eps rho + (u* . h_perp)(h_perp . d_hat) - w . d_hat exactly (the
    lemma of docs/simulate.md): check its bound rho' <= -kappa eps rho (1 - s) + s L + ||w||
    with finite differences on a run without limits."""
    data = sim_dict(
        "unicycle", parameters={"lookahead": 0.0}, disturbance={"kind": "constant", "bound": 0.05}
    )
    data["system"]["initial_state"] = [1.1, 0.9, 1.0]
    spec = spec_from_dict(data)
    tube = straight_tube(spec)
    ro = simulate(tube, spec, rollouts=1, dt=0.001)
    assert ro.all_satisfied
    c, r = tube.evaluate(ro.t)
    cd, _ = tube.derivative(ro.t)
    y, th = ro.x[0, :, :2], ro.x[0, :, 2]
    d = c - y
    rho = np.linalg.norm(d, axis=1)
    e = rho / r
    eps = np.log((1 + e) / (1 - e))
    kappa = Unicycle.PROJECTION_GAINS[0]
    ustar = cd + kappa * eps[:, None] * d
    hperp = np.stack([-np.sin(th), np.cos(th)], axis=1)
    s = np.abs((ustar * hperp).sum(1)) / np.maximum(np.linalg.norm(ustar, axis=1), 1e-12)
    drho = np.diff(rho) / np.diff(ro.t)
    speed = np.linalg.norm(cd, axis=1)
    bound = -kappa * eps * rho * (1 - s) + s * speed + math.sqrt(2) * 0.05
    assert (drho <= bound[:-1] + 2e-3).all()  # the sampled-data step costs O(dt)


def test_unicycle_spec_checks() -> None:
    base = EXAMPLE.read_text()
    for old, new, why in (
        ("[0.35, 0.35, 0.785]", "[0.35, 0.35]", "has 2 entries, but unicycle with n=2 has 3"),
        (
            "plant: unicycle",
            "plant: unicycle\n  parameters: {heading_gain: 0}",
            "must be a number > 0",
        ),
        ("plant: unicycle", "plant: unicycel", "did you mean 'unicycle'?"),
    ):
        with pytest.raises(SpecError, match=why):
            load_spec_text(base.replace(old, new))
    three_d = sim_dict("unicycle")
    for k in ("start", "target"):
        three_d["task"][k]["center"] = [*three_d["task"][k]["center"], 0.0]
    three_d["task"]["workspace"]["box"] = {"lower": [0, 0, -1], "upper": [4, 4, 1]}
    three_d["task"]["obstacles"] = []
    with pytest.raises(SpecError, match="unicycle has a 2-D output"):
        spec_from_dict(three_d)


def test_the_default_gain_is_the_plants_own() -> None:
    spec = load_spec(EXAMPLE)
    cfg = ControllerConfig.from_spec(spec.controller, 1, 0.001, Unicycle.DEFAULT_GAINS)
    assert cfg.gains == Unicycle.DEFAULT_GAINS
    assert ControllerConfig.from_spec(spec.controller, 1, 0.001).gains == (20.0,)  # the others


def test_unicycle_follows_a_straight_tube_within_its_limits() -> None:
    data = sim_dict("unicycle", disturbance={"kind": "sinusoid", "bound": 0.05})
    data["system"]["initial_state"] = [1.0, 1.0, math.atan2(1.0, 2.0)]  # facing the target
    data["system"]["input_limits"] = [1.5, 3.0]  # the tube moves at 1.12 m/s
    spec = spec_from_dict(data)
    ro = simulate(straight_tube(spec), spec, rollouts=8, dt=0.002)
    assert ro.all_satisfied, ro.reason
    assert not ro.saturated.any() and (ro.u_max_inputs <= [1.5, 3.0]).all()


@pytest.fixture(scope="module")
def crossing(trained):
    """The example scene trained and verified once per session (conftest.py)."""
    example = trained(EXAMPLE.stem)
    return example.spec, example.tube, example.certificate


def test_the_example_scene_is_certified_and_all_200_rollouts_hold(crossing) -> None:
    """The issue's scene: plant unicycle, input_limits [1.0, 3.0], initial_state facing the
    target, tube.lipschitz.center 0.9: certified, 200 of 200 disturbed rollouts satisfy the
    task, none leaves the tube, and none saturates."""
    spec, tube, cert = crossing
    assert cert.certified
    assert cert.lipschitz.center_bound <= 0.9 * (1 + 1e-3)
    check = speed_check(spec, cert.lipschitz.center_bound, cert.lipschitz.radius_bound)
    assert check.level != "warning"  # the proved speed is below the top speed 1 m/s
    # simulation.rollouts = 200, in this process: spawned workers give a unicycle's rollouts
    # as one process does (tests/test_simulation.py), and two cost more CPU than the rollouts
    ro = simulate(tube, spec, record_every=0, workers=1)
    assert ro.count == 200
    assert ro.all_satisfied, ro.summary()["failures"]
    assert ro.in_tube.all() and ro.worst_e1.max() < 1.0
    s = ro.summary()
    assert s["saturated_rollouts"] == 0, s  # the goal: no rollout saturates
    assert (ro.u_max_inputs <= [1.0, 3.0]).all()


def test_a_too_fast_tube_for_the_limits_is_warned_and_reported_honestly(crossing) -> None:
    spec, tube, cert = crossing
    slow = spec.model_copy(
        update={"system": spec.system.model_copy(update={"input_limits": (0.6, 3.0)})}
    )
    check = speed_check(slow, cert.lipschitz.center_bound, cert.lipschitz.radius_bound)
    assert check.level == "warning" and "can hold only 0.6 m/s" in check.message
    conds = {c.name: c for c in guarantee_conditions(slow, cert)}
    assert not conds["speed"].holds and "tube.lipschitz.center <=" in conds["speed"].fix
    # ten starts a law: a law that saturates or breaks its limits from some starts only is
    # caught from ten (four missed such starts more often). A step of 5 ms, not the spec's
    # 1 ms (1000 steps, not 5000: the steps are the cost of a simulation): saturation and the
    # limits are checked at every step whatever its length, and the tube moves 4.5 mm a step
    # at its 0.9 m/s, so the robot falling behind it is resolved as well
    ro = simulate(tube, slow, rollouts=10, workers=1, record_every=0, dt=0.005)
    # the look-ahead law caps its own speed inside the limits: it never saturates, and
    # too slow a robot falls behind the tube and leaves it
    assert not ro.saturated.any()
    assert not ro.all_satisfied and (~ro.in_tube).any()
    assert (np.abs(ro.u_max_inputs[:, 0]) <= 0.6 + 1e-12).all()
    assert (np.abs(ro.u_max_inputs[:, 1]) <= 3.0 + 1e-12).all()
    axle = slow.model_copy(
        update={"system": slow.system.model_copy(update={"parameters": {"lookahead": 0.0}})}
    )
    ro = simulate(tube, axle, rollouts=10, workers=1, record_every=0, dt=0.005)
    assert ro.saturated.all()  # the projection law asks for more than 0.6 m/s
    s = ro.summary()
    assert s["saturated_rollouts"] == 10
    assert s["saturated_satisfied"] == int(ro.satisfied.sum())


def test_the_kinematic_bicycle_follows_the_same_scene(crossing) -> None:
    spec, tube, _ = crossing
    system = spec.system.model_copy(
        update={"plant": "kinematic_bicycle", "input_limits": (1.0, 0.6)}
    )
    car = spec.model_copy(update={"system": system})
    # a step of 5 ms, not the spec's 1 ms (as above): the car's law and limits at every step
    ro = simulate(tube, car, rollouts=20, workers=1, record_every=0, dt=0.005)
    assert ro.all_satisfied, ro.summary()["failures"]
    assert (np.abs(ro.u_max_inputs[:, 1]) <= 0.6 + 1e-12).all()
    p = KinematicBicycle(2, {"lookahead": 0.0})
    x = np.array([[0.0, 0.0, 0.0]])
    dx = p.rhs(0.0, x, np.array([[1.0, 0.3]]), np.zeros((1, 3)))
    assert np.allclose(dx[0, 2], math.tan(0.3) / p.params["wheelbase"])
    stopped = p.actuate(x, np.array([[0.0, 1.0]]))  # a sideways command at standstill
    assert stopped[0, 0] == 0.0 and stopped[0, 1] == 0.0  # no steering while stopped
    q = KinematicBicycle(2, {"lookahead": 0.4})
    sideways = q.actuate(x, np.array([[0.0, 1.0]]))  # p cannot move sideways at standstill:
    assert sideways[0, 0] == 0.0 and sideways[0, 1] == pytest.approx(math.pi / 2)  # saturates
    assert plant_class("kinematic_bicycle").input_labels(2) == [("v", "m/s"), ("delta", "rad")]


def test_the_scene_draws_a_heading_arrow(tmp_path: Path) -> None:
    from pinstt_cli import geometry
    from pinstt_cli.outputs.foxglove_scene import scene_update

    data = sim_dict("unicycle")
    spec = spec_from_dict(data)
    ro = simulate(straight_tube(spec), spec, rollouts=1, dt=0.01)
    obstacles = geometry.Obstacles.from_task(spec.task)
    scene = scene_update(0, 0.0, ro, spec, 0, [0], obstacles)
    robot = [e for e in scene["entities"] if e["id"].startswith("robot/")]
    assert robot and robot[0]["arrows"]
