"""The stage runner: :func:`run_pipeline` runs train -> verify -> simulate -> report into one
folder, skips the stages that are up to date and writes run.json (see the package doc)."""

from __future__ import annotations

import os
import re
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from .._version import __version__
from ..atomic import atomic_write_text
from ..errors import EXIT_BAD_INPUT, EXIT_INTERNAL, EXIT_OK, EXIT_TASK_FAILED, PinsttError
from ..learn.checkpoint import file_sha256
from ..proof.blas import single_threaded_blas
from ..spec import Spec, load_spec, spec_sha256
from .artifacts import (
    check_outputs,
    infeasible_summary,
    read_rollouts,
    write_report,
)
from .cores import figure_workers
from .figure_reuse import figures_key, reusable_figures, reused_count
from .lock import folder_lock
from .record import (
    CERTIFICATE,
    FIGURES,
    HTML,
    MARKDOWN,
    ROLLOUT,
    RUN_JSON,
    STAGES,
    TUBE,
    Log,
    RunRecord,
    StageRecord,
    now,
    previous_stages,
    up_to_date,
)


class _Run:
    """State shared by the stages of one run_pipeline call."""

    def __init__(
        self, spec: Spec, spec_path: Path, out: Path, force: bool, log: Log, options: dict[str, Any]
    ) -> None:
        self.spec, self.spec_path, self.out, self.force, self.log = spec, spec_path, out, force, log
        self.sha = spec_sha256(spec)
        self.options = options
        self.previous = previous_stages(out, log)
        self.records: dict[str, StageRecord] = {}
        self._tube: Any = None
        self._rollouts: Any = None
        self._cert: Any = None  # the certificate proved in this process (fresh or re-checked)
        self._proofs: list[Any] = []  # the certificates training's loop proved in this process

    def path(self, name: str) -> Path:
        return self.out / name

    def base_inputs(self) -> dict[str, str]:
        inputs = {"spec": self.sha, "pinstt": __version__}
        for k, v in sorted(self.options.items()):
            if v is not None:
                inputs[f"option:{k}"] = str(v)
        return inputs

    def up_to_date(self, name: str, inputs: dict[str, str]) -> StageRecord | None:
        """The previous record when it succeeded with these inputs and its outputs are intact."""
        prev = self.previous.get(name)
        return prev if not self.force and up_to_date(prev, inputs, self.out) else None

    def tube(self) -> Any:
        if self._tube is None:
            from ..learn.checkpoint import load_tube

            self._tube = load_tube(self.path(TUBE), self.spec)
            self.spec = self.spec.with_end_of(self._tube.spec)  # the end it chose (issue 27)
        return self._tube

    def certificate(self) -> Any:
        """This tube's certificate as proved in this process: the verify stage's, or the
        folder's certificate.json proved again (:meth:`certificate_problem`)."""
        if self._cert is None:
            why = self.certificate_problem()
            if why is not None:
                from ..errors import ArtifactError

                raise ArtifactError(why)
        return self._cert

    def certificate_problem(self) -> str | None:
        """Why the folder's certificate does not vouch for this tube and the given spec file
        (unreadable, older, another tube or spec, or a claim the proof run again does not
        give: proof/recheck.py), or None when it does (and it is then kept, re-proved)."""
        from ..errors import ArtifactError
        from ..proof.certificate import certificate_mismatch, load_certificate
        from ..proof.recheck import recheck

        if self._cert is not None:
            return None
        try:
            cert = load_certificate(self.path(CERTIFICATE))
        except ArtifactError as exc:
            return str(exc)
        why = certificate_mismatch(cert, self.tube())
        if why is None:
            try:
                self._cert = recheck(cert, self.tube(), exact=True)  # else: written anew
            except ArtifactError as exc:
                why = str(exc)
        return None if why is None else f"{self.path(CERTIFICATE)}: {why}"

    def rollouts(self) -> Any:
        if self._rollouts is None:
            self._rollouts, _ = read_rollouts(self.path(ROLLOUT))
        return self._rollouts


