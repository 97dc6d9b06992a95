"""verify(): soundness against dense brute force, counterexamples, pruning, the Lipschitz route."""

from __future__ import annotations

import math
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from verify_helpers import make_spec, random_tube, straight_tube

from pinstt_cli.errors import ArtifactError, SpecError
from pinstt_cli.geometry import Obstacles, workspace_margins
from pinstt_cli.proof.enclosures import TubeParams, tube_bounds
from pinstt_cli.proof.verification import (
    _anchors,
    _margin_lower,
    _point_bounds,
    _Problem,
    _single_threaded_blas,
    covering_radius,
    derivative_bounds,
    verify,
)
from pinstt_cli.tube import Tube

DENSE = 100_001
SPECS = Path(__file__).resolve().parents[1] / "specs"


def dense_margins_at(tube: Tube, t: np.ndarray) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Brute force, independent of the verifier: every margin at the times t."""
    task = tube.spec.task
    # one forward pass gives c, r and their forward-mode derivatives: the numbers of
    # tube.evaluate and tube.derivative, bit for bit (both return parts of Tube._all), at
    # half the cost of calling each on 100 001 times
    with _single_threaded_blas():  # OpenBLAS threads on a busy 2-core machine: 50x slower
        c, r, dc, dr = tube._all(t)
    out: dict[str, np.ndarray] = {}
    ws = workspace_margins(c, r, task.workspace)
    if task.workspace.box is not None:
        n = task.dim
        for i in range(n):
            out[f"workspace.lower[{i}]"] = ws[:, i]
            out[f"workspace.upper[{i}]"] = ws[:, n + i]
    else:
        out["workspace"] = ws[:, 0]
    out["radius"] = r - task.min_radius
    obs = Obstacles.from_task(task)
    if obs.count:
        sd = obs.signed_distance(c, t) - r[:, None]
        for j, name in enumerate(obs.names):
            out[f"obstacle:{name}"] = sd[:, j]
    # (dc, dr: the forward-mode derivative from above, not the interval code)
    lip = tube.spec.tube.lipschitz
    out["speed:center"] = lip.center - np.linalg.norm(dc, axis=1)
    out["speed:radius"] = lip.radius - np.abs(dr)
    return t, out


def proved_bound(cert, name: str) -> float:
    """The certificate's proved lower bound of a margin (a speed limit's as L - max speed).

    A violated speed limit's ``max_speed`` is the speed at its counterexample (docs/verify.md),
    a witness and not a bound: it has none (-inf); :func:`check_case` checks the witness."""
    if name.startswith("speed:"):
        v = cert.speed_limit(name.split(":", 1)[1])
        return -math.inf if v.status == "violated" else v.limit - v.max_speed
    return cert.constraint(name).min_margin


def dense_margins(tube: Tube, count: int = DENSE) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    return dense_margins_at(tube, np.linspace(0.0, tube.spec.task.horizon, count))


def margin_at(tube: Tube, name: str, time: float) -> float:
    return float(dense_margins_at(tube, np.array([time]))[1][name][0])


# ----------------------------------------------------------------------------------------
# Hand-built tubes
def grazing_case() -> Tube:
    """A straight tube along the x axis; a ball oscillates across it with period 0.2 s.

    At the collocation points t = k 0.1 s the ball sits at its mean position (1 m off the
    path, clear by 0.7 m); at t = 4.95 s it is 0.25 m from the center line while the tube's
    center passes x = 4.95: it overlaps the tube (radius 0.2) by about 0.045 m.
    """
    ob = {
        "name": "fast",
        "ball": {"center": [5.0, 1.0], "radius": 0.1},
        "motion": {"oscillate": {"axis": 1, "amplitude": 0.75, "period": 0.2}},
    }
    spec = make_spec(obstacles=[ob], collocation=101)
    times = np.linspace(0.0, 10.0, 101)
    return straight_tube(spec, {"training": {"collocation_times": times.tolist()}})


def test_grazing_fast_obstacle_between_collocation_points_is_violated() -> None:
    tube = grazing_case()
    times = np.linspace(0.0, 10.0, 101)
    _, at_points = dense_margins_at(tube, times)
    assert min(v.min() for v in at_points.values()) > 0.09  # every collocation point is clear
    cert = verify(tube)
    assert cert.status == "violated"
    cex = cert.counterexample
    assert cex is not None and cex.constraint == "obstacle:fast" and cex.obstacle == "fast"
    assert abs(cex.time - 4.95) < 0.03  # the true violation: t in about [4.92, 4.98]
    assert cex.margin < -0.03 and margin_at(tube, "obstacle:fast", cex.time) == pytest.approx(
        cex.margin
    )
    result = cert.constraint("obstacle:fast")
    assert result.status == "violated" and result.min_margin <= cex.margin
    assert result.sampled_margin > 0.09
    # route 2 fails honestly, and only thanks to the obstacle's speed v_U = 0.75 * 2 pi / 0.2
    lip = cert.lipschitz
    assert lip.collocation_source == "metadata" and lip.collocation_points == 101
    assert lip.epsilon == pytest.approx(0.05)
    assert lip.obstacle_speed_bounds["fast"] == pytest.approx(0.75 * 2 * math.pi / 0.2)
    assert not lip.condition_holds
    check = next(c for c in lip.checks if c.name == "obstacle:fast")
    assert not check.holds
    # the paper's form (L_c + L_r, no obstacle motion) would have "proved" this tube
    assert check.sampled_margin - (lip.center_bound + lip.radius_bound) * lip.epsilon > 0


def test_straight_tube_clear_of_everything_is_certified_with_tight_margins() -> None:
    obs = [
        {"name": "ball", "ball": {"center": [5.0, 1.2], "radius": 0.3}},
        {"name": "box", "box": {"lower": [2.0, -2.5], "upper": [3.0, -1.0]}},
        {
            "name": "slow",
            "ball": {"center": [8.0, 2.0], "radius": 0.2},
            "motion": {"oscillate": {"axis": 1, "amplitude": 0.5, "period": 7.0}},
        },
    ]
    tube = straight_tube(make_spec(obstacles=obs))
    cert = verify(tube)
    assert cert.status == "certified" and cert.counterexample is None
    assert cert.unproved_pieces == [] and cert.pieces_proved >= 1
    exact = {
        "workspace.lower[0]": 0.8,
        "workspace.lower[1]": 2.8,
        "workspace.upper[0]": 0.8,
        "workspace.upper[1]": 2.8,
        "radius": 0.1,
        "obstacle:ball": 1.2 - 0.3 - 0.2,
        "obstacle:box": 1.0 - 0.2,
        "obstacle:slow": 1.5 - 0.2 - 0.2,
        "start": 0.0,
        "target": 0.0,
    }
    for name, value in exact.items():
        res = cert.constraint(name)
        assert res.status == "proved"
        assert value - 1e-6 <= res.min_margin <= value + 1e-12, name
    assert cert.constraint("start").min_margin == 0.0  # Γ(0) = S exactly, proved exactly
    assert cert.lipschitz.condition_holds
    assert cert.lipschitz.center_bound == pytest.approx(1.0)  # 10 m in 10 s


def test_ball_workspace_and_box_obstacle() -> None:
    obs = [{"name": "shelf", "box": {"lower": [4.0, 0.5], "upper": [6.0, 1.0]}}]
    spec = make_spec(box=None, ball_ws=([5.0, 0.0], 5.5), obstacles=obs)
    cert = verify(straight_tube(spec))
    assert cert.status == "certified"
    assert cert.constraint("workspace").min_margin == pytest.approx(0.3, abs=1e-6)
    assert cert.constraint("obstacle:shelf").min_margin == pytest.approx(0.3, abs=1e-6)
    # push the shelf into the path: a proved violation
    obs = [{"name": "shelf", "box": {"lower": [4.0, 0.1], "upper": [6.0, 1.0]}}]
    cert = verify(straight_tube(make_spec(box=None, ball_ws=([5.0, 0.0], 5.5), obstacles=obs)))
    assert cert.status == "violated" and cert.counterexample.obstacle == "shelf"
    assert 3.8 <= cert.counterexample.time <= 6.2


@pytest.mark.parametrize("delta", [0.01, -0.01])
def test_three_dimensions_near_tangent_ball(delta: float) -> None:
    ob = {"name": "ball", "ball": {"center": [5.0, 0.6 + delta, 0.0], "radius": 0.4}}
    spec = make_spec(
        box=([-1.0, -3.0, -3.0], [11.0, 3.0, 3.0]),
        start=([0.0, 0.0, 0.0], 0.2),
        target=([10.0, 0.0, 0.0], 0.2),
        obstacles=[ob],
    )
    cert = verify(straight_tube(spec))
    assert cert.status == ("certified" if delta > 0 else "violated")
    if delta < 0:
        assert abs(cert.counterexample.time - 5.0) < 0.5
    else:
        assert 0.0 < cert.constraint("obstacle:ball").min_margin <= delta


def test_margin_exactly_zero_at_the_start_is_proved() -> None:
    """1-D, r grows from r_S = r_d: the radius margin is 0 at t = 0 and positive after; the
    first piece's mean-value form, anchored at s = 0 where the ansatz is exact, proves it."""
    spec = make_spec(box=([-1.0], [11.0]), start=([0.0], 0.2), target=([10.0], 0.3), min_radius=0.2)
    cert = verify(straight_tube(spec))
    assert cert.status == "certified"
    assert cert.constraint("radius").min_margin == 0.0


