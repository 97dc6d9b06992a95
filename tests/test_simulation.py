"""simulate(): RK4 order, time grid, sampling, disturbances, metrics by a second route, workers."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from sim_helpers import sim_dict, sim_spec, straight_tube, wavy_tube

from pinstt_cli import geometry
from pinstt_cli.errors import InputError
from pinstt_cli.outputs.mcap_log import read_rollouts
from pinstt_cli.sim.disturbance import counter_uniform, make_disturbance
from pinstt_cli.sim.simulation import Rollouts, recorded_indices, rk4_step, simulate, time_grid
from pinstt_cli.spec import DisturbanceSpec, spec_from_dict


def _rk4_error(f, x0, exact, t_end: float, steps: int) -> float:
    h = t_end / steps
    x = np.array(x0, dtype=float)
    for j in range(steps):
        x = rk4_step(f, j * h, x, h)
    return float(np.abs(x - exact).max())


def test_rk4_is_fourth_order_on_a_linear_oscillator():
    """x'' = -w^2 x: x(t) = cos(w t), x'(t) = -w sin(w t)."""
    w = 2.0
    a = np.array([[0.0, 1.0], [-(w**2), 0.0]])

    def f(t, x):
        return a @ x

    exact = np.array([math.cos(w * 3.0), -w * math.sin(w * 3.0)])
    errs = [_rk4_error(f, [1.0, 0.0], exact, 3.0, m) for m in (20, 40, 80, 160)]
    orders = [math.log2(errs[i] / errs[i + 1]) for i in range(3)]
    assert all(3.8 < o < 4.2 for o in orders), orders


def test_rk4_is_fourth_order_with_time_varying_forcing():
    """x' = -x + sin t, x(0) = 1: x(t) = 1.5 e^-t + (sin t - cos t) / 2."""
    t_end = 3.0  # (at t = 2 the leading error term nearly cancels)
    exact = 1.5 * math.exp(-t_end) + (math.sin(t_end) - math.cos(t_end)) / 2

    def f(t, x):
        return -x + math.sin(t)

    errs = [_rk4_error(f, [1.0], exact, t_end, m) for m in (20, 40, 80)]
    orders = [math.log2(errs[i] / errs[i + 1]) for i in range(2)]
    assert all(3.8 < o < 4.2 for o in orders), orders


def test_time_grid_ends_exactly_at_the_horizon():
    t = time_grid(1.0, 0.3)
    np.testing.assert_allclose(t, [0.0, 0.3, 0.6, 0.9, 1.0])
    assert time_grid(2.0, 0.01).size == 201
    np.testing.assert_array_equal(recorded_indices(10, 4), [0, 4, 8, 10])
    np.testing.assert_array_equal(recorded_indices(10, 0), [0, 10])


@pytest.mark.parametrize("kind", ["none", "constant", "sinusoid", "uniform"])
def test_disturbances_are_bounded_and_rollout_zero_is_nominal(kind):
    spec = DisturbanceSpec(kind=kind, bound=0.3, frequency=2.0)
    ids = np.arange(6)
    d = make_disturbance(spec, 4, ids, seed=9)
    t = np.linspace(0.0, 3.0, 301)
    w = d.block(t, np.arange(t.size))
    assert w.shape == (301, 6, 4)
    assert np.abs(w).max() <= 0.3
    if kind == "constant":
        np.testing.assert_array_equal(w[:, 0], 0.3)
        assert (np.abs(w) == 0.3).all()
    if kind == "sinusoid":
        np.testing.assert_allclose(w[:, 0, 0], 0.3 * np.sin(4 * np.pi * t), atol=1e-15)
    if kind == "uniform":
        assert np.abs(w).max() > 0.25 and abs(w.mean()) < 0.02
    # the same rollout gets the same disturbance in any batch
    sub = make_disturbance(spec, 4, ids[3:5], seed=9)
    np.testing.assert_array_equal(sub.block(t, np.arange(t.size)), w[:, 3:5])


def test_counter_uniform_depends_only_on_seed_rollout_step_component():
    a = counter_uniform(1, np.arange(5), np.arange(3), 2)
    b = counter_uniform(1, np.array([4, 2]), np.array([2]), 2)
    np.testing.assert_array_equal(b[0], a[2, [4, 2]])
    assert not np.array_equal(counter_uniform(2, np.arange(5), np.arange(3), 2), a)
    assert ((a >= 0) & (a < 1)).all() and np.unique(a).size == a.size


