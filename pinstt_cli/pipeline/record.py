"""The run record: ``run.json`` as :class:`RunRecord` (one :class:`StageRecord` per stage), its
file names, reading it back (:func:`load_run`), and whether a stage is up to date (it succeeded
with exactly these inputs and its outputs are intact)."""

from __future__ import annotations

import datetime
import json
import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .._version import __version__
from ..errors import ArtifactError
from ..learn.checkpoint import file_sha256

RUN_SCHEMA_VERSION = 5  # 5: spec_file (the spec's absolute path); 4: agents (a fleet's names,
RUN_READS = (1, 2, 3, 4, 5)  # null for one robot); 3: the simulate summary holds visits; 2:
# saturation and speed_check; older files read as they were (no spec_file before 5, no agents
# before 4, no visits before 3, no limits in 1)
STAGES = ("train", "verify", "simulate", "report")
TUBE, CERTIFICATE, ROLLOUT = "tube.pt", "certificate.json", "rollout.mcap"
HTML, MARKDOWN, RUN_JSON, FIGURES = "report.html", "report.md", "run.json", "figures"
FIGURE_KEYS = ("overview", "frames", "tube", "clearance", "loss", "e1", "controls")
FLEET_FIGURE_KEYS = ("separation",)  # a fleet's report adds these (outputs/report/separation.py)
MAX_RUN_JSON_BYTES = 10_000_000

Log = Callable[[str], None]


def now() -> str:
    """The time as run.json writes it (UTC, seconds)."""
    return datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")


@dataclass(frozen=True)
class StageRecord:
    """One stage of a run. status: "ok" | "failed" (honest) | "error" (bad input) | "not_run".

    skipped: this run reused the outputs of an earlier success (inputs unchanged); then
    ``started_at`` and ``elapsed_s`` are those of the run that produced them.
    """

    name: str
    status: str
    skipped: bool = False
    inputs: dict[str, str] = field(default_factory=dict)  # what it read -> sha256 (or version)
    outputs: dict[str, str] = field(default_factory=dict)  # file name in the folder -> sha256
    started_at: str | None = None
    elapsed_s: float = 0.0
    summary: dict[str, Any] = field(default_factory=dict)
    message: str = ""

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "status": self.status,
            "skipped": self.skipped,
            "inputs": dict(self.inputs),
            "outputs": dict(self.outputs),
            "started_at": self.started_at,
            "elapsed_s": round(float(self.elapsed_s), 6),
            "summary": _jsonable(self.summary),
            "message": self.message,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> StageRecord:
        return cls(
            name=str(d["name"]),
            status=str(d["status"]),
            skipped=bool(d.get("skipped", False)),
            inputs={str(k): str(v) for k, v in dict(d.get("inputs", {})).items()},
            outputs={str(k): str(v) for k, v in dict(d.get("outputs", {})).items()},
            started_at=d.get("started_at"),
            elapsed_s=float(d.get("elapsed_s", 0.0)),
            summary=dict(d.get("summary", {})),
            message=str(d.get("message", "")),
        )


