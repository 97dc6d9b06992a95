"""train(): convergence, determinism, budget, refinement loop, collocation rule; the CLI."""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
import torch
from train_helpers import tiny_dict, tiny_spec, write_tiny
from typer.testing import CliRunner

from pinstt_cli.cli import app
from pinstt_cli.errors import InputError
from pinstt_cli.geometry import Obstacles, workspace_margins
from pinstt_cli.learn import losses, training
from pinstt_cli.learn.checkpoint import load_tube
from pinstt_cli.learn.training import (
    TrainResult,
    auto_collocation_points,
    collocation_times,
)
from pinstt_cli.learn.training import train as _train
from pinstt_cli.spec import load_spec, spec_from_dict


def train(*args, **kwargs):
    """train() from the straight line: these tests are about the optimizer, the budget, the
    refinement loop and escalation; planning (routes, proofs) is tests/test_planning.py's."""
    return _train(*args, route=False, **kwargs)


HAS_VERIFIER = importlib.util.find_spec("pinstt_cli.proof.verification") is not None


def _margins_at(tube, t):
    """Every constraint margin of a tube at times t, computed with pinstt_cli.geometry."""
    spec = tube.spec
    c, r = tube.evaluate(t)
    obs = Obstacles.from_task(spec.task)
    ws = workspace_margins(c, r, spec.task.workspace)
    return np.concatenate(
        [ws, (r - spec.task.min_radius)[:, None], obs.signed_distance(c, t) - r[:, None]], axis=1
    )


# ----------------------------------------------------------------------------------------
def test_tiny_spec_trains_to_zero_loss():
    spec = tiny_spec()
    res = train(spec, verifier=None)
    assert res.converged
    assert res.final_loss == 0.0
    assert res.final_terms == dict.fromkeys(losses.TERMS, 0.0)
    assert res.violated_points == dict.fromkeys(losses.TERMS, 0)
    assert 0 < res.epochs < spec.tube.epochs
    assert res.refinement_rounds == 0 and res.verified is None
    # every constraint holds with the margin at every collocation point (an independent check)
    t = np.asarray(res.collocation_times)
    assert len(t) == 33 and t[0] == 0.0 and t[-1] == 2.0
    assert np.all(_margins_at(res.tube, t) >= spec.tube.margin - 1e-12)
    # the straight start needed training: the initial loss was positive
    assert res.history["loss"][0] > 0 and res.history["loss"][-1] == 0.0
    assert res.history["epoch"][-1] == res.epochs
    # the tube meets the boundary conditions exactly
    c, r = res.tube.evaluate(np.array([0.0, 2.0]))
    assert c.tolist() == [[0.5, 0.5], [3.5, 3.5]] and r.tolist() == [0.3, 0.3]
    assert res.tube.metadata["training"]["converged"] is True
    assert TrainResult.from_dict(res.to_dict(), res.tube) == res


def test_start_and_target_touching_the_workspace_converge():
    """S and T touch the workspace's walls (valid: the balls lie inside it). The exact ansatz
    pins Γ(0) = S and Γ(t_c) = T, so no weight gives them the margin: there the constraints
    must hold, the margin is demanded at the other points (a held-out task with its start
    against a wall spent whole budgets, 16 attempts, before, on a tube verify certifies)."""
    data = tiny_dict()
    data["task"]["start"]["center"] = [0.3, 0.5]  # 0.3 - 0.3: on the wall x = 0
    data["task"]["target"]["center"] = [3.5, 3.75]  # 3.75 + 0.25: on the wall y = 4
    data["task"]["target"]["radius"] = 0.25
    spec = spec_from_dict(data)
    res = train(spec, verifier=None)
    assert res.converged and 0 < res.epochs < spec.tube.epochs
    t = np.asarray(res.collocation_times)
    m = _margins_at(res.tube, t)
    assert np.min(m[[0, -1]]) == 0.0  # the pinned ends touch, exactly
    assert np.all(m[[0, -1]] >= 0.0)
    assert np.all(m[1:-1] >= spec.tube.margin - 1e-12)  # the margin everywhere else


