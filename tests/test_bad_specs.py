"""Bad specs never crash pinstt: exit 2, a message naming file, line and field, no traceback.

The corpus lives in tests/data/bad_specs/ with the expected problems in expected.yaml; cases
that cannot be committed (a missing file, a directory, a 10 MB file) are generated here. Every
command that reads a spec is run on every case, and hypothesis mutates valid specs at random.
"""

from __future__ import annotations

import copy
import tempfile
from pathlib import Path
from typing import Any

import pytest
import typer
import yaml
from fleet_helpers import single_robot
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from pinstt_cli.cli import app
from pinstt_cli.errors import SpecError
from pinstt_cli.spec import MAX_SPEC_BYTES, load_spec

ROOT = Path(__file__).resolve().parent.parent
CORPUS_DIR = ROOT / "tests" / "data" / "bad_specs"
EXPECTED: dict[str, list[list[Any]]] = yaml.safe_load(
    (CORPUS_DIR / "expected.yaml").read_text(encoding="utf-8")
)
CORPUS = sorted(p.name for p in CORPUS_DIR.iterdir() if p.name != "expected.yaml")
EXAMPLE_SPECS = sorted((ROOT / "specs").glob("*.yaml"))

# Commands whose input is a spec given as the first positional argument. The test below checks
# this list against the commands registered in the Typer app: a registered command with a
# positional spec argument (named spec/specs/spec_path, or shown as SPEC) that is missing here
# fails the test, and a command listed here is skipped only while it is not registered at all.
SPEC_COMMANDS = ("validate", "train", "run")
SPEC_ARGUMENT_NAMES = ("spec", "specs", "spec_path", "spec_paths")  # or metavar SPEC


_MODULE_FOLDER: list[Path] = []  # this module's own temporary folder, while its tests run


@pytest.fixture(scope="module", autouse=True)
def _module_folder(tmp_path_factory: pytest.TempPathFactory) -> Any:
    _MODULE_FOLDER.append(tmp_path_factory.mktemp("bad_specs"))
    yield
    _MODULE_FOLDER.pop()


def _generated(kind: str, tmp: Path) -> tuple[Path, list[list[Any]]]:
    """Bad inputs that are not committed: returns (path, expected problems)."""
    if kind == "missing-file":
        return tmp / "no-such-spec.yaml", [[None, "", "no such file"]]
    if kind == "directory":
        d = tmp / "a-folder.yaml"
        d.mkdir()
        return d, [[None, "", "is a directory, not a spec file"]]
    if kind == "ten-megabytes":  # written once per module (7 tests read it: 10 MB each)
        p = _MODULE_FOLDER[-1] / "huge.yaml"
        if not p.exists():
            good = (EXAMPLE_SPECS[0]).read_text(encoding="utf-8")
            filler = "# " + "x" * 1021 + "\n"  # 1 KiB of comment per line: valid YAML, huge
            p.write_text(good + filler * (10 * 1024), encoding="utf-8")
        assert p.stat().st_size > 10 * 1024 * 1024 > MAX_SPEC_BYTES
        return p, [[None, "", "file is too large for a spec"]]
    raise AssertionError(kind)


GENERATED = ("missing-file", "directory", "ten-megabytes")
CASES = [*CORPUS, *(f"generated:{g}" for g in GENERATED)]


def _case(name: str, tmp: Path) -> tuple[Path, list[list[Any]]]:
    if name.startswith("generated:"):
        return _generated(name.split(":", 1)[1], tmp)
    return CORPUS_DIR / name, EXPECTED[name]


def _prefix(path: Path, line: int | None, field: str) -> str:
    where = f"{path}:{line}" if line is not None else f"{path}"
    return f"{where}: {field}: " if field else f"{where}: "


def _assert_reported(output: str, path: Path, expected: list[list[Any]]) -> None:
    assert "Traceback" not in output, output
    assert "internal error" not in output, output
    for line, field, fragment in expected:
        hits = [row for row in output.splitlines() if _prefix(path, line, field) in row]
        assert hits, f"no line starting {_prefix(path, line, field)!r} in:\n{output}"
        assert any(fragment in row for row in hits), f"{fragment!r} not in {hits}"


