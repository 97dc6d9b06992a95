"""``pinstt_cli.verify``: one robot's tube or a fleet, whichever it is given."""

from __future__ import annotations

from typing import Any

from .fleet_verification import verify_fleet
from .verification import DEFAULT_MAX_DEPTH, DEFAULT_MAX_PIECES, DEFAULT_TIME_BUDGET
from .verification import verify as verify_tube


def verify(
    tube: Any,
    *,
    max_depth: int = DEFAULT_MAX_DEPTH,
    time_budget: float | None = DEFAULT_TIME_BUDGET,
    max_pieces: int | None = DEFAULT_MAX_PIECES,
    **options: Any,
) -> Any:
    """A :class:`~pinstt_cli.tube.Tube`'s certificate (:func:`.verification.verify`, which
    takes ``prune`` and ``initial_depth`` too), or a :class:`~pinstt_cli.tube.FleetTube`'s
    fleet certificate (:func:`.fleet_verification.verify_fleet`)."""
    if getattr(tube, "agents", None) is not None:
        return verify_fleet(
            tube, max_depth=max_depth, time_budget=time_budget, max_pieces=max_pieces
        )
    return verify_tube(
        tube, max_depth=max_depth, time_budget=time_budget, max_pieces=max_pieces, **options
    )
