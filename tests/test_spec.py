"""The spec: YAML round trips (hypothesis), every semantic check, messages with file:line:field."""

from __future__ import annotations

import json
import math
import re
import typing
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from process_helpers import run_python
from pydantic import BaseModel

from pinstt_cli import geometry
from pinstt_cli.errors import SpecError
from pinstt_cli.plants import plant_names
from pinstt_cli.spec import (
    Spec,
    load_spec,
    load_spec_text,
    semantic_problems,
    spec_from_dict,
    spec_sha256,
    spec_to_dict,
    spec_to_yaml,
)

ROOT = Path(__file__).resolve().parent.parent

# ----------------------------------------------------------------------------------------
# A small valid spec whose lines the tests below refer to (by content, see line_of).
BASE = """\
version: 1
task:
  horizon: 10.0
  workspace:
    box: {lower: [0, 0], upper: [10, 10]}
  start: {center: [1, 1], radius: 0.5}
  target: {center: [9, 9], radius: 0.5}
  min_radius: 0.2
  obstacles:
    - name: rock
      ball: {center: [5, 5], radius: 1}
system:
  plant: single_integrator
"""


def edit(*pairs: str, base: str = BASE) -> str:
    """Apply (old, new) replacements to the text; each old must occur exactly once."""
    text = base
    for old, new in zip(pairs[::2], pairs[1::2], strict=True):
        assert text.count(old) == 1, old
        text = text.replace(old, new)
    return text


def line_of(text: str, fragment: str) -> int:
    """1-based line of the only line containing ``fragment``."""
    hits = [i + 1 for i, row in enumerate(text.splitlines()) if fragment in row]
    assert len(hits) == 1, (fragment, hits)
    return hits[0]


def problems_of(text: str, tmp_path: Path, name: str = "spec.yaml") -> list[tuple]:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    with pytest.raises(SpecError) as info:
        load_spec(path)
    assert str(info.value) == "\n".join(SpecError.format_problem(*p) for p in info.value.problems)
    return info.value.problems


def assert_problem(problems: list[tuple], file: Path, line: int, field: str, fragment: str) -> None:
    match = [p for p in problems if p[0] == str(file) and p[1] == line and p[2] == field]
    assert match, f"no problem at {file}:{line}: {field} in {problems}"
    assert any(fragment in p[3] for p in match), f"{fragment!r} not in {match}"
    text = SpecError.format_problem(*match[0])
    assert text.startswith(f"{file}:{line}: {field}: ")


def test_base_is_valid(tmp_path: Path) -> None:
    (tmp_path / "base.yaml").write_text(BASE)
    spec = load_spec(tmp_path / "base.yaml")
    assert spec.dim == 2 and spec.task.obstacles[0].name == "rock"
    assert semantic_problems(spec) == []


