"""Reading a spec: ``load_spec(path)`` is the only way a spec enters pinstt.

It parses the YAML safely (:mod:`.yaml_reader`: no duplicate keys, no alias bombs, bounded
size), validates it with pydantic (:mod:`.messages` words the errors: unknown keys get a "did you
mean"), runs the semantic checks of :mod:`.checks`, and raises one
:class:`~pinstt_cli.errors.SpecError` that lists every problem as ``file:line: field: message``.
Also the canonical form: plain data, the hash and the YAML round trip.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from ..errors import SpecError
from .checks import semantic_problems
from .field_paths import by_line, path_str
from .messages import line_for, pydantic_problems
from .model import BoxSpec, Spec, WorkspaceSpec


# ----------------------------------------------------------------------------------------
# Canonical form, hashing, YAML round trip
def spec_to_dict(spec: Spec) -> dict[str, Any]:
    """The spec as plain JSON data (tuples become lists), every default filled in.

    A spec without ``task.map`` has no ``map`` key (so its form and hash are those of specs
    before maps existed); with one, ``task.map.resolved`` holds the resolved map (the sha256
    of its files and its boxes), which makes the data self-contained: :func:`spec_from_dict`
    needs no map file. Every field of :data:`V1_ADDITIONS` is left out the same way when it
    is null, so a spec that does not use it keeps its hash.
    """
    out = spec.model_dump(mode="json")
    for section, key in V1_ADDITIONS:
        if out[section].get(key, ...) is None:
            del out[section][key]
    lip = out["tube"]["lipschitz"]
    if lip.get("acceleration", ...) is None:  # an addition to v1 (tube.lipschitz)
        del lip["acceleration"]
    task = out["task"]
    _drop_null_items(task)
    end = spec.task.end_choice  # the end training chose is not the user's: left out (issue 27)
    if end is not None and end[0] == "free":
        task.pop("target", None)
    elif end is not None:
        task["target"] = {"any_of": task["target"]["any_of"]}
    for key in MAP_V1_ADDITIONS:  # a map_server YAML's map keeps its form and hash
        if "map" in task and task["map"].get(key, ...) is None:
            del task["map"][key]
    if "map" in task and spec.task.grid_map is not None:
        task["map"]["resolved"] = spec.task.grid_map.to_dict()
    return out


# Fields added to spec v1 after its release, as (section, key): null means "not used", and
# a null one is absent from the canonical form (every existing spec keeps its meaning and hash).
V1_ADDITIONS: tuple[tuple[str, str], ...] = (
    ("task", "map"),
    ("system", "input_limits"),
    ("system", "footprint_radius"),
    ("task", "visits"),
    ("task", "agents"),
    ("task", "separation"),
    ("task", "start"),  # null only in a fleet (task.agents)
    ("task", "target"),
    ("simulation", "surprises"),  # read by simulate (docs/replan.md)
    ("simulation", "sensing"),
    ("simulation", "replan"),
)


# Fields added inside the items of task's lists and mappings after their release, left out
# when null: (key of task, field); a list's items each.
ITEM_V1_ADDITIONS: tuple[tuple[str, str], ...] = (
    ("workspace", "union"),
    ("obstacles", "until"),
    ("visits", "any_of"),
    ("visits", "hold"),
    ("target", "any_of"),  # a ball target: {center, radius} as before (issue 27)
    ("target", "center"),  # null only with any_of
    ("target", "radius"),
)


def _drop_null_items(task: dict[str, Any]) -> None:
    for key, field in ITEM_V1_ADDITIONS:
        value = task.get(key)
        for item in value if isinstance(value, list) else [value]:
            if isinstance(item, dict) and item.get(field, ...) is None:
                del item[field]


# Fields added to task.map after its release (a MovingAI .map's placement), left out when null.
MAP_V1_ADDITIONS: tuple[str, ...] = ("resolution", "origin", "bounds")


def spec_sha256(spec: Spec) -> str:
    """sha256 of the canonical JSON of the spec: formatting and comments do not change it."""
    text = json.dumps(spec_to_dict(spec), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def spec_to_yaml(spec: Spec) -> str:
    import yaml  # imported where YAML is written or read, not with the spec

    return yaml.safe_dump(spec_to_dict(spec), sort_keys=False)


def spec_from_dict(data: Any, source: str = "<spec>") -> Spec:
    """Validate plain data (e.g. the spec embedded in a checkpoint) into a Spec.

    A map comes from ``task.map.resolved`` (what :func:`spec_to_dict` writes), never from
    the map's files.
    """
    return _validate(data, source, lines={}, embedded=True)


def spec_json_schema() -> dict[str, Any]:
    schema = Spec.model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "pinstt T-RAS spec (version 1)"
    return schema


def load_spec(path: str | Path) -> Spec:
    """Read, parse and validate a spec file. Raises SpecError listing every problem.

    The spec's ``name`` defaults to the file's stem.
    """
    from .yaml_reader import parse_yaml, read_spec_text

    p = Path(path)
    text = read_spec_text(p)
    data, lines = parse_yaml(text, str(p))
    if data.get("name") is None and p.stem:
        data = {**data, "name": p.stem}
    return _validate(data, str(p), lines, base=p.parent)


def load_spec_text(text: str, source: str = "<string>", base: str | Path | None = None) -> Spec:
    """Parse and validate spec text; a ``task.map.file`` is relative to ``base`` (default:
    the current directory)."""
    from .yaml_reader import parse_yaml

    data, lines = parse_yaml(text, source)
    return _validate(data, source, lines, base=Path(base) if base is not None else None)


def _pop_resolved(data: Any) -> tuple[Any, Any]:
    """(data without task.map.resolved, the resolved map's data or None)."""
    task = data.get("task") if isinstance(data, dict) else None
    m = task.get("map") if isinstance(task, dict) else None
    if not isinstance(m, dict) or "resolved" not in m:
        return data, None
    m = dict(m)
    resolved = m.pop("resolved")
    return {**data, "task": {**task, "map": m}}, resolved


def _with_map(
    spec: Spec, source: str, lines: dict, base: Path | None, embedded: bool, resolved: Any
) -> Spec:
    """The spec with its map resolved (from the files, or from embedded data) and the default
    workspace (the map's extent) filled in."""
    from .occupancy import GridMap, load_grid_map

    m = spec.task.map
    at = (source, line_for(lines, ("task", "map", "file")), "task.map.file", "")
    if embedded:
        if resolved is None:
            raise SpecError([(source, None, "task.map", "the embedded spec has no resolved map")])
        try:
            grid = GridMap.from_dict(m.file, resolved)
        except ValueError as exc:
            raise SpecError([(source, None, "task.map.resolved", str(exc))]) from None
    else:
        path = Path(m.file).expanduser()
        path = path if path.is_absolute() else (base or Path.cwd()) / path
        grid = load_grid_map(
            path,
            file=m.file,
            unknown=m.unknown,
            inflate=m.inflate,
            at=at,
            resolution=m.resolution,
            origin=m.origin,
        )
    ws = None
    if spec.task.workspace is None:  # the map's extent: its image, or its known cells
        lower, upper = grid.lower_corner, grid.upper_corner
        if m.bounds == "known" and grid.known is not None:
            lower, upper = grid.known[:2], grid.known[2:]
        ws = WorkspaceSpec(box=BoxSpec(lower=lower, upper=upper))
    return spec.model_copy(update={"task": spec.task.with_grid(grid, ws)})


def _validate(
    data: Any,
    source: str,
    lines: dict[tuple[Any, ...], int],
    base: Path | None = None,
    embedded: bool = False,
) -> Spec:
    resolved = None
    if embedded:
        data, resolved = _pop_resolved(data)
    try:
        spec = Spec.model_validate(data)
    except ValidationError as exc:
        raise SpecError(by_line(pydantic_problems(exc, data, source, lines))) from None
    if spec.task.map is not None:
        spec = _with_map(spec, source, lines, base, embedded, resolved)
    problems = [
        (source, line_for(lines, loc), path_str(loc), msg) for loc, msg in semantic_problems(spec)
    ]
    if problems:
        raise SpecError(by_line(problems))
    return spec
