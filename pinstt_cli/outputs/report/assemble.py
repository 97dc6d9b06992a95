"""What every view of the report shares (:mod:`.detail`, one agent in detail; :mod:`.agents`,
several side by side): :class:`Inputs`, the artifacts given and the figure helper; :func:`why`,
the line of ``missing`` that says why an artifact is absent; and the tail: the warnings, the
headline's warning suffix, the summary's warning rows and the :class:`Report`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from ...spec import Spec
from .model import FigureItem, Report, Section
from .tables import NOT_FOR_THIS_TUBE


@dataclass(frozen=True)
class Inputs:
    """The artifacts :func:`~.build.build_report` was given (any subset) and how to draw."""

    spec: Spec
    tube: Any
    certificate: dict[str, Any] | None
    problem: str | None  # why the certificate does not vouch for this tube and spec
    rollouts: Any
    run: dict[str, Any] | None
    missing: list[str]
    figures: bool
    animate: bool
    frames: int
    reuse: dict[str, bytes] | None = None  # figure files of an earlier report of these inputs
    workers: int = 1  # > 1: figures recorded as jobs, rendered after (.render)
    jobs: list[Callable[[], bytes]] = field(default_factory=list)
    costs: list[float] = field(default_factory=list)  # each job's, for the order they go in
    pending: dict[int, tuple[int, int | None]] = field(default_factory=dict)

    @property
    def own(self) -> dict[str, Any] | None:
        """The certificate when it is this tube's and this spec's (it draws bounds), else None."""
        return self.certificate if self.problem is None else None

    def fig(
        self,
        key: str,
        title: str,
        caption: str,
        draw: Callable[[], Any],
        gif: Callable[[], bytes] | None = None,
        cost: float = 1.0,
        gif_cost: float = 3.5,
    ) -> list[FigureItem]:
        """One figure (``draw()`` rendered to PNG, ``gif()`` its animation), none without
        figures; read from ``reuse`` (an earlier report of the same inputs) when it has it.
        ``cost`` and ``gif_cost``: about how long each takes to draw, in tenths of a second
        of CPU (a curve figure's about 1), so that two processes take the longest first and
        end together (:func:`.render.render_jobs`); a wrong guess costs time, never bytes."""
        if not self.figures:
            return []
        old = self.reuse or {}
        if f"{key}.png" in old and (gif is None or f"{key}.gif" in old):
            return [FigureItem(key, title, caption, old[f"{key}.png"], old.get(f"{key}.gif"))]
        from .. import figures as F

        if self.workers <= 1:
            return [FigureItem(key, title, caption, F.png(draw()), gif() if gif else None)]
        item = FigureItem(key, title, caption, b"", None)
        g = None
        if gif is not None:
            g = len(self.jobs)
            self.jobs.append(gif)
            self.costs.append(gif_cost)
        self.jobs.append(lambda: F.png(draw()))
        self.costs.append(cost)
        self.pending[id(item)] = (len(self.jobs) - 1, g)
        return [item]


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
    ok: bool | None,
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