# ----------------------------------------------------------------------------------------
# Every semantic check (spec.semantic_problems) and every cross-field model check fails here
OSC = "      ball: {center: [5, 5], radius: 1}\n"
SEMANTIC_CASES = [
    # id, edits, field, message fragment, text marking the reported line
    (
        "target-dimension",
        ("target: {center: [9, 9]", "target: {center: [9, 9, 9]"),
        "task.target.center",
        "has dimension 3, but the task has dimension 2 (from task.start.center)",
        "target:",
    ),
    (
        "workspace-box-dimension",
        ("box: {lower: [0, 0], upper: [10, 10]}", "box: {lower: [0], upper: [10]}"),
        "task.workspace.box.lower",
        "has dimension 1, but the task has dimension 2",
        "box:",
    ),
    (
        "workspace-ball-dimension",
        ("box: {lower: [0, 0], upper: [10, 10]}", "ball: {center: [5, 5, 5], radius: 9}"),
        "task.workspace.ball.center",
        "has dimension 3, but the task has dimension 2",
        "ball: {center: [5, 5, 5]",
    ),
    (
        "obstacle-ball-dimension",
        ("ball: {center: [5, 5], radius: 1}", "ball: {center: [5, 5, 5], radius: 1}"),
        "task.obstacles[0].ball.center",
        "has dimension 3, but the task has dimension 2",
        "ball: {center: [5, 5, 5]",
    ),
    (
        "obstacle-box-dimension",
        ("ball: {center: [5, 5], radius: 1}", "box: {lower: [4], upper: [6]}"),
        "task.obstacles[0].box.lower",
        "has dimension 1, but the task has dimension 2",
        "box: {lower: [4]",
    ),
    (
        "oscillate-axis",
        (OSC, OSC + "      motion:\n        oscillate: {axis: 2, amplitude: 1, period: 3}\n"),
        "task.obstacles[0].motion.oscillate.axis",
        "must be < 2, the task's dimension (got 2)",
        "oscillate:",
    ),
    (
        "linear-velocity-dimension",
        (OSC, OSC + "      motion:\n        linear:\n          velocity: [0.1]\n"),
        "task.obstacles[0].motion.linear.velocity",
        "has dimension 1, but the task has dimension 2",
        "velocity:",
    ),
    (
        "waypoint-offsets-dimension",
        (
            OSC,
            OSC + "      motion:\n        waypoints:\n          times: [0, 1]\n"
            "          offsets: [[0, 0, 0], [1, 1, 1]]\n",
        ),
        "task.obstacles[0].motion.waypoints.offsets",
        "has dimension 3, but the task has dimension 2",
        "offsets:",
    ),
    (
        "duplicate-obstacle-name",
        (OSC, OSC + "    - name: rock\n      box: {lower: [2, 6], upper: [3, 7]}\n"),
        "task.obstacles[1].name",
        "duplicate obstacle name 'rock'",
        "- name: rock\n      box",
    ),
    (
        "default-obstacle-name-collides",
        (
            "    - name: rock\n",
            "    - name: obstacle-1\n",
            OSC,
            OSC + "    - box: {lower: [2, 6], upper: [3, 7]}\n",
        ),
        "task.obstacles[1].name",
        "duplicate obstacle name 'obstacle-1'",
        "- box: {lower: [2, 6]",
    ),
    (
        "min-radius-above-start",
        ("start: {center: [1, 1], radius: 0.5}", "start: {center: [1, 1], radius: 0.1}"),
        "task.min_radius",
        "must be <= the start radius 0.1 (got 0.2)",
        "min_radius:",
    ),
    (
        "min-radius-above-target",
        ("target: {center: [9, 9], radius: 0.5}", "target: {center: [9, 9], radius: 0.15}"),
        "task.min_radius",
        "must be <= the target radius 0.15 (got 0.2)",
        "min_radius:",
    ),
    (
        "initial-state-too-short",
        ("  plant: single_integrator\n", "  plant: single_integrator\n  initial_state: [1]\n"),
        "system.initial_state",
        "has 1 entry, fewer than the output dimension 2",
        "initial_state:",
    ),
    (
        "too-many-gains",
        ("system:\n", "controller:\n  gains: [" + ", ".join(["1"] * 17) + "]\nsystem:\n"),
        "controller.gains",
        "allows at most 16 stages",
        "gains:",
    ),
    (
        "gains-per-stage",
        (
            "plant: single_integrator",
            "plant: double_integrator",
            "system:\n",
            "controller: {gains: [1]}\nsystem:\n",
        ),
        "controller.gains",
        "has 1 entry, but plant double_integrator has 2 stage(s)",
        "controller:",
    ),
    (
        "funnels-per-stage",
        (
            "plant: single_integrator",
            "plant: chain_integrator\n  parameters: {order: 2}",
            "system:\n",
            "controller:\n  funnel: [{q: 1}, {q: 2}]\nsystem:\n",
        ),
        "controller.funnel",
        "lists 2 funnel(s), but plant chain_integrator has 1 stage(s) after the first",
        "funnel:",
    ),
    (
        "plant-parameters",
        ("plant: single_integrator", "plant: chain_integrator\n  parameters: {order: 0}"),
        "system.parameters.order",
        "must be an integer >= 1 (got 0)",
        "parameters:",
    ),
    (
        "unknown-plant",
        ("plant: single_integrator", "plant: dubins_car"),
        "system.plant",
        "unknown plant 'dubins_car'",
        "plant:",
    ),
    (
        "misspelled-plant",
        ("plant: single_integrator", "plant: double_integrater"),
        "system.plant",
        "did you mean 'double_integrator'?",
        "plant:",
    ),
    (
        "start-outside-box-workspace",
        ("start: {center: [1, 1]", "start: {center: [0.2, 1]"),
        "task.start",
        "ball is not inside the workspace (sticks out by 0.3 m)",
        "start:",
    ),
    (
        "target-outside-box-workspace",
        ("target: {center: [9, 9]", "target: {center: [9, 10.25]"),
        "task.target",
        "ball is not inside the workspace (sticks out by 0.75 m)",
        "target:",
    ),
    (
        "target-outside-ball-workspace",
        ("box: {lower: [0, 0], upper: [10, 10]}", "ball: {center: [1, 1], radius: 11.5}"),
        "task.target",
        "ball is not inside the workspace",
        "target:",
    ),
    (
        "start-touches-ball-obstacle",
        ("ball: {center: [5, 5], radius: 1}", "ball: {center: [2.5, 1], radius: 1}"),
        "task.start",
        "ball touches obstacle 'rock' at t=0 (clearance 0 m)",  # exactly touching is refused
        "start:",
    ),
    (
        "start-inside-box-obstacle",
        ("ball: {center: [5, 5], radius: 1}", "box: {lower: [0.5, 0.5], upper: [1.2, 1.2]}"),
        "task.start",
        "ball touches obstacle 'rock' at t=0",
        "start:",
    ),
    (
        "start-hit-by-oscillating-obstacle-at-t0",
        (
            OSC,
            "      ball: {center: [5, 1], radius: 1}\n      motion:\n        oscillate: "
            "{axis: 0, amplitude: -4, period: 40, phase: 1.5707963267948966}\n",
        ),
        "task.start",
        "ball touches obstacle 'rock' at t=0",
        "start:",
    ),
    (
        "target-hit-by-linear-obstacle-at-horizon",
        (OSC, OSC + "      motion: {linear: {velocity: [0.4, 0.4]}}\n"),
        "task.target",
        "ball touches obstacle 'rock' at t=10 (the horizon)",
        "target:",
    ),
    (
        "target-hit-by-waypoint-obstacle-at-horizon",
        (
            OSC,
            OSC + "      motion:\n        waypoints: {times: [0, 5], offsets: [[0, 0], [4, 4]]}\n",
        ),
        "task.target",
        "ball touches obstacle 'rock' at t=10 (the horizon)",
        "target:",
    ),
    # model-level cross-field checks
    (
        "box-bounds-dimension",
        ("upper: [10, 10]}", "upper: [10]}"),
        "task.workspace.box",
        "lower and upper differ in dimension (2 vs 1)",
        "box:",
    ),
    (
        "box-lower-not-below-upper",
        ("upper: [10, 10]}", "upper: [10, 0]}"),
        "task.workspace.box",
        "lower must be < upper on every axis (not on axis 1)",
        "box:",
    ),
    (
        "workspace-both-shapes",
        (
            "    box: {lower: [0, 0], upper: [10, 10]}\n",
            "    box: {lower: [0, 0], upper: [10, 10]}\n    ball: {center: [5, 5], radius: 9}\n",
        ),
        "task.workspace",
        "workspace needs exactly one of ball, box (got 2)",
        "workspace:",
    ),
    (
        "obstacle-no-shape",
        ("      ball: {center: [5, 5], radius: 1}\n", ""),
        "task.obstacles[0]",
        "obstacle needs exactly one of ball, box (got 0)",
        "- name: rock",
    ),
    (
        "motion-empty",
        (OSC, OSC + "      motion: {}\n"),
        "task.obstacles[0].motion",
        "motion needs exactly one of oscillate, linear, waypoints (got 0)",
        "motion:",
    ),
    (
        "waypoint-times-decreasing",
        (
            OSC,
            OSC + "      motion:\n        waypoints: {times: [0, 2, 1], offsets: [[0, 0], [1, 0], "
            "[2, 0]]}\n",
        ),
        "task.obstacles[0].motion.waypoints",
        "times must be strictly increasing (times[2] = 1.0 after 2.0)",
        "waypoints:",
    ),
    (
        "waypoint-lengths",
        (OSC, OSC + "      motion:\n        waypoints: {times: [0, 2], offsets: [[0, 0]]}\n"),
        "task.obstacles[0].motion.waypoints",
        "times and offsets differ in length (2 vs 1)",
        "waypoints:",
    ),
    (
        "waypoint-ragged-offsets",
        (OSC, OSC + "      motion:\n        waypoints: {times: [0, 2], offsets: [[0, 0], [1]]}\n"),
        "task.obstacles[0].motion.waypoints",
        "every offset must have the same dimension",
        "waypoints:",
    ),
]