def run_pipeline(
    spec_path: str | os.PathLike[str],
    out_dir: str | os.PathLike[str] | None = None,
    *,
    force: bool = False,
    log: Log | None = None,
    animate: bool = True,
    figures: bool = True,
    train_progress: Callable[[Any], None] | None = None,
    simulate_progress: Callable[[int, int], None] | None = None,
    route: bool = True,
) -> RunRecord:
    """Run train -> verify -> simulate -> report for the spec into ``out_dir``; -> RunRecord.

    ``out_dir`` defaults to ``runs/<spec name>`` (the file's stem without a name). ``log``
    receives one line per stage (ran, skipped and why, failed). ``animate`` / ``figures``:
    the report's GIF / all its figures (False: tables only). ``route``: plan before training
    (docs/train.md, "Hard tasks"); a task proved infeasible ends the run with status
    "infeasible" (exit 1), the reason and the blocking obstacles in the train stage. Raises
    SpecError for a bad spec (before anything is written) and PinsttError from a stage (after
    run.json is written).
    """
    log = log or (lambda _msg: None)
    spec_path = Path(spec_path)
    spec = load_spec(spec_path)
    out = Path(out_dir) if out_dir is not None else default_run_dir(spec, spec_path)
    check_outputs(out, (RUN_JSON, TUBE, CERTIFICATE, ROLLOUT, HTML, MARKDOWN), figures)
    t0, started = time.perf_counter(), now()
    # BLAS on one thread for every stage (this thread's calls; the same for `pinstt run`, a
    # batch worker and a library caller): 10-18 % less CPU a spec, the same results
    # (docs/scaling.md, "All of BLAS on one thread")
    with folder_lock(out), single_threaded_blas():
        run = _Run(spec, spec_path, out, force, log, {"route": bool(route)})
        error: BaseException | None = None
        failed = False
        for name in STAGES[:-1]:
            if failed or error is not None:
                why = next(f"{r.name} {r.status}" for r in run.records.values() if r.status != "ok")
                run.records[name] = StageRecord(name, "not_run", message=f"not run: {why}")
                continue
            try:
                rec = _STAGE_FUNCS[name](run, train_progress, simulate_progress)
            except Exception as exc:  # recorded in run.json, then raised again below
                rec = StageRecord(name, "error", started_at=now(), message=_describe(exc))
                error = exc
                log(f"{name}: error: {_describe(exc)}")
            run.records[name] = rec
            failed = rec.status == "failed"
        try:
            run.records["report"] = _report_stage(run, animate, figures)
        except Exception as exc:
            run.records["report"] = StageRecord("report", "error", message=_describe(exc))
            error = error or exc
            log(f"report: error: {_describe(exc)}")
        status = "error" if error is not None else ("failed" if failed else "ok")
        train_rec = run.records.get("train")
        if status == "failed" and train_rec is not None and train_rec.summary.get("infeasible"):
            status = "infeasible"  # proved: no tube exists (docs/errors.md)
        record = RunRecord(
            spec_path=str(spec_path),
            spec_file=str(spec_path.resolve()),
            spec_name=spec.name,
            spec_sha256=run.sha,
            out_dir=str(out),
            status=status,
            exit_code={
                "ok": EXIT_OK,
                "failed": EXIT_TASK_FAILED,
                "infeasible": EXIT_TASK_FAILED,
            }.get(status, _error_exit_code(error)),
            started_at=started,
            finished_at=now(),
            elapsed_s=time.perf_counter() - t0,
            force=force,
            stages=tuple(run.records[n] for n in STAGES),
            agents=spec.task.agent_names,  # None: one robot (a fleet of one, unnamed)
        )
        atomic_write_text(out / RUN_JSON, record.to_json())
    if error is not None:
        raise error
    return record


def _error_exit_code(exc: BaseException | None) -> int:
    """2 for bad input (a PinsttError), 70 for a bug in pinstt (any other exception)."""
    if exc is None or isinstance(exc, PinsttError):
        return getattr(exc, "exit_code", EXIT_BAD_INPUT)
    return EXIT_INTERNAL


def _describe(exc: BaseException) -> str:
    if isinstance(exc, PinsttError):
        return str(exc)
    return f"internal error ({type(exc).__name__}: {exc})"


def default_run_dir(spec: Spec, spec_path: Path) -> Path:
    """``runs/<spec name>`` (the file's stem without a name), as one safe folder name."""
    name = re.sub(r"[^A-Za-z0-9._-]+", "-", spec.name or "").strip("-.")
    return Path("runs") / (name or re.sub(r"[^A-Za-z0-9._-]+", "-", spec_path.stem) or "run")


def _skip(run: _Run, name: str, inputs: dict[str, str]) -> StageRecord | None:
    prev = run.up_to_date(name, inputs)
    if prev is None:
        return None
    said = f"; {prev.message}" if prev.message else ""  # what that run found, said once
    run.log(f"{name}: skipped (inputs unchanged since its success at {prev.started_at}){said}")
    return replace(prev, skipped=True)


