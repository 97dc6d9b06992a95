"""The layer rule of docs/architecture.md, enforced by import-linter (pyproject.toml).

The contracts pass on the package as it is, and fail on a copy with one deliberate upward
import (the proof importing training) and one import circle (the spec's messages importing
its load), each named in its contract's report: a test that the linter would catch the
mistakes it exists for.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LINT = Path(sys.executable).with_name("lint-imports")

pytestmark = pytest.mark.skipif(not LINT.exists(), reason="import-linter is not installed")


def _lint(root: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(LINT), "--config", str(root / "pyproject.toml"), "--no-cache"],
        cwd=root,
        capture_output=True,
        text=True,
        timeout=120,
    )


def _copy(tmp_path: Path) -> Path:
    dst = tmp_path / "repo"
    shutil.copytree(
        ROOT / "pinstt_cli", dst / "pinstt_cli", ignore=shutil.ignore_patterns("__pycache__")
    )
    shutil.copy(ROOT / "pyproject.toml", dst / "pyproject.toml")
    return dst


def test_the_package_keeps_its_layers():
    res = _lint(ROOT)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "2 kept, 0 broken" in res.stdout


def _append(path: Path, line: str) -> None:
    path.write_text(path.read_text() + "\n" + line + "\n")


def test_an_upward_import_and_an_import_circle_break_the_contracts(tmp_path):
    """One copy with both mistakes, one run of the linter (issue 23: a run is 0.35 s of CPU):
    each is named in its own contract's report. The upward import makes a circle between
    proof and learn too; the spec's circle is reported apart, in the spec package."""
    repo = _copy(tmp_path)
    _append(repo / "pinstt_cli/proof/verification.py", "from ..learn import training  # noqa")
    _append(repo / "pinstt_cli/spec/messages.py", "from . import load  # noqa")
    res = _lint(repo)
    assert res.returncode != 0
    out = res.stdout
    assert "stages in layers, no circles BROKEN" in out
    assert "pinstt_cli.proof.verification -> pinstt_cli.learn.training" in out
    assert "no import circles among the modules of any package BROKEN" in out
    spec_circle = out.split("No cycles are allowed in pinstt_cli.spec.", 1)
    assert len(spec_circle) == 2, out
    assert "- .messages -> .load" in spec_circle[1].split("No cycles are allowed", 1)[0], out
