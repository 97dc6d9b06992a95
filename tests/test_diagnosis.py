"""Issue 26: failures that say what to change. The deadline's shortest horizon (rounded so it is
true), validate's warning, the diagnosis of a tube that did not converge (train and run say the
same), train --json."""

from __future__ import annotations

import json
import re
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from train_helpers import DEADLINE
from typer.testing import CliRunner

from pinstt_cli.cli import app
from pinstt_cli.learn.diagnosis import diagnose, round_down, round_up
from pinstt_cli.learn.planning import deadline_advice
from pinstt_cli.spec.visits import speed_lo

# a rock in the way and too little time: 40 epochs from the straight line do not converge
FAST = """\
version: 1
name: fast
task:
  horizon: 2.4
  workspace: {box: {lower: [0, 0], upper: [10, 10]}}
  start: {center: [1, 5], radius: 0.5}
  target: {center: [9, 5], radius: 0.5}
  min_radius: 0.3
  obstacles:
    - {name: rock, ball: {center: [5, 5], radius: 2.5}}
tube:
  lipschitz: {center: 4.0}
  epochs: 40
system: {plant: single_integrator}
"""


def test_rounding_outward() -> None:
    rng = np.random.default_rng(0)
    for x in np.exp(rng.uniform(-8, 8, 2000)):
        lo, hi = Fraction(round_down(x, 3)), Fraction(round_up(x, 3))
        assert lo <= Fraction(float(x)) <= hi  # against the float's exact value
        assert hi - lo <= Fraction(float(x)) / 50  # 3 significant digits
    assert (round_up(8.21), round_down(8.29), round_up(5.0), round_down(0.0)) == (
        "8.3", "8.2", "5", "0")  # fmt: skip


def test_the_deadline_advice_is_true_and_passes_the_test() -> None:
    """t_c >= X holds for every tube (X <= dist / L_c exactly); the horizon and the speed it
    offers pass the deadline test (it refuses only speed_lo(dist, t_c) > L_c)."""
    rng = np.random.default_rng(1)
    for _ in range(3000):
        dist, horizon, speed = np.exp(rng.uniform(-5, 5, 3))
        text = deadline_advice(float(dist), float(horizon), float(speed))
        m = re.fullmatch(r": a tube needs t_c ≥ (\S+) s at this L_c; try task.horizon: (\S+), "
                         r"or tube.lipschitz.center: (\S+)", text)  # fmt: skip
        assert m, text
        bound, longer, faster = (Fraction(g) for g in m.groups())
        assert bound <= Fraction(float(dist)) / Fraction(float(speed))
        if Fraction(float(dist)) / Fraction(float(speed)) > Fraction(float(horizon)) * 1.000001:
            assert bound > Fraction(float(horizon))  # the bound stated is not met already
        assert speed_lo(float(dist), float(longer)) <= speed
        assert speed_lo(float(dist), float(horizon)) <= float(faster)


def test_the_deadline_bound_exceeds_the_horizon_it_refuses() -> None:
    """A held-out spec with t_c = 1.5984 s was told "a tube needs t_c ≥ 1.59 s" (true, and
    already met by 1.5984): the bound gets the digits it takes to exceed the horizon."""
    text = deadline_advice(1.6, 1.5984, 1.0)
    assert text.startswith(": a tube needs t_c ≥ 1.5999 s") or text.startswith(
        ": a tube needs t_c ≥ 1.6 s"), text  # fmt: skip
    assert deadline_advice(5.65 * 2, 1.0, 2.0).startswith(": a tube needs t_c ≥ 5.65 s")