@pytest.mark.parametrize(
    ("edits", "field", "fragment", "marker"),
    [c[1:] for c in SEMANTIC_CASES],
    ids=[c[0] for c in SEMANTIC_CASES],
)
def test_semantic_check_fails_with_file_line_field(
    edits: tuple[str, ...], field: str, fragment: str, marker: str, tmp_path: Path
) -> None:
    text = edit(*edits)
    problems = problems_of(text, tmp_path)
    line = (
        line_of(text, marker) if "\n" not in marker else text[: text.index(marker)].count("\n") + 1
    )
    assert_problem(problems, tmp_path / "spec.yaml", line, field, fragment)


def test_obstacles_that_move_away_or_arrive_later_are_fine(tmp_path: Path) -> None:
    """Start is checked at t=0 only and target at t=t_c only (the tube handles the rest)."""
    text = edit(
        OSC,
        # covers the target at t=0 and the start at t=t_c, but neither at the time it matters
        "      ball: {center: [9, 9], radius: 1}\n"
        "      motion: {linear: {velocity: [-0.8, -0.8]}}\n",
    )
    (tmp_path / "ok.yaml").write_text(text)
    assert load_spec(tmp_path / "ok.yaml").task.obstacles[0].motion.kind == "linear"


def test_geometry_checks_are_skipped_when_dimensions_disagree() -> None:
    spec = load_spec_text(BASE)
    bad = spec.model_copy(
        update={
            "task": spec.task.model_copy(
                update={"target": spec.task.target.model_copy(update={"center": (9.0, 9.0, 9.0)})}
            )
        }
    )
    problems = semantic_problems(bad)  # must not raise on the 3-vs-2 mismatch
    assert [loc for loc, _ in problems] == [("task", "target", "center")]