@dataclass(frozen=True)
class RunRecord:
    """The content of run.json. status: "ok" | "failed" | "infeasible" (proved: no tube, see
    the train stage's reason and blocking) | "error"; exit_code 0 / 1 / 1 / 2."""

    spec_path: str
    spec_name: str | None
    spec_sha256: str
    out_dir: str
    status: str
    exit_code: int
    started_at: str
    finished_at: str
    elapsed_s: float
    force: bool
    stages: tuple[StageRecord, ...]
    pinstt_version: str = __version__
    schema_version: int = RUN_SCHEMA_VERSION
    agents: tuple[str, ...] | None = None  # a fleet's agents (task.agents), None: one robot
    # spec_path resolved when the run ran (spec_path is as typed, relative to a folder the
    # record does not name); None: an older run.json
    spec_file: str | None = None

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def stage(self, name: str) -> StageRecord:
        for s in self.stages:
            if s.name == name:
                return s
        raise KeyError(name)

    @property
    def report_html(self) -> Path:
        return Path(self.out_dir) / HTML

    def to_dict(self) -> dict[str, Any]:
        return {
            "schema_version": self.schema_version,
            "pinstt_version": self.pinstt_version,
            "spec_path": self.spec_path,
            "spec_file": self.spec_file,
            "spec_name": self.spec_name,
            "spec_sha256": self.spec_sha256,
            "agents": None if self.agents is None else list(self.agents),
            "out_dir": self.out_dir,
            "status": self.status,
            "exit_code": self.exit_code,
            "started_at": self.started_at,
            "finished_at": self.finished_at,
            "elapsed_s": round(float(self.elapsed_s), 6),
            "force": self.force,
            "files": {
                "tube": TUBE,
                "certificate": CERTIFICATE,
                "rollout": ROLLOUT,
                "report_html": HTML,
                "report_md": MARKDOWN,
            },
            "stages": [s.to_dict() for s in self.stages],
        }

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2, allow_nan=False) + "\n"

    @classmethod
    def from_dict(cls, d: Any) -> RunRecord:
        if not isinstance(d, dict) or d.get("schema_version") not in RUN_READS:
            got = d.get("schema_version") if isinstance(d, dict) else type(d).__name__
            raise ArtifactError(f"run.json: unknown schema_version {got!r}")
        try:
            return cls(
                spec_path=str(d["spec_path"]),
                spec_name=d.get("spec_name"),
                spec_sha256=str(d["spec_sha256"]),
                out_dir=str(d["out_dir"]),
                status=str(d["status"]),
                exit_code=int(d["exit_code"]),
                started_at=str(d["started_at"]),
                finished_at=str(d["finished_at"]),
                elapsed_s=float(d["elapsed_s"]),
                force=bool(d.get("force", False)),
                stages=tuple(StageRecord.from_dict(s) for s in d["stages"]),
                pinstt_version=str(d.get("pinstt_version", "?")),
                agents=None if d.get("agents") is None else tuple(str(a) for a in d["agents"]),
                spec_file=None if d.get("spec_file") is None else str(d["spec_file"]),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise ArtifactError(f"run.json: malformed ({type(exc).__name__}: {exc})") from None


def load_run(path: str | os.PathLike[str]) -> RunRecord:
    """Read a run.json; ArtifactError when missing, invalid or of another version."""
    p = Path(path)
    try:
        if p.stat().st_size > MAX_RUN_JSON_BYTES:
            raise ArtifactError(f"{p}: too large for a run record")
        data = json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ArtifactError(f"{p}: no such file") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ArtifactError(f"{p}: not a valid run record ({exc})") from None
    try:
        return RunRecord.from_dict(data)
    except ArtifactError as exc:
        raise ArtifactError(f"{p}: {str(exc).removeprefix('run.json: ')}") from None


def _jsonable(v: Any) -> Any:
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_jsonable(x) for x in v]
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if hasattr(v, "item"):  # numpy scalars
        return _jsonable(v.item())
    return v


# ----------------------------------------------------------------------------------------
# Up to date
def previous_stages(folder: Path, log: Log) -> dict[str, StageRecord]:
    """The stages of the folder's run.json by name ({} without one; an unreadable one is noted)."""
    p = folder / RUN_JSON
    if not p.exists():
        return {}
    try:
        return {s.name: s for s in load_run(p).stages}
    except ArtifactError as exc:
        log(f"note: ignoring the previous run record ({exc}); every stage runs")
        return {}


def up_to_date(prev: StageRecord | None, inputs: dict[str, str], folder: Path) -> bool:
    """``prev`` succeeded with exactly these inputs and its outputs are still in ``folder`` with
    the recorded sha256."""
    if prev is None or prev.status != "ok" or prev.inputs != inputs:
        return False
    return all(
        (folder / name).is_file() and file_sha256(folder / name) == sha
        for name, sha in prev.outputs.items()
    )
