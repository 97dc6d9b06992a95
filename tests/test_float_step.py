"""One rollout stepped on Python floats (sim/float_step) is the array loop's rollout bit for
bit: whole rollouts of every plant with float forms, against the array loop forced on the same
spec, and each float form against its array form on random rows (NaN and failures included)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from sim_helpers import sim_dict, straight_tube, wavy_tube

from pinstt_cli.plants import make_plant
from pinstt_cli.plants.base import Plant
from pinstt_cli.sim import simulation
from pinstt_cli.sim.controller import ControllerConfig, FunnelController
from pinstt_cli.sim.tracking import TrackingController
from pinstt_cli.spec import spec_from_dict


def _spec(plant: str, limits=None, **kw):
    data = sim_dict(plant, **kw)
    if limits is not None:
        data["system"]["input_limits"] = limits
    return spec_from_dict(data)


def _both(tube, spec, monkeypatch, **kw):
    """simulate() of one rollout on floats, then with the array loop forced."""
    fast = simulation.simulate(tube, spec, rollouts=1, **kw)
    with monkeypatch.context() as m:
        m.setattr(Plant, "float_forms", lambda self: None)
        slow = simulation.simulate(tube, spec, rollouts=1, **kw)
    return fast, slow


def _same(a, b) -> None:
    da, db = a.to_dict(), b.to_dict()
    for d in (da, db):
        d.pop("controller_time")  # wall-clock timing
    assert da == db


UNIFORM = {"kind": "uniform", "bound": 0.2}
SINE = {"kind": "sinusoid", "bound": 0.2, "frequency": 0.7}
CASES = [
    ("single_integrator", {"disturbance": UNIFORM}, None, "straight"),
    ("single_integrator", {"disturbance": {"kind": "uniform", "bound": 3.0}, "gains": [0.5]},
     None, "straight"),  # leaves the tube: stops at the same step
    ("single_integrator", {"disturbance": UNIFORM}, [0.6, 0.6], "wavy"),  # saturates
    ("omnidirectional_robot", {"disturbance": SINE}, None, "wavy"),
    ("omnidirectional_robot", {"disturbance": {"kind": "constant", "bound": 0.1}}, [1.0, 1.0, 1.0],
     "wavy"),
    ("double_integrator", {"disturbance": UNIFORM}, None, "wavy"),  # the funnel law
    ("double_integrator", {"disturbance": UNIFORM}, [20.0, 20.0], "straight"),  # tracking law
    ("chain_integrator", {"disturbance": SINE, "parameters": {"order": 3}}, None, "straight"),
    ("nonlinear_pure_feedback", {"disturbance": SINE}, None, "wavy"),
    ("unicycle", {"disturbance": SINE}, [1.5, 3.0], "wavy"),  # the look-ahead law, capped
    ("unicycle", {"disturbance": UNIFORM, "parameters": {"lookahead": 0.0}}, None, "wavy"),
]  # fmt: skip


@pytest.mark.parametrize("plant, kw, limits, tube", CASES)
def test_one_rollout_on_floats_is_the_array_loop_bit_for_bit(plant, kw, limits, tube, monkeypatch):
    spec = _spec(plant, limits, **kw)
    t = straight_tube(spec) if tube == "straight" else wavy_tube(spec, amplitude=0.3)
    assert make_plant(spec).float_forms() is not None
    fast, slow = _both(t, spec, monkeypatch, seed=3)
    _same(fast, slow)


def test_the_stop_and_saturation_paths_are_exercised(monkeypatch):
    spec = _spec("single_integrator", None, disturbance={"kind": "uniform", "bound": 3.0},
                 gains=[0.5])  # fmt: skip
    fast, _ = _both(straight_tube(spec), spec, monkeypatch, seed=3)
    assert fast.last[0] < fast.t.size - 1 and not fast.satisfied[0]
    spec = _spec("single_integrator", [0.6, 0.6], disturbance=UNIFORM)
    fast, _ = _both(wavy_tube(spec, amplitude=0.3), spec, monkeypatch, seed=3)
    assert fast.saturated_share[0] > 0


def test_plants_without_float_forms_keep_the_array_loop():
    assert make_plant(_spec("kinematic_bicycle")).float_forms() is None

    class Mine(type(make_plant(_spec("single_integrator")))):
        def rhs(self, t, x, u, w):  # overrides the array form only
            return 2.0 * u + w

    assert Mine(2).float_forms() is None


@pytest.mark.parametrize("plant, params, limits", [
    ("single_integrator", None, None), ("omnidirectional_robot", None, None),
    ("double_integrator", None, None), ("chain_integrator", {"order": 3}, None),
    ("nonlinear_pure_feedback", None, None),
    ("unicycle", None, [1.0, 2.0]), ("unicycle", {"lookahead": 0.0}, None),
])  # fmt: skip
def test_float_forms_equal_the_array_forms_on_random_rows(plant, params, limits):
    p = make_plant(_spec(plant, limits, parameters=params))
    rhs_f, act_f = p.float_forms()
    rng = np.random.default_rng(7)
    for _ in range(300):
        x = rng.normal(0, 3, (1, p.state_dim))
        v = rng.normal(0, 3, (1, p.n))
        u = p.actuate(x, v)
        assert act_f(x[0].tolist(), v[0].tolist()) == u[0].tolist()
        w = rng.normal(0, 1, (1, p.state_dim))
        want = p.rhs(0.3, x, u, w)[0].tolist()
        assert rhs_f(0.3, x[0].tolist(), u[0].tolist(), w[0].tolist()) == want


def _eq(a, b) -> bool:
    return a == b or (math.isnan(a) and math.isnan(b))


@pytest.mark.parametrize("order", [1, 2, 3])
def test_funnel_control_on_floats_equals_the_array_form(order):
    n = 2
    spec = _spec("chain_integrator", parameters={"order": order})
    cfg = ControllerConfig.from_spec(spec.controller, order, 0.01)
    ctrl = FunnelController(cfg, n)
    rng = np.random.default_rng(1)
    for trial in range(400):
        x = rng.normal(0, 0.3, (1, n * order))
        if trial % 50 == 7:
            x[0, -1] = np.nan  # a NaN stage: flagged, zero command
        c = rng.normal(0, 0.1, (1, n))
        r = float(rng.choice([0.5, 0.2, 0.0]))
        stages = [x[:, i * n : (i + 1) * n] for i in range(order)]
        p = ctrl.funnel_p(stages, c, max(r, 0.1)) if order > 1 else []
        vel = rng.normal(0, 1, (1, n)) if trial % 2 else None
        with np.errstate(all="ignore"):
            cs = ctrl.control(0.37, stages, c, r, p, velocity=vel)
        cmd, e1, ei, bad = ctrl.control_floats(
            0.37, x[0].tolist(), c[0].tolist(), r, [pk[0].tolist() for pk in p],
            None if vel is None else vel[0].tolist(),
        )  # fmt: skip
        assert all(map(_eq, cmd, cs.command[0].tolist()))
        assert _eq(e1, float(cs.e1[0]))
        assert (ei is None) == (cs.e_inner is None)
        assert ei is None or _eq(ei, float(cs.e_inner[0]))
        assert bad == (0 if cs.bad is None else int(cs.bad_stage[0]))


def test_tracking_control_on_floats_equals_the_array_form():
    ctrl = TrackingController(3.0, 2, 1.7)
    rng = np.random.default_rng(2)
    for _ in range(300):
        x = rng.normal(0, 0.3, (1, 4))
        c, v, a = (rng.normal(0, 0.3, (1, 2)) for _ in range(3))
        r = float(rng.choice([0.5, 0.2]))
        cs = ctrl.control(0.1, [x[:, :2], x[:, 2:]], c, r, [], velocity=v, acceleration=a)
        cmd, e1, ei, bad = ctrl.control_floats(0.1, x[0].tolist(), c[0].tolist(), r, [],
                                               v[0].tolist(), a[0].tolist())  # fmt: skip
        assert cmd == cs.command[0].tolist() and e1 == float(cs.e1[0])
        assert ei == float(cs.e_inner[0]) and bad == (0 if cs.bad is None else 1)


def test_a_float_rhs_of_another_length_than_the_state_is_caught():
    """What the strict zips checked, checked once a step: a plant's rhs_floats that gives a
    list shorter or longer than the state raises ValueError (the first stages' inside the
    step's try: the rollout ends as a non-finite state, as it did), never truncated
    silently."""
    from pinstt_cli.sim.float_step import FloatRollout

    def stepper(rhs):
        fr = object.__new__(FloatRollout)
        fr.rhs, fr.x, fr.t = rhs, [0.0, 1.0], [0.0, 0.1]
        return fr

    good = stepper(lambda t, x, u, w: [u[0], u[1]])
    assert good._next(0, [1.0, 2.0], [0.0], [0.0], [0.0]) == pytest.approx([0.1, 1.2])
    short = stepper(lambda t, x, u, w: [u[0]])
    assert all(math.isnan(v) for v in short._next(0, [1.0, 2.0], [0.0], [0.0], [0.0]))
    long_ = stepper(lambda t, x, u, w: [u[0], u[1], 0.0])
    assert all(math.isnan(v) for v in long_._next(0, [1.0, 2.0], [0.0], [0.0], [0.0]))
    calls = []

    def late(t, x, u, w):  # right for the first three stages, one too many at the fourth
        calls.append(t)
        return [u[0], u[1]] + ([0.0] if len(calls) == 4 else [])

    with pytest.raises(ValueError, match="another length"):
        stepper(late)._next(0, [1.0, 2.0], [0.0], [0.0], [0.0])