# ----------------------------------------------------------------------------------------
# Messages: unknown keys, several errors together, lines
@pytest.mark.parametrize(
    ("old", "new", "field", "fragment"),
    [
        ("version: 1", "versoin: 1", "versoin", "unknown key 'versoin' (did you mean 'version'?)"),
        ("  horizon: 10.0", "  horizon: 10.0\n  horizn: 3", "task.horizn", "'horizon'?"),
        ("radius: 1}", "radius: 1, raduis: 2}", "task.obstacles[0].ball.raduis", "'radius'?"),
        (
            "plant: single_integrator",
            "plant: single_integrator\n  disturbanse: {}",
            "system.disturbanse",
            "(did you mean 'disturbance'?)",
        ),
        ("system:\n", "tube:\n  hiden: [8]\nsystem:\n", "tube.hiden", "(did you mean 'hidden'?)"),
        ("system:\n", "controller:\n  gain: [1]\nsystem:\n", "controller.gain", "'gains'?"),
        ("version: 1", "version: 1\nzzz: 1", "zzz", "(valid: controller, description, name,"),
    ],
)
def test_unknown_keys_did_you_mean(
    old: str, new: str, field: str, fragment: str, tmp_path: Path
) -> None:
    text = edit(old, new)
    problems = problems_of(text, tmp_path)
    key = field.rsplit(".", 1)[-1].split("]")[-1]
    assert_problem(problems, tmp_path / "spec.yaml", line_of(text, key + ":"), field, fragment)


def test_several_errors_are_reported_together(tmp_path: Path) -> None:
    text = edit(
        "horizon: 10.0",
        "horizon: -2",
        "radius: 1}",
        "radius: .nan}",
        "plant: single_integrator",
        "plant: 7",
        "min_radius: 0.2",
        "min_radius: 0.2\n  colour: red",
    )
    problems = problems_of(text, tmp_path)
    f = tmp_path / "spec.yaml"
    assert len(problems) == 4
    assert_problem(problems, f, 3, "task.horizon", "must be > 0 (got -2)")
    assert_problem(problems, f, 9, "task.colour", "unknown key 'colour'")
    assert_problem(problems, f, 12, "task.obstacles[0].ball.radius", "finite number (got nan)")
    assert_problem(problems, f, 14, "system.plant", "must be a string (got 7)")
    assert [p[1] for p in problems] == sorted(p[1] for p in problems)  # in file order


def test_several_semantic_errors_are_reported_together(tmp_path: Path) -> None:
    text = edit(
        "min_radius: 0.2",
        "min_radius: 0.7",
        "plant: single_integrator",
        "plant: hovercraft",
        "start: {center: [1, 1]",
        "start: {center: [5, 4.2]",
    )
    problems = problems_of(text, tmp_path)
    fields = sorted(p[2] for p in problems)
    assert fields == ["system.plant", "task.min_radius", "task.min_radius", "task.start"]


def test_lines_in_block_style_and_lists(tmp_path: Path) -> None:
    text = """\
version: 1

# comments and blank lines count
task:
  horizon: 10
  workspace:
    box:
      lower:
        - 0
        - 0
      upper:
        - 10
        - ten
  start:
    center: [1, 1]
    radius: 0.5
  target:
    center:
      - 9
      - 9
    radius: -1
  min_radius: 0.2
  obstacles:
    - name: a
      ball: {center: [5, 5], radius: 1}
    -
      name: b
      box:
        lower: [3, 3]
        upper: [4, 4]
      motion:
        oscillate:
          axis: 1
          amplitude: 1
          period: 0
system:
  plant: single_integrator
"""
    problems = problems_of(text, tmp_path)
    f = tmp_path / "spec.yaml"
    assert_problem(problems, f, 13, "task.workspace.box.upper[1]", "must be a number (got 'ten')")
    assert_problem(problems, f, 21, "task.target.radius", "must be > 0 (got -1)")
    assert_problem(problems, f, 35, "task.obstacles[1].motion.oscillate.period", "must be > 0")
    assert len(problems) == 3