def test_same_seed_same_weights_other_seed_other_weights():
    spec = tiny_spec()
    a = train(spec, seed=3, verifier=None)
    b = train(spec, seed=3, verifier=None)
    c = train(spec, seed=4, verifier=None)
    assert a.epochs == b.epochs
    for x, y in zip(a.tube.weights + a.tube.biases, b.tube.weights + b.tube.biases, strict=True):
        assert np.array_equal(x, y)
    assert not np.array_equal(a.tube.weights[0], c.tube.weights[0])
    assert a.tube.metadata["training"]["seed"] == 3


def test_budget_spent_is_reported_not_converged():
    res = train(tiny_spec(), epochs=1, verifier=None)
    assert not res.converged
    assert res.epochs == 1
    assert res.final_loss > 0
    assert res.violated_points["obstacle"] > 0
    assert res.tube.metadata["training"]["converged"] is False


def test_penalty_boundary_mode_runs_and_reports_the_boundary_term():
    res = train(tiny_spec(boundary="penalty"), epochs=30, verifier=None)
    assert "boundary" in res.final_terms and res.final_terms["boundary"] > 0
    assert not res.converged  # 30 epochs do not fit the boundary to BOUNDARY_TOL
    c, _ = res.tube.evaluate(np.array([0.0]))
    assert not np.array_equal(c[0], [0.5, 0.5])  # soft: Γ(0) is not S exactly


def test_lbfgs_option_runs_after_adam():
    res = train(tiny_spec(lbfgs=True), epochs=2, verifier=None)
    # Adam spent its 2 epochs; L-BFGS continued for up to 10% more (at least one)
    assert res.epochs >= 2
    assert res.epochs <= 2 + max(1, int(2 * training.LBFGS_FRACTION))


def test_bad_options_are_input_errors():
    spec = tiny_spec()
    with pytest.raises(InputError, match="--epochs"):
        train(spec, epochs=0)
    with pytest.raises(InputError, match="--seed"):
        train(spec, seed=-1)
    if not torch.cuda.is_available():
        with pytest.raises(InputError, match="CUDA is not available"):
            train(spec, device="cuda")
    with pytest.raises(InputError, match="unknown device"):
        train(spec, device="tpu")


def test_progress_callback_sees_epochs_and_violations():
    seen = []
    train(tiny_spec(), verifier=None, progress=seen.append)
    assert seen[0].epoch == 0 and seen[0].violated["obstacle"] > 0
    assert seen[-1].phase == "done" and seen[-1].loss == 0.0
    assert all(p.budget == 400 for p in seen)


# ----------------------------------------------------------------------------------------
# Collocation points
def test_collocation_grid_is_even_and_includes_both_ends():
    spec = tiny_spec(collocation_points=17)
    t = collocation_times(spec)
    assert t[0] == 0.0 and t[-1] == spec.task.horizon and len(t) == 17
    np.testing.assert_allclose(np.diff(t), spec.task.horizon / 16)


def test_auto_collocation_grows_with_horizon_and_obstacle_speed():
    def m(horizon=None, velocity=None, **tube):
        data = tiny_dict(collocation_points="auto", **tube)
        if horizon is not None:
            data["task"]["horizon"] = horizon
        if velocity is not None:
            data["task"]["obstacles"][1]["motion"] = {"linear": {"velocity": velocity}}
        return auto_collocation_points(spec_from_dict(data))

    base = m()
    assert training.MIN_POINTS <= base <= training.MAX_POINTS
    assert m(horizon=20.0) > base  # longer horizon: more points (same speeds)
    assert m(velocity=[2.0, 0.0]) > m(velocity=[0.5, 0.0]) > m(velocity=[0.0, 0.0])
    assert m(margin=0.1) < base  # a wider margin tolerates sparser points
    # the documented formula
    v_tube = 2 * np.hypot(3, 3) / 2.0
    expect = int(np.ceil(2.0 * (v_tube + 0.1) / (2 * 0.02))) + 1
    assert base == expect
    assert m(horizon=1e5) == training.MAX_POINTS


