"""The foundation of the CLI: validate, schema, start-up cost, and the example specs."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import jsonschema
import numpy as np
import pytest
import yaml
from fleet_helpers import single_robot
from process_helpers import run_python
from typer.testing import CliRunner

from pinstt_cli.cli import app
from pinstt_cli.geometry import Obstacles
from pinstt_cli.spec import load_spec, spec_json_schema

ROOT = Path(__file__).resolve().parent.parent
SPECS = sorted((ROOT / "specs").glob("*.yaml"))
# the fleet specs (FLEET_SPECS) have no task.start: the tests below that read it leave them out
SINGLE = single_robot(SPECS)
SCHEMA_FILE = ROOT / "docs" / "spec.schema.json"
HEAVY = ("torch", "matplotlib", "mcap")


def run(*args: str) -> tuple[int, str]:
    result = CliRunner().invoke(app, list(args))
    assert "Traceback" not in result.output
    return result.exit_code, result.output


# ----------------------------------------------------------------------------------------
# validate
def test_there_are_example_specs() -> None:
    names = {p.stem for p in SPECS}
    assert {"omnibot-dynamic", "quadrotor-static"} <= names and len(SPECS) >= 4


def test_validate_all_example_specs() -> None:
    code, out = run("validate", *map(str, SPECS))
    assert code == 0, out
    rows = out.splitlines()
    assert len(rows) == len(SPECS)  # one summary line per file, nothing else
    for path, row in zip(SPECS, rows, strict=True):
        assert row.startswith(f"valid   {path}: {path.stem}, n=")
        assert "sha256 " in row


def test_validate_bad_spec_exits_2_and_names_the_problem(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text(SINGLE[0].read_text().replace("horizon: 10.0", "horizon: -1.0"))
    code, out = run("validate", str(bad))
    assert code == 2
    assert f"{bad}:" in out and "task.horizon: must be > 0 (got -1.0)" in out
    assert out.splitlines()[-1] == f"invalid {bad} (1 problem(s))"


def test_validate_needs_an_argument() -> None:
    code, out = run("validate")
    assert code == 2 and "Missing argument" in out


def test_version() -> None:
    from pinstt_cli import __version__

    code, out = run("--version")
    assert code == 0 and out.strip() == f"pinstt {__version__}"


# ----------------------------------------------------------------------------------------
# schema
def test_schema_prints_the_json_schema() -> None:
    code, out = run("schema")
    assert code == 0
    schema = json.loads(out)
    assert schema == json.loads(json.dumps(spec_json_schema()))
    jsonschema.Draft202012Validator.check_schema(schema)
    assert set(schema["required"]) == {"task", "system"}


def test_docs_schema_file_is_current() -> None:
    """docs/spec.schema.json must be regenerated whenever the spec models change."""
    code, out = run("schema")
    assert code == 0
    assert SCHEMA_FILE.exists(), "run: .venv/bin/pinstt schema -o docs/spec.schema.json"
    assert SCHEMA_FILE.read_text(encoding="utf-8") == out, (
        "docs/spec.schema.json is stale; run: .venv/bin/pinstt schema -o docs/spec.schema.json"
    )


def test_schema_accepts_the_examples_and_rejects_typos() -> None:
    validator = jsonschema.Draft202012Validator(json.loads(SCHEMA_FILE.read_text()))
    for path in SPECS:
        data = yaml.safe_load(path.read_text())
        assert not list(validator.iter_errors(data)), path
        assert "yaml-language-server: $schema=../docs/spec.schema.json" in path.read_text()
    data = yaml.safe_load(SPECS[0].read_text())
    data["task"]["horizn"] = data["task"].pop("horizon")
    assert list(validator.iter_errors(data))


def test_schema_output_file(tmp_path: Path) -> None:
    out = tmp_path / "new" / "folder" / "schema.json"
    code, text = run("schema", "-o", str(out))
    assert code == 0 and f"wrote {out}" in text
    assert json.loads(out.read_text()) == json.loads(run("schema")[1])
    assert [p.name for p in out.parent.iterdir()] == ["schema.json"]  # no temporary left
    code, text = run("schema", "-o", str(tmp_path))  # a directory: refused
    assert code == 2 and "is an existing directory" in text


# ----------------------------------------------------------------------------------------
# Start-up: no heavy imports, fast --help
def _python(code: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}
    return run_python(code, cwd=ROOT, env=env, timeout=60)


COMMANDS = sorted(c.name or c.callback.__name__.replace("_", "-") for c in app.registered_commands)


ARGVS = [["--help"], ["validate", *map(str, SPECS)], ["schema"]] + [[c, "--help"] for c in COMMANDS]


def test_cli_does_not_import_heavy_modules() -> None:
    """One fresh interpreter: `import pinstt_cli` (and its load_spec), then each command line
    in turn, the heavy modules listed after each. None may appear: a command that imported one
    is named (and every later line would list it too). Right after `import pinstt_cli`, before
    anything else of the package is imported (as a fresh ``python -m pinstt_cli`` finds it),
    the package's ``__main__`` runs as ``python -m pinstt_cli --help`` would (runpy, the
    machinery of ``-m``): the help with its commands and exit codes, exit 0 (issue 23: one
    interpreter start for both, 0.5 s of CPU less)."""
    code = f"""