def test_rollout_zero_starts_at_the_center_and_others_inside_the_start_ball():
    spec = sim_spec()
    ro = simulate(straight_tube(spec), rollouts=40, seed=4, record_every=0)
    y0 = ro.x[:, 0, :2]
    np.testing.assert_array_equal(y0[0], [1.0, 1.0])
    dist = np.linalg.norm(y0 - [1.0, 1.0], axis=1)
    assert (dist[1:] < 0.9 * 0.3).all() and dist[1:].max() > 0.2  # start_fraction 0.9
    half = simulate(straight_tube(spec), rollouts=40, seed=4, record_every=0, start_fraction=0.5)
    dist_half = np.linalg.norm(half.x[:, 0, :2] - [1.0, 1.0], axis=1)
    np.testing.assert_allclose(dist_half, dist * 0.5 / 0.9, rtol=1e-12)  # same directions
    assert half.start_fraction == 0.5
    again = simulate(straight_tube(spec), rollouts=40, seed=4, record_every=0)
    np.testing.assert_array_equal(again.x[:, 0], ro.x[:, 0])
    other = simulate(straight_tube(spec), rollouts=40, seed=5, record_every=0)
    assert not np.array_equal(other.x[1:, 0], ro.x[1:, 0])


def test_metrics_agree_with_a_second_route_from_the_trajectories():
    spec = sim_spec("double_integrator", disturbance={"kind": "sinusoid", "bound": 0.1})
    tube = wavy_tube(spec, amplitude=0.3)
    ro = simulate(tube, rollouts=4, seed=1)
    assert ro.t.size == ro.steps + 1  # record_every = 1
    c, r = tube.evaluate(ro.t)
    np.testing.assert_array_equal(ro.center, c)
    y = ro.output()
    e1 = np.linalg.norm(y - c[None], axis=2) / r[None]
    np.testing.assert_allclose(ro.e1, e1, rtol=1e-12)
    np.testing.assert_allclose(ro.worst_e1, e1.max(axis=1), rtol=1e-12)
    obs = geometry.Obstacles.from_task(spec.task)
    for k in range(ro.count):
        sd = obs.signed_distance(y[k], ro.t).min(axis=1)
        np.testing.assert_allclose(ro.clearance[k], sd, rtol=1e-12, atol=1e-14)
        assert ro.min_clearance[k] == pytest.approx(sd.min(), rel=1e-12)
    h = np.diff(ro.t)
    effort = ((ro.u[:, :-1] ** 2).sum(axis=2) * h).sum(axis=1)  # u held over each step
    np.testing.assert_allclose(ro.effort, effort, rtol=1e-12)
    np.testing.assert_allclose(ro.u_max, np.abs(ro.u[:, :-1]).max(axis=(1, 2)))
    d_target = np.linalg.norm(y[:, -1] - [3.0, 2.0], axis=1)
    np.testing.assert_allclose(ro.target_distance, d_target, rtol=1e-12)
    assert (ro.satisfied == (ro.in_tube & ro.collision_free & ro.in_target)).all()
    assert (ro.controller_time > 0).all()


def test_collision_and_missed_target_are_reported():
    data = sim_dict()
    data["task"]["obstacles"] = [
        {"name": "wall", "box": {"lower": [1.8, 0.5], "upper": [2.2, 2.5]}}
    ]
    spec = spec_from_dict(data)
    ro = simulate(straight_tube(spec), rollouts=2)  # the straight tube runs through the wall
    assert not ro.collision_free.any() and not ro.satisfied.any()
    assert ro.reason[0].startswith("hit obstacle 'wall' at t=")
    assert (ro.min_clearance < 0).all() and (ro.violation_time < 2.0).all()
    assert ro.in_tube.all()  # it followed the tube: the tube is what is wrong


def test_stopped_rollouts_freeze_and_others_continue():
    spec = sim_spec("single_integrator", disturbance={"kind": "uniform", "bound": 3.0}, gains=[0.5])
    ro = simulate(straight_tube(spec), rollouts=6, seed=3)
    stopped = ro.last < ro.t.size - 1
    assert stopped.any()
    for k in np.flatnonzero(stopped):
        assert (ro.x[k, ro.last[k] :] == ro.x[k, ro.last[k]]).all()
        assert ro.violation_time[k] == pytest.approx(ro.t[ro.last[k]])
        assert not ro.satisfied[k]


