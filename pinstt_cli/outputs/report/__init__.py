"""The report of a run: figures and tables from whatever artifacts exist, as HTML and Markdown.

One model, two templates: :func:`build_report` (``build.py``) turns the spec and any subset of
the artifacts into a :class:`Report` (``model.py``; its tables in ``tables.py``) on one path for
A >= 1 agents, with the view of one agent in detail (``detail.py``) or of several side by side
(``agents.py``) and the pairs' section (``separation.py``), and
``writers.py`` renders it with ``templates/report.html.j2`` (one self-contained file: figures
as base64 ``data:`` URIs, inline CSS, no scripts, no network) or ``templates/report.md.j2``
(figures linked as files next to it, for CI logs and pull requests). Writing files is the
caller's job (:func:`pinstt_cli.pipeline.write_report`).
"""

from .build import build_report
from .model import FigureItem, Report, RolloutData, Section, Table
from .tables import (
    INPUT_NAMES,
    TUBE_KINDS,
    certificate_tables,
    fmt,
    input_names,
    rollout_tables,
    run_table,
    spec_tables,
    training_table,
)

__all__ = [
    "INPUT_NAMES",
    "TUBE_KINDS",
    "FigureItem",
    "Report",
    "RolloutData",
    "Section",
    "Table",
    "build_report",
    "certificate_tables",
    "fmt",
    "input_names",
    "rollout_tables",
    "run_table",
    "spec_tables",
    "training_table",
]
