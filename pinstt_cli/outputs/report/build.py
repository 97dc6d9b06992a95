"""Building a report: :func:`build_report` from the spec and any subset of the artifacts.

:func:`build_report` is pure: it takes the spec and any subset of the tube, the certificate
(JSON data), the rollouts and the run record (``run.json`` data) and returns a
:class:`~.model.Report` holding PNG figures (bytes) and tables (strings). Missing artifacts are
named in ``Report.missing`` and in the report itself; the figures that need them are left out.

One path for a task with A >= 1 agents: the sections in one order (run, feasibility, overview,
tube and training, agents, separation, certificate, visits, rollouts, spec), the headline and the
summary. What a section shows of the agents comes from the report's view of them, the one
choice it makes: one agent in detail (:mod:`.detail`: a one-robot task) or several side by side,
each in its colour (:mod:`.agents`: ``task.agents``); both views have the same functions. The
pairs of agents (none for one robot) have their section in :mod:`.separation`.
"""

from __future__ import annotations

from functools import singledispatch
from typing import Any

from ...sim.separation import pair_indices
from ...spec import Spec
from ...spec.model import AgentSpec
from . import agents, detail, tables
from .assemble import Inputs, assemble_report, why
from .model import Report, RolloutData, Section
from .separation import separation_sections
from .tables import NOT_FOR_THIS_TUBE, fmt
from .visit_table import visit_table


def build_report(
    spec: Spec,
    *,
    tube: Any = None,
    certificate: dict[str, Any] | None = None,
    certificate_problem: str | None = None,
    rollouts: RolloutData | Any = None,
    run: dict[str, Any] | None = None,
    missing: tuple[str, ...] | list[str] = (),
    warnings: tuple[str, ...] | list[str] = (),
    sources: dict[str, str] | None = None,
    animate: bool = True,
    frames: int = 6,
    figures: bool = True,
    reuse: dict[str, bytes] | None = None,
    workers: int = 1,
    spec_hash: str | None = None,
) -> Report:
    """Figures and tables for the artifacts given (any subset; ``missing`` says what is not).

    ``certificate`` is the certificate's JSON data; ``certificate_problem`` why it does not
    vouch for this tube and spec (:func:`pinstt_cli.proof.certificate.certificate_mismatch`):
    then the report says "not certified for this tube" in red, shows the certificate only for
    reference and draws none of its bounds. ``run`` the run.json data. One robot's ``tube`` is
    a :class:`~pinstt_cli.tube.Tube` and its ``rollouts`` a :class:`~.model.RolloutData`; a
    fleet's (``task.agents``) a FleetTube and a FleetRollouts. ``animate``: add an animated GIF
    of the frames (tasks with moving obstacles, fleets; about a second of rendering);
    ``figures=False``: tables only (no matplotlib). ``reuse``: figure files (``"overview.png"``
    -> bytes) of an earlier report of the same inputs, used instead of drawing them
    (:mod:`pinstt_cli.pipeline.figure_reuse` decides when they are the same). ``workers``
    > 1: the figures are drawn on that many forked processes (:mod:`.render`), the same bytes.
    ``spec_hash``: ``spec_sha256(spec)`` when the caller has it (``pinstt report``'s drawer is
    given the one its parent computed of the same spec: computing it again would build the
    spec's serializer there, 0.05 s before its first figure); None: computed here.
    BLAS runs single-threaded meanwhile: the tubes' products are small ((2 001, 32) @ (32, 32)),
    and OpenBLAS's worker threads made each one six times slower on a busy machine.
    """
    from ...proof.blas import single_threaded_blas

    with single_threaded_blas():
        return _build(spec, tube, certificate, certificate_problem, rollouts, run, missing,
                      warnings, sources, animate, frames, figures, reuse, workers,
                      spec_hash)  # fmt: skip


