"""The report's two writers: one :class:`~.model.Report`, two jinja2 templates.

``templates/report.html.j2``: one self-contained file (figures as base64 ``data:`` URIs, inline
CSS, no scripts, no network); every value is HTML-escaped (autoescape).
``templates/report.md.j2``: Markdown for CI logs and pull requests, the figures linked as files
in ``figure_dir``.
"""

from __future__ import annotations

import base64
from functools import cache
from typing import Any


def html(report: Any) -> str:
    return _environment().get_template("report.html.j2").render(r=report)


def markdown(report: Any, figure_dir: str = "figures") -> str:
    return _environment().get_template("report.md.j2").render(r=report, figure_dir=figure_dir)


def prepare() -> None:
    """Compile both templates now (jinja2 imported, each template made into code once a
    process, about 0.05 s of CPU): ``pinstt report`` does it while its figures are drawn
    elsewhere (:mod:`pinstt_cli.pipeline.drawer`), not after."""
    env = _environment()
    for name in ("report.html.j2", "report.md.j2"):
        env.get_template(name)


@cache
def _environment() -> Any:
    import jinja2

    env = jinja2.Environment(
        loader=jinja2.PackageLoader(__package__, "templates"),
        autoescape=lambda name: name is not None and name.endswith(".html.j2"),
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        undefined=jinja2.StrictUndefined,
    )
    env.filters.update(b64=_b64, md_cell=_md_cell)
    env.tests["numeric"] = _numeric
    return env


def _b64(data: bytes) -> str:
    return base64.b64encode(data).decode("ascii")


def _numeric(s: str) -> bool:
    """A table cell that reads as a number (right-aligned in HTML)."""
    try:
        float(s.replace("∞", "inf").replace("—", "x"))
        return True
    except ValueError:
        return False


def _md_cell(s: Any) -> str:
    return str(s).replace("|", "\\|").replace("\n", " ")