def test_penalty_boundary_missing_start_and_target_is_violated_there() -> None:
    rng = np.random.default_rng(5)
    spec = make_spec(boundary="penalty", hidden=(6,))
    tube = random_tube(spec, rng, out_scale=0.3)
    cert = verify(tube, max_depth=8)
    assert cert.status == "violated"
    cex = cert.counterexample
    assert (cex.constraint, cex.time) in (("start", 0.0), ("target", 10.0))
    c, r = tube.evaluate(np.array([0.0, 10.0]))
    true = 0.2 - np.linalg.norm(c - np.array([[0.0, 0.0], [10.0, 0.0]]), axis=1) - r
    for k, name in enumerate(("start", "target")):
        res = cert.constraint(name)
        assert res.min_margin <= true[k] and res.status == ("violated" if true[k] < 0 else "proved")
    assert cex.margin == pytest.approx(true.min())


def test_zero_margin_everywhere_is_never_reported_violated() -> None:
    """r(t) = r_d exactly (in real arithmetic): float noise must not fake a counterexample."""
    spec = make_spec(min_radius=0.2)
    cert = verify(straight_tube(spec), max_depth=9)
    assert cert.status == "inconclusive" and cert.reason == "max_depth"
    assert cert.counterexample is None and cert.constraint("radius").status == "unproved"
    pieces = cert.unproved_pieces
    assert pieces and all(0.0 <= a < b <= 10.0 for a, b in pieces)
    assert cert.max_depth_reached == 9