def _build(
    spec: Spec,
    tube: Any,
    certificate: dict[str, Any] | None,
    certificate_problem: str | None,
    rollouts: Any,
    run: dict[str, Any] | None,
    missing: Any,
    warnings: Any,
    sources: dict[str, str] | None,
    animate: bool,
    frames: int,
    figures: bool,
    reuse: dict[str, bytes] | None,
    workers: int,
    spec_hash: str | None = None,
) -> Report:
    missing = list(missing)
    for what, have in (("tube", tube), ("certificate", certificate), ("rollouts", rollouts)):
        if have is None and not any(m.split(":")[0].strip() == what for m in missing):
            missing.append(f"{what}: not given")
    inp = Inputs(spec, tube, certificate, certificate_problem, rollouts, run, missing, figures,
                 animate, frames, reuse, workers)  # fmt: skip
    view: Any = _view(spec.task.agent_list[0])  # the one choice, by the agents' kind
    sections: list[Section] = []
    if run is not None:
        sections.append(Section("Run", (tables.run_table(run),)))
        sections += view.feasibility(inp)
    sections.append(view.overview(inp))
    if tube is not None:
        sections.append(view.training(inp))
    else:
        sections.append(Section("Tube and training", missing=why(missing, "tube")))
    sections += view.agents(inp)
    sections += separation_sections(inp, pair_indices(spec.task.agent_count))
    sections.append(_certificate(inp, view))
    visits = visit_table(spec, tube, inp.own, rollouts)
    if visits is not None:
        sections.append(Section("Visits", (visits,)))
    if rollouts is not None:
        sections.append(view.rollouts(inp))
    else:
        sections.append(Section("Rollouts", missing=why(missing, "rollouts")))
    sections.append(Section("Spec", view.spec_tables(spec, spec_hash)))
    if inp.jobs:
        from .render import fill, render_jobs

        sections = fill(sections, inp.pending, render_jobs(inp.jobs, workers, inp.costs))
    headline, ok = _headline(inp, view)
    return assemble_report(
        title=f"pinstt report: {spec.name or 'unnamed ' + view.NAME}",
        headline=headline,
        ok=ok,
        sections=sections,
        summary=_summary(inp, view),
        missing=missing,
        warnings=list(warnings),
        certificate_problem=certificate_problem,
        sources=sources,
    )


@singledispatch
def _view(agent: Any) -> Any:
    """The report's form, by the kind of the task's agents (``task.agent_list``): a one-robot
    task's own agent in detail (:mod:`.detail`)."""
    return detail


@_view.register
def _(agent: AgentSpec) -> Any:
    return agents  # a fleet's agents side by side, with their pairs (:mod:`.agents`)


def _certificate(inp: Inputs, view: Any) -> Section:
    """The certificate's tables; one of another tube or spec only for reference, in red."""
    if inp.certificate is None:
        return Section("Certificate", missing=why(inp.missing, "certificate"))
    warning = ""
    if inp.problem is not None:
        warning = (
            f"{NOT_FOR_THIS_TUBE.upper()}: {inp.problem}. The certificate below is shown "
            f"for reference only; it proves nothing about this {view.PROVES}."
        )
    return Section("Certificate", view.certificate_tables(inp), warning=warning)


def _headline(inp: Inputs, view: Any) -> tuple[str, bool | None]:
    parts, oks = view.headline_lead(inp.spec), []
    if inp.tube is not None:
        conv = bool(inp.tube.metadata.get("training", {}).get("converged", False))
        parts.append("trained (converged)" if conv else "trained (NOT converged)")
        oks.append(conv)
    cert = inp.certificate
    if cert is not None and inp.problem is not None:
        parts.append(NOT_FOR_THIS_TUBE)
        oks.append(False)
    elif cert is not None:
        st = str(cert.get("status", "?"))
        parts.append(st + (view.certified_extra(cert) if st == "certified" else ""))
        oks.append(st == "certified")
    if inp.rollouts is not None:
        text, ok = view.rollouts_verdict(inp.rollouts)
        parts.append(text)
        oks.append(ok)
    name = inp.spec.name or view.NAME
    return f"{name}: " + (" · ".join(parts) if parts else "no artifacts"), (
        all(oks) if oks else None
    )


def _summary(inp: Inputs, view: Any) -> list[tuple[str, str]]:
    out: list[tuple[str, str]] = [("spec", view.spec_summary(inp.spec))]
    if inp.tube is not None:
        tr = inp.tube.metadata.get("training", {})
        out.append(
            (
                "training",
                f"{'converged' if tr.get('converged') else 'NOT converged'}, "
                f"{tr.get('epochs', '?')} epochs"
                + ("" if tr.get("wall_time_s") is None else f", {fmt(tr['wall_time_s'])} s"),
            )
        )
    if inp.certificate is not None:
        txt = view.certificate_summary(inp.certificate)
        if inp.problem is not None:
            txt = f"{NOT_FOR_THIS_TUBE} (the file says {txt}, but {inp.problem})"
        out.append(("certificate", txt))
    if inp.rollouts is not None:
        out.append(("rollouts", view.rollouts_summary(inp.rollouts)))
    out += [("missing", m) for m in inp.missing]
    return out
