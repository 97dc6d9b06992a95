"""What users of a CLI expect (issue 18): clean help, shell completion, plain lines when piped,
validate's problems on stdout, and ``--json`` on validate, verify, simulate and run."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from sim_helpers import tiny_run_yaml
from typer.testing import CliRunner

from pinstt_cli.cli import COMMAND_MODULES, app

ROOT = Path(__file__).resolve().parent.parent
SPECS = sorted((ROOT / "specs").glob("*.yaml"))
COMMANDS = (*COMMAND_MODULES, "schema")
TOP_KEYS = {"command", "schema_version", "exit_code", "ok"}

TINY = tiny_run_yaml()


def invoke(*args: str, env: dict[str, str] | None = None) -> tuple[int, str, str]:
    result = CliRunner().invoke(app, list(args), env=env)
    assert "Traceback" not in result.stdout + result.stderr
    return result.exit_code, result.stdout, result.stderr


def cli(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(Path(sys.executable).parent / "pinstt"), *args],  # the installed entry point
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, **(env or {})},
    )


# ----------------------------------------------------------------------------------------
# help
@pytest.mark.parametrize("command", COMMANDS)
def test_help_shows_no_internals(command: str) -> None:
    code, out, _ = invoke(command, "--help", env={"COLUMNS": "100"})
    assert code == 0
    for internal in ("[[", "{", "<list", "<bool>", "<path>", "<int", "<float", "<str>", "list["):
        assert internal not in out, (internal, out)
    usage = out.splitlines()[0]
    assert re.fullmatch(r"Usage: pinstt \w+ \[OPTIONS\]( \[?[A-Z_]+\]?(\.\.\.)?)?", usage), usage


@pytest.mark.parametrize("command", COMMANDS)
def test_help_paragraphs_are_rewrapped_not_broken_mid_sentence(command: str) -> None:
    """Each paragraph of the docstring fills the width: a line ends early only at the end of
    its paragraph, never in the middle of a sentence because of the source's line breaks."""
    code, out, _ = invoke(command, "--help", env={"COLUMNS": "100"})  # click caps it at 80
    assert code == 0
    text = out.split("\nArguments:")[0].split("\nOptions:")[0]
    paragraphs = [p.splitlines() for p in text.split("\n\n")[1:]]
    for lines in paragraphs:
        for line, following in zip(lines, lines[1:], strict=False):
            first_word = following.split()[0]
            assert len(line) + 1 + len(first_word) > 78, (line, following)


def test_usage_names_the_arguments() -> None:
    assert invoke("report", "--help")[1].startswith("Usage: pinstt report [OPTIONS] [RUN_DIR]")
    assert invoke("validate", "--help")[1].startswith("Usage: pinstt validate [OPTIONS] SPEC...")
    assert invoke("run", "--help")[1].startswith("Usage: pinstt run [OPTIONS] SPEC\n")
    out = invoke("verify", "--help", env={"COLUMNS": "100"})[1]
    assert "--max-depth INTEGER" in out and "--spec PATH" in out and "--time-budget FLOAT" in out


def test_typer_is_pinned_to_a_range() -> None:
    text = (ROOT / "pyproject.toml").read_text()
    assert re.search(r'"typer>=[\d.]+,<[\d.]+"', text)


# ----------------------------------------------------------------------------------------
# shell completion
def _is_bash_completion_script(text: str) -> bool:
    return "_pinstt_completion" in text and "complete " in text


def test_bash_completion_script() -> None:
    """The installed entry point answers _PINSTT_COMPLETE with bash's completion script, in
    click's order (bash_source: pinstt_cli.cli.main turns it into Typer's source_bash)."""
    done = cli(env={"_PINSTT_COMPLETE": "bash_source"})
    assert done.returncode == 0, done.stderr
    assert _is_bash_completion_script(done.stdout), done.stdout