import sys
HEAVY = {HEAVY!r}

def heavy():
    return sorted(m for m in sys.modules if m.split(".")[0] in HEAVY)

import pinstt_cli
print("HEAVY import pinstt_cli:", heavy())
import runpy
sys.argv = ["pinstt_cli", "--help"]
print("MODULE HELP", flush=True)
try:
    runpy.run_module("pinstt_cli", run_name="__main__", alter_sys=True)  # python -m pinstt_cli
except SystemExit as exc:
    print("MODULE EXIT", exc.code, flush=True)
pinstt_cli.load_spec
print("HEAVY load_spec:", heavy())
from pinstt_cli.cli import app
for argv in {ARGVS!r}:
    try:
        app(argv, prog_name="pinstt")
    except SystemExit as exc:
        assert exc.code in (0, None), (argv, exc.code)
    print("HEAVY", " ".join(argv[:2])[:40] + ":", heavy(), flush=True)
"""
    proc = _python(code)
    assert proc.returncode == 0, proc.stderr
    rows = [ln for ln in proc.stdout.splitlines() if ln.startswith("HEAVY")]
    assert len(rows) == 2 + len(ARGVS), proc.stdout[-2000:]
    for row in rows:
        assert row.endswith(": []"), row
    module = proc.stdout.split("MODULE HELP\n", 1)[1].split("\nHEAVY load_spec", 1)[0]
    for command in ("validate", "schema"):
        assert command in module
    assert "Exit codes" in module
    assert module.splitlines()[-1] in ("MODULE EXIT 0", "MODULE EXIT None"), module[-500:]


# ----------------------------------------------------------------------------------------
# The example specs are non-trivial: the straight line is blocked
# (a fleet's straight tubes meet each other instead)
@pytest.mark.parametrize("path", SPECS, ids=[p.stem for p in SPECS])
def test_straight_line_from_start_to_target_hits_an_obstacle(path: Path) -> None:
    spec = load_spec(path)
    task = spec.task
    if task.is_fleet:
        from pinstt_cli.learn.fleet_plan import pair_gaps, straight_tubes
        from pinstt_cli.spec import agent_specs

        t = np.linspace(0.0, task.horizon, 4001)
        c, r = straight_tubes(agent_specs(spec), t)
        gaps = pair_gaps(c, r, task.separation_m)
        assert gaps.min() < 0, f"{path.name}: the straight tubes never meet"
        hit = np.argwhere(gaps < 0)
        assert 0 < t[hit[0, 0]] < task.horizon
        return
    t = np.linspace(0.0, task.horizon, 4001)
    s = t / task.horizon
    c_s, c_t = np.asarray(task.start.center), np.asarray(task.target.center)
    center = (1 - s)[:, None] * c_s + s[:, None] * c_t  # constant speed, start to target
    radius = (1 - s) * task.start.radius + s * task.target.radius
    if task.visits:  # a mission: the straight tube misses a visit instead
        from pinstt_cli.spec.visits import Region

        def misses(v) -> bool:
            a, b = v.window
            inside = (t >= a) & (t <= b)
            m = Region.of(v).margin(center[inside], radius[inside])
            return bool(m.min() < 0) if v.mode == "during" else bool(m.max() < 0)

        assert any(misses(v) for v in task.visits), f"{path.name}: the straight tube visits all"
        return
    clearance = Obstacles.from_task(task).signed_distance(center, t) - radius[:, None]  # (T, K)
    assert clearance.min() < 0, f"{path.name}: the straight tube never touches an obstacle"
    hit = np.argwhere(clearance < 0)
    assert 0 < t[hit[0, 0]] < task.horizon  # blocked in between, not at the ends