def _finished(
    run: _Run,
    name: str,
    ok: bool,
    inputs: dict[str, str],
    outputs: dict[str, str],
    started: str,
    t0: float,
    summary: dict[str, Any],
    msg: str,
) -> StageRecord:
    """Log a stage's message and record it: status ok or failed (honest), elapsed since t0."""
    run.log(f"{name}: {msg}")
    elapsed = time.perf_counter() - t0
    status = "ok" if ok else "failed"
    return StageRecord(name, status, False, inputs, outputs, started, elapsed, summary, msg)


def _train_stage(run: _Run, progress: Any, _sim: Any) -> StageRecord:
    inputs = run.base_inputs()
    prev = _skip(run, "train", inputs)
    if prev is not None:
        return prev
    from ..learn.checkpoint import save_tube
    from ..learn.training import train

    started, t0 = now(), time.perf_counter()
    run.log("train: training the tube ...")
    from ..errors import TaskInfeasible

    proofs: list[Any] = []
    try:
        result = train(run.spec, progress=progress, route=run.options.get("route", True),
                       verifier=_kept_proofs(proofs))  # fmt: skip
    except TaskInfeasible as exc:  # proved: no tube; nothing written, the report still is
        summary = infeasible_summary(exc)
        return _finished(run, "train", False, inputs, {}, started, t0, summary, str(exc))
    save_tube(result.tube, run.path(TUBE))
    run._tube = result.tube
    run._proofs = proofs
    run.spec = run.spec.with_end_of(result.tube.spec)  # the end training chose (issue 27)
    summary = {
        "converged": result.converged,
        "epochs": result.epochs,
        "optimization_time_s": result.optimization_time_s,
        "final_loss": result.final_loss,
        "refinement_rounds": result.refinement_rounds,
        "verified": result.verified,
        "route": result.route,
    }
    ok = bool(result.converged)
    msg = (
        f"converged in {result.epochs} epochs ({result.optimization_time_s:.2f} s optimizing)"
        if ok
        else f"not converged: budget of {result.epochs} epochs spent, loss {result.final_loss:.3e}"
    )
    if not ok:  # what blocked, where, what to change: the line pinstt train prints too
        from ..learn.diagnosis import diagnose

        diagnosis = diagnose(run.spec, result.tube, result.route)
        summary["diagnosis"] = diagnosis.to_dict()
        msg += f"; {diagnosis.text()}" if diagnosis.text() else ""
    choice = _training_record(result.tube).get("speed_choice")  # bounds chosen from the limits
    if choice:  # the line pinstt train prints too
        summary["speed_choice"] = choice
        msg += f"; {choice.get('text', '')}"
    return _finished(
        run, "train", ok, inputs, {TUBE: file_sha256(run.path(TUBE))}, started, t0, summary, msg
    )


def _kept_proofs(proofs: list[Any]) -> Any:
    """The verifier in training's loop (:func:`~pinstt_cli.proof.verification.verify` with its
    defaults, what training runs anyway), each certificate kept in ``proofs``: the verify
    stage takes the one of the very tube it is to prove (:func:`_proved_in_training`)."""
    from ..proof.verification import verify

    def check(tube: Any) -> Any:
        cert = verify(tube)
        proofs.append(cert)
        return cert

    return check


def _proved_in_training(run: _Run, tube: Any) -> Any:
    """The certificate training's loop proved for ``tube`` in this process, or None. The same
    tube content hash (weights, architecture, base curve, the spec's hash) and the same
    settings (verify's defaults, the verify stage's) make the same proof: the same result,
    the same certificate bytes (the file holds no time), so it is not run twice."""
    sha = tube.sha256
    for cert in reversed(run._proofs):
        if cert.tube_sha256 == sha:
            return cert
    return None


def _training_record(tube: Any) -> dict[str, Any]:
    return dict(getattr(tube, "metadata", {}).get("training", {}) or {})


def _verify_stage(run: _Run, _progress: Any, _sim: Any) -> StageRecord:
    tube_sha = run.records["train"].outputs[TUBE]
    inputs = {**run.base_inputs(), TUBE: tube_sha}
    prev = _skip(run, "verify", inputs)
    if prev is not None:
        why = run.certificate_problem()
        if why is None:
            return prev
        run.log(f"verify: verifying again: {why}")
    from ..proof.certificate import save_certificate
    from ..proof.verification import verify  # one robot or a fleet

    started, t0 = now(), time.perf_counter()
    tube = run.tube()
    cert = _proved_in_training(run, tube) or verify(tube)
    save_certificate(cert, run.path(CERTIFICATE))
    run._cert = cert
    summary, msg = _verify_summary(cert)
    return _finished(
        run,
        "verify",
        cert.certified,
        inputs,
        {CERTIFICATE: file_sha256(run.path(CERTIFICATE))},
        started,
        t0,
        summary,
        msg,
    )


