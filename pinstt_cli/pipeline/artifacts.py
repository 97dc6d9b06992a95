"""``pinstt report`` on a folder: load whatever artifacts exist (any subset), name what is
missing, check that they belong together (a certificate or a log made for another tube is
flagged, never shown as if it were this tube's), and write the report files."""

from __future__ import annotations

import contextlib
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..atomic import atomic_write_bytes, atomic_write_text, folder_syncs_deferred, prepare_output
from ..errors import ArtifactError, InputError, PinsttError
from ..learn.checkpoint import file_sha256
from ..spec import Spec, load_spec, spec_from_dict, spec_sha256
from .cores import figure_workers
from .drawer import Drawer, take_early
from .figure_reuse import MANIFEST, figures_key, reusable_figures, write_manifest
from .record import (
    CERTIFICATE,
    FIGURE_KEYS,
    FIGURES,
    FLEET_FIGURE_KEYS,
    HTML,
    MARKDOWN,
    ROLLOUT,
    RUN_JSON,
    TUBE,
    load_run,
)


# Loading artifacts for a report
@dataclass
class Artifacts:
    """What a report is made of; None where missing (``missing`` says why)."""

    spec: Spec | None = None
    tube: Any = None
    certificate: dict[str, Any] | None = None
    rollouts: Any = None  # RolloutData
    run: dict[str, Any] | None = None
    certificate_problem: str | None = None  # why the certificate is not this tube's
    to_recheck: Any = None  # the certificate, matched to the tube: proved again before use
    missing: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    sources: dict[str, str] = field(default_factory=dict)
    hashes: dict[str, str] = field(default_factory=dict)  # artifact -> its file's sha256


def load_artifacts(
    run_dir: str | os.PathLike[str] | None = None,
    *,
    tube: str | os.PathLike[str] | None = None,
    certificate: str | os.PathLike[str] | None = None,
    rollout: str | os.PathLike[str] | None = None,
    spec: str | os.PathLike[str] | None = None,
) -> Artifacts:
    """Load any subset of the artifacts (explicit paths win over ``run_dir``'s files).

    An explicit path that does not exist is an InputError; a file of the run folder that does
    not exist is recorded as missing. A corrupt artifact raises ArtifactError (exit 2).
    Needs a spec: the tube's embedded one, else ``spec``, else the run.json's spec_path.
    A log of another tube (or, without a tube, of another spec) is stale: a warning, listed
    as missing, its rollouts not used; a spec file run.json names that now holds another spec
    is warned of, and named so in the run's record (docs/report.md).
    """
    from ..learn.checkpoint import load_tube
    from ..proof.certificate import certificate_mismatch, load_certificate

    art = Artifacts()
    base = Path(run_dir) if run_dir is not None else None
    if base is not None and not base.is_dir():
        raise InputError(f"{base}: not a folder (pass a run folder, or --tube/--certificate/...)")

    def pick(explicit: Any, name: str, what: str) -> Path | None:
        if explicit is not None:
            p = Path(explicit)
            if not p.is_file():
                raise InputError(f"{p}: no such {what} file")
            return p
        if base is not None:
            p = base / name
            if p.is_file():
                return p
            art.missing.append(f"{what}: {p} not found")
            return None
        art.missing.append(f"{what}: not given")
        return None

    run_path = base / RUN_JSON if base is not None else None
    if run_path is not None and run_path.is_file():
        with contextlib.suppress(ArtifactError):
            art.run = load_run(run_path).to_dict()
    tube_path = pick(tube, TUBE, "tube")
    cert_path = pick(certificate, CERTIFICATE, "certificate")
    roll_path = pick(rollout, ROLLOUT, "rollouts")

    given_spec = load_spec(spec) if spec is not None else None
    tube_file_sha = None
    if tube_path is not None:
        art.tube = load_tube(tube_path, given_spec)
        tube_file_sha = file_sha256(tube_path)
        art.spec = art.tube.spec
        art.sources["tube"] = f"{tube_path} (sha256 {tube_file_sha[:12]})"
        art.hashes["tube"] = tube_file_sha
    else:
        art.spec = given_spec
    if art.spec is None and art.run is not None:
        p = Path(art.run.get("spec_file") or art.run["spec_path"])
        with contextlib.suppress(PinsttError, OSError):
            s = load_spec(p)
            if spec_sha256(s) == art.run["spec_sha256"]:
                art.spec = s
    if cert_path is not None:
        cert = load_certificate(cert_path)
        art.certificate = cert.to_dict()
        art.hashes["certificate"] = file_sha256(cert_path)
        art.sources["certificate"] = f"{cert_path} (sha256 {art.hashes['certificate'][:12]})"
        why = None
        if art.tube is not None:
            why = certificate_mismatch(cert, art.tube)
            art.to_recheck = cert if why is None else None
        elif art.spec is not None and cert.spec_sha256 != spec_sha256(art.spec):
            why = (
                f"it certifies spec {cert.spec_sha256[:12]}, not this spec "
                f"{spec_sha256(art.spec)[:12]}"
            )
        else:
            why = "not re-checked: there is no tube to run its proof on"
        if why is not None:
            art.certificate_problem = f"the certificate {cert_path}: {why}"
            art.warnings.append(f"not certified for this tube: {art.certificate_problem}")
    if roll_path is not None:
        art.rollouts, meta = read_rollouts(roll_path)
        art.hashes["rollouts"] = file_sha256(roll_path)
        art.sources["rollouts"] = f"{roll_path} (sha256 {art.hashes['rollouts'][:12]})"
        stale = _stale_rollouts(meta, art, tube_file_sha)
        if stale is not None:  # another tube's or spec's: not this task's evidence
            art.warnings.append(
                f"the rollouts {roll_path} {stale}: stale, not shown and not counted as "
                "satisfying this task; simulate this tube again (`pinstt run SPEC` skips no "
                "stage whose inputs changed)"
            )
            art.missing.append(f"rollouts: {roll_path} {stale} (stale)")
            art.rollouts = None
        if art.spec is None and isinstance(meta.get("spec"), dict):
            with contextlib.suppress(PinsttError):
                art.spec = spec_from_dict(meta["spec"], str(roll_path))
    run_sha = None if art.run is None else art.run.get("spec_sha256")
    if art.spec is not None and art.run is not None and run_sha != spec_sha256(art.spec):
        art.warnings.append(  # another spec's run: none of its claims are this spec's
            f"{run_path} is the record of another spec (sha256 {str(run_sha)[:12]}, not "
            f"{spec_sha256(art.spec)[:12]}): not used"
        )
        art.run = None
    if art.run is not None:
        _check_spec_file(art)
    if art.spec is None:
        raise InputError(
            "no spec to report on: give a tube (it carries its spec) or --spec SPEC"
            + (f" ({'; '.join(art.missing)})" if art.missing else "")
        )
    return art