@pytest.mark.parametrize("name", ["omnibot-dynamic", "quadrotor-static"])
def test_example_spec_collocation_and_first_steps(name):
    spec = load_spec(Path(__file__).parents[1] / "specs" / f"{name}.yaml")
    t = collocation_times(spec)
    assert t[0] == 0.0 and t[-1] == spec.task.horizon
    assert 200 < len(t) < 2000


# ----------------------------------------------------------------------------------------
# Verifier in the loop (with stand-in verifiers), then for real
@dataclass
class _Cex:
    time: float


@dataclass
class _Cert:
    status: str
    counterexample: _Cex | None = None
    unproved_pieces: list = field(default_factory=list)


def test_refinement_adds_counterexample_times_until_certified():
    calls = []

    def fake(tube):
        calls.append(tube)
        if len(calls) == 1:
            return _Cert("violated", _Cex(0.7777))
        return _Cert("certified")

    res = train(tiny_spec(), verifier=fake)
    assert res.verified == "certified" and res.refinement_rounds == 1
    assert len(calls) == 2
    t = np.asarray(res.collocation_times)
    assert 0.7777 in t and res.extra_points == 5 and len(t) == 33 + 5
    assert np.all(np.diff(t) > 0)
    # the verifier saw the collocation set the tube was trained on
    assert (
        calls[0].metadata["training"]["collocation_times"]
        == collocation_times(tiny_spec()).tolist()
    )
    assert res.tube.metadata["training"]["collocation_times"] == list(t)


def test_refinement_inconclusive_adds_midpoints_with_a_wider_margin():
    def fake(tube):
        return _Cert("inconclusive", unproved_pieces=[(0.5, 0.6), (1.2, 1.3)])

    spec = tiny_spec(refinement_rounds=2)
    res = train(spec, verifier=fake)
    assert res.verified == "inconclusive"
    # round 1 adds the midpoints; round 2 finds nothing new: the loop stops
    assert res.refinement_rounds == 1
    t = np.asarray(res.collocation_times)
    assert 0.55 in t and 1.25 in t
    # those points demand REFINE_MARGIN_FACTOR times the margin
    m = _margins_at(res.tube, np.array([0.55, 1.25]))
    assert np.all(m >= training.REFINE_MARGIN_FACTOR * spec.tube.margin - 1e-12)


def test_refinement_stops_at_the_round_budget():
    calls = []

    def counting(tube):
        calls.append(1)
        return _Cert("violated", _Cex(0.1 * len(calls)))

    res = train(tiny_spec(refinement_rounds=2), verifier=counting)
    assert res.refinement_rounds == 2 and len(calls) == 3
    assert res.verified == "violated" and res.converged


def test_no_verifier_module_means_no_refinement(monkeypatch):
    monkeypatch.setattr(training, "_default_verifier", lambda: None)
    res = train(tiny_spec())
    assert res.verified is None and res.refinement_rounds == 0


@pytest.mark.skipif(not HAS_VERIFIER, reason="pinstt_cli.proof.verification not available")
def test_real_verifier_refines_a_coarse_tube_until_certified():
    from pinstt_cli.proof.verification import verify

    spec = tiny_spec(collocation_points=4, margin=0.01, epochs=2000)
    plain = train(spec, verifier=None)
    assert plain.converged  # zero loss at the 4 points...
    assert verify(plain.tube).status == "violated"  # ...but not between them
    res = train(spec)
    assert res.converged
    assert res.verified == "certified"
    assert res.refinement_rounds >= 1 and res.extra_points > 0
    assert verify(res.tube).status == "certified"


# ----------------------------------------------------------------------------------------
# CLI
runner = CliRunner()


