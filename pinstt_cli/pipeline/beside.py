"""One piece of work on a forked process while this one does another: :func:`beside`.

``pinstt report`` proves a certificate again before it draws (a certificate file is a record
anyone can edit), and drawing first imports matplotlib and fills its caches
(``figures.style.warm_up``): neither needs the other, and each is a tenth to half a second
of CPU, so with a core free the proof runs on a forked process while this one imports. The
result comes back pickled through a pipe: the same object the work returns here. A child that
gives none (it raised, or died) leaves the work to be done again here, where its error is
raised as it would have been without the fork.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any, TypeVar

T = TypeVar("T")


def beside(work: Callable[[], T], meanwhile: Callable[[], Any]) -> T:
    """``work()``'s result, computed on a forked process while ``meanwhile()`` runs here (see
    the module); ``work()`` run here when the child returns nothing."""
    import gc
    import multiprocessing

    ctx = multiprocessing.get_context("fork")
    recv, send = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_child, args=(work, send), daemon=True)
    # every object moved out of the collector's reach while both processes live: a
    # collection then visits (and so copies, page by page) none of the shared heap, in the
    # child nor here (the gc module's documented use of freeze() before fork)
    gc.freeze()
    proc.start()
    send.close()
    done, value = False, None
    try:
        meanwhile()
        try:
            done, value = recv.recv()
        except (EOFError, OSError):  # the child died before it answered
            done = False
        proc.join()
    finally:
        recv.close()
        if proc.is_alive():  # meanwhile() raised, or an interruption
            proc.terminate()
            proc.join()
        gc.unfreeze()
    return value if done else work()


def _child(work: Callable[[], Any], send: Any) -> None:
    """The forked process: ``(True, work())`` sent back, or ``(False, None)`` when it raised
    (the parent then does the work itself and raises the error). A Ctrl-C reaches this
    process too (the terminal's process group): it ends quietly, the parent reports it."""
    try:
        try:
            result = (True, work())
        except Exception:  # noqa: BLE001 - done again by the parent, which raises it
            result = (False, None)
        try:
            send.send(result)
        except Exception:  # noqa: BLE001 - a result that does not pickle: done there
            send.send((False, None))
    except KeyboardInterrupt:
        os._exit(130)  # no traceback from multiprocessing's bootstrap
    finally:
        send.close()
