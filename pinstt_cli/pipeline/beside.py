"""One piece of work on a forked process while this one does another: :func:`beside`.

``pinstt report`` proves a certificate again before it draws (a certificate file is a record
anyone can edit), and drawing first imports matplotlib and fills its caches
(``figures.style.warm_up``): neither needs the other, and each is a tenth to half a second
of CPU, so with a core free the proof runs on a forked process while this one imports. The
result comes back pickled through a pipe: the same object the work returns here. A child that
gives none (it raised, or died), none within :data:`LIMIT_S` (it hangs: it is ended), or a
fork that fails (``OSError``: no process or memory to spare) leaves the work to be done here,
where its error is raised as it would have been without the fork. The work is deterministic
(a proof), so done here it gives the same result.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any, TypeVar

T = TypeVar("T")

LIMIT_S = 60.0  # a child silent this long is ended and the work done here (a proof: 0.1-1 s)


def beside(work: Callable[[], T], meanwhile: Callable[[], Any]) -> T:
    """``work()``'s result, computed on a forked process while ``meanwhile()`` runs here (see
    the module); ``work()`` run here when the child returns nothing, nothing within
    :data:`LIMIT_S`, or cannot be started."""
    import gc
    import multiprocessing

    ctx = multiprocessing.get_context("fork")
    recv, send = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_child, args=(work, send), daemon=True)
    # every object moved out of the collector's reach while both processes live: a
    # collection then visits (and so copies, page by page) none of the shared heap, in the
    # child nor here (the gc module's documented use of freeze() before fork)
    gc.freeze()
    try:
        proc.start()
    except OSError:  # no fork to spare (EAGAIN, ENOMEM): both done here, one after the other
        gc.unfreeze()
        recv.close()
        send.close()
        meanwhile()
        return work()
    send.close()
    done, value = False, None
    try:
        meanwhile()
        try:
            if recv.poll(LIMIT_S):
                done, value = recv.recv()
        except (EOFError, OSError):  # the child died before it answered
            done = False
        proc.join(LIMIT_S if done else 0)  # a silent child is ended below
    finally:
        recv.close()
        if proc.is_alive():  # silent past the limit, meanwhile() raised, or an interruption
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