def test_missing_field_points_at_its_parent(tmp_path: Path) -> None:
    text = edit("  start: {center: [1, 1], radius: 0.5}\n", "  start:\n    center: [1, 1]\n")
    problems = problems_of(text, tmp_path)
    assert_problem(
        problems,
        tmp_path / "spec.yaml",
        line_of(text, "start:"),
        "task.start.radius",
        "required field is missing",
    )


def test_union_field_gets_one_message(tmp_path: Path) -> None:
    text = edit("system:\n", "tube:\n  collocation_points: -5\nsystem:\n")
    problems = problems_of(text, tmp_path)
    assert len(problems) == 1
    line = line_of(text, "collocation_points:")
    assert_problem(problems, tmp_path / "spec.yaml", line, "tube.collocation_points", "'auto'")
    assert "(got -5)" in problems[0][3]


def test_exponent_without_dot_is_a_number(tmp_path: Path) -> None:
    text = edit("system:\n", "simulation: {dt: 1e-3}\nsystem:\n")
    (tmp_path / "s.yaml").write_text(text)
    assert load_spec(tmp_path / "s.yaml").simulation.dt == 1e-3


def test_duplicate_keys_all_reported(tmp_path: Path) -> None:
    text = edit(
        "version: 1",
        "version: 1\nversion: 1",
        "min_radius: 0.2",
        "min_radius: 0.2\n  min_radius: 0.3",
    )
    problems = problems_of(text, tmp_path)
    assert [(p[1], p[2]) for p in problems] == [(2, "version"), (10, "task.min_radius")]
    assert "first defined on line 1" in problems[0][3]


def test_strings_that_look_like_numbers_get_a_hint(tmp_path: Path) -> None:
    problems = problems_of(edit("horizon: 10.0", 'horizon: "10"'), tmp_path)
    assert_problem(problems, tmp_path / "spec.yaml", 3, "task.horizon", "write it without quotes")


@pytest.mark.parametrize("value", ['"yes"', "1", "0", '"true"'])
def test_booleans_are_strict(tmp_path: Path, value: str) -> None:
    text = edit("system:\n", f"tube: {{lbfgs: {value}}}\nsystem:\n")
    problems = problems_of(text, tmp_path)
    assert_problem(
        problems, tmp_path / "spec.yaml", line_of(text, "lbfgs"), "tube.lbfgs", "true or false"
    )


# ----------------------------------------------------------------------------------------
# Names, hashing
def test_name_defaults_to_file_stem(tmp_path: Path) -> None:
    (tmp_path / "my-task.v2.yaml").write_text(BASE)
    assert load_spec(tmp_path / "my-task.v2.yaml").name == "my-task.v2"
    (tmp_path / "named.yaml").write_text("name: explicit\n" + BASE)
    assert load_spec(tmp_path / "named.yaml").name == "explicit"
    (tmp_path / "null.yaml").write_text("name: null\n" + BASE)
    assert load_spec(tmp_path / "null.yaml").name == "null"
    assert load_spec_text(BASE).name is None


def test_sha256_ignores_formatting_and_comments() -> None:
    block = """\
# a comment
version: 1
system:   # order of keys does not matter
  plant: single_integrator
task:
  min_radius: 0.20
  horizon: 10          # seconds
  target:
    radius: 5.0e-1
    center:
      - 9
      - 9.0
  start: {radius: 0.5, center: [1, 1]}
  workspace: {box: {upper: [10, 10], lower: [0, 0]}}
  obstacles:
    - ball: {radius: 1, center: [5, 5]}
      name: rock
tube: {}
"""
    a, b = load_spec_text(BASE), load_spec_text(block)
    assert a == b
    assert spec_sha256(a) == spec_sha256(b)
    c = load_spec_text(edit("radius: 1}", "radius: 1.0000001}"))
    assert spec_sha256(c) != spec_sha256(a)
    d = load_spec_text("description: x\n" + BASE)
    assert spec_sha256(d) != spec_sha256(a)  # the description is part of the spec
    assert len(spec_sha256(a)) == 64 and int(spec_sha256(a), 16) >= 0