@pytest.fixture(scope="module")
def spawned_pool():
    """One pool of two spawned worker processes for this file's cases (each spawned worker
    imports pinstt again: 0.55 s of CPU): ``run_parallel`` is given it in place of the pool
    it would start (:func:`_shared_pool`), and uses it as its own."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    from pinstt_cli.sim import simulation as S

    ctx = mp.get_context("spawn")
    with ProcessPoolExecutor(2, mp_context=ctx, initializer=S._init_worker,
                             initargs=(ctx.Queue(),)) as pool:  # fmt: skip
        yield pool


def _shared_pool(monkeypatch, pool) -> list[int]:  # noqa: ANN001
    """concurrent.futures.ProcessPoolExecutor as run_parallel calls it: the arguments it asks
    for checked (a spawn context, one process a batch, its initializer), the shared pool
    returned, not shut down when run_parallel's ``with`` ends. The calls counted."""
    import concurrent.futures as cf
    import contextlib

    from pinstt_cli.sim import simulation as S

    calls: list[int] = []

    def make(n, mp_context, initializer, initargs):  # noqa: ANN001, ANN202
        assert mp_context.get_start_method() == "spawn" and initializer is S._init_worker
        assert n == pool._max_workers
        calls.append(n)
        return contextlib.nullcontext(pool)

    monkeypatch.setattr(cf, "ProcessPoolExecutor", make)
    return calls


# the unicycle too: its look-ahead law and parameters go through the spawned workers
# (tests/test_unicycle.py runs the example's 200 rollouts in one process). Both cases' batches
# go to the same two spawned processes (spawned_pool): the first case's are each a fresh
# interpreter's first job, and each case's rollouts are pickled to, stepped in and returned
# from another process, split in two batches and put back in order, as with a pool of its own.
@pytest.mark.parametrize("plant, rollouts", [("double_integrator", 5), ("unicycle", 4)])
def test_workers_give_the_same_results_as_one_process(plant, rollouts, spawned_pool, monkeypatch):
    spec = sim_spec(plant, disturbance={"kind": "uniform", "bound": 0.2})
    tube = straight_tube(spec)
    one = simulate(tube, rollouts=rollouts, seed=11, record_every=5)
    calls = _shared_pool(monkeypatch, spawned_pool)
    two = simulate(tube, rollouts=rollouts, seed=11, record_every=5, workers=2)
    assert calls == [2] and two.metadata["workers"] == 2
    a, b = one.to_dict(), two.to_dict()
    for d in (a, b):
        d.pop("controller_time")  # wall-clock timing
        d.pop("metadata")
    assert a == b


def test_rollouts_round_trip_through_json():
    spec = sim_spec()
    ro = simulate(straight_tube(spec), rollouts=3, record_every=20)
    data = json.loads(json.dumps(ro.to_dict()))
    back = Rollouts.from_dict(data)
    for name in ("x", "u", "e1", "clearance", "satisfied", "violation_time", "min_clearance"):
        np.testing.assert_array_equal(getattr(back, name), getattr(ro, name))
    assert back.reason == ro.reason and back.plant == ro.plant
    assert json.loads(json.dumps(ro.summary()))["rollouts"] == 3
    slim = Rollouts.from_dict(json.loads(json.dumps(ro.to_dict(trajectories=False))))
    np.testing.assert_array_equal(slim.worst_e1, ro.worst_e1)
    with pytest.raises(ValueError, match="schema_version"):
        Rollouts.from_dict({**data, "schema_version": 99})


def test_progress_counts_rollout_steps():
    spec = sim_spec()
    seen: list[tuple[int, int]] = []
    simulate(straight_tube(spec), rollouts=3, progress=lambda d, t: seen.append((d, t)))
    assert seen[-1] == (600, 600) and all(d <= t for d, t in seen)


@pytest.mark.parametrize("kind", ["uniform", "sinusoid"])
def test_the_step_loop_is_rk4_with_the_input_held(kind):
    """x_{j+1} = rk4_step of the plant with u_j held and the logged disturbance law."""
    from pinstt_cli.plants import make_plant

    spec = sim_spec("nonlinear_pure_feedback", disturbance={"kind": kind, "bound": 0.2})
    ro = simulate(wavy_tube(spec, amplitude=0.3), rollouts=2, seed=3)
    plant = make_plant(spec)
    dist = make_disturbance(spec.system.disturbance, plant.state_dim, ro.rollout_ids, 3)
    for j in (0, 57, 199):
        t, h = ro.t[j], ro.t[j + 1] - ro.t[j]

        def f(tt, xx, j=j, t=t):
            w = dist.block(np.array([tt if kind == "sinusoid" else t]), np.array([j]))[0]
            return plant.rhs(tt, xx, ro.u[:, j], w)

        np.testing.assert_allclose(rk4_step(f, t, ro.x[:, j], h), ro.x[:, j + 1], rtol=1e-13)


def test_bad_settings_are_input_errors():
    spec = sim_spec()
    tube = straight_tube(spec)
    with pytest.raises(InputError, match="rollouts"):
        simulate(tube, rollouts=0)
    with pytest.raises(InputError, match="dt"):
        simulate(tube, dt=-1.0)
    with pytest.raises(InputError, match="workers"):
        simulate(tube, workers=0)
    other = sim_dict()
    other["task"]["horizon"] = 3.0
    with pytest.raises(InputError, match="task differs"):
        simulate(tube, spec_from_dict(other))


