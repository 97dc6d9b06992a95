"""The fleet example specs (task.agents, issue 17) among specs/*.yaml.

Fleet training, verification and simulation land separately (the lead is writing them). Until
then, the tests that train, verify or simulate every example spec, or read each one's
task.start, leave these out through :data:`FLEET_SPECS` (never silently: every such loop says
so). Remove this list and its uses when fleets train.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

FLEET_SPECS: frozenset[str] = frozenset({"fleet-swap-8"})  # stems of specs/*.yaml


def single_robot(paths: Iterable[Path]) -> list[Path]:
    """``paths`` without the fleet specs of :data:`FLEET_SPECS`."""
    return [p for p in paths if p.stem not in FLEET_SPECS]
