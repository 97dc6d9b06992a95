"""The tail both reports share (one robot's :mod:`.build`, a fleet's :mod:`.fleet`): the
warnings, the headline's warning suffix, the summary's warning rows and the :class:`Report`;
and :func:`why`, the line of ``missing`` that says why an artifact is absent.
"""

from __future__ import annotations

from .model import Report, Section
from .tables import NOT_FOR_THIS_TUBE


def why(missing: list[str], what: str) -> str:
    """The entry of ``missing`` about ``what`` (``"tube"``, ...), or ``"what: not available"``."""
    for m in missing:
        if m.split(":")[0].strip() == what:
            return m
    return f"{what}: not available"


def assemble_report(
    *,
    title: str,
    headline: str,
    ok: bool,
    sections: list[Section],
    summary: list[tuple[str, str]],
    missing: list[str],
    warnings: list[str],
    certificate_problem: str | None,
    sources: dict[str, str] | None,
) -> Report:
    """The :class:`Report`: ``certificate_problem`` added to ``warnings`` (unless one says it
    already), any warning marking the headline and clearing ``ok``, one summary row a warning."""
    if certificate_problem is not None and not any(NOT_FOR_THIS_TUBE in w for w in warnings):
        warnings = [*warnings, f"{NOT_FOR_THIS_TUBE}: {certificate_problem}"]
    if warnings:
        ok = False
        headline += " · WARNING: artifacts do not belong together"
    summary = [*summary, *(("warning", w) for w in warnings)]
    return Report(
        title=title,
        headline=headline,
        ok=ok,
        sections=tuple(sections),
        missing=tuple(missing),
        summary=tuple(summary),
        warnings=tuple(warnings),
        sources=dict(sources or {}),
    )