def test_sha256_same_when_defaults_are_written_out() -> None:
    from pinstt_cli.spec import SimulationSpec, TubeConfig

    explicit = edit(
        "system:\n",
        f"tube: {{epochs: {TubeConfig().epochs}}}\nsimulation: {{dt: {SimulationSpec().dt!r}}}\n"
        "system:\n",
    )
    assert spec_sha256(load_spec_text(explicit)) == spec_sha256(load_spec_text(BASE))


def test_models_are_frozen() -> None:
    spec = load_spec_text(BASE)
    with pytest.raises(Exception):  # noqa: B017 - pydantic raises ValidationError
        spec.task.horizon = 3.0  # type: ignore[misc]


# ----------------------------------------------------------------------------------------
# Hypothesis: valid specs round-trip spec -> YAML -> spec
finite = {"allow_nan": False, "allow_infinity": False}


def _vec(draw: st.DrawFn, n: int, lo: float, hi: float) -> np.ndarray:
    return np.array([draw(st.floats(lo, hi, **finite)) for _ in range(n)])


@st.composite
def valid_specs(draw: st.DrawFn) -> dict[str, Any]:
    n = draw(st.integers(1, 3))
    horizon = draw(st.floats(0.1, 100, **finite))
    if draw(st.booleans()):
        lower = _vec(draw, n, -20, 20)
        upper = lower + _vec(draw, n, 2, 30)
        workspace = {"box": {"lower": lower.tolist(), "upper": upper.tolist()}}
        lim = float((upper - lower).min())

        def inside(r: float) -> list[float]:
            u = _vec(draw, n, 0, 1)
            return (lower + r + 1e-6 + u * (upper - lower - 2 * r - 2e-6)).tolist()
    else:
        cy, big = _vec(draw, n, -20, 20), draw(st.floats(2, 30, **finite))
        workspace = {"ball": {"center": cy.tolist(), "radius": big}}
        lim = 2 * big

        def inside(r: float) -> list[float]:
            d = _vec(draw, n, -1, 1)
            d = d / np.linalg.norm(d) if np.linalg.norm(d) > 1e-3 else np.eye(n)[0]
            rho = draw(st.floats(0, 1, **finite)) * (big - r) * 0.999
            return (cy + rho * d).tolist()

    rs = draw(st.floats(0.01, 0.4, **finite)) * lim / 2
    rt = draw(st.floats(0.01, 0.4, **finite)) * lim / 2
    start = {"center": inside(rs), "radius": rs}
    target = {"center": inside(rt), "radius": rt}
    task: dict[str, Any] = {
        "horizon": horizon,
        "workspace": workspace,
        "start": start,
        "target": target,
        "min_radius": min(rs, rt) * draw(st.floats(0.01, 1, **finite)),
        "obstacles": [],
    }
    for j in range(draw(st.integers(0, 5))):
        ob: dict[str, Any] = {}
        if draw(st.booleans()):
            ob["name"] = f"ob{j}-" + draw(st.text(max_size=6))
        center = _vec(draw, n, -25, 25)
        if draw(st.booleans()):
            ob["ball"] = {"center": center.tolist(), "radius": draw(st.floats(0.01, 5, **finite))}
        else:
            half = _vec(draw, n, 0.01, 5)
            ob["box"] = {"lower": (center - half).tolist(), "upper": (center + half).tolist()}
        kind = draw(st.sampled_from(["static", "oscillate", "linear", "waypoints"]))
        if kind == "oscillate":
            ob["motion"] = {
                "oscillate": {
                    "axis": draw(st.integers(0, n - 1)),
                    "amplitude": draw(st.floats(-5, 5, **finite)),
                    "period": draw(st.floats(0.1, 50, **finite)),
                    "phase": draw(st.floats(-7, 7, **finite)),
                }
            }
        elif kind == "linear":
            ob["motion"] = {"linear": {"velocity": _vec(draw, n, -2, 2).tolist()}}
        elif kind == "waypoints":
            w = draw(st.integers(1, 4))
            times = np.cumsum([draw(st.floats(0.01, 5, **finite)) for _ in range(w)]) - 1.0
            if len(np.unique(times)) < w:  # rounding merged two times
                continue
            offs = [_vec(draw, n, -3, 3).tolist() for _ in range(w)]
            ob["motion"] = {"waypoints": {"times": times.tolist(), "offsets": offs}}
        task["obstacles"].append(ob)
    task["obstacles"] = [ob for ob in task["obstacles"] if _clear(ob, task)]
    names = [ob.get("name") for ob in task["obstacles"]]
    task["obstacles"] = [
        ob
        for k, ob in enumerate(task["obstacles"])
        if "name" not in ob or names.index(ob["name"]) == k
    ]
    data: dict[str, Any] = {
        "version": 1,
        "name": draw(st.text(min_size=1, max_size=20)),
        "description": draw(st.text(max_size=40)),
        "task": task,
        "system": {
            "plant": draw(st.sampled_from(plant_names())),
            "disturbance": {
                "kind": draw(st.sampled_from(["none", "constant", "sinusoid", "uniform"])),
                "bound": draw(st.floats(0, 1, **finite)),
            },
        },
    }
    if draw(st.booleans()):
        data["system"]["initial_state"] = _vec(draw, draw(st.integers(n, 2 * n)), -5, 5).tolist()
    if draw(st.booleans()):
        data["tube"] = {
            "hidden": draw(st.lists(st.integers(1, 64), min_size=1, max_size=4)),
            "activation": draw(st.sampled_from(["tanh", "softplus", "sin"])),
            "epochs": draw(st.integers(1, 10_000)),
            "learning_rate": draw(st.floats(1e-5, 1, **finite)),
            "seed": draw(st.integers(0, 2**31)),
        }
    if draw(st.booleans()):
        data["controller"] = {
            "gains": draw(st.lists(st.floats(0.01, 10, **finite), min_size=1, max_size=4))
        }
    if draw(st.booleans()):
        data["simulation"] = {
            "dt": draw(st.floats(1e-5, 0.1, **finite)),
            "rollouts": draw(st.integers(1, 10)),
            "seed": draw(st.integers(0, 1000)),
        }
    return _repair(data)


