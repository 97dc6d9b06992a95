"""A batch worker's loop keeps its warm heap frozen (gc.freeze): after warm-up, during every
job, and again after a job whose report unfroze it (a fork does: pipeline.beside,
outputs.report.render). Behaviour, not timing."""

from __future__ import annotations

import gc
import signal
from typing import Any

import pytest

from pinstt_cli.pipeline.batch import worker


class _Conn:
    """A worker's end of the pipe: hands out ``jobs`` then None, keeps what is sent."""

    def __init__(self, jobs: list[Any]) -> None:
        self.jobs, self.sent = [*jobs, None], []

    def recv(self) -> Any:
        return self.jobs.pop(0)

    def send(self, msg: Any) -> None:
        self.sent.append(msg)


@pytest.fixture()
def restore_gc_and_signals():
    handlers = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    yield
    gc.unfreeze()  # this test process's heap goes back to the collector
    for s, h in handlers.items():
        signal.signal(s, h)


def test_the_loop_freezes_after_warm_up_and_again_after_a_fork_unfroze(
    monkeypatch: pytest.MonkeyPatch, restore_gc_and_signals: None
) -> None:
    import torch

    monkeypatch.setattr(torch, "set_num_threads", lambda n: None)  # this process's threads kept
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        monkeypatch.setenv(var, "1")
    seen: list[int] = []

    def job(msg: dict[str, Any]) -> dict[str, Any]:
        seen.append(gc.get_freeze_count())
        if msg["unfreeze"]:
            gc.freeze()  # what a fork in the report does: freeze, fork, then unfreeze all
            gc.unfreeze()
        return {"key": msg["key"]}

    monkeypatch.setattr(worker, "job_from_dict", lambda d: d)
    monkeypatch.setattr(worker, "run_job", job)
    gc.unfreeze()
    conn = _Conn([{"key": "a", "unfreeze": True}, {"key": "b", "unfreeze": False}])
    worker.worker_main(conn)
    assert conn.sent[0][0] == "ready"
    assert conn.sent[1:] == [("done", {"key": "a"}), ("done", {"key": "b"})]
    assert len(seen) == 2 and all(n > 0 for n in seen), seen  # frozen in each job
    assert gc.get_freeze_count() > 0


def test_keep_frozen_freezes_once_and_leaves_a_frozen_heap_alone(
    restore_gc_and_signals: None,
) -> None:
    gc.unfreeze()
    worker.keep_frozen()
    frozen = gc.get_freeze_count()
    assert frozen > 0
    worker.keep_frozen()  # frozen already: nothing collected, nothing more frozen
    assert gc.get_freeze_count() == frozen


def test_warm_up_and_a_dask_task_leave_the_heap_to_the_collector(
    monkeypatch: pytest.MonkeyPatch, restore_gc_and_signals: None, tmp_path: Any
) -> None:
    """A Dask worker runs warm_up (and dask_task) in a process pinstt does not own: on an
    in-process cluster the caller's own; nothing there may be frozen (garbage made before
    would never be collected, its finalizers never run). Only worker_main freezes."""
    import torch

    from pinstt_cli.pipeline.batch import dask_run

    monkeypatch.setattr(torch, "set_num_threads", lambda n: None)
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        monkeypatch.setenv(var, "1")
    monkeypatch.setattr(worker, "run_job", lambda job: {"key": job.key})
    gc.unfreeze()
    worker.warm_up()
    assert gc.get_freeze_count() == 0
    job = {"spec_path": "a.yaml", "out_dir": "out", "key": "a"}
    assert dask_run.dask_task(job, str(tmp_path)) == {"key": "a"}
    assert gc.get_freeze_count() == 0
