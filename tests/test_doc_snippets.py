"""Every Python and shell snippet of README.md and docs/*.md runs (issue 23).

The blocks are read from the Markdown files themselves, not copied: a fenced block whose info
string is ``python``, ``sh`` or ``bash`` runs, in the order of its file, in a temporary folder
of its own file where ``specs/`` is the repository's (a link). The python blocks of a file share
one namespace and run in this process. A sh or bash block whose every line is a plain
``pinstt ...`` command (words, quotes, globs and comments; no pipes, redirections, variables or
other programs) runs its commands in this process too, through the CLI's Typer app with the
same arguments: the same code as the installed entry point minus a process start (about 2 s
each; tests/test_cli_foundation.py runs the installed ``pinstt`` itself). Every other shell
block runs through ``bash -e`` with .venv/bin first on PATH, so ``pinstt`` is the installed
entry point. A block may use what an earlier block of its file made (a tube file, a variable).

A block that does not claim to run (an illustration, a benchmark of minutes, ``make demo``, a
placeholder name) is marked on the line right before its fence::

    <!-- not run: REASON -->

and the reason is required. Every other block runs and must succeed. A plain (unlabelled) block
holds no command line a reader would paste: commands are labelled sh.
"""

from __future__ import annotations

import contextlib
import functools
import glob
import io
import json
import os
import re
import shlex
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
RUNS = {"python": "python", "sh": "bash", "bash": "bash"}  # info string -> how it runs
FENCE = re.compile(r"^(?P<indent> {0,3})(?P<fence>`{3,}|~{3,})\s*(?P<info>[^`\s]*)")
NOT_RUN = re.compile(r"^\s*<!--\s*not run\b:?(?P<reason>.*?)-->\s*$")


@dataclass(frozen=True)
class Block:
    path: Path
    line: int  # 1-based line of the opening fence
    info: str  # the fence's language, lower case
    code: str
    not_run: str | None  # the marker's reason; None when the block runs

    @property
    def where(self) -> str:
        return f"{self.path.relative_to(ROOT)}:{self.line}"


def blocks(path: Path) -> list[Block]:
    """The fenced blocks of a Markdown file, with the `not run` marker right before each."""
    lines = path.read_text(encoding="utf-8").splitlines()
    for i, line in enumerate(lines):  # a marker is a line of its own, right before a fence
        if NOT_RUN.match(line):
            after = lines[i + 1] if i + 1 < len(lines) else ""
            assert FENCE.match(after), f"{path.name}:{i + 1}: no fence right after the marker"
    out: list[Block] = []
    i = 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        fence, indent = m["fence"], len(m["indent"])
        end = i + 1
        while end < len(lines) and not lines[end].strip().startswith(fence):
            end += 1
        assert end < len(lines), f"{path.name}:{i + 1}: the block is never closed"
        marker = NOT_RUN.match(lines[i - 1]) if i else None
        body = "\n".join(ln[indent:] if ln[:indent].isspace() else ln for ln in lines[i + 1 : end])
        reason = marker["reason"].strip() if marker else None
        out.append(Block(path, i + 1, m["info"].lower(), body + "\n", reason))
        i = end + 1
    return out


ALL = {path: blocks(path) for path in DOCS}


def test_every_not_run_marker_gives_a_reason_and_marks_a_block_that_would_run() -> None:
    for bs in ALL.values():
        for b in bs:
            if b.not_run is not None:
                assert b.not_run, f"{b.where}: `<!-- not run: REASON -->` needs its reason"
                assert b.info in RUNS, f"{b.where}: a {b.info or 'plain'} block never runs"


# a command line as a reader would paste it (not a synopsis: those hold [OPTIONS]-like brackets)
COMMAND = re.compile(r"^(\.venv/bin/|make |pip |python |pinstt [a-z][^\[]*$)")


def test_plain_blocks_hold_no_commands() -> None:
    """A block of commands says it is shell (and then runs, or says why not)."""
    for bs in ALL.values():
        for b in bs:
            if b.info in ("", "text"):
                for line in b.code.splitlines():
                    assert not COMMAND.match(line), f"{b.where}: label it sh: {line!r}"