def _stale_rollouts(meta: dict[str, Any], art: Artifacts, tube_file_sha: str | None) -> str | None:
    """Why a log's rollouts are not of the tube and spec shown (None: they are): the tube
    hash it recorded is not this tube's, or (no tube) its spec hash is not this spec's. A hash
    its schema always records but this log lacks (removed, or another writer's) ties it to
    nothing: stale too. Every version records spec_sha256; tube_sha256 was optional in
    schema_version 1 (the checkpoint file's sha256, when given): such a log without it is
    checked by its spec hash against the tube's spec instead."""
    old = meta.get("schema_version") == "1"
    logged = meta.get("tube_sha256") or None
    # schema_version 1 logs name the checkpoint file, later ones the tube's content
    this = tube_file_sha if old else None
    if art.tube is not None and this is None:
        this = art.tube.sha256
    if this is not None and logged is None and not old:
        return (
            f"record no tube hash (tube_sha256), which their log's schema_version "
            f"{meta.get('schema_version')} always records: not tied to this tube {this[:12]}"
        )
    if this is not None and logged not in (None, this):
        return (
            f"were made with another tube (tube_sha256 {str(logged)[:12]}, this tube {this[:12]})"
        )
    logged_spec = meta.get("spec_sha256") or None  # a tube's hash covers its spec
    if art.spec is None or (art.tube is not None and logged is not None):
        return None
    mine = spec_sha256(art.spec)
    if logged_spec is None:
        return (
            "record no spec hash (spec_sha256), which every log's schema records: not tied "
            f"to this spec {mine[:12]}"
        )
    if logged_spec != mine:
        return (
            f"were made for another spec (spec_sha256 {str(logged_spec)[:12]}, this spec "
            f"{mine[:12]})"
        )
    return None