def _repair(data: dict[str, Any]) -> dict[str, Any]:
    """Drop optional settings outside ``task`` that a plant or trainer refuses.

    The task geometry is generated valid by construction (a problem there fails the test);
    the other sections belong to stages that may add their own checks (e.g. the number of
    controller gains of a plant), so a setting they refuse is left at its default instead.
    """
    for _ in range(4):
        try:
            spec_from_dict(data)
            return data
        except SpecError as exc:
            fields = [p[2] for p in exc.problems]
        if any(not f or f.startswith(("task", "version", "name", "description")) for f in fields):
            return data  # let the test fail on it
        if "system.plant" in fields:  # e.g. a 2-D plant for a 1-D task: pick one that fits
            for plant in plant_names():
                data["system"]["plant"] = plant
                try:
                    spec_from_dict(data)
                    break
                except SpecError as exc:
                    if "system.plant" not in [p[2] for p in exc.problems]:
                        break
            continue
        for f in fields:
            section, _, key = f.partition(".")
            key = key.split(".")[0].split("[")[0]
            if key and key in data.get(section, {}) and key != "plant":
                del data[section][key]
            elif section != "system":
                data.pop(section, None)
    return data


def _clear(ob: dict[str, Any], task: dict[str, Any]) -> bool:
    """Whether the obstacle leaves the start clear at t=0 and the target at the horizon."""
    from pinstt_cli.spec import ObstacleSpec

    spec = ObstacleSpec.model_validate(ob)
    for key, t in (("start", 0.0), ("target", task["horizon"])):
        c = np.asarray(task[key]["center"])
        if geometry.point_obstacle_distance(c, spec, t) - task[key]["radius"] <= 1e-9:
            return False
    return True


ROUND_TRIP = settings(
    max_examples=50, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True
)


@ROUND_TRIP
@given(valid_specs())
def test_round_trip_spec_yaml_spec(data: dict[str, Any]) -> None:
    spec = spec_from_dict(data)
    assert semantic_problems(spec) == []
    text = spec_to_yaml(spec)
    again = load_spec_text(text, "<round-trip>")
    assert again == spec
    assert spec_sha256(again) == spec_sha256(spec)
    assert spec_to_dict(again) == spec_to_dict(spec)
    # the user's own YAML (before defaults are filled in) gives the same spec too, written by
    # PyYAML's pure emitter: it folds long quoted strings with backslash continuations, which
    # libyaml's does not, and those must reach pinstt's reader and its line map too
    user = load_spec_text(yaml.safe_dump(data, sort_keys=False))
    assert spec_sha256(user) == spec_sha256(spec)
    # and the JSON form embedded in artifacts
    assert spec_from_dict(json.loads(json.dumps(spec_to_dict(spec)))) == spec


def test_spec_to_yaml_keeps_line_break_characters() -> None:
    """PyYAML with allow_unicode=True writes U+0085 raw and reads it back as a space; the
    ASCII-escaped output of spec_to_yaml keeps every character (keep it that way)."""
    spec = load_spec_text('description: "a\\Nb\\Lc\\Pd\\x00e"\n' + BASE)
    assert spec.description == "a\x85b\u2028c\u2029d\x00e"
    assert load_spec_text(spec_to_yaml(spec)) == spec
    assert spec_to_yaml(spec).isascii()