@pytest.mark.parametrize("instruction", ["source_bash", "bash_source"])
def test_both_orders_give_the_completion_script(
    instruction: str, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """Typer's order and click's, through ``main`` (what the installed script runs; its
    process is test_bash_completion_script's: issue 23, an interpreter start is 0.5 s of
    CPU), with the script's argv and a script's ``__main__`` (click names the program, and
    so the variable, after them: under pytest's ``__main__`` it is "python -m pytest")."""
    import types

    from pinstt_cli.cli import main

    monkeypatch.setenv("_PINSTT_COMPLETE", instruction)
    monkeypatch.setattr(sys, "argv", [str(Path(sys.executable).parent / "pinstt")])
    monkeypatch.setitem(sys.modules, "__main__", types.ModuleType("__main__"))
    with pytest.raises(SystemExit) as done:
        main()
    out = capsys.readouterr().out
    assert done.value.code in (0, None), out
    assert _is_bash_completion_script(out), out


def test_completion_completes_commands_and_options() -> None:
    """What bash's completion function gets back for a word: the click command as the
    installed ``pinstt`` runs it (prog_name "pinstt", so the same _PINSTT_COMPLETE variable),
    in this process; that the installed entry point answers the variable at all is
    test_bash_completion_script's (issue 23: two interpreter starts, 1.3 s of CPU)."""

    def complete(words: str, cword: str) -> tuple[int, list[str]]:
        env = {"_PINSTT_COMPLETE": "complete_bash", "COMP_WORDS": words, "COMP_CWORD": cword}
        result = CliRunner().invoke(app, [], env=env, prog_name="pinstt")
        assert "Traceback" not in result.output, result.output
        return result.exit_code, result.output.split()

    assert complete("pinstt va", "1") == (0, ["validate"])
    code, words = complete("pinstt simulate --log-", "2")
    assert code == 0 and "--log-every" in words, words


def test_show_completion_and_install_completion_are_offered() -> None:
    out = invoke("--help", env={"COLUMNS": "100"})[1]
    assert "--install-completion" in out and "--show-completion" in out


# ----------------------------------------------------------------------------------------
# validate: results, problems included, on stdout
def bad_spec(tmp_path: Path) -> Path:
    bad = tmp_path / "bad.yaml"
    bad.write_text(TINY.replace("horizon: 2.0", "horizon: -1.0"))
    return bad


def test_validate_prints_problems_on_stdout(tmp_path: Path) -> None:
    bad = bad_spec(tmp_path)
    code, out, err = invoke("validate", str(bad))
    assert code == 2 and err == ""
    assert out.splitlines() == [
        f"{bad}:4: task.horizon: must be > 0 (got -1.0)",
        f"invalid {bad} (1 problem(s))",
    ]


def test_validate_json(tmp_path: Path) -> None:
    bad = bad_spec(tmp_path)
    code, out, _ = invoke("validate", "--json", str(bad), *map(str, SPECS))
    assert code == 2
    doc = json.loads(out)
    assert TOP_KEYS | {"files"} == set(doc)
    assert doc["command"] == "validate" and doc["exit_code"] == 2 and doc["ok"] is False
    first, *rest = doc["files"]
    problem = {"file": str(bad), "line": 4, "field": "task.horizon"}
    problem["message"] = "must be > 0 (got -1.0)"
    assert first == {"path": str(bad), "valid": False, "problems": [problem]}
    keys = {"path", "valid", "problems", "name", "dim", "horizon_s", "obstacles", "map_boxes"}
    keys |= {"agents"}
    for row, path in zip(rest, SPECS, strict=True):
        assert set(row) == keys | {"plant", "spec_sha256", "warnings"} and row["valid"] is True
        assert row["path"] == str(path) and len(row["spec_sha256"]) == 64
    code, out, _ = invoke("validate", "--json", *map(str, SPECS))
    assert code == 0 and json.loads(out)["ok"] is True


# ----------------------------------------------------------------------------------------
# --json on verify, simulate, run; plain lines when piped
@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, dict]:
    base = tmp_path_factory.mktemp("polish")
    spec = base / "tiny.yaml"
    spec.write_text(TINY)
    code, out, err = invoke("run", str(spec), "--out", str(base / "run"), "--json", "--no-figures")
    assert code == 0, err
    return spec, base / "run", json.loads(out)