def _check_spec_file(art: Artifacts) -> None:
    """run.json names its spec file; one that now holds another spec (edited since the run, or
    another file at that path) is said so, and the report names it as such: what the report
    shows and proves is the run's spec (the tube's own), not the file as it is now.

    The file checked is ``spec_file`` (the path resolved when the run ran, run.json schema 5);
    an older run.json has only ``spec_path`` as typed: a relative one names a file of a folder
    the record does not say, so another spec found from here proves no edit. It is said to
    be unchecked (a note, among what is missing), not warned of."""
    run = art.run or {}
    typed = str(run.get("spec_path") or "")
    p = Path(run.get("spec_file") or typed)
    if not typed or not p.is_file():
        return
    try:
        now: str | None = spec_sha256(load_spec(p))
    except (PinsttError, OSError):
        now = None
    run_sha = str(run.get("spec_sha256"))
    if now == run_sha:
        return
    if not run.get("spec_file") and not p.is_absolute():
        art.missing.append(
            f"spec file: {typed} could not be checked (a relative path from another folder: "
            "this run.json does not record which)"
        )
        art.run = {**run, "spec_path": f"{typed} (not checked: not necessarily the spec shown)"}
        return
    what = (
        "can no longer be read as a spec" if now is None else f"now holds another spec ({now[:12]})"
    )
    art.warnings.append(
        f"the spec file {p} {what}, not the run's (sha256 {run_sha[:12]}; edited since the run?): "
        "this report is of the run's spec, shown below, not of the file as it is now; run "
        f"`pinstt run {p}` again for the file (it skips no stage whose inputs changed)"
    )
    art.run = {**run, "spec_path": f"{typed} (changed since this run: not the spec shown)"}


MAX_FIGURE_BOXES = 600  # boxes of the infeasibility figure kept in run.json