def test_budgets_stop_with_inconclusive_and_list_the_pieces() -> None:
    spec = make_spec(min_radius=0.2)
    cert = verify(straight_tube(spec), time_budget=1e-6)
    assert cert.status == "inconclusive" and cert.reason == "time_budget"
    assert cert.unproved_pieces
    for bad in ({"max_depth": -1}, {"time_budget": 0.0}, {"max_depth": 1.5}):
        with pytest.raises(ValueError):
            verify(straight_tube(spec), **bad)


def test_non_finite_weights_are_refused() -> None:
    tube = straight_tube(make_spec())
    w = [x.copy() for x in tube.weights]
    w[0][0, 0] = np.nan
    with pytest.raises(ArtifactError):
        verify(Tube(tube.spec, tuple(w), tube.biases, tube.activation))


# ----------------------------------------------------------------------------------------
# Random near-tangent cases: no false certificate, no false violation
ACTS = ("tanh", "softplus", "sin")


def near_tangent_case(seed: int) -> Tube | None:
    """A random tube, and a constraint (radius, obstacle or workspace face) tuned so that its
    dense-sampled minimum margin is +-delta with delta in [1e-4, 3e-2]: a mix of certifiable,
    violated and hard cases. None when the spec it leads to is invalid."""
    rng = np.random.default_rng(seed)
    act = ACTS[seed % 3]
    hidden = ((8, 8), (6,), (5, 4))[(seed // 3) % 3]
    horizon = 5.0
    kw = dict(horizon=horizon, hidden=hidden, activation=act, start=([0.0, 0.0], 0.3))
    kw.update(target=([6.0, 1.0], 0.3), box=([-4.0, -5.0], [10.0, 6.0]), min_radius=0.05)
    base = random_tube(
        make_spec(**kw), rng, scale=rng.uniform(0.5, 2.0), out_scale=rng.uniform(0.2, 1.2)
    )
    t = np.linspace(0.0, horizon, 20_001)
    c, r = base.evaluate(t)
    delta = float(rng.choice([-1.0, 1.0]) * 10.0 ** rng.uniform(-4, -1.5))
    what = ("radius", "obstacle", "obstacle", "workspace")[int(rng.integers(4))]
    obstacles = []
    if what == "radius":
        kw["min_radius"] = float(r.min() - delta)
    elif what == "workspace" and seed % 2:
        upper = float((c[:, 1] + r).max() + delta)
        kw["box"] = ([-4.0, -5.0], [10.0, upper])
    elif what == "workspace":
        center = np.array([3.0, 0.5])
        big = float((np.linalg.norm(c - center, axis=1) + r).max() + delta)
        kw["box"], kw["ball_ws"] = None, (center.tolist(), big)
    else:
        ts = rng.uniform(0.2, 0.8) * horizon
        k = int(np.searchsorted(t, ts))
        u = rng.normal(size=2)
        u /= np.linalg.norm(u)
        center = c[k] + u * (r[k] + 0.7)
        ob = {"name": "o", "ball": {"center": center.tolist(), "radius": 0.4}}
        kind = int(rng.integers(3))
        if kind == 1:
            ob["motion"] = {
                "oscillate": {
                    "axis": int(rng.integers(2)),
                    "amplitude": float(rng.uniform(0.2, 0.8)),
                    "period": float(rng.uniform(0.3, 3.0)),
                    "phase": float(rng.uniform(0, 6)),
                }
            }
        elif kind == 2:
            ob["motion"] = {"linear": {"velocity": (rng.normal(size=2) * 0.1).tolist()}}
        try:
            probe = Obstacles.from_task(make_spec(**kw, obstacles=[ob]).task)
        except SpecError:
            return None
        clear = (probe.signed_distance(c, t)[:, 0] - r).min()
        ob["ball"]["radius"] = float(0.4 + clear - delta)
        if ob["ball"]["radius"] <= 0.01:
            return None
        obstacles = [ob]
    try:
        spec = make_spec(**kw, obstacles=obstacles)
    except SpecError:
        return None
    return Tube(spec, base.weights, base.biases, act, {})


def check_case(tube: Tube, cert) -> None:
    """The soundness contract between a certificate and brute force."""
    _, dense = dense_margins(tube)
    dense_min = {k: float(v.min()) for k, v in dense.items()}
    for name, value in dense_min.items():
        assert value >= proved_bound(cert, name) - 1e-12, (name, value)
    for v in cert.speed_limits:  # a violated limit's speed is the tube's, at worst_time
        if v.status == "violated":
            at = margin_at(tube, f"speed:{v.name}", v.worst_time)
            assert at < 0 and at == pytest.approx(v.limit - v.max_speed, rel=1e-9, abs=1e-12)
    if cert.status == "certified":
        assert min(dense_min.values()) >= 0.0
    if min(dense_min.values()) < 0.0:
        assert cert.status != "certified"
    if cert.status == "violated":
        cex = cert.counterexample
        assert cex is not None and cex.margin < 0
        if cex.constraint not in ("start", "target"):
            assert margin_at(tube, cex.constraint, cex.time) < 0


def test_no_false_certificate_on_random_near_tangent_tubes() -> None:
    statuses: Counter[str] = Counter()
    seed, done = 0, 0
    while done < 24:
        tube = near_tangent_case(seed)
        seed += 1
        if tube is None:
            continue
        done += 1
        cert = verify(tube, max_depth=20, time_budget=3.0)
        check_case(tube, cert)
        statuses[cert.status] += 1
    assert statuses["certified"] >= 4 and statuses["violated"] >= 4, statuses


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(1000, 100_000))
def test_no_false_certificate_hypothesis(seed: int) -> None:
    tube = near_tangent_case(seed)
    if tube is not None:
        check_case(tube, verify(tube, max_depth=16, time_budget=2.0))


def test_pruning_never_changes_the_status() -> None:
    seen = 0
    for seed in range(40, 60):
        tube = near_tangent_case(seed)
        if tube is None:
            continue
        a = verify(tube, max_depth=16, time_budget=None, prune=True)
        b = verify(tube, max_depth=16, time_budget=None, prune=False)
        assert a.status == b.status, seed
        assert a.counterexample == b.counterexample
        assert a.unproved_pieces == b.unproved_pieces
        for ra, rb in zip(a.constraints, b.constraints, strict=True):
            assert ra.status == rb.status
            assert ra.min_margin <= rb.min_margin + 1e-15  # no pruning: never looser
        seen += 1
    assert seen >= 8


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 100_000), depth=st.integers(0, 14))
def test_piece_bounds_bracket_dense_samples(seed: int, depth: int) -> None:
    """Every per-piece lower bound (each of its forms can be the one that counts) is below the
    margins sampled inside that piece; the point bounds bracket the margins at points."""
    tube = near_tangent_case(seed)
    if tube is None:
        return
    prob = _Problem.from_tube(tube)
    rng = np.random.default_rng(seed)
    k = 1 << depth
    idx = rng.choice(k, size=min(k, 16), replace=False)
    lo, hi = idx / k, (idx + 1) / k
    tb = tube_bounds(prob.params, lo, hi, _anchors(lo, hi))
    lb = _margin_lower(prob, tb, None)
    t_c = tube.spec.task.horizon
    for p in range(len(lo)):
        t = np.linspace(lo[p] * t_c, hi[p] * t_c, 400)
        _, m = dense_margins_at(tube, t)
        for j, name in enumerate(prob.names):
            assert lb[p, j] <= m[name].min() + 1e-12, (name, p)
    t = np.concatenate([[0.0, t_c], rng.uniform(0, t_c, size=64)])
    lo_pt, hi_pt = _point_bounds(prob, t)
    _, m = dense_margins_at(tube, t)
    for j, name in enumerate(prob.names):
        assert np.all(lo_pt[:, j] <= m[name] + 1e-12) and np.all(m[name] <= hi_pt[:, j] + 1e-12)
        assert np.all(hi_pt[:, j] - lo_pt[:, j] <= 1e-9)  # a point: nearly exact