# ----------------------------------------------------------------------------------------
# The corpus itself
def test_corpus_is_large_and_every_file_has_an_expectation() -> None:
    assert len(CORPUS) >= 30
    assert set(EXPECTED) == set(CORPUS), "expected.yaml and the corpus files disagree"
    for name, problems in EXPECTED.items():
        assert problems, name
        for line, field, fragment in problems:
            assert line is None or (isinstance(line, int) and line >= 1), name
            assert isinstance(field, str) and isinstance(fragment, str) and fragment, name


@pytest.mark.parametrize("name", CASES)
def test_load_spec_reports_file_line_and_field(name: str, tmp_path: Path) -> None:
    path, expected = _case(name, tmp_path)
    with pytest.raises(SpecError) as info:
        load_spec(path)
    got = info.value.problems
    for line, field, fragment in expected:
        assert any(
            p[0] == str(path) and p[1] == line and p[2] == field and fragment in p[3] for p in got
        ), f"expected ({line}, {field!r}, {fragment!r}) in {got}"
    # every problem names the file, and a line whenever it names a field
    for file, line, field, _ in got:
        assert file == str(path)
        assert not field or line is not None, got


# ----------------------------------------------------------------------------------------
# Every command that reads a spec
def _click_commands() -> dict[str, Any]:
    """name -> the click command Typer builds (Typer vendors click; duck-typed here)."""
    return dict(typer.main.get_command(app).commands)


def _spec_argument(cmd: Any) -> Any:
    for param in cmd.params:
        if param.param_type_name != "argument":
            continue
        metavar = (getattr(param, "metavar", None) or "").upper()
        if param.name in SPEC_ARGUMENT_NAMES or metavar.startswith("SPEC"):
            return param
    return None


def test_spec_command_list_matches_the_app() -> None:
    commands = _click_commands()
    registered = {c.name or c.callback.__name__.replace("_", "-") for c in app.registered_commands}
    assert set(commands) == registered
    reading = {name for name, cmd in commands.items() if _spec_argument(cmd) is not None}
    assert "validate" in reading
    missing = reading - set(SPEC_COMMANDS)
    assert not missing, f"commands that read a spec but are not tested here: {missing}"
    for name in set(SPEC_COMMANDS) & set(commands):
        assert name in reading, f"`{name}` is listed as reading a spec but has no spec argument"


def _invocation(name: str, spec: Path, tmp: Path) -> list[str]:
    """Arguments that run ``name`` on ``spec``, with every output sent into ``tmp/out``."""
    cmd = _click_commands()[name]
    args = [name, str(spec)]
    for param in cmd.params:
        if param.param_type_name != "option":
            continue
        if any(o.lstrip("-").startswith(("output", "out")) for o in param.opts) or "-o" in (
            param.opts
        ):
            args += [param.opts[0], str(tmp / "out" / (param.name or "artifact"))]
        elif param.required:
            pytest.fail(f"`pinstt {name}` needs {param.opts[0]}; teach _invocation about it")
    return args


@pytest.mark.parametrize("command", SPEC_COMMANDS)
@pytest.mark.parametrize("name", CASES)
def test_every_spec_command_exits_2_with_file_line_field(
    command: str, name: str, tmp_path: Path
) -> None:
    if command not in _click_commands():
        pytest.skip(f"`pinstt {command}` is not registered yet")
    path, expected = _case(name, tmp_path)
    result = CliRunner().invoke(app, _invocation(command, path, tmp_path))
    assert result.exit_code == 2, result.output
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    _assert_reported(result.output, path, expected)
    _assert_nothing_written(tmp_path / "out")


def _assert_nothing_written(out: Path) -> None:
    """No file under ``out`` (an output folder created up front is fine)."""
    written = [p for p in out.rglob("*") if p.is_file()] if out.exists() else []
    assert not written, f"a command wrote {written} for a bad spec"


# Commands that take a spec through --spec next to another input (a tube). They share
# load_spec with the commands above, so a sample of the corpus, one per kind of problem, runs
# through them; the list is checked against the app like SPEC_COMMANDS.
SPEC_OPTION_COMMANDS = ("verify", "simulate", "report")
OPTION_CASES = [
    "empty.yaml",
    "binary.yaml",
    "tab-indentation.yaml",
    "yaml-bomb.yaml",
    "several-errors.yaml",
    "misspelled-key.yaml",
    "start-inside-obstacle.yaml",
    "gains-count-mismatch.yaml",
    *(f"generated:{g}" for g in GENERATED),
]