def test_cli_train_writes_a_converged_checkpoint(tmp_path, monkeypatch):
    spec_path = write_tiny(tmp_path / "tiny.yaml")
    monkeypatch.chdir(tmp_path)
    res = runner.invoke(app, ["train", str(spec_path), "--quiet", "--seed", "2", "--no-route"])
    assert res.exit_code == 0, res.output
    assert "converged" in res.output and "tube.pt" in res.output
    tube = load_tube(tmp_path / "tube.pt")  # default -o: tube.pt in the current folder
    assert tube.converged and tube.metadata["training"]["seed"] == 2
    assert tube.spec == load_spec(spec_path)


def test_cli_train_budget_spent_exits_1_and_still_writes(tmp_path):
    spec_path = write_tiny(tmp_path / "tiny.yaml")
    out = tmp_path / "out" / "t.pt"
    res = runner.invoke(
        app, ["train", str(spec_path), "-o", str(out), "--epochs", "1", "-q", "--no-route"]
    )
    assert res.exit_code == 1, res.output
    assert "not converged" in res.output
    assert load_tube(out).converged is False


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--device", "tpu"], "--device must be one of cpu, cuda"),
        (["--epochs", "0"], "--epochs must be >= 1"),
        (["--seed", "-3"], "--seed must be >= 0"),
    ],
)
def test_cli_train_bad_options_exit_2(tmp_path, args, message):
    spec_path = write_tiny(tmp_path / "tiny.yaml")
    res = runner.invoke(
        app, ["train", str(spec_path), "-o", str(tmp_path / "t.pt"), "--no-route", *args]
    )
    assert res.exit_code == 2
    assert message in res.output and "Traceback" not in res.output
    assert not (tmp_path / "t.pt").exists()


def test_cli_train_bad_inputs_exit_2(tmp_path):
    res = runner.invoke(app, ["train", str(tmp_path / "missing.yaml")])
    assert res.exit_code == 2 and "no such file" in res.output
    spec_path = write_tiny(tmp_path / "tiny.yaml")
    res = runner.invoke(app, ["train", str(spec_path), "-o", str(tmp_path)])
    assert res.exit_code == 2 and "existing directory" in res.output
    if not torch.cuda.is_available():
        res = runner.invoke(app, ["train", str(spec_path), "-o", str(tmp_path / "t.pt"),
                                  "--device", "cuda"])  # fmt: skip
        assert res.exit_code == 2 and "CUDA is not available" in res.output
        assert not (tmp_path / "t.pt").exists()


def test_cli_train_ctrl_c_exits_130_and_leaves_no_file(tmp_path, monkeypatch):
    spec_path = write_tiny(tmp_path / "tiny.yaml")

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(training, "train", interrupted)
    out = tmp_path / "t.pt"
    res = runner.invoke(app, ["train", str(spec_path), "-o", str(out)])
    assert res.exit_code == 130
    assert "interrupted" in res.output
    assert not out.exists()
    assert [p.name for p in tmp_path.iterdir()] == ["tiny.yaml"]


@pytest.mark.parametrize("activation", ["tanh", "softplus", "sin"])
def test_training_forward_is_tube_forward(activation):
    """The trainer's precomputed ansatz gives exactly tube.forward's values (bit for bit)."""
    from pinstt_cli.tube import forward

    spec = tiny_spec(activation=activation, hidden=[16, 16])
    tr = training.Trainer(spec, 1, torch.device("cpu"), torch.float64)
    with torch.no_grad():
        tr.theta.mul_(3.0)
    ws, bs = tr.effective()
    ref = forward(ws, bs, activation, tr.bc, tr.problem.times, True)
    for a, b in zip(tr.forward(), ref, strict=True):
        assert torch.equal(a, b)
    # and the exported tube (numpy) agrees to rounding
    c, r = tr.tube({}).evaluate(tr.times)
    np.testing.assert_allclose(c, ref[0].detach().numpy(), rtol=0, atol=1e-14)
    np.testing.assert_allclose(r, ref[1].detach().numpy(), rtol=0, atol=1e-14)


