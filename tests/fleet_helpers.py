"""The fleet example specs (task.agents, issue 17) among specs/*.yaml.

Fleets train, verify, simulate, log, report and run (tests/test_fleet*.py; `make examples` and
the slow train-and-verify loop over every example include specs/fleet-swap-8.yaml). The few
tests that need one robot's spec or tube (they read task.start, or build a single tube) take
:func:`single_robot` of the examples and say so.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

FLEET_SPECS: frozenset[str] = frozenset({"fleet-swap-8"})  # stems of specs/*.yaml


def single_robot(paths: Iterable[Path]) -> list[Path]:
    """``paths`` without the fleet specs of :data:`FLEET_SPECS`."""
    return [p for p in paths if p.stem not in FLEET_SPECS]