# ----------------------------------------------------------------------------------------
# Route 2 ingredients
@pytest.mark.parametrize("act", ACTS)
def test_derivative_bounds_dominate_the_sampled_derivative(act: str) -> None:
    rng = np.random.default_rng(11)
    for _ in range(3):
        spec = make_spec(activation=act, hidden=(8, 8))
        tube = random_tube(spec, rng, scale=rng.uniform(0.5, 2.0))
        lc, lr = derivative_bounds(TubeParams.from_tube(tube))
        t = np.linspace(0.0, spec.task.horizon, DENSE)
        with _single_threaded_blas():
            dc, dr = tube.derivative(t)
        speed, rate = np.linalg.norm(dc, axis=1).max(), np.abs(dr).max()
        assert speed <= lc and rate <= lr
        assert lc <= 1.5 * speed + 1e-9 and lr <= 1.5 * rate + 1e-9  # and not absurdly loose


def test_covering_radius() -> None:
    assert covering_radius(np.linspace(0, 10, 11), 10.0) == pytest.approx(0.5)
    assert covering_radius(np.array([1.0, 2.0]), 4.0) == pytest.approx(2.0)
    assert covering_radius(np.array([0.0, 1.0, 4.0]), 4.0) >= 1.5


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(p.stem for p in SPECS.glob("*.yaml")))
def test_every_example_spec_trains_to_a_certified_tube(name: str, trained) -> None:
    cert = trained(name).certificate  # train(spec), then verify(tube): a fleet's too (conftest)
    assert cert.status == "certified", (cert.counterexample, cert.reason)
    for c in getattr(cert, "agent_certificates", None) or (cert,):  # the benchmark times it
        assert c.reason is None and c.pieces_evaluated < 1 << 16


