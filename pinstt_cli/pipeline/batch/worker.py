"""Inside a worker: :func:`run_job` runs one job with :func:`~pinstt_cli.pipeline.run_pipeline`
(exactly what ``pinstt run`` does) and turns whatever happened into an index record;
:func:`worker_main` is a long-lived worker process's loop (import once, then job after job).

Only what ``worker_main`` is given travels between processes: a job's plain dict in, a record's
plain dict out.
"""

from __future__ import annotations

import gc
import os
import signal
import sys
import time
from typing import Any

from ...errors import EXIT_INTERNAL, PinsttError
from .index import INDEX_SCHEMA_VERSION, run_json_path
from .jobs import Job

WARM_MODULES = (  # imported once when a worker starts, before its first job
    "pinstt_cli.pipeline.stages",
    "pinstt_cli.spec.yaml_reader",  # the YAML reader: every job reads a spec
    "pinstt_cli.learn.training",
    "pinstt_cli.proof.verification",
    "pinstt_cli.sim.simulation",
    "pinstt_cli.outputs.mcap_log",
    "pinstt_cli.outputs.report",
)


def job_from_dict(d: dict[str, Any]) -> Job:
    return Job(**d)


def base_record(job: Job) -> dict[str, Any]:
    """The fields every record of ``job`` has, before anything ran."""
    return {
        "schema_version": INDEX_SCHEMA_VERSION,
        "key": job.key,
        "spec_path": job.spec_path,
        "spec_file_sha256": job.spec_file_sha256,
        "variant": dict(job.variant),
        "seed": job.seed,
        "run_spec_path": job.run_spec_path,
        "out_dir": job.out_dir,
        "spec_name": None,
        "spec_sha256": None,
        "run_json": None,
        "status": None,
        "exit_code": None,
        "stages": {},
        "certified": None,
        "weakest_margin": None,
        "weakest": None,
        "started_at": None,
        "finished_at": None,
        "elapsed_s": None,
        "message": "",
        "worker_pid": os.getpid(),
        "worker_max_rss_mb": None,
    }


def run_job(job: Job) -> dict[str, Any]:
    """Run ``job`` in this process; its index record. Never raises for the job's own failures
    (a bad spec: status "error", exit 2; a bug: "error", exit 70); KeyboardInterrupt passes."""
    from ...atomic import atomic_write_text, folder_syncs_deferred
    from ..record import now
    from ..stages import run_pipeline

    rec = base_record(job)
    rec["started_at"] = now()
    t0 = time.perf_counter()
    o = job.options
    try:
        # the run folder's renames made durable once, at its end (pinstt_cli/atomic.py): the
        # index hears of the run only after
        with folder_syncs_deferred():
            if job.is_variant:
                from .jobs import variant_text

                text = variant_text(job)
                path = job.run_spec_path
                if not os.path.exists(path) or _read(path) != text:
                    atomic_write_text(path, text)
            record = run_pipeline(
                job.run_spec_path,
                job.out_dir,
                force=bool(o.get("force", False)),
                animate=bool(o.get("animate", True)),
                figures=bool(o.get("figures", True)),
                route=bool(o.get("route", True)),
            )
        _fill(rec, record.to_dict())
    except PinsttError as exc:
        rec.update(status="error", exit_code=exc.exit_code, message=str(exc))
        _fill_from_folder(rec)
    except Exception as exc:  # noqa: BLE001 - a bug in pinstt: recorded, the batch goes on
        rec.update(status="error", exit_code=EXIT_INTERNAL,
                   message=f"internal error ({type(exc).__name__}: {exc})")  # fmt: skip
        _fill_from_folder(rec)
    rec["finished_at"] = rec["finished_at"] or now()
    rec["elapsed_s"] = round(time.perf_counter() - t0, 6)
    rec["worker_max_rss_mb"] = max_rss_mb()
    return rec


def _read(path: str) -> str | None:
    try:
        with open(path, encoding="utf-8") as fh:
            return fh.read()
    except OSError:
        return None


def _fill(rec: dict[str, Any], run: dict[str, Any]) -> None:
    """The run's fields from run.json's content (a RunRecord's dict)."""
    stages = {s["name"]: s for s in run["stages"]}
    verify = stages.get("verify", {})
    summary = verify.get("summary") or {}
    rec.update(
        spec_name=run.get("spec_name"),
        spec_sha256=run.get("spec_sha256"),
        run_json=run_json_path(rec["out_dir"]),
        status=run["status"],
        exit_code=run["exit_code"],
        stages={n: s["status"] for n, s in stages.items()},
        certified=None if verify.get("status") in (None, "not_run") else verify["status"] == "ok",
        weakest_margin=summary.get("min_margin"),
        weakest=summary.get("weakest") or summary.get("weakest_pair"),
        finished_at=run.get("finished_at"),
        tube_sha256=_tube_sha256(rec["out_dir"], stages.get("train", {})),
    )
    errors = [s.get("message", "") for s in run["stages"] if s["status"] in ("error", "failed")]
    rec["message"] = errors[0] if errors else ""
    infeasible = stages.get("train", {}).get("summary", {}).get("infeasible")
    if infeasible:
        rec["message"] = stages["train"].get("message", rec["message"])


