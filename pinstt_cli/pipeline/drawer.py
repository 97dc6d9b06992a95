"""The report built by a process forked before the artifacts are loaded: :class:`Drawer`.

A fresh ``pinstt report`` process must import matplotlib and fill its first-draw caches
(:func:`~pinstt_cli.outputs.figures.style.warm_up`, about half a second) before it draws, and
must load the artifacts and prove the certificate again before it knows what to draw. Neither
needs the other. With a core free, :meth:`Drawer.start` forks a process at the start of
:func:`~.artifacts.generate_report` that warms up while this one loads and proves; this one
then sends it :func:`~pinstt_cli.outputs.report.build_report`'s arguments (pickled), the
drawer builds the report there (its figures on it and on one process it forks, which inherits
the warm caches: :func:`~pinstt_cli.outputs.report.render.render_jobs`) and sends the
:class:`~pinstt_cli.outputs.report.model.Report` back. This process never imports matplotlib.

The same bytes as built here: the same pure function of the same arguments. A drawer that
gives no report (it raised, died, or an argument does not pickle) leaves the build to this
process, where its error is raised as it would have been without the drawer; a fork that
fails (``OSError``: no process or memory to spare) gives no drawer. Nothing bounds the build's
time there any more than here: a drawer that ends without answering is seen at once (its
sentinel), and one left running when this process stops waiting (an error, a Ctrl-C) is ended.

``pinstt report`` forks its drawer earlier still, as the command line's package is imported
(:func:`start_early`, from :mod:`pinstt_cli.cli`): matplotlib's import then overlaps the
command line's own imports (typer, rich, the commands) too; :func:`take_early` hands it to
:func:`~.artifacts.generate_report`, and one never taken is ended at exit.
"""

from __future__ import annotations

import contextlib
import os
from typing import Any


class Drawer:
    """A forked process that warms matplotlib up, then builds one report (see the module).
    ``workers``: the processes its figures are drawn on, decided when it was started."""

    def __init__(self, proc: Any, send: Any, recv: Any, workers: int) -> None:
        self._proc, self._send, self._recv = proc, send, recv
        self.workers = workers
        self._thread: Any = None  # writing the arguments (send)
        self._sent = False

    @classmethod
    def start(cls, workers: int = 2) -> Drawer | None:
        """The drawer, forked now; None when the fork fails."""
        import gc
        import multiprocessing

        ctx = multiprocessing.get_context("fork")
        args_recv, args_send = ctx.Pipe(duplex=False)
        rep_recv, rep_send = ctx.Pipe(duplex=False)
        # not a daemon: a daemonic process may not fork, and the drawer forks one worker
        ours = (args_send, rep_recv)  # closed in the drawer: this process's death is its EOF
        proc = ctx.Process(target=_draw, args=(args_recv, rep_send, ours), daemon=False)
        # the objects of both processes moved out of the collector's reach while both live
        # (the gc module's documented use of freeze() before fork): no copied pages
        gc.freeze()
        try:
            proc.start()
        except OSError:  # no fork to spare (EAGAIN, ENOMEM): built here
            gc.unfreeze()
            for end in (args_recv, args_send, rep_recv, rep_send):
                end.close()
            return None
        args_recv.close()
        rep_send.close()
        return cls(proc, args_send, rep_recv, workers)

    def send(self, **kwargs: Any) -> None:
        """Give the drawer ``build_report``'s arguments: pickled here, now (what they hold may
        change after), written by a thread (the pipe takes them as the drawer reads, once it
        has warmed up), so that this process goes on meanwhile."""
        import threading
        from multiprocessing.reduction import ForkingPickler

        try:
            data = bytes(ForkingPickler.dumps(kwargs))
        except Exception:  # noqa: BLE001 - an argument that does not pickle: built here
            data = None
        self._thread = threading.Thread(target=self._write, args=(data,), daemon=True)
        self._thread.start()

    def _write(self, data: bytes | None) -> None:
        try:
            if data is not None:
                self._send.send_bytes(data)
                self._sent = True
        except OSError:  # the drawer is gone
            pass
        finally:
            self._send.close()

    def result(self) -> Any:
        """The report the drawer built from what :meth:`send` gave, or None."""
        from multiprocessing.connection import wait

        self._thread.join()
        if not self._sent:
            return None
        try:
            wait([self._recv, self._proc.sentinel])
            if not self._recv.poll():  # ended without an answer
                return None
            done, rep = self._recv.recv()
        except (EOFError, OSError):  # died while answering
            return None
        return rep if done else None

    def close(self) -> None:
        """End the drawer (at once if it still runs) and thaw the collector."""
        import gc

        if self._proc.is_alive():  # not asked, or not waited for (an error, an interruption)
            self._proc.terminate()
        self._proc.join()
        if self._thread is not None:  # its write fails once the drawer is gone
            self._thread.join()
        self._send.close()
        self._recv.close()
        gc.unfreeze()


_EARLY: list[Drawer] = []  # the drawer start_early forked, until taken


def start_early(workers: int) -> None:
    """Fork the drawer of the report this process will build now (:func:`take_early` gives
    it), its figures to be drawn on ``workers`` processes; one never taken is ended at exit
    (before multiprocessing's own exit handler, which would wait for it)."""
    import atexit

    if _EARLY:
        return
    drawer = Drawer.start(workers)
    if drawer is not None:
        _EARLY.append(drawer)
        atexit.register(_end_early)


def take_early() -> Drawer | None:
    """The drawer :func:`start_early` forked (once; None if none)."""
    return _EARLY.pop() if _EARLY else None


def _end_early() -> None:
    while _EARLY:
        _EARLY.pop().close()


def _draw(recv: Any, send: Any, parents: tuple[Any, ...] = ()) -> None:
    """The drawer: warm up, read the arguments, send ``(True, Report)``, or ``(False, None)``
    when it raised (this process then builds it and raises the error). No arguments (the
    parent closed its end or died: bad input, an error): it ends; so it first closes its
    copies of the parent's ends (``parents``), which would keep its own pipe open for ever. A
    Ctrl-C reaches this process too (the terminal's process group): it ends quietly, the
    parent reports it."""
    for end in parents:
        end.close()
    try:
        try:
            from ..outputs.figures.style import warm_up

            warm_up()
        except Exception:  # noqa: BLE001 - the build below fails too: done there
            pass
        try:
            kwargs = recv.recv()
        except (EOFError, OSError):
            return
        try:
            from ..outputs.report import build_report

            result: tuple[bool, Any] = (True, build_report(**kwargs))
        except Exception:  # noqa: BLE001 - built again by the parent, which raises it
            result = (False, None)
        try:
            send.send(result)
        except Exception:  # noqa: BLE001 - a report that does not pickle: built there
            with contextlib.suppress(OSError):  # (the parent gone: no one to tell)
                send.send((False, None))
    except KeyboardInterrupt:
        os._exit(130)  # no traceback from multiprocessing's bootstrap
    finally:
        recv.close()
        send.close()
