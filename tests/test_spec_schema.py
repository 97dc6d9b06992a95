"""The spec's JSON Schema for editors (issue 18): descriptions with units from docs/spec.md (one
source), oneOf for shapes and motions, the plant names, $id, and agreement with
``pinstt validate`` on every bad spec the schema can express."""

from __future__ import annotations

import copy
import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import jsonschema
import pytest
import yaml

from pinstt_cli.errors import SpecError
from pinstt_cli.plants import BUILTIN_PLANTS
from pinstt_cli.spec import load_spec_text, spec_from_dict, spec_json_schema
from pinstt_cli.spec.field_docs import FIELDS
from pinstt_cli.spec.json_schema import SCHEMA_ID, field_docs_from_markdown

ROOT = Path(__file__).resolve().parent.parent
SPECS = sorted((ROOT / "specs").glob("*.yaml"))
BASES = [ROOT / "specs" / f"{n}.yaml" for n in ("omnibot-dynamic", "quadrotor-static")]
FLEET = ROOT / "specs" / "fleet-swap-8.yaml"  # task.agents in place of task.start/target
SCHEMA = spec_json_schema()
VALIDATOR = jsonschema.Draft202012Validator(SCHEMA)


def schema_ok(data: Any) -> bool:
    return VALIDATOR.is_valid(data)


def validate_ok(data: Any, base: Path = ROOT / "specs") -> bool:
    """Whether ``pinstt validate`` accepts the data. Without a ``task.map`` (whose files the
    text's route reads) the data is validated as it is: what parse_yaml gives for the data's
    YAML dump is the data itself, and a YAML dump and parse per mutant was 99 % of this
    function's CPU (the same verdict on each of the 348 mutants of the three bases both ways
    when this changed; tests/test_bad_specs.py sends mutated YAML text through validate)."""
    task = data.get("task") if isinstance(data, dict) else None
    try:
        if isinstance(task, dict) and "map" not in task:
            spec_from_dict(data, "<mutant>")
        else:
            load_spec_text(yaml.safe_dump(data, sort_keys=False), "<mutant>", base=base)
    except SpecError:
        return False
    return True


def test_schema_is_valid_draft_2020_12_with_an_id() -> None:
    jsonschema.Draft202012Validator.check_schema(SCHEMA)
    assert SCHEMA["$id"] == SCHEMA_ID and "$defs" not in SCHEMA


def test_field_docs_are_generated_from_docs_spec_md() -> None:
    text = (ROOT / "docs" / "spec.md").read_text(encoding="utf-8")
    assert field_docs_from_markdown(text) == FIELDS, (
        "stale pinstt_cli/spec/field_docs.py: make schema"
    )


def _properties(node: Any, path: str = "") -> Iterator[tuple[str, dict]]:
    if isinstance(node, dict):
        for name, prop in node.get("properties", {}).items():
            yield f"{path}{name}", prop
            yield from _properties(prop, f"{path}{name}.")
        for key in ("anyOf", "oneOf", "items"):
            for child in node.get(key, []) if key != "items" else [node.get(key)]:
                yield from _properties(child, path)


def test_every_property_has_the_docs_text_with_its_unit() -> None:
    props = list(_properties(SCHEMA))
    assert len(props) > 70
    for path, prop in props:
        assert prop.get("description"), path
    described = {p: prop["description"] for p, prop in props}
    assert described["task.horizon"].startswith("t_c: the time by which the target")
    assert "Type: real > 0 (s)." in described["task.horizon"]
    assert "(m/s)" in described["tube.lipschitz.center"]
    # a oneOf branch's keys (ball / box, start / target / agents) are described too
    branch = SCHEMA["properties"]["task"]["oneOf"][1]["properties"]
    assert branch["start"]["description"].startswith("Absent (or null) in this form. S, a ball")
    # a field shared by several places is described where it is used
    assert described["task.start.center"] != described["task.obstacles.ball.center"]


def test_every_number_field_names_its_unit() -> None:
    """A number's type says its unit in parentheses, "(dimensionless)", "(count)" or "(no
    unit)" included (issue 26: a user should never guess what 0.35 means)."""
    import re

    for path, (kind, _default, _meaning) in FIELDS.items():
        if re.search(r"\b(real|reals|integer|integers)\b", kind):
            assert "(" in kind or "unit" in kind, f"{path}: {kind!r} names no unit"


def test_plant_names_are_offered_and_entry_point_plants_still_pass() -> None:
    plant = SCHEMA["properties"]["system"]["properties"]["plant"]
    assert sorted(plant["anyOf"][0]["enum"]) == sorted(BUILTIN_PLANTS)
    data = yaml.safe_load(BASES[0].read_text())
    data["system"]["plant"] = "my_company_robot"  # could be an entry point: schema says yes
    assert schema_ok(data)