def test_validate_warns_of_an_infeasible_deadline_and_exits_0(tmp_path: Path) -> None:
    spec = tmp_path / "deadline.yaml"
    spec.write_text(DEADLINE)
    ok = tmp_path / "ok.yaml"
    ok.write_text(DEADLINE.replace("horizon: 1.0", "horizon: 5.66"))
    result = CliRunner().invoke(app, ["validate", str(spec), str(ok)])
    assert result.exit_code == 0, result.output
    warned = [line for line in result.stderr.splitlines() if line.startswith("warning:")]
    assert len(warned) == 1 and str(spec) in warned[0]
    assert "a tube needs t_c ≥ 5.65 s at this L_c; try task.horizon: 5.66" in warned[0]
    doc = json.loads(CliRunner().invoke(app, ["validate", str(spec), str(ok), "--json"]).stdout)
    assert doc["exit_code"] == 0 and [len(f["warnings"]) for f in doc["files"]] == [1, 0]


def test_train_json_of_an_infeasible_task(tmp_path: Path) -> None:
    spec = tmp_path / "deadline.yaml"
    spec.write_text(DEADLINE)
    result = CliRunner().invoke(app, ["train", str(spec), "-o", str(tmp_path / "t.pt"), "--json"])
    doc = json.loads(result.stdout)
    assert result.exit_code == doc["exit_code"] == 1 and doc["command"] == "train"
    assert doc["status"] == "infeasible" and doc["tube_path"] is None
    assert "t_c ≥ 5.65 s" in doc["reason"] and not (tmp_path / "t.pt").exists()


@pytest.fixture(scope="module")
def not_converged(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict, str]:
    base = tmp_path_factory.mktemp("diagnosis")
    spec = base / "fast.yaml"
    spec.write_text(FAST)
    args = ["train", str(spec), "-o", str(base / "tube.pt"), "--no-route"]
    text = CliRunner().invoke(app, [*args, "-q"])
    doc = CliRunner().invoke(app, [*args, "--json"])
    assert text.exit_code == doc.exit_code == 1, text.output
    return base / "tube.pt", json.loads(doc.stdout), text.stdout


def test_the_diagnosis_names_what_blocked_and_what_to_change(not_converged) -> None:  # noqa: ANN001
    from pinstt_cli.learn.checkpoint import load_tube

    path, doc, text = not_converged
    tube = load_tube(path)
    spec = tube.spec
    # brute force: the worst clearance to the rock and the peak speed on a dense grid
    t = np.linspace(0.0, spec.task.horizon, 2001)
    c, r = tube.evaluate(t)
    dc, _ = tube.derivative(t)
    clearance = np.linalg.norm(c - [5.0, 5.0], axis=1) - 2.5 - r
    peak = float(np.linalg.norm(dc, axis=1).max())
    d = diagnose(spec, tube)
    rock = next(b for b in d.blockers if b.what == "obstacle 'rock'")
    assert rock.margin == pytest.approx(clearance.min()) and rock.margin < 0
    assert rock.time == pytest.approx(t[np.argmin(clearance)])
    assert peak > 4.0  # the tube is faster than L_c: a longer horizon is the first advice
    assert d.suggestions[0].startswith(f"task.horizon: {round_up(2.4 * peak / 4.0)} ")
    assert d.suggestions[1] == f"tube.lipschitz.center: {round_up(peak * 1.05)}"
    # train prints it, and --json holds it
    assert d.text() in text.splitlines()
    assert doc["status"] == "not_converged" and doc["diagnosis"] == json.loads(
        json.dumps(d.to_dict()))  # fmt: skip
    assert doc["file_sha256"] != doc["tube_sha256"] and "wall_time_s" in doc["training"]
    assert "(file sha256 " in text


def test_run_prints_the_same_diagnosis_as_train(not_converged, tmp_path: Path) -> None:  # noqa: ANN001
    from pinstt_cli.learn.checkpoint import load_tube

    path, _doc, _text = not_converged
    spec = tmp_path / "fast.yaml"
    spec.write_text(FAST)
    result = CliRunner().invoke(
        app, ["run", str(spec), "--out", str(tmp_path / "run"), "--no-route", "--no-figures"]
    )
    assert result.exit_code == 1
    line = next(x for x in result.stdout.splitlines() if x.startswith("train: not converged"))
    expected = diagnose(load_tube(path).spec, load_tube(path)).text()
    assert line.endswith(f"; {expected}")
    assert (tmp_path / "run" / "tube.pt").read_bytes() == path.read_bytes()  # the same tube