# ----------------------------------------------------------------------------------------
# Escalation: restarts on a stall with another seed / activation / width (docs/train.md)
def _viol(count: int) -> dict[str, torch.Tensor]:
    """Per-point violations with ``count`` violated points (of 10)."""
    v = torch.zeros(10, 3)
    v[:count, 1] = 1.0
    return {"obstacle": v, "radius": torch.zeros(10, 1)}


def test_stall_detector_counts_epochs_since_the_last_progress():
    stall = training._Stall(epochs=3, rel=0.1)
    # epoch 0: first record (progress); 1: loss down 5 % (< 10 %: no progress), same count
    assert not stall(0, 10.0, _viol(5))
    assert not stall(1, 9.5, _viol(5))
    assert not stall(2, 9.2, _viol(5))
    assert stall(3, 9.1, _viol(5))  # 3 epochs since epoch 0 without progress
    stall = training._Stall(epochs=3, rel=0.1)
    assert not any(stall(e, 10.0, _viol(5)) for e in range(3))
    assert not stall(3, 8.9, _viol(5))  # 11 % lower: progress at epoch 3
    assert not stall(4, 8.9, _viol(4))  # fewer violated points: progress at epoch 4
    assert not stall(6, 8.9, _viol(6))
    assert stall(7, 8.9, _viol(6)) and stall.stalled


def test_escalation_ladder_and_derived_seeds():
    cfgs = [training.escalation_config((8, 4), "tanh", 3, k) for k in range(7)]
    assert [c[:2] for c in cfgs] == [
        ((8, 4), "tanh"),
        ((8, 4), "tanh"),
        ((8, 4), "sin"),
        ((16, 8), "tanh"),
        ((16, 8), "sin"),
        ((8, 4), "tanh"),
        ((8, 4), "sin"),
    ]
    seeds = [c[2] for c in cfgs]
    assert seeds[0] == 3 and len(set(seeds)) == 7  # every attempt its own initialization
    assert seeds == [training.derive_seed(3, k) for k in range(7)]  # a pure function
    assert training.escalation_config((8,), "sin", 0, 2)[1] == "tanh"


class _FakeStall:
    """Stalls on its third call for the first ``stalls`` attempts, never afterwards."""

    made = 0
    stalls = 4

    def __init__(self) -> None:
        type(self).made += 1
        self.index, self.calls, self.stalled = type(self).made - 1, 0, False

    def __call__(self, epoch, loss, viol) -> bool:
        self.calls += 1
        self.stalled = self.index < self.stalls and self.calls >= 3
        return self.stalled


def _escalated(monkeypatch, seed=0, **tube):
    monkeypatch.setattr(training, "MIN_ATTEMPT_EPOCHS", 50)
    monkeypatch.setattr(training, "_Stall", _FakeStall)
    monkeypatch.setattr(_FakeStall, "made", 0)
    return train(tiny_spec(**tube), seed=seed, verifier=None)


def test_escalation_restarts_on_a_stall_and_records_every_attempt(monkeypatch):
    res = _escalated(monkeypatch, seed=5)
    assert res.converged and res.final_loss == 0.0
    att = res.attempts
    assert [a["outcome"] for a in att] == ["stalled"] * 4 + ["met"]
    for k, a in enumerate(att):
        hidden, act, seed = training.escalation_config((8,), "tanh", 5, k)
        assert (a["attempt"], tuple(a["hidden"]), a["activation"], a["seed"]) == (
            k,
            hidden,
            act,
            seed,
        )
    assert [a["epochs"] for a in att[:4]] == [2, 2, 2, 2]  # the third evaluation stalls
    assert [a["start_epoch"] for a in att] == [0, 2, 4, 6, 8]
    assert sum(a["epochs"] for a in att) == res.epochs  # one budget for all attempts
    assert all(a["final_loss"] > 0 and a["violated_points"] > 0 for a in att[:4])
    assert att[-1]["final_loss"] == 0.0 and att[-1]["violated_points"] == 0
    # the tube is the last attempt's: twice the widths, the other activation
    assert res.hidden == (16,) and res.activation == "sin"
    assert res.tube.activation == "sin"
    assert [w.shape for w in res.tube.weights] == [(16, 1), (3, 16)]
    assert res.tube.metadata["architecture"]["hidden"] == [16]
    assert res.tube.metadata["architecture"]["activation"] == "sin"
    assert res.tube.spec.tube.hidden == (8,)  # the spec stays what the user wrote
    assert TrainResult.from_dict(res.to_dict(), res.tube) == res