def test_the_snippets_are_found() -> None:
    """The parser sees the README's library snippet and the docs' shell blocks."""
    readme = [b for b in ALL[ROOT / "README.md"] if b.info == "python"]
    assert readme and "from pinstt_cli import" in readme[0].code and readme[0].not_run is None
    assert sum(b.info in RUNS and b.not_run is None for bs in ALL.values() for b in bs) >= 12


def _run_python(block: Block, namespace: dict) -> None:
    code = compile(block.code, block.where, "exec")
    out = io.StringIO()
    try:
        with contextlib.redirect_stdout(out):
            exec(code, namespace)  # noqa: S102 - the documentation's own code
    except Exception as exc:  # noqa: BLE001 - say which block failed, with its output
        raise AssertionError(f"{block.where} failed: {exc!r}\n{out.getvalue()[-2000:]}") from exc


# what makes a line more than a plain command: pipes, redirections, variables, subshells, ...
SHELL_SYNTAX = re.compile(r"[|&;<>$`(){}\\]")


def pinstt_commands(code: str) -> list[list[str]] | None:
    """The argument lists of a block made of plain ``pinstt ...`` lines only, globs expanded
    as bash expands them (sorted; a pattern that matches nothing stays as it is); None when
    any line needs a shell."""
    commands: list[list[str]] = []
    for line in code.splitlines():
        words = shlex.split(line, comments=True)
        if not words:
            continue
        text = line.split("#", 1)[0]
        if words[0] != "pinstt" or SHELL_SYNTAX.search(text) or "'" in text or '"' in text:
            return None
        args: list[str] = []
        for w in words[1:]:
            hits = sorted(glob.glob(w)) if any(ch in w for ch in "*?[") else []
            args.extend(hits or [w])
        commands.append(args)
    return commands or None


def test_plain_pinstt_blocks_are_recognised() -> None:
    assert pinstt_commands("pinstt validate specs/a.yaml  # check\n\npinstt train x -o y\n") == [
        ["validate", "specs/a.yaml"],
        ["train", "x", "-o", "y"],
    ]
    for shell in (
        "pinstt run x | tee log",
        "pinstt run x > out",
        "make demo",
        "pinstt run $X",
        'eval "$(pinstt)"',
        "pinstt run x && pinstt report y",
        "cc -O2 robot.c",
    ):
        assert pinstt_commands(shell) is None, shell


def _run_in_process(block: Block, commands: list[list[str]]) -> None:
    from typer.testing import CliRunner

    from pinstt_cli.cli import app

    for args in commands:
        result = CliRunner().invoke(app, args)
        assert result.exit_code == 0, (
            f"{block.where}: pinstt {shlex.join(args)} exited {result.exit_code}:\n"
            f"{result.output[-2000:]}{result.exception!r}"
        )