# ----------------------------------------------------------------------------------------
# CLI
def test_cli_verify_writes_certificates_and_exits_by_status(tmp_path) -> None:
    from typer.testing import CliRunner

    from pinstt_cli.cli import app
    from pinstt_cli.cli import verify as cli_verify
    from pinstt_cli.learn.checkpoint import save_tube
    from pinstt_cli.proof.certificate import load_certificate
    from pinstt_cli.proof.verification import DEFAULT_MAX_DEPTH, DEFAULT_TIME_BUDGET
    from pinstt_cli.spec import spec_sha256, spec_to_yaml

    assert (cli_verify.DEFAULT_MAX_DEPTH, cli_verify.DEFAULT_TIME_BUDGET) == (
        DEFAULT_MAX_DEPTH,
        DEFAULT_TIME_BUDGET,
    )
    runner = CliRunner()
    ok = straight_tube(make_spec())
    good = save_tube(ok, tmp_path / "ok" / "tube.pt")
    res = runner.invoke(app, ["verify", str(good)])
    assert res.exit_code == 0, res.output
    assert "certified" in res.output and "workspace.lower[0]" in res.output
    cert = load_certificate(tmp_path / "ok" / "certificate.json")  # default: next to TUBE
    assert cert.status == "certified" and cert.tube_sha256 == ok.sha256  # content, not file
    assert cert.spec_sha256 == spec_sha256(ok.spec)
    said = " ".join(res.output.split())  # which spec was proved, and from where
    name = ok.spec.name or "(unnamed)"
    assert f"spec proved: {name} (sha256 {cert.spec_sha256[:12]}, embedded in the checkpoint)" in (
        said
    )

    # the same spec as a file is accepted; a different one is refused with exit 2
    same = tmp_path / "same.yaml"
    same.write_text(spec_to_yaml(ok.spec))
    out = tmp_path / "c.json"
    res = runner.invoke(app, ["verify", str(good), "--spec", str(same), "-o", str(out)])
    assert res.exit_code == 0 and load_certificate(out).certified
    said = " ".join(res.output.split())
    assert f"(sha256 {cert.spec_sha256[:12]}, the file {same}, the same as embedded" in said
    other = tmp_path / "other.yaml"
    other.write_text(spec_to_yaml(make_spec(min_radius=0.15)))
    res = runner.invoke(app, ["verify", str(good), "--spec", str(other), "-o", str(out)])
    assert res.exit_code == 2 and "differs from the one embedded" in res.output
    assert "Traceback" not in res.output

    bad = save_tube(grazing_case(), tmp_path / "bad.pt")
    res = runner.invoke(app, ["verify", str(bad), "-o", str(tmp_path / "bad.json")])
    assert res.exit_code == 1 and "counterexample" in res.output
    assert load_certificate(tmp_path / "bad.json").status == "violated"

    hard = save_tube(straight_tube(make_spec(min_radius=0.2)), tmp_path / "hard.pt")
    res = runner.invoke(app, ["verify", str(hard), "--max-depth", "7", "-o", str(out)])
    assert res.exit_code == 1 and load_certificate(out).status == "inconclusive"

    broken = tmp_path / "broken.pt"
    broken.write_bytes(good.read_bytes()[:100])
    for args in (
        [str(broken)],
        [str(tmp_path / "nowhere" / "missing.pt")],
        [str(good), "-o", str(tmp_path)],
        [str(good), "--max-depth", "-1"],
    ):
        res = runner.invoke(app, ["verify", *args])
        assert res.exit_code == 2, (args, res.output)
        assert "Traceback" not in res.output
    assert not (tmp_path / "nowhere").exists()