# ----------------------------------------------------------------------------------------
# agreement with pinstt validate
@pytest.mark.parametrize("path", SPECS, ids=lambda p: p.stem)
def test_every_example_passes_both(path: Path) -> None:
    data = yaml.safe_load(path.read_text())
    assert schema_ok(data) and validate_ok(data, path.parent)


def _mappings(node: Any, path: tuple = ()) -> Iterator[tuple[tuple, dict]]:
    if isinstance(node, dict):
        yield path, node
        for k, v in node.items():
            yield from _mappings(v, (*path, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _mappings(v, (*path, i))


def _leaves(node: Any, path: tuple = ()) -> Iterator[tuple[tuple, Any]]:
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _leaves(v, (*path, k))
    elif isinstance(node, list) and node and not all(isinstance(v, int | float) for v in node):
        for i, v in enumerate(node):
            yield from _leaves(v, (*path, i))
    else:
        yield path, node


def _at(data: Any, path: tuple) -> Any:
    for key in path:
        data = data[key]
    return data


def _set(data: Any, path: tuple, value: Any) -> Any:
    out = copy.deepcopy(data)
    _at(out, path[:-1])[path[-1]] = value
    return out


def _mutants(data: dict) -> Iterator[tuple[str, Any]]:
    """Bad specs the schema can express, each with what is wrong."""
    for path, mapping in _mappings(data):
        out = copy.deepcopy(data)
        _at(out, path)["unknwon_key"] = 1
        yield f"unknown key in {path}", out
        for key in mapping:
            optional = key in ("name", "description", "motion", "obstacles", "version")
            if optional or (isinstance(mapping[key], dict) and key not in ("task", "system")):
                continue
            out = copy.deepcopy(data)
            del _at(out, path)[key]
            yield f"{path}.{key} removed", out
    for path, value in _leaves(data):
        if path in (("name",), ("description",)) or path[-1] == "name":
            continue
        wrong = [1, 2] if isinstance(value, str) else "text"
        yield f"{path} = {wrong!r} (was {value!r})", _set(data, path, wrong)
        if isinstance(value, int | float) and not isinstance(value, bool):
            yield f"{path} = true", _set(data, path, True)
    task = data["task"]
    ws = task["workspace"]
    fleet = "agents" in task
    n = len((task["agents"][0] if fleet else task)["start"]["center"])
    yield "empty workspace", _set(data, ("task", "workspace"), {})
    both = {"ball": {"center": [1.0] * n, "radius": 1.0}, **ws}
    yield (
        "workspace ball and box",
        _set(data, ("task", "workspace"), {**both, "box": ws.get("box")}),
    )
    start = ("task", "agents", 0, "start") if fleet else ("task", "start")
    yield "start radius -1", _set(data, (*start, "radius"), -1.0)
    yield from _fleet_mutants(data) if fleet else _one_robot_mutants(data)
    yield "horizon 0", _set(data, ("task", "horizon"), 0.0)
    yield "version 2", _set(data, ("version",), 2)
    yield "epochs 0", _set(data, ("tube",), {"epochs": 0})
    yield "hidden []", _set(data, ("tube",), {"hidden": []})
    yield "activation relu", _set(data, ("tube",), {"activation": "relu"})
    yield "plant ''", _set(data, ("system", "plant"), "")
    if task.get("obstacles"):
        obstacle = task["obstacles"][0]
        shape = {k: v for k, v in obstacle.items() if k in ("ball", "box")}
        yield "obstacle without shape", _set(data, ("task", "obstacles", 0), {"name": "x"})
        two = {
            "oscillate": {"axis": 0, "amplitude": 1.0, "period": 2.0},
            "linear": {"velocity": [1.0]},
        }
        yield "two motions", _set(data, ("task", "obstacles", 0), {**shape, "motion": two})
        yield "empty motion", _set(data, ("task", "obstacles", 0), {**shape, "motion": {}})
        ball = {"center": [1.0] * n, "radius": 0.1}
        box = {"lower": [0.0] * len(ball["center"]), "upper": [0.5] * len(ball["center"])}
        yield (
            "obstacle ball and box",
            _set(data, ("task", "obstacles", 0), {"ball": ball, "box": box}),
        )


def _one_robot_mutants(data: dict) -> Iterator[tuple[str, Any]]:
    """A one-robot spec that is neither one robot nor a fleet, or both."""
    task = data["task"]
    for key in ("start", "target"):
        out = copy.deepcopy(data)
        del out["task"][key]
        yield f"task.{key} removed", out
    agents = [{"name": f"a{k}", "start": task["start"], "target": task["target"]} for k in (0, 1)]
    yield "start, target and agents", _set(data, ("task", "agents"), agents)
    yield "separation without agents", _set(data, ("task", "separation"), 0.5)


def _fleet_mutants(data: dict) -> Iterator[tuple[str, Any]]:
    """Bad fleets the schema can express: neither or both ways, too few agents, bad agents."""
    task = data["task"]
    agent = task["agents"][0]
    yield "agents and start", _set(data, ("task", "start"), agent["start"])
    yield "agents and target", _set(data, ("task", "target"), agent["target"])
    out = copy.deepcopy(data)
    del out["task"]["agents"]
    yield "agents removed (neither way)", out
    yield "agents null (neither way)", _set(data, ("task", "agents"), None)
    yield "one agent", _set(data, ("task", "agents"), task["agents"][:1])
    yield "no agents", _set(data, ("task", "agents"), [])
    yield "agents a mapping", _set(data, ("task", "agents"), agent)
    yield "separation -1", _set(data, ("task", "separation"), -1.0)
    for key in ("name", "start", "target"):
        yield f"agent without {key}", _set(data, ("task", "agents", 0), {
            k: v for k, v in agent.items() if k != key})  # fmt: skip
    yield "agent name ''", _set(data, ("task", "agents", 0, "name"), "")
    yield "agent name 7", _set(data, ("task", "agents", 0, "name"), 7)
    yield "agent min_radius 0", _set(data, ("task", "agents", 0), {**agent, "min_radius": 0.0})
    yield "agent initial_state []", _set(data, ("task", "agents", 0), {
        **agent, "initial_state": []})  # fmt: skip
    yield "agent target without radius", _set(data, ("task", "agents", 0, "target"), {
        "center": agent["target"]["center"]})  # fmt: skip


# none left (this test found `version: true` accepted by validate: pydantic's Literal[1] took
# true as 1; spec/model.py refuses it now)
KNOWN_GAPS: set[str] = set()


@pytest.mark.parametrize("base", [*BASES, FLEET], ids=lambda p: p.stem)
def test_schema_and_validate_agree_on_every_bad_spec_the_schema_can_express(base: Path) -> None:
    data = yaml.safe_load(base.read_text())
    mutants = list(_mutants(data))
    assert len(mutants) > 60
    disagree, refused = [], 0
    for what, mutant in mutants:
        s, v = schema_ok(mutant), validate_ok(mutant, base.parent)
        refused += not s and not v
        if s != v and what not in KNOWN_GAPS:
            disagree.append(f"{what}: schema {'accepts' if s else 'refuses'}, validate "
                            f"{'accepts' if v else 'refuses'}")  # fmt: skip
    assert refused > 60
    assert not disagree, "\n".join(disagree)


@pytest.mark.parametrize(
    ("what", "path", "value"),
    [
        ("an integer written as a real", ("tube", "epochs"), 10.0),
        ("a plant that does not exist", ("system", "plant"), "no_such_plant"),
        ("a start outside the workspace", ("task", "start", "center"), [50.0, 50.0]),
    ],
)
def test_what_only_validate_can_refuse(what: str, path: tuple, value: Any) -> None:
    """docs/cli.md, "The spec's JSON Schema": JSON Schema counts 10.0 as an integer, cannot
    list plants installed later, and has no geometry; pinstt validate refuses these."""
    data = yaml.safe_load(BASES[0].read_text())
    data.setdefault("tube", {})
    mutant = _set(data, path, value)
    assert schema_ok(mutant) and not validate_ok(mutant)


@pytest.mark.parametrize(
    ("what", "path", "value"),
    [
        ("a duplicate agent name", ("task", "agents", 1, "name"), "a0"),
        ("overlapping starts", ("task", "agents", 1, "start", "center"), [8.0, 0.5]),
        ("overlapping targets", ("task", "agents", 1, "target", "center"), [-8.0, 1.0]),
        ("agents of two dimensions", ("task", "agents", 1, "target", "center"), [1.0, 2.0, 3.0]),
        ("a separation the targets do not leave", ("task", "separation"), 4.0),
        ("one initial state for a fleet", ("system", "initial_state"), [8.0, 0.0]),
        (
            "an agent's start outside the workspace",
            ("task", "agents", 2, "start", "center"),
            [0.0, 9.9],
        ),
        (
            "visits in a fleet",
            ("task", "visits"),
            [{"ball": {"center": [0, 0], "radius": 1}, "during": [1.0, 2.0]}],
        ),
    ],
)
def test_what_only_validate_can_refuse_in_a_fleet(what: str, path: tuple, value: Any) -> None:
    """Unique names, one dimension, disjoint starts and targets: checks across the agents."""
    mutant = _set(yaml.safe_load(FLEET.read_text()), path, value)
    assert schema_ok(mutant) and not validate_ok(mutant)


def test_docs_schema_file_is_this_schema() -> None:
    on_disk = json.loads((ROOT / "docs" / "spec.schema.json").read_text())
    assert on_disk == json.loads(json.dumps(SCHEMA)), "stale docs/spec.schema.json: make schema"