DETOUR = """
task:
  horizon: 6.0
  workspace: {box: {lower: [0, 0], upper: [7, 7]}}
  start: {center: [1.5, 1.5], radius: 0.25}
  target: {center: [5.5, 5.5], radius: 0.25}
  min_radius: 0.1
  obstacles:
    - {name: rock, ball: {center: [3.5, 3.5], radius: 1.5}}
system: {plant: omnidirectional_robot}
tube: {lipschitz: {center: 1.0}}
"""


def test_a_detour_too_long_for_the_deadline_says_the_shortest_horizon() -> None:
    """Around a static rock every path is longer than L_c t_c: the claim gives the horizon
    its proved length allows, a true bound (t_c L_c <= the proved length, which is below the
    true shortest path around the ball: 2 (sqrt(d^2 - R^2) + R asin-arc) with d, R of the
    centres' problem)."""
    import math

    from pinstt_cli.errors import TaskInfeasible
    from pinstt_cli.learn.training import train
    from pinstt_cli.spec import load_spec_text

    with pytest.raises(TaskInfeasible) as err:
        train(load_spec_text(DETOUR))
    reason = str(err.value.reason)
    m = re.search(r"at least ([\d.]+) m long.*a tube needs t_c ≥ ([\d.]+) s at this L_c", reason)
    assert m, reason
    length, bound = float(m[1]), float(m[2])
    # the centres keep r_d = 0.1 from the rock: a disc of radius R = 1.6; S and T centres at
    # distance d = 2 sqrt(2) from its centre; the shortest path is two tangents and an arc
    d, rr = 2 * math.sqrt(2), 1.6
    tangent = math.sqrt(d * d - rr * rr)
    arc = rr * (math.pi - 2 * math.acos(rr / d))
    shortest = 2 * tangent + arc
    assert bound * 1.0 <= length <= shortest
    assert "try task.horizon:" in reason


def test_a_fleet_pair_that_meets_is_a_blocker() -> None:
    """Two agents on one line towards each other (x = t and x = 10 - t over 10 s, radii 0.2,
    no separation): the gap |10 - 2t| - 0.4 is least, -0.4 m, at t = 5 s, closed form; the
    same pair 1 m apart sideways keeps 0.6 m and is no blocker. A held-out corridor pass was
    told "every constraint holds on a dense grid" of a tube whose two agents met."""
    from types import SimpleNamespace

    from pinstt_cli.learn.diagnosis import _pair_blockers

    def agent(x0: float, v: float, y: float) -> SimpleNamespace:
        def evaluate(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            return np.stack([x0 + v * t, np.full_like(t, y)], axis=1), np.full_like(t, 0.2)

        return SimpleNamespace(evaluate=evaluate)

    task = SimpleNamespace(horizon=10.0, separation_m=0.0, min_radius=0.1)
    spec = SimpleNamespace(task=task)
    ((rel, i, b),) = _pair_blockers(spec, [agent(0, 1, 0), agent(10, -1, 0)], ("l", "r"))
    assert (i, b.what) == (0, "separation of 'l' and 'r'")
    assert b.margin == pytest.approx(-0.4, abs=1e-9) and b.time == pytest.approx(5.0, abs=1e-9)
    assert rel == pytest.approx(-4.0, abs=1e-8)  # relative to min_radius, as the others
    assert _pair_blockers(spec, [agent(0, 1, 0), agent(10, -1, 1.0)], ("l", "r")) == []
    assert _pair_blockers(spec, [agent(0, 1, 0)], ("l",)) == []  # one robot: no pairs