def _verify_summary(cert: Any) -> tuple[dict[str, Any], str]:
    """A certificate's run.json summary and the stage's one-line message: one robot's weakest
    constraint, or a fleet's agents and weakest pair."""
    if cert.pairs:
        w = cert.weakest_pair
        summary = {
            "status": cert.status,
            "agents": list(cert.agents),
            "agent_statuses": [c.status for c in cert.per_agent],
            "min_margin": cert.min_margin,
            "weakest_pair": None if w is None else list(w.agents),
            "weakest_pair_margin": None if w is None else w.min_margin,
            "elapsed_s": cert.elapsed_s,
        }
        weakest = f" (weakest pair {' / '.join(w.agents)}: {w.min_margin:.4g} m)" if w else ""
        done = f"certified: {len(cert.agents)} agents{weakest}"
    else:
        kinds = [c for c in cert.constraints if c.kind in ("workspace", "radius", "obstacle")]
        low = min(kinds, key=lambda c: c.min_margin, default=None)
        summary = {
            "status": cert.status,
            "min_margin": None if low is None else low.min_margin,
            "weakest": None if low is None else low.name,
            "pieces_proved": cert.pieces_proved,
            "lipschitz_condition_holds": cert.lipschitz.condition_holds,
            "elapsed_s": cert.elapsed_s,
        }
        done = "certified" + (f" (weakest {low.name}: {low.min_margin:.4g} m)" if low else "")
    if cert.certified:
        return summary, done
    if cert.counterexample is not None:
        ce = cert.counterexample
        who = f" ({', '.join(ce.agents)})" if getattr(ce, "agents", None) else ""
        return summary, (f"{cert.status}: {ce.constraint}{who} at t = {ce.time:.6g} s, "
                         f"margin {ce.margin:.3g}")  # fmt: skip
    return summary, f"{cert.status} ({cert.reason or 'unproved pieces left'})"


def _simulate_stage(run: _Run, _progress: Any, sim_progress: Any) -> StageRecord:
    tube_sha = run.records["train"].outputs[TUBE]
    inputs = {**run.base_inputs(), TUBE: tube_sha}
    prev = _skip(run, "simulate", inputs)
    if prev is not None:
        return prev
    from ..outputs.mcap_log import DEFAULT_LOG_RATE, write_rollouts
    from ..sim.limits import task_speed_checks
    from ..sim.simulation import simulate

    started, t0 = now(), time.perf_counter()
    tube = run.tube()
    status = cert = None
    if run.records.get("verify") is not None and run.certificate_problem() is None:
        cert = run.certificate()  # this tube's and this spec's own certificate
        status = cert.status
    # before simulating: can each plant keep up with its tube under its input limits?
    checks = task_speed_checks(run.spec, cert)
    warned = None
    for who, check in checks:
        if check.level != "ok":
            run.log(f"simulate: {check.level}: {who}{check.message}")
            warned = warned or f"{who}{check.message}"
    from ..sim.guarantee import holds, task_guarantees

    groups = task_guarantees(run.spec, cert)  # the look-ahead robots' guarantee conditions
    for who, conds in groups:
        for c in conds:
            run.log(f"simulate: {who}{c.line()}")
    sched = None
    if run.spec.simulation.surprises:  # replanning (docs/replan.md): the tube versions
        from ..replanning.loop import simulate_surprises

        ro, sched = simulate_surprises(
            tube, run.spec, progress=sim_progress, certified=status == "certified"
        )
        for line in sched.lines():
            run.log(f"simulate: {line}")
    else:
        ro = simulate(tube, run.spec, progress=sim_progress)
    write_rollouts(
        run.path(ROLLOUT),
        ro,
        tube,
        spec=run.spec,
        certificate_status=status,
        speed_check=warned,
        log_rate=DEFAULT_LOG_RATE,  # the report uses every step (from memory), the log 50 Hz
    )
    from .simulate_record import simulate_record

    run._rollouts, summary, msg = simulate_record(ro, checks, warned)
    if sched is not None:
        summary["replans"] = sched.to_dict()
        msg += f"; {summary['replans']['replans']} replan(s)"
    if groups:
        ok_all = holds(groups)
        summary["guarantee"] = {
            "holds": ok_all,
            "conditions": [{"agent": who, **c.to_dict()} for who, cs in groups for c in cs],
        }
        failed = sorted({c.name for _, cs in groups for c in cs if not c.holds})
        msg += (
            "; guarantee conditions hold" if ok_all else f"; guarantee fails: {', '.join(failed)}"
        )
    outputs = {ROLLOUT: file_sha256(run.path(ROLLOUT))}
    ok = bool(ro.all_satisfied)
    return _finished(run, "simulate", ok, inputs, outputs, started, t0, summary, msg)


