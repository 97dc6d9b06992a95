"""The fleet example specs (task.agents, issue 17) among specs/*.yaml.

Fleets simulate, log, report and run (tests/test_fleet_sim.py, test_fleet_outputs.py; `make
examples` runs specs/fleet-swap-8.yaml). The tests that read each example's task.start, and
the slow train-and-verify loop over every example, still leave these out through
:data:`FLEET_SPECS` (never silently: every such loop says so).
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

FLEET_SPECS: frozenset[str] = frozenset({"fleet-swap-8"})  # stems of specs/*.yaml


def single_robot(paths: Iterable[Path]) -> list[Path]:
    """``paths`` without the fleet specs of :data:`FLEET_SPECS`."""
    return [p for p in paths if p.stem not in FLEET_SPECS]