def _tube_sha256(out_dir: str, train: dict[str, Any]) -> str | None:
    """The tube's content hash (tube.tube_sha256: what certificates name; the file's own
    sha256 also covers training times), when the train stage wrote one."""
    if "tube.pt" not in train.get("outputs", {}):
        return None
    from ...errors import ArtifactError
    from ...learn.checkpoint import checkpoint_sha256

    try:  # the file read and hashed; built and checked again unless this process wrote it
        return checkpoint_sha256(os.path.join(out_dir, "tube.pt"))
    except ArtifactError:
        return None


def _fill_from_folder(rec: dict[str, Any]) -> None:
    """After a stage raised: run_pipeline wrote run.json first (unless the spec itself was
    refused, or the folder could not be used): take its stages, keep the error's exit code."""
    from ...errors import ArtifactError
    from ..record import load_run

    path = run_json_path(rec["out_dir"])
    try:
        run = load_run(path)
    except ArtifactError:
        return
    if run.spec_sha256 and rec["started_at"] and run.started_at >= rec["started_at"]:
        code, status, msg = rec["exit_code"], rec["status"], rec["message"]
        _fill(rec, run.to_dict())
        rec.update(exit_code=code, status=status, message=msg)


def max_rss_mb() -> float | None:
    """This process's peak resident memory (MB)."""
    try:
        import resource
    except ImportError:  # pragma: no cover - not POSIX
        return None
    kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return round(kb / (1024 * 1024) if sys.platform == "darwin" else kb / 1024, 1)


def warm_up() -> None:
    """One thread per worker (the workers are the parallelism), then the heavy imports.

    The variables come after numpy has loaded (unpickling the worker's target imports
    pinstt_cli), so they set torch's threads, not OpenBLAS's; every stage's BLAS calls run on
    one thread anyway, inside ``run_pipeline`` (``proof.blas.single_threaded_blas``), as in a
    ``pinstt run`` process, so a worker's results are bit for bit ``pinstt run``'s
    (docs/scaling.md, "All of BLAS on one thread")."""
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    import importlib

    for name in WARM_MODULES:
        importlib.import_module(name)
    from ...spec import Spec

    # the spec's validator built here, once (its models are built when first used): not by
    # the first jobs of a Dask worker's threads at once
    Spec.model_rebuild()
    import torch

    torch.set_num_threads(int(os.environ.get("OMP_NUM_THREADS", "1")))


def keep_frozen() -> None:
    """What the warm worker holds moved out of the garbage collector's reach, once, and again
    after a job whose report forked (see below); nothing when it is frozen already.

    A warm worker keeps torch, numpy, scipy and pinstt's modules (a few hundred thousand
    objects) for its whole life, and each full (generation 2) collection visited them all
    again, about 0.1 s of CPU each (docs/scaling.md, "Small costs"). ``gc.freeze()`` is the gc
    module's documented way for a long-lived process to leave what it made at start-up out of
    later collections; the objects live as before (reference counting frees what a job drops,
    frozen or not) and every result is the same. One collection first, so no garbage is
    frozen. A fork during a job's report (``pipeline.beside``, ``outputs.report.render``)
    freezes the heap and then unfreezes all of it, the warm-up's objects too: the loop calls
    this after each job, so they are frozen again (the count is then 0).

    Only :func:`worker_main`, a process pinstt owns, freezes; :func:`warm_up` does not, since
    a Dask worker runs it too (once per task), in a process that is not pinstt's (and, on an
    in-process cluster, the caller's own), whose garbage must stay collectable."""
    if gc.get_freeze_count() == 0:
        gc.collect()
        gc.freeze()


def _terminate(_signum: int, _frame: Any) -> None:
    raise KeyboardInterrupt  # run_pipeline's cleanup runs: lock and temporary files removed


def worker_main(conn: Any) -> None:
    """A worker process: ignore Ctrl-C (the parent decides), warm up, then answer each job
    dict received on ``conn`` with its record; ``None`` ends the loop. SIGTERM interrupts the
    job in hand cleanly."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _terminate)
    try:
        warm_up()
        keep_frozen()
        conn.send(("ready", os.getpid()))
        while True:
            msg = conn.recv()
            if msg is None:
                return
            conn.send(("done", run_job(job_from_dict(msg))))
            keep_frozen()
    except (KeyboardInterrupt, EOFError, BrokenPipeError):
        return