@settings(ROUND_TRIP, max_examples=25)
@given(valid_specs())
def test_round_trip_through_a_file(data: dict[str, Any]) -> None:
    import tempfile

    spec = spec_from_dict(data)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "task.yaml"
        path.write_text(spec_to_yaml(spec), encoding="utf-8")
        assert load_spec(path) == spec
    assert spec.dim == len(data["task"]["start"]["center"])
    assert all(math.isfinite(v) for v in spec.task.start.center)


# ----------------------------------------------------------------------------------------
# docs/spec.md documents every field of the models, with the model's default
def _field_paths(model: type[BaseModel], prefix: str = "") -> list[tuple[str, Any, Any]]:
    """(dotted path, FieldInfo, nested model or None) for every field, recursively."""
    from pinstt_cli.spec.messages import inner_model

    out = []
    for name, info in model.model_fields.items():
        path = f"{prefix}{info.alias or name}"  # the name the user writes (`from`)
        inner = inner_model(info.annotation)
        out.append((path, info, inner))
        if inner is not None:
            ann = info.annotation  # a list of sub-models, optional or not (task.visits)
            many = typing.get_origin(ann) is tuple or any(
                typing.get_origin(a) is tuple for a in typing.get_args(ann)
            )
            out += _field_paths(inner, f"{path}[]." if many else f"{path}.")
    return out


def _doc_rows() -> dict[str, list[str]]:
    """Table rows of docs/spec.md whose first cell is a backticked field path."""
    rows = {}
    for line in (ROOT / "docs" / "spec.md").read_text(encoding="utf-8").splitlines():
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line.strip().strip("|"))]
        if line.startswith("|") and cells and cells[0].startswith("`") and cells[0].endswith("`"):
            rows[cells[0].strip("`")] = cells
    return rows


def _yaml_default(value: Any) -> str:
    value = json.loads(json.dumps(value, default=lambda o: o.model_dump(mode="json")))
    return yaml.safe_dump(value, default_flow_style=True).strip().removesuffix("...").strip()


def test_docs_spec_md_lists_every_field_with_its_default() -> None:
    rows = _doc_rows()
    missing, wrong = [], []
    for path, info, inner in _field_paths(Spec):
        if path not in rows:
            missing.append(path)
            continue
        if inner is not None or path == "version":
            continue  # sections and sub-models: their fields carry the defaults
        cell = rows[path][2] if len(rows[path]) > 2 else ""
        if info.is_required():
            if "required" not in cell:
                wrong.append(f"{path}: default column should say 'required' (got {cell!r})")
        else:
            want = _yaml_default(info.get_default(call_default_factory=True))
            if cell.strip("`") != want and f"`{want}`" not in cell:
                wrong.append(f"{path}: default column {cell!r}, the model says `{want}`")
    assert not missing, f"fields missing from docs/spec.md: {missing}"
    assert not wrong, "\n".join(wrong)
    known = {p for p, _, _ in _field_paths(Spec)}
    stale = [p for p in rows if p not in known]
    assert not stale, f"docs/spec.md documents fields the models do not have: {stale}"


def test_model_defaults_made_without_validation_are_the_validated_ones() -> None:
    """The model defaults made by model_construct() (spec.fields._Model: nothing built at
    import) equal the models validated from nothing, field by field and dumped."""
    from pydantic import BaseModel

    from pinstt_cli.spec import model, plant_models

    seen = 0
    for module in (model, plant_models):
        for cls in vars(module).values():
            if not (isinstance(cls, type) and issubclass(cls, BaseModel)):
                continue
            for name, info in cls.model_fields.items():
                default = info.default
                if isinstance(default, BaseModel):
                    seen += 1
                    fresh = type(default)()
                    assert default == fresh, (cls.__name__, name)
                    assert default.model_dump() == fresh.model_dump(), (cls.__name__, name)
    assert seen >= 7


def test_importing_the_spec_builds_no_model() -> None:
    """defer_build: importing the spec builds no validator (it is built at the first spec
    loaded), and a spec loaded then validates and hashes as before."""

    code = (
        "import pinstt_cli.spec as s\n"
        "print(s.Spec.__pydantic_complete__)\n"
        "spec = s.load_spec('specs/omnibot-dynamic.yaml')\n"
        "again = s.spec_from_dict(s.spec_to_dict(spec))\n"
        "print(s.Spec.__pydantic_complete__, s.spec_sha256(spec) == s.spec_sha256(again))\n"
    )
    res = run_python(code, cwd=ROOT)
    assert res.returncode == 0, res.stderr
    assert res.stdout.split() == ["False", "True", "True"]
