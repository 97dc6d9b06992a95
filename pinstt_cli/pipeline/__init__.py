"""``run``: train -> verify -> simulate -> report into one folder, skipping what is up to date.

Folder layout (``runs/<spec name>/`` by default)::

    tube.pt            the tube checkpoint (train)
    certificate.json   the verification certificate (verify)
    rollout.mcap       the closed-loop rollouts (simulate)
    report.html        self-contained report (report); report.md + figures/*.png beside it
    run.json           this record: every stage's inputs (sha256), outputs (sha256), status, time

A stage is **skipped** when its last record in ``run.json`` says it succeeded with exactly the
same inputs (the spec's canonical sha256, the sha256 of the upstream files it reads, the pinstt
version) and its outputs are still there with the recorded sha256; ``force`` reruns every stage.
The pipeline stops at the first stage that fails honestly (training budget spent, certificate
not "certified", a rollout that violates the task): the later stages are recorded as
``not_run``, the report of what exists is still written and the run's exit code is 1. A stage
that raises a :class:`~pinstt_cli.errors.PinsttError` (bad input) is recorded as ``error``, the
report and run.json are written, and the error propagates (exit 2); any other exception is a
bug in pinstt, recorded the same way with exit code 70. Every stage reads the folder's artifacts
only for the spec file it was given: the tube is loaded against that spec, and the certificate
counts only when it names this tube and this spec (a skipped verify stage whose certificate
does not is run again). One run per folder at a time (``lock.py``): the lock file lasts as long
as the run.

:func:`generate_report` is ``pinstt report``: it loads whatever artifacts exist (any subset),
names what is missing, checks that they belong together (a certificate or a log made for
another tube is flagged, never shown as if it were this tube's) and writes the report files.

``record.py``: run.json (the records, reading it back, what is up to date); ``artifacts.py``:
``pinstt report`` (loading a folder's artifacts, writing the report files); ``stages.py``: the
stage runner; ``lock.py``: the folder's run lock.
"""

from __future__ import annotations

import importlib
from typing import Any

# name -> the module defining it, imported when first read (PEP 562): importing a light module
# of the package (.cores, .drawer: `pinstt report` asks them before it forks its drawer) does
# not import the stages and the artifacts
_LAZY = {
    **dict.fromkeys(("Artifacts", "check_outputs", "generate_report", "load_artifacts",
                     "read_rollouts", "write_report"), "artifacts"),
    **dict.fromkeys(("CERTIFICATE", "FIGURE_KEYS", "FIGURES", "HTML", "MARKDOWN",
                     "MAX_RUN_JSON_BYTES", "ROLLOUT", "RUN_JSON", "RUN_SCHEMA_VERSION", "STAGES",
                     "TUBE", "Log", "RunRecord", "StageRecord", "load_run"), "record"),
    **dict.fromkeys(("default_run_dir", "run_pipeline"), "stages"),
}  # fmt: skip

__all__ = [
    "CERTIFICATE",
    "FIGURES",
    "FIGURE_KEYS",
    "HTML",
    "MARKDOWN",
    "MAX_RUN_JSON_BYTES",
    "ROLLOUT",
    "RUN_JSON",
    "RUN_SCHEMA_VERSION",
    "STAGES",
    "TUBE",
    "Artifacts",
    "Log",
    "RunRecord",
    "StageRecord",
    "check_outputs",
    "default_run_dir",
    "generate_report",
    "load_artifacts",
    "load_run",
    "read_rollouts",
    "run_pipeline",
    "write_report",
]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