def _run_shell(block: Block, folder: Path) -> None:
    commands = pinstt_commands(block.code)
    if commands is not None:
        _run_in_process(block, commands)
        return
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    done = subprocess.run(
        ["bash", "-e", "-o", "pipefail", "-c", block.code],
        cwd=folder,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, f"{block.where} exited {done.returncode}:\n{block.code}\n" + (
        done.stdout[-2000:] + done.stderr[-2000:]
    )


@functools.cache
def _example_stems() -> dict[str, str]:
    """specs/*.yaml by content (the spec's JSON) -> the file's stem."""
    from pinstt_cli.spec import load_spec

    return {load_spec(p).model_dump_json(): p.stem for p in sorted((ROOT / "specs").glob("*.yaml"))}


_SIMULATED: dict[str, Any] = {}  # the rollouts of simulate's calls so far, by their inputs


@pytest.fixture
def shared_work(trained: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    """The snippets run as written; two of their costliest calls give a result computed once
    (issue 23: several snippets train and simulate the same example, 12 s of CPU in all):

    * ``train(spec)`` of an example spec of specs/ with no argument but ``progress`` is the
      session's ``trained(stem).result`` (tests/conftest.py: training is deterministic given
      the spec, so it is the tube, hash for hash, that training again gives; the fleet example
      is trained there for other tests too). Any other argument trains for real.
    * ``simulate`` with the same tube (by its hash), spec (by content) and settings as an
      earlier call of this module gives that call's rollouts (seeded: the same arrays); a
      progress callback is called once at the end, with the total. The settings are what
      simulate itself resolves them to (the tube's spec where none is given, each None of
      rollouts, seed, dt, workers and start_fraction from the spec's simulation section), so
      README.md's ``simulate(tube, spec, rollouts=2)`` and docs/report.md's ``simulate(tube,
      rollouts=2)`` of the same tube are one simulation.
    * ``verify(tube)`` with no argument, of a tube that ``train`` gave here, is the session's
      ``trained(stem).certificate`` (verify's result for that tube, made once per session for
      every worker; README.md's fleet certificate is tests/test_fleet_review.py's). Any
      other call verifies for real.
    Every other step (the pipeline's verify, the reports, the writers, the CLI) runs for
    real."""
    import inspect

    from pinstt_cli.learn import training
    from pinstt_cli.proof import verification
    from pinstt_cli.sim import simulation

    real_train, real_simulate = training.train, simulation.simulate
    real_verify = verification.verify
    stems: dict[str, str] = {}  # the tubes train gave here, by hash -> their spec's stem
    verifying: list[bool] = []  # trained(...).certificate calls verify: that one is real
    defaults = {
        name: param.default
        for name, param in inspect.signature(real_train).parameters.items()
        if param.kind is param.KEYWORD_ONLY
    }

    def train(spec: Any, **kwargs: Any) -> Any:
        stem = _example_stems().get(spec.model_dump_json())
        given = {k: v for k, v in kwargs.items() if k != "progress"}
        if stem is None or any(v is not defaults[k] and v != defaults[k] for k, v in given.items()):
            return real_train(spec, **kwargs)
        stems[trained(stem).tube.sha256] = stem
        return trained(stem).result

    def verify(tube: Any, **kwargs: Any) -> Any:
        stem = stems.get(tube.sha256)
        if kwargs or stem is None or verifying:
            return real_verify(tube, **kwargs)
        verifying.append(True)
        try:
            return trained(stem).certificate
        finally:
            verifying.pop()

    signature = inspect.signature(real_simulate)

    def simulate(tube: Any, spec: Any = None, **kwargs: Any) -> Any:
        progress = kwargs.pop("progress", None)
        args = signature.bind(tube, spec, **kwargs)
        args.apply_defaults()
        a = args.arguments
        # what simulate does first: the spec it simulates, then its settings
        eff = tube.spec if spec is None else spec.with_end_of(tube.spec)
        settings = simulation.resolve_settings(
            eff, a["rollouts"], a["seed"], a["dt"], a["workers"], a["start_fraction"]
        )
        key = json.dumps([tube.sha256, eff.model_dump_json(), settings, a["record_every"]])
        if key not in _SIMULATED:
            _SIMULATED[key] = real_simulate(tube, spec, progress=progress, **kwargs)
        elif progress is not None:
            progress(1, 1)
        return _SIMULATED[key]

    monkeypatch.setattr(training, "train", train)
    monkeypatch.setattr(verification, "verify", verify)
    monkeypatch.setattr(simulation, "simulate", simulate)


@pytest.mark.parametrize("path", DOCS, ids=[p.name for p in DOCS])
@pytest.mark.usefixtures("shared_work")
def test_the_snippets_run(path: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    runnable = [b for b in ALL[path] if b.info in RUNS and b.not_run is None]
    if not runnable:
        return  # nothing in this file claims to run (every such block is marked)
    (tmp_path / "specs").symlink_to(ROOT / "specs", target_is_directory=True)
    monkeypatch.chdir(tmp_path)
    namespace: dict = {"__name__": "__doc_snippet__"}
    for block in runnable:
        if RUNS[block.info] == "python":
            _run_python(block, namespace)
        else:
            _run_shell(block, tmp_path)
