"""Rendering a report's figures, in this process or in a few forked ones.

:meth:`~.assemble.Inputs.fig` with ``workers > 1`` does not draw: it records the figure's
``draw`` and ``gif`` callables as jobs and returns a placeholder; :func:`render_jobs` then
runs every job (a PNG or a GIF each, the slowest first) on this process and ``workers - 1``
forked ones, which inherit the callables and the imported matplotlib, and :func:`fill` puts
the bytes into the report's sections. The figures are the same bytes as drawn in order in
one process (Agg is deterministic). Whether a pool pays is the caller's choice
(:func:`pinstt_cli.pipeline.cores.figure_workers`: only with a free core).
"""

from __future__ import annotations

import dataclasses
import gc
from collections.abc import Callable
from typing import Any

_JOBS: list[tuple[int, Callable[[], bytes]]] = []  # (index, job) as taken: inherited by the
# forked workers, not pickled


def render_jobs(
    jobs: list[Callable[[], bytes]], workers: int, costs: list[float] | None = None
) -> list[bytes]:
    """Every job's bytes, in order; with several jobs and ``workers``, drawn by this process
    and ``workers - 1`` forked ones together, each taking the next job not yet taken, else
    here. The jobs are taken the costliest first (``costs``, each job's guessed drawing
    time; without, in order): the processes then end within about the last, smallest job
    of each other (the longest-first rule), not within whatever job came last.

    This process draws too (before, it waited on a pool of ``workers``): one process fewer
    to fork and end. A worker sends each result as it is done, received by a thread here
    (so a worker never waits on a full pipe while this process draws); a job a worker took
    and did not finish (it raised, or the worker died) is drawn again here, where its error
    is raised."""
    if workers <= 1 or len(jobs) <= 1:
        return [job() for job in jobs]
    import multiprocessing
    import threading

    from ..figures.style import warm_up

    warm_up()  # once here, not once in each worker
    global _JOBS
    _JOBS = [(k, jobs[k]) for k in taking_order(len(jobs), costs)]
    ctx = multiprocessing.get_context("fork")
    taken = ctx.Value("i", 0)  # the index of the next job to take
    out: list[bytes | None] = [None] * len(jobs)
    procs, readers = [], []
    # Every object of this process moved to the collector's permanent generation before the
    # fork: a worker's collections then never visit (and so copy) the parent's pages
    # (the gc module's documented use of freeze() before fork)
    gc.freeze()
    try:
        pipes = []
        for _ in range(min(workers, len(jobs)) - 1):
            recv, send = ctx.Pipe(duplex=False)
            proc = ctx.Process(target=_worker, args=(taken, send), daemon=True)
            proc.start()
            send.close()
            procs.append(proc)
            pipes.append(recv)
        for recv in pipes:  # the threads after every fork
            reader = threading.Thread(target=_receive, args=(recv, out), daemon=True)
            reader.start()
            readers.append(reader)
        for n in _untaken(taken, len(jobs)):
            k, job = _JOBS[n]
            out[k] = job()
        for proc, reader in zip(procs, readers, strict=True):
            reader.join()
            proc.join()
    finally:
        _JOBS = []
        gc.unfreeze()
        for proc in procs:
            if proc.is_alive():  # an error or an interruption here
                proc.terminate()
    return [b if b is not None else jobs[k]() for k, b in enumerate(out)]


def taking_order(count: int, costs: list[float] | None) -> list[int]:
    """The jobs' indices in the order they are taken: the costliest first, ties in order."""
    return sorted(range(count), key=lambda k: -costs[k]) if costs else list(range(count))


def _untaken(taken: Any, count: int):  # noqa: ANN202 - a generator of positions
    """The positions (in the order of taking) of the jobs not yet taken by any process, each
    taken as it is yielded."""
    while True:
        with taken.get_lock():
            k = taken.value
            taken.value = k + 1
        if k >= count:
            return
        yield k


def _worker(taken: Any, send: Any) -> None:
    """A forked worker: draw the next untaken job until none is left, sending each
    (index, bytes); a job that raises is left to the parent (drawn there again). A Ctrl-C
    reaches the worker too (the terminal's process group): it ends quietly, the parent
    reports it."""
    import os

    try:
        for n in _untaken(taken, len(_JOBS)):
            k, job = _JOBS[n]
            try:
                data = job()
            except Exception:  # noqa: BLE001 - the parent draws it again and raises
                continue
            send.send_bytes(k.to_bytes(4, "little") + data)
    except KeyboardInterrupt:
        os._exit(130)  # no traceback from multiprocessing's bootstrap
    finally:
        send.close()


def _receive(recv: Any, out: list[bytes | None]) -> None:
    """A thread of the parent: a worker's results into ``out`` until its pipe closes."""
    with recv:
        while True:
            try:
                msg = recv.recv_bytes()
            except (EOFError, OSError):
                return
            out[int.from_bytes(msg[:4], "little")] = msg[4:]


def fill(sections: list[Any], pending: dict[int, tuple[int, int | None]], out: list[bytes]) -> list:
    """The sections with each placeholder figure (by ``id``) given its rendered bytes:
    ``pending[id(item)] = (png job, gif job or None)``."""
    done = []
    for sec in sections:
        figs = []
        for f in sec.figures:
            if id(f) in pending:
                p, g = pending[id(f)]
                f = dataclasses.replace(f, png=out[p], gif=None if g is None else out[g])
            figs.append(f)
        done.append(dataclasses.replace(sec, figures=tuple(figs)))
    return done
