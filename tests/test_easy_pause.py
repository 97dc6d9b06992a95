"""The first round's pause (docs/train.md, "The first round"): the straight-line attempt stops
at EASY_PAUSE epochs to plan; with no route it resumes, and gives the tube, the loss history
and the attempt record one uninterrupted attempt gives, float for float."""

from __future__ import annotations

import numpy as np
import pytest

from pinstt_cli.learn import training
from pinstt_cli.spec import load_spec_text
from pinstt_cli.tube import tube_sha256

# the straight line crosses the rock off its centre: Adam bends it clear in 7 epochs
ROCK = """
task:
  horizon: 6.0
  workspace: {box: {lower: [0, 0], upper: [10, 10]}}
  start: {center: [1, 5], radius: 0.3}
  target: {center: [9, 5], radius: 0.3}
  min_radius: 0.1
  obstacles:
    - {name: rock, ball: {center: [5, 5.3], radius: 2.0}}
system: {plant: single_integrator}
tube: {epochs: 400}
"""


def _train(monkeypatch: pytest.MonkeyPatch, pause: int, plan):
    monkeypatch.setattr(training, "EASY_PAUSE", pause)
    monkeypatch.setattr(training, "EASY_PAUSE_LOSS", 0.0)  # plan at the pause whatever is left
    monkeypatch.setattr(training, "robot_candidates", plan)
    return training.train(load_spec_text(ROCK), verifier=None)


def _same_but_times(a: dict, b: dict) -> None:
    for key in ("epochs", "history", "attempts", "route", "final_terms", "violated_points"):
        assert a[key] == b[key], key


def test_a_resumed_straight_line_is_the_uninterrupted_one(monkeypatch) -> None:
    calls = []

    def no_route(spec, subs, route, after_easy):  # the planner found nothing, proved nothing
        calls.append(after_easy)
        return [(None,)], {"method": "static grid", "feasibility": "undecided"}, {}

    whole = _train(monkeypatch, training.EASY_EPOCHS, no_route)
    assert whole.converged and 2 < whole.epochs < training.EASY_EPOCHS and calls == []
    paused = _train(monkeypatch, 2, no_route)  # paused at epoch 2, planned, resumed
    assert calls == [True]
    assert tube_sha256(paused.tube) == tube_sha256(whole.tube)
    for w, v in zip(paused.tube.weights, whole.tube.weights, strict=True):
        assert np.array_equal(w, v)
    _same_but_times(paused.tube.metadata["training"], whole.tube.metadata["training"])
    assert paused.tube.metadata["training"]["attempts"][0]["outcome"] == "met"
    monkeypatch.setattr(training, "EASY_PAUSE_LOSS", 1e9)  # little loss left: no plan, on
    on = training.train(load_spec_text(ROCK), verifier=None)
    assert calls == [True] and tube_sha256(on.tube) == tube_sha256(whole.tube)
    _same_but_times(on.tube.metadata["training"], whole.tube.metadata["training"])


def test_with_a_route_the_paused_attempt_is_left(monkeypatch) -> None:
    real = training.robot_candidates
    result = _train(monkeypatch, 2, real)  # the plan finds a way round the rock
    first = result.tube.metadata["training"]["attempts"][0]
    assert first == {**first, "epochs": 2, "outcome": "easy budget", "route": "straight line"}
    assert result.tube.metadata["training"]["attempts"][1]["route"].startswith("route 1")
    assert result.converged