# ----------------------------------------------------------------------------------------
# pinstt simulate (CLI)
def _saved_tube(tmp_path, spec=None):
    from pinstt_cli.learn.checkpoint import save_tube

    spec = spec if spec is not None else sim_spec()
    path = tmp_path / "tube.pt"
    save_tube(straight_tube(spec), path)
    return path


def _cli(*args):
    from typer.testing import CliRunner

    from pinstt_cli.cli import app

    return CliRunner().invoke(app, ["simulate", *map(str, args)])


def test_cli_writes_the_log_and_exits_0_when_all_rollouts_satisfy(tmp_path):
    tube = _saved_tube(tmp_path)
    res = _cli(tube, "--rollouts", 3, "--seed", 1)
    assert res.exit_code == 0, res.output
    assert "3/3 rollouts" in res.output and "not certified (certificate absent)" in res.output
    log = read_rollouts(tmp_path / "rollout.mcap")
    assert log.metadata["rollouts"] == "3" and log.metadata["certificate_status"] == "absent"
    assert log.t.size == 3 * 101  # 201 steps of 0.01 s, logged at 50 Hz (--log-rate)


def test_cli_reads_the_certificate_next_to_the_tube(tmp_path):
    from pinstt_cli.learn.checkpoint import load_tube
    from pinstt_cli.proof.certificate import save_certificate
    from pinstt_cli.proof.verification import verify

    tube = _saved_tube(tmp_path)
    cert = verify(load_tube(tube), time_budget=10)
    assert cert.status == "certified"
    save_certificate(cert, tmp_path / "certificate.json")
    res = _cli(tube, "-o", tmp_path / "out" / "r.mcap", "--dt", 0.02)
    assert res.exit_code == 0, res.output
    assert "not certified" not in res.output
    log = read_rollouts(tmp_path / "out" / "r.mcap")
    assert log.metadata["certified"] == "true" and "warning" not in log.metadata
    (tmp_path / "copy").mkdir()
    other = _saved_tube(tmp_path / "copy")  # no certificate.json beside this one
    res = _cli(other, "--certificate", tmp_path / "certificate.json", "--dt", 0.02)
    assert res.exit_code == 0  # the same weights and spec: the same tube, still certified
    assert _cli(tube, "--certificate", tmp_path / "nope.json").exit_code == 2


def test_cli_exits_1_when_a_rollout_fails(tmp_path):
    tube = _saved_tube(tmp_path)
    data = sim_dict(disturbance={"kind": "constant", "bound": 10.0}, gains=[0.1])
    import yaml

    spec_file = tmp_path / "weak.yaml"
    spec_file.write_text(yaml.safe_dump(data))
    res = _cli(tube, "--spec", spec_file, "--rollouts", 2)
    assert res.exit_code == 1, res.output
    assert "rollout 0 violated: left the tube at t=" in res.output
    assert (tmp_path / "rollout.mcap").exists()


def test_cli_bad_input_exits_2_without_traceback(tmp_path):
    import yaml

    res = _cli(tmp_path / "missing.pt")
    assert res.exit_code == 2 and "Traceback" not in res.output
    tube = _saved_tube(tmp_path)
    data = sim_dict()
    data["task"]["horizon"] = 5.0
    spec_file = tmp_path / "other.yaml"
    spec_file.write_text(yaml.safe_dump(data))
    res = _cli(tube, "--spec", spec_file)
    assert res.exit_code == 2 and "task differs" in res.output
    (tmp_path / "dir.mcap").mkdir()
    res = _cli(tube, "-o", tmp_path / "dir.mcap")
    assert res.exit_code == 2 and "directory" in res.output
    assert _cli(tube, "--rollouts", 0).exit_code == 2


@pytest.mark.parametrize("kind", ["box", "ball"])
def test_workspace_margin_equals_geometry(kind):
    from pinstt_cli.sim.metric_accumulator import workspace_margin
    from pinstt_cli.spec import WorkspaceSpec

    if kind == "box":
        ws = WorkspaceSpec.model_validate({"box": {"lower": [0, -1, 2], "upper": [4, 1, 3]}})
    else:
        ws = WorkspaceSpec.model_validate({"ball": {"center": [1, 0, -2], "radius": 3.0}})
    y = np.random.default_rng(1).uniform(-3, 5, size=(7, 11, 3))
    ref = geometry.workspace_margins(y.reshape(-1, 3), np.zeros(77), ws).min(axis=1)
    np.testing.assert_allclose(workspace_margin(y, ws).reshape(-1), ref, rtol=1e-14, atol=1e-14)