def test_escalation_is_deterministic(monkeypatch):
    a = _escalated(monkeypatch, seed=2)
    b = _escalated(monkeypatch, seed=2)
    assert a.attempts == b.attempts and a.epochs == b.epochs
    for x, y in zip(a.tube.weights + a.tube.biases, b.tube.weights + b.tube.biases, strict=True):
        assert np.array_equal(x, y)


def test_escalation_off_or_small_budget_is_one_attempt(monkeypatch):
    monkeypatch.setattr(training, "MIN_ATTEMPT_EPOCHS", 50)
    monkeypatch.setattr(training, "_Stall", _FakeStall)
    monkeypatch.setattr(_FakeStall, "made", 0)
    res = train(tiny_spec(escalate=False), verifier=None)
    assert _FakeStall.made == 0 and len(res.attempts) == 1
    assert res.attempts[0]["outcome"] == "met" and res.hidden == (8,)
    res = train(tiny_spec(epochs=99), verifier=None)  # budget < 2 x MIN_ATTEMPT_EPOCHS
    assert _FakeStall.made == 0 and len(res.attempts) == 1


def test_escalation_after_each_share_and_the_last_attempt_takes_the_rest(monkeypatch):
    # shares of 3 epochs in an 18-epoch budget (the real stall detector needs 250 epochs):
    # every attempt but the one that meets or the last (from epoch 15) ends after its share
    monkeypatch.setattr(training, "MIN_ATTEMPT_EPOCHS", 3)
    monkeypatch.setattr(training, "ATTEMPT_SHARE", 0.0)
    res = train(tiny_spec(), epochs=18, verifier=None)
    att = res.attempts
    assert len(att) >= 2 and [a["start_epoch"] for a in att] == [3 * k for k in range(len(att))]
    assert [a["outcome"] for a in att[:-1]] == ["share"] * (len(att) - 1)
    assert all(a["epochs"] == 3 for a in att[:-1])
    assert att[-1]["outcome"] == "met" or (att[-1]["start_epoch"] == 15 and res.epochs == 18)
    assert res.epochs == sum(a["epochs"] for a in att) <= 18
    assert res.converged == (att[-1]["outcome"] == "met")
    if not res.converged:  # the tube returned is the attempt with the lowest final loss
        k = int(np.argmin([a["final_loss"] for a in att]))
        assert res.final_loss == att[k]["final_loss"]
        assert res.activation == att[k]["activation"]


@pytest.mark.parametrize("name", ["omnibot-dynamic", "quadrotor-static"])
def test_example_specs_never_escalate(name):
    spec = load_spec(Path(__file__).parents[1] / "specs" / f"{name}.yaml")
    res = train(spec, verifier=None)
    assert res.converged and len(res.attempts) == 1 and res.attempts[0]["outcome"] == "met"
    assert res.hidden == tuple(spec.tube.hidden) and res.activation == spec.tube.activation