def _report_stage(run: _Run, animate: bool, figures: bool) -> StageRecord:
    inputs = run.base_inputs()
    upstream = []
    for name, fname in (("train", TUBE), ("verify", CERTIFICATE), ("simulate", ROLLOUT)):
        rec = run.records.get(name)
        upstream.append(f"{name}={rec.status if rec else 'not_run'}")
        if rec is not None and rec.status in ("ok", "failed") and fname in rec.outputs:
            inputs[fname] = rec.outputs[fname]
    inputs["stages"] = " ".join(upstream)
    inputs["figures"] = "animated" if figures and animate else ("static" if figures else "none")
    prev = _skip(run, "report", inputs)
    if prev is not None:
        return prev
    from ..outputs.report import build_report
    from ..proof.certificate import certificate_mismatch, load_certificate

    started, t0 = now(), time.perf_counter()
    have = {f for f in (TUBE, CERTIFICATE, ROLLOUT) if f in inputs}
    missing = []
    for what, fname, stage in (
        ("tube", TUBE, "train"),
        ("certificate", CERTIFICATE, "verify"),
        ("rollouts", ROLLOUT, "simulate"),
    ):
        if fname not in have:
            rec = run.records.get(stage)
            why = "its stage did not run" if rec is None else f"stage {stage}: {rec.status}"
            if rec is not None and rec.message:
                why += f" ({rec.message})"
            missing.append(f"{what}: {why}")
    tube = run.tube() if TUBE in have else None
    cert = load_certificate(run.path(CERTIFICATE)).to_dict() if CERTIFICATE in have else None
    cert_problem = None
    if cert is not None:
        cert_problem = certificate_mismatch(cert, tube) if tube is not None else None
        if cert_problem is None and cert["spec_sha256"] != run.sha:
            cert_problem = f"it certifies spec {cert['spec_sha256'][:12]}, not {run.sha[:12]}"
        if cert_problem is None and tube is None:
            cert_problem = "not re-checked: there is no tube to run its proof on"
        if cert_problem is None:  # what the report says is the proof's, run again
            cert_problem = run.certificate_problem()
            if cert_problem is None:
                cert = run.certificate().to_dict()
    ro = run.rollouts() if ROLLOUT in have else None
    partial = {
        "status": "running",
        "spec_path": str(run.spec_path),
        "stages": [r.to_dict() for r in run.records.values()],
    }
    # the figures of an earlier report of the same inputs are read, not drawn again
    # (figure_reuse: the same key as pinstt report's on this folder)
    drawn_from = _DrawnFrom(run.spec, partial, {"tube": inputs.get(TUBE),
                            "rollouts": inputs.get(ROLLOUT)}, cert, cert_problem)  # fmt: skip
    key = figures_key(drawn_from, animate) if figures else None
    reuse = reusable_figures(run.path(FIGURES), key) if key is not None else None
    rep = build_report(
        run.spec,
        tube=tube,
        certificate=cert,
        certificate_problem=cert_problem,
        rollouts=ro,
        run=partial,
        missing=missing,
        sources={f: f"{run.path(f)} (sha256 {inputs[f][:12]})" for f in sorted(have)},
        animate=animate,
        figures=figures,
        reuse=reuse,
        workers=figure_workers() if figures and not reuse else 1,
    )
    files = write_report(rep, run.out, key)
    outputs = {name: file_sha256(p) for name, p in files.items()}
    reused = reused_count(rep.figures, reuse)
    msg = f"wrote {run.path(HTML)}" + (f" ({reused} figures reused)" if reused else "")
    summary = {"figures": len(rep.figures), "figures_reused": reused}
    return _finished(run, "report", True, inputs, outputs, started, t0, summary, msg)


@dataclass(frozen=True)
class _DrawnFrom:
    """What a run's report figures are drawn from, as figure_reuse.figures_key reads it."""

    spec: Spec
    run: dict[str, Any]
    hashes: dict[str, str | None]
    certificate: dict[str, Any] | None
    certificate_problem: str | None


_STAGE_FUNCS = {"train": _train_stage, "verify": _verify_stage, "simulate": _simulate_stage}