def test_run_json(tiny_run: tuple) -> None:
    _spec, run, doc = tiny_run
    assert TOP_KEYS | {"status", "out_dir", "report_path", "run"} == set(doc)
    assert doc["command"] == "run" and doc["ok"] is True and doc["exit_code"] == 0
    assert doc["report_path"] == str(run / "report.html")
    assert doc["run"] == json.loads((run / "run.json").read_text())


def test_run_piped_prints_plain_lines(tiny_run: tuple) -> None:
    spec, run, _doc = tiny_run
    (run / "report.html").unlink()  # the report runs again (without figures), the rest skip
    args = ["run", str(spec), "--out", str(run), "--quiet", "--no-figures"]
    code, out, _ = invoke(*args, env={"COLUMNS": "40"})
    assert code == 0
    lines = out.splitlines()
    for stage in ("train", "verify", "simulate", "report"):
        row = next(line for line in lines if re.match(rf"{stage}: ok( \(skipped\))?, ", line))
        assert row.endswith(" s") or "; " in row  # time and message on the stage's line
        assert ("(skipped)" in row) == (stage != "report"), row
    assert max(map(len, lines)) > 40  # not wrapped at the terminal's 40 columns
    assert not any(line.startswith(("━", "─", " ")) for line in lines)


def test_verify_json(tiny_run: tuple, tmp_path: Path) -> None:
    _spec, run, _doc = tiny_run
    cert = tmp_path / "cert.json"
    code, out, _ = invoke("verify", str(run / "tube.pt"), "-o", str(cert), "--json")
    doc = json.loads(out)
    assert code == doc["exit_code"] == 0
    keys = {"status", "certificate_path", "tube_sha256", "spec_sha256", "certificate"}
    assert TOP_KEYS | keys == set(doc)
    assert doc["status"] == "certified" and doc["certificate_path"] == str(cert)
    assert doc["certificate"] == json.loads(cert.read_text())


def test_simulate_json(tiny_run: tuple, tmp_path: Path) -> None:
    _spec, run, _doc = tiny_run
    log = tmp_path / "r.mcap"
    code, out, _ = invoke("simulate", str(run / "tube.pt"), "-o", str(log), "--json")
    doc = json.loads(out)
    assert code == doc["exit_code"] == 0
    keys = {"log_path", "log_bytes", "log_state_period_s", "certificate_status", "plant"}
    keys |= {"inputs", "summary", "rollouts"}
    assert TOP_KEYS | keys == set(doc)
    assert doc["log_path"] == str(log) and doc["certificate_status"] == "certified"
    assert doc["log_bytes"] == log.stat().st_size and doc["log_state_period_s"] == 0.02
    assert doc["summary"]["rollouts"] == len(doc["rollouts"]) == 2
    assert doc["inputs"][0]["unit"] == "m/s"
    assert {"rollout", "satisfied", "worst_e1", "min_clearance"} <= set(doc["rollouts"][0])


def test_json_refusals_are_documents_too(tmp_path: Path) -> None:
    code, out, err = invoke("verify", str(tmp_path / "missing.pt"), "--json")
    assert code == 2 and "error:" in err
    doc = json.loads(out)
    assert doc["ok"] is False and doc["exit_code"] == 2 and "missing.pt" in doc["error"]
    assert {"command", "schema_version", "exit_code", "ok", "error"} == set(doc)


def test_json_keys_are_documented() -> None:
    text = (ROOT / "docs" / "cli.md").read_text()
    for key in ("files", "problems", "certificate_path", "log_path", "rollouts", "report_path"):
        assert re.search(rf"`[^`]*\b{key}\b[^`]*`", text), key