def test_escalated_checkpoint_round_trip_and_refusals(monkeypatch, tmp_path):
    import io

    from pinstt_cli.errors import ArtifactError
    from pinstt_cli.learn.checkpoint import _digest, save_tube, tube_from_bytes, tube_to_dict
    from pinstt_cli.tube import Tube

    res = _escalated(monkeypatch)
    path = save_tube(res.tube, tmp_path / "tube.pt")
    back = load_tube(path, res.tube.spec)
    assert back.activation == "sin" and back.metadata["architecture"]["hidden"] == [16]
    for x, y in zip(back.weights + back.biases, res.tube.weights + res.tube.biases, strict=True):
        assert np.array_equal(x, y)
    t = np.linspace(0.0, 2.0, 17)
    for a, b in zip(back.evaluate(t), res.tube.evaluate(t), strict=True):
        assert np.array_equal(a, b)
    assert back.metadata["training"]["attempts"] == list(res.attempts)
    if HAS_VERIFIER:
        from pinstt_cli.proof.verification import verify

        assert verify(back).status == verify(res.tube).status

    def resealed(obj):
        obj["payload_sha256"] = _digest(obj)
        buf = io.BytesIO()
        torch.save(obj, buf)
        return buf.getvalue()

    # recorded architecture disagrees with the weights (checksum recomputed: only the check)
    obj = tube_to_dict(res.tube)
    obj["architecture"]["hidden"] = [8]
    with pytest.raises(ArtifactError, match="nor the network its training record says"):
        tube_from_bytes(resealed(obj))
    obj["training"]["hidden"] = [8]  # record and architecture agree, the weights do not
    with pytest.raises(ArtifactError, match=r"layer 0: shapes \(16, 1\) and \(16,\)"):
        tube_from_bytes(resealed(obj))
    obj = tube_to_dict(res.tube)
    obj["architecture"]["activation"] = "relu"
    with pytest.raises(ArtifactError, match="activation 'relu'"):
        tube_from_bytes(resealed(obj))
    obj = tube_to_dict(res.tube)
    obj["architecture"]["output"] = 4
    with pytest.raises(ArtifactError, match="does not match its spec"):
        tube_from_bytes(resealed(obj))
    # a spec with escalate: false cannot have produced another architecture
    fixed = tiny_spec(escalate=False)
    other = Tube(fixed, res.tube.weights, res.tube.biases, "sin", {})
    with pytest.raises(ArtifactError, match="escalate: false"):
        tube_from_bytes(resealed(tube_to_dict(other)))
    # while the spec's own architecture loads as before
    plain = train(fixed, verifier=None).tube
    assert tube_from_bytes(resealed(tube_to_dict(plain))).metadata["architecture"]["hidden"] == [8]


def test_checkpoint_architecture_must_agree_with_the_training_record(monkeypatch):
    import io

    from pinstt_cli.errors import ArtifactError
    from pinstt_cli.learn.checkpoint import _digest, tube_from_bytes, tube_to_dict

    res = _escalated(monkeypatch)
    for key, value in (("activation", "tanh"), ("hidden", [12])):
        obj = tube_to_dict(res.tube)
        obj["training"][key] = value  # the record now names a network other than the weights'
        obj["payload_sha256"] = _digest(obj)
        buf = io.BytesIO()
        torch.save(obj, buf)
        with pytest.raises(ArtifactError, match="nor the network its training record says"):
            tube_from_bytes(buf.getvalue())


def test_cli_train_reports_the_escalated_network(tmp_path, monkeypatch):
    monkeypatch.setattr(training, "MIN_ATTEMPT_EPOCHS", 50)
    monkeypatch.setattr(training, "_Stall", _FakeStall)
    monkeypatch.setattr(_FakeStall, "made", 0)
    spec_path = write_tiny(tmp_path / "tiny.yaml")
    out = tmp_path / "t.pt"
    res = CliRunner().invoke(app, ["train", str(spec_path), "-o", str(out), "--no-route"])
    assert res.exit_code == 0, res.output
    assert "5 attempts, trained hidden [16], sin" in " ".join(res.output.split())
    assert load_tube(out).activation == "sin"
