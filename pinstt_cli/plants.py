"""Plant registry (numpy only). Filled in by the simulate stage; names are validated by specs."""

from __future__ import annotations

from typing import Any

BUILTIN_PLANTS = (
    "single_integrator",
    "omnidirectional_robot",
    "double_integrator",
    "chain_integrator",
    "nonlinear_pure_feedback",
)


def plant_names() -> list[str]:
    """Names valid in ``system.plant``: the built-ins and the ``pinstt.plants`` entry points."""
    from importlib.metadata import entry_points

    extra = [ep.name for ep in entry_points(group="pinstt.plants")]
    return sorted(set(BUILTIN_PLANTS) | set(extra))


def parameter_problems(spec: Any) -> list[tuple[tuple[Any, ...], str]]:
    """Problems with ``system.parameters`` / ``initial_state`` for the chosen plant."""
    return []