def _spec_option(cmd: Any) -> Any:
    for param in cmd.params:
        if param.param_type_name == "option" and "--spec" in param.opts:
            return param
    return None


def test_spec_option_command_list_matches_the_app() -> None:
    commands = _click_commands()
    reading = {name for name, cmd in commands.items() if _spec_option(cmd) is not None}
    missing = reading - set(SPEC_OPTION_COMMANDS)
    assert not missing, f"commands with --spec that are not tested here: {missing}"
    for name in set(SPEC_OPTION_COMMANDS) & set(commands):
        assert name in reading, f"`{name}` is listed as taking --spec but has no such option"


@pytest.fixture(scope="module")
def tube_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A valid checkpoint (the straight tube of an example spec: all-zero network)."""
    import numpy as np

    from pinstt_cli.learn.checkpoint import save_tube
    from pinstt_cli.tube import Tube, layer_shapes

    spec = load_spec(single_robot(EXAMPLE_SPECS)[0])  # one robot's tube (not a fleet's)
    shapes = layer_shapes(spec)
    weights = tuple(np.zeros(s) for s in shapes)
    biases = tuple(np.zeros(s[0]) for s in shapes)
    return save_tube(
        Tube(spec, weights, biases, spec.tube.activation, {}),
        tmp_path_factory.mktemp("tube") / "tube.pt",
    )


def _option_invocation(name: str, tube: Path, spec: Path, tmp: Path) -> list[str]:
    cmd = _click_commands()[name]
    args = [name]
    positional = [p for p in cmd.params if p.param_type_name == "argument"]
    if positional and positional[0].required:
        args.append(str(tube))  # the TUBE argument
    else:
        tube_opt = [p for p in cmd.params if "--tube" in getattr(p, "opts", [])]
        assert tube_opt, f"`pinstt {name}`: teach _option_invocation how to pass a tube"
        args += ["--tube", str(tube)]
    args += ["--spec", str(spec)]
    for param in cmd.params:
        if param.param_type_name == "option" and "-o" in param.opts:
            args += ["-o", str(tmp / "out" / (param.name or "artifact"))]
    return args


@pytest.mark.parametrize("command", SPEC_OPTION_COMMANDS)
@pytest.mark.parametrize("name", OPTION_CASES)
def test_commands_with_a_spec_option_exit_2_with_file_line_field(
    command: str, name: str, tube_file: Path, tmp_path: Path
) -> None:
    if command not in _click_commands():
        pytest.skip(f"`pinstt {command}` is not registered yet")
    path, expected = _case(name, tmp_path)
    result = CliRunner().invoke(app, _option_invocation(command, tube_file, path, tmp_path))
    assert result.exit_code == 2, result.output
    _assert_reported(result.output, path, expected)
    _assert_nothing_written(tmp_path / "out")


def test_validate_reports_each_file_and_goes_on_after_a_bad_one(tmp_path: Path) -> None:
    bad = [CORPUS_DIR / "several-errors.yaml", CORPUS_DIR / "empty.yaml"]
    result = CliRunner().invoke(app, ["validate", str(bad[0]), str(EXAMPLE_SPECS[0]), str(bad[1])])
    assert result.exit_code == 2
    rows = result.output.splitlines()
    assert sum(r.startswith("invalid ") for r in rows) == 2
    assert sum(r.startswith("valid ") for r in rows) == 1
    assert f"invalid {bad[0]} (3 problem(s))" in rows


# ----------------------------------------------------------------------------------------
# Fuzzing: random mutations of valid specs
JUNK = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(10**30), max_value=10**30),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8),
    st.lists(st.integers(-3, 3), max_size=4),
    st.dictionaries(st.text(max_size=5), st.integers(), max_size=3),
    st.just([[1.0, 2.0], [3.0]]),
    st.just({"ball": {"center": [0, 0], "radius": 1}}),
    st.dates(),
)
# The fuzzers' own data, read with libyaml (C; the pure parser took 0.1 s of every xdist
# worker's collection): what the product reads is the mutated text, through its own parser;
# test_the_fuzzers_data_is_the_pure_parsers checks that the data are the same. The mutated
# texts are written by the pure emitter (test_mutated_specs_never_crash).
_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)
SPEC_DATA = [yaml.load(p.read_text(encoding="utf-8"), Loader=_LOADER) for p in EXAMPLE_SPECS]


def test_the_fuzzers_data_is_the_pure_parsers() -> None:
    """libyaml reads the example specs as PyYAML's pure parser does, and writes them back as
    the pure emitter does (the same text), so the fuzzers start from the same data."""
    for path, data in zip(EXAMPLE_SPECS, SPEC_DATA, strict=True):
        assert yaml.safe_load(path.read_text(encoding="utf-8")) == data, path
        pure = yaml.safe_dump(data, sort_keys=False, allow_unicode=True)
        assert yaml.dump(data, Dumper=_DUMPER, sort_keys=False, allow_unicode=True) == pure


def _containers(data: Any, path: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = [path]
    items = data.items() if isinstance(data, dict) else enumerate(data)
    for key, value in items:
        if isinstance(value, dict | list) and value:
            out += _containers(value, (*path, key))
    return out


def _get(data: Any, path: tuple[Any, ...]) -> Any:
    for key in path:
        data = data[key]
    return data


@st.composite
def mutated_specs(draw: st.DrawFn) -> Any:
    data = copy.deepcopy(draw(st.sampled_from(SPEC_DATA)))
    for _ in range(draw(st.integers(1, 3))):
        if not isinstance(data, dict):
            break
        where = _get(data, draw(st.sampled_from(_containers(data))))
        keys = list(where) if isinstance(where, dict) else list(range(len(where)))
        op = draw(st.sampled_from(["delete", "replace", "insert", "swap", "rename"]))
        key = draw(st.sampled_from(keys)) if keys else None
        if op == "delete" and key is not None:
            del where[key]
        elif op == "replace" and key is not None:
            where[key] = copy.deepcopy(draw(JUNK))
        elif op == "insert":
            if isinstance(where, dict):
                where[draw(st.text(min_size=1, max_size=8))] = copy.deepcopy(draw(JUNK))
            else:
                where.insert(draw(st.integers(0, len(where))), copy.deepcopy(draw(JUNK)))
        elif op == "swap" and len(keys) >= 2:
            other = draw(st.sampled_from(keys))
            where[key], where[other] = where[other], where[key]
        elif op == "rename" and isinstance(where, dict) and key is not None:
            new = str(key)[:-1] + draw(st.sampled_from("aexs_")) if str(key) else "x"
            where[new] = where.pop(key)
    return data


def _validate_bytes(raw: bytes) -> tuple[int, str, str]:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "fuzzed.yaml"
        path.write_bytes(raw)
        result = CliRunner().invoke(app, ["validate", str(path)])
        return result.exit_code, result.output, str(path)


def _assert_clean(code: int, output: str, path: str) -> None:
    assert code in (0, 1, 2), output
    assert "Traceback" not in output and "internal error" not in output, output
    for row in output.splitlines():  # every line names the file: a problem or the summary
        assert path in row, row


FUZZ = settings(
    max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True
)


@FUZZ
@given(mutated_specs())
def test_mutated_specs_never_crash(data: Any) -> None:
    # the pure emitter, not libyaml's: libyaml escapes characters above U+FFFF, which the pure
    # emitter writes raw (11 of 400 mutated specs), so the product's reader would no longer
    # see them
    text = yaml.safe_dump(data, sort_keys=False, allow_unicode=True)
    code, output, path = _validate_bytes(text.encode("utf-8"))
    _assert_clean(code, output, path)


@FUZZ
@given(
    st.sampled_from(EXAMPLE_SPECS),
    st.lists(st.tuples(st.floats(0, 1), st.binary(min_size=0, max_size=6)), min_size=1, max_size=4),
    st.booleans(),
)
def test_byte_level_mutations_never_crash(
    spec: Path, edits: list[tuple[float, bytes]], truncate: bool
) -> None:
    raw = bytearray(spec.read_bytes())
    for where, junk in edits:
        i = int(where * len(raw))
        raw[i : i + len(junk)] = junk
    if truncate:
        raw = raw[: int(edits[0][0] * len(raw))]
    code, output, path = _validate_bytes(bytes(raw))
    _assert_clean(code, output, path)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(st.binary(max_size=400))
def test_random_bytes_never_crash(raw: bytes) -> None:
    code, output, path = _validate_bytes(raw)
    _assert_clean(code, output, path)
    assert code == 2  # random bytes are never a spec with a task and a system
