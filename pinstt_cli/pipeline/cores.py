"""How many processes may draw a report's figures now: :func:`figure_workers`.

Light on purpose (``os`` only), as :mod:`.drawer` is: ``pinstt report`` asks it before it forks
its drawer (:mod:`pinstt_cli.cli.early`), which should inherit only what it needs (numpy,
pydantic, the spec's models), not what the artifacts' loading imports."""

from __future__ import annotations

import os


def figure_workers() -> int:
    """2 (the figures drawn on two forked processes) when a core is free now: at least two
    cores and, on each of three reads of the kernel's count of runnable tasks a few ms apart
    (this process included), at most cores - 1 of them; else 1. On a busy machine a second
    process only takes turns with the first (benchmarks/report.py measures both). The load
    average, a one-minute mean, was the test before: it counts the work this process and the
    commands just before it did (``pinstt run``'s training, a benchmark's previous process),
    so on an idle machine it sat near 1 and the figures were drawn on one process. Without
    /proc the load average decides."""
    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cores = os.cpu_count() or 1
    if cores < 2:
        return 1
    running = _running_now()
    if running is not None:
        return 2 if running <= cores - 1 else 1
    try:
        load = os.getloadavg()[0]
    except OSError:
        return 1
    return 2 if load <= cores - 1 else 1


def _running_now(reads: int = 3, gap_s: float = 0.002, path: str = "/proc/loadavg") -> int | None:
    """The most runnable tasks over ``reads`` reads of /proc/loadavg (its fourth field,
    ``running/total``, counts this process), or None where it cannot be read."""
    import time

    most = 0
    for k in range(reads):
        if k:
            time.sleep(gap_s)
        try:
            with open(path, encoding="ascii") as f:
                most = max(most, int(f.read().split()[3].split("/")[0]))
        except (OSError, ValueError, IndexError):
            return None
    return most