def _box_list(boxes: Any) -> list:
    """At most MAX_FIGURE_BOXES (B, 2, n) boxes as plain lists (evenly strided)."""
    import numpy as np

    arr = np.asarray(boxes if boxes is not None else [], dtype=float)
    if arr.ndim != 3 or arr.shape[0] == 0:
        return []
    step = max(1, -(-arr.shape[0] // MAX_FIGURE_BOXES))
    return arr[::step].tolist()


def infeasible_summary(exc: Any) -> dict[str, Any]:
    """The train stage's run.json summary of a TaskInfeasible: the claim, its reason, the
    blocking obstacles and the boxes of the infeasibility figure."""
    return {
        "infeasible": True,
        "reason": exc.reason,
        "blocking": list(exc.blocking),
        "blocked_boxes": _box_list(exc.blocked_boxes),
        "reachable_boxes": _box_list(exc.reachable_boxes),
    }


def reprove_infeasibility(art: Artifacts) -> None:
    """A run.json whose train stage says "infeasible (proved)" is a claim like "certified":
    the proof is run again (:func:`pinstt_cli.learn.training.prove_no_tube`) and what the
    report shows is what it gives now; a claim it does not give is dropped, with a warning."""
    stages = (art.run or {}).get("stages") or []
    train = next((s for s in stages if s.get("name") == "train"), None)
    if art.spec is None or train is None or not (train.get("summary") or {}).get("infeasible"):
        return
    from ..learn.training import prove_no_tube

    exc = prove_no_tube(art.spec)
    if exc is not None:
        train["summary"] = {**train["summary"], **infeasible_summary(exc)}
        return
    train["summary"] = {k: v for k, v in train["summary"].items() if k != "infeasible"}
    train["message"] = "infeasibility not reproduced"
    art.warnings.append(
        "run.json says the task is infeasible (proved), but the proof run again does not "
        "give it (an edited file, or another pinstt's): not shown; train the spec again"
    )


def recheck_certificate(art: Artifacts, meanwhile: Any = None) -> None:
    """Replace a certificate that matches the tube by its proof run again (what the report
    says is that proof's, :mod:`pinstt_cli.proof.recheck`); one whose claim the proof does not
    give again is flagged, never shown as this tube's. With ``meanwhile`` (a callable), the
    proof runs on a forked process while this one calls it (:func:`.beside.beside`: the
    same result, pickled back)."""
    cert, art.to_recheck = art.to_recheck, None
    if cert is None:
        if meanwhile is not None:
            meanwhile()
        return
    if meanwhile is not None:
        from .beside import beside

        ok, value = beside(lambda: _recheck(cert, art.tube), meanwhile)
    else:
        ok, value = _recheck(cert, art.tube)
    if ok:
        art.certificate = value
    else:
        art.certificate_problem = f"the certificate: {value}"
        art.warnings.append(f"not certified for this tube: {art.certificate_problem}")


def _recheck(cert: Any, tube: Any) -> tuple[bool, Any]:
    """(True, the certificate proved again as a dict) or (False, why it is not given again)."""
    from ..proof.blas import single_threaded_blas
    from ..proof.recheck import recheck

    try:
        with single_threaded_blas():  # small products (the pairs' too): no worker threads
            return True, recheck(cert, tube).to_dict()
    except ArtifactError as exc:
        return False, str(exc)


def read_rollouts(path: str | os.PathLike[str]) -> tuple[Any, dict[str, Any]]:
    """A rollout.mcap as (RolloutData, its ``pinstt`` metadata record); a fleet's log as
    (:class:`~pinstt_cli.sim.rollout_metrics.FleetRollouts`, metadata)."""
    from ..outputs.mcap_log import read_rollouts as read_log
    from .simulate_record import report_rollouts

    log = read_log(path)
    try:
        run = log.run  # one robot's Rollouts, or a fleet's FleetRollouts
    except (KeyError, TypeError, ValueError) as exc:
        raise ArtifactError(
            f"{path}: malformed rollout summary ({type(exc).__name__}: {exc})"
        ) from None
    return report_rollouts(run), dict(log.metadata)


# ----------------------------------------------------------------------------------------
# Writing a report
def write_report(
    report: Any, out_dir: str | os.PathLike[str], figures_key: str | None = None
) -> dict[str, Path]:
    """report.html, report.md and figures/*.png (+ .gif) into ``out_dir``, each atomically.

    Figure files of pinstt's names that this report does not have (left from an earlier report
    with more artifacts) are removed, so report.md never links a stale picture. With
    ``figures_key`` (:func:`.figure_reuse.figures_key` of the report's inputs) the figures'
    manifest is written beside them, so that the next report of the same inputs reuses them;
    without, any manifest is removed. Each file is fsynced before its rename; the two
    folders once each at the end (:func:`~pinstt_cli.atomic.folder_syncs_deferred`), not
    after every file.
    """
    with folder_syncs_deferred():
        return _write_report(report, Path(out_dir), figures_key)


def _write_report(report: Any, out: Path, figures_key: str | None) -> dict[str, Path]:
    figdir = out / FIGURES
    written: dict[str, Path] = {}
    keep = set()
    for f in report.figures:
        p = atomic_write_bytes(figdir / f"{f.key}.png", f.png)
        written[f"{FIGURES}/{f.key}.png"] = p
        keep.add(p.name)
        if f.gif is not None:
            p = atomic_write_bytes(figdir / f"{f.key}.gif", f.gif)
            written[f"{FIGURES}/{f.key}.gif"] = p
            keep.add(p.name)
    for key in (*FIGURE_KEYS, *FLEET_FIGURE_KEYS):
        for ext in ("png", "gif"):
            stale = figdir / f"{key}.{ext}"
            if stale.name not in keep and stale.is_file():
                with contextlib.suppress(OSError):
                    stale.unlink()
    write_manifest(figdir, figures_key, report.figures)
    written[MARKDOWN] = atomic_write_text(out / MARKDOWN, report.markdown(FIGURES))
    written[HTML] = atomic_write_text(out / HTML, report.html())
    return written


def generate_report(
    run_dir: str | os.PathLike[str] | None = None,
    *,
    tube: str | os.PathLike[str] | None = None,
    certificate: str | os.PathLike[str] | None = None,
    rollout: str | os.PathLike[str] | None = None,
    spec: str | os.PathLike[str] | None = None,
    out_dir: str | os.PathLike[str] | None = None,
    animate: bool = True,
    figures: bool = True,
    workers: int | None = None,
) -> tuple[Any, dict[str, Path]]:
    """``pinstt report``: load what exists, build the report, write it. -> (Report, files).

    ``workers``: processes drawing the figures (default :func:`figure_workers`)."""

    out = Path(out_dir) if out_dir is not None else (Path(run_dir) if run_dir else Path("."))
    # the drawer the command line forked (.drawer.start_early): it decided the workers (a
    # count of runnable tasks now would count the drawer)
    drawer = take_early()
    if drawer is not None and workers is None:
        workers = drawer.workers
    workers = figure_workers() if workers is None else workers
    # with a core free and figures to draw (a manifest may mean nothing to draw): a forked
    # process imports matplotlib while this one loads, then builds the report while this one
    # proves (.drawer); a fork that fails: matplotlib imported while a forked process proves
    # the certificate again (.beside)
    drawing = figures and workers > 1 and not (out / FIGURES / MANIFEST).is_file()
    if drawer is not None and not (figures and workers > 1):
        drawer.close()
        drawer = None
    if drawer is None and drawing:
        drawer = Drawer.start(workers)
    try:
        # inputs first (quick), so bad input creates no output folder; then the output path,
        # before the figures (the slow part)
        art = load_artifacts(
            run_dir, tube=tube, certificate=certificate, rollout=rollout, spec=spec
        )
        check_outputs(out, (HTML, MARKDOWN), figures)
        guess: tuple[str | None, dict[str, Any]] | None = None
        if drawer is not None:
            # the drawer builds, while the certificate is proved again here, the report of
            # the certificate (and run.json) as their files say; it is used only if the
            # proofs leave every input as guessed (below), else built here
            guess = _report_inputs(art, out, animate, figures, workers, snapshot=True)
            drawer.send(**guess[1])
            recheck_certificate(art)
        elif drawing:
            from ..outputs.figures.style import warm_up

            recheck_certificate(art, meanwhile=warm_up)
        else:
            recheck_certificate(art)
        reprove_infeasibility(art)
        key, inputs = _report_inputs(art, out, animate, figures, workers, known=guess)
        rep, written = None, None
        if drawer is not None:
            prepare_writers()  # the templates compiled here while the drawer draws
            if guess is not None and _same_inputs(guess[1], inputs):
                rep = drawer.result()
            if rep is not None:  # written while the drawer ends (closed below)
                written = write_report(rep, out, key)
    finally:
        if drawer is not None:
            drawer.close()
    if rep is None:  # no drawer, another guess, or no report: built here (its error raised here)
        from ..outputs.report import build_report

        rep = build_report(**inputs)
    return rep, written if written is not None else write_report(rep, out, key)


def _report_inputs(
    art: Artifacts,
    out: Path,
    animate: bool,
    figures: bool,
    workers: int,
    snapshot: bool = False,
    known: tuple[str | None, dict[str, Any]] | None = None,
) -> tuple[str | None, dict[str, Any]]:
    """(the figures' key, ``build_report``'s arguments) of ``art`` now. ``snapshot``: the
    lists and run.json data copied (the re-checks change them in place; the certificate
    they replace); ``known``: an earlier answer, whose reusable figures stand for this key
    when it is the same."""
    import copy

    key = figures_key(art, animate) if figures else None
    if known is not None and known[0] == key:
        reuse = known[1]["reuse"]
    else:
        reuse = reusable_figures(out / FIGURES, key) if key is not None else None
    inputs = {
        "spec": art.spec,
        "tube": art.tube,
        "certificate": art.certificate,
        "certificate_problem": art.certificate_problem,
        "rollouts": art.rollouts,
        "run": copy.deepcopy(art.run) if snapshot else art.run,
        "missing": list(art.missing) if snapshot else art.missing,
        "warnings": list(art.warnings) if snapshot else art.warnings,
        "sources": dict(art.sources) if snapshot else art.sources,
        "animate": animate,
        "figures": figures,
        "reuse": reuse,
        "workers": workers,
        # the spec's hash, computed here (its serializer built here already): the drawer
        # shows it without building its own (outputs.report.build_report); the guess's when
        # it is of the same spec (the proofs do not change the spec)
        "spec_hash": (
            known[1]["spec_hash"]
            if known is not None and known[1]["spec"] is art.spec
            else spec_sha256(art.spec)
        ),
    }
    return key, inputs


def _same_inputs(guess: dict[str, Any], inputs: dict[str, Any]) -> bool:
    """Every argument the same object or equal (the spec, the tube and the rollouts are the
    same objects; a NaN anywhere else only makes the report be built again)."""
    return guess.keys() == inputs.keys() and all(
        guess[k] is inputs[k] or (type(guess[k]) is type(inputs[k]) and guess[k] == inputs[k])
        for k in inputs
    )


def prepare_writers() -> None:
    """The report's templates compiled (:func:`pinstt_cli.outputs.report.writers.prepare`)."""
    from ..outputs.report.writers import prepare

    prepare()


def check_outputs(out: Path, names: tuple[str, ...], figures: bool) -> None:
    """prepare_output for every file written into ``out`` (and figures/*.png), before any
    long work: a folder in the way fails now, not after training or drawing."""
    for name in names:
        prepare_output(out / name)
    if figures:
        for key in (*FIGURE_KEYS, *FLEET_FIGURE_KEYS):
            prepare_output(out / FIGURES / f"{key}.png")
