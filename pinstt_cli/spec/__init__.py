"""The spec: what the user wrote, parsed, validated and checked (the models, the YAML reader, the
error wording, the cross-field checks and the canonical form)."""

from .agents import agent_spec, agent_specs
from .checks import semantic_problems
from .json_schema import spec_json_schema  # the editor's schema (load.py's is the bare one)
from .load import (
    load_spec,
    load_spec_text,
    spec_from_dict,
    spec_sha256,
    spec_to_dict,
    spec_to_yaml,
)
from .model import (
    SPEC_VERSION,
    AgentSpec,
    BallSpec,
    BoxSpec,
    ControllerSpec,
    DisturbanceSpec,
    FunnelSpec,
    LinearSpec,
    LipschitzSpec,
    LossWeights,
    MotionSpec,
    ObstacleSpec,
    OscillateSpec,
    SimulationSpec,
    Spec,
    SystemSpec,
    TaskSpec,
    TubeConfig,
    WaypointsSpec,
    WorkspaceSpec,
)

__all__ = [
    "AgentSpec",
    "BallSpec",
    "BoxSpec",
    "ControllerSpec",
    "DisturbanceSpec",
    "FunnelSpec",
    "LinearSpec",
    "LipschitzSpec",
    "LossWeights",
    "MAX_SPEC_BYTES",
    "MAX_YAML_NODES",
    "MotionSpec",
    "ObstacleSpec",
    "OscillateSpec",
    "SPEC_VERSION",
    "SimulationSpec",
    "Spec",
    "SystemSpec",
    "TaskSpec",
    "TubeConfig",
    "WaypointsSpec",
    "WorkspaceSpec",
    "agent_spec",
    "agent_specs",
    "load_spec",
    "load_spec_text",
    "semantic_problems",
    "spec_from_dict",
    "spec_json_schema",
    "spec_sha256",
    "spec_to_dict",
    "spec_to_yaml",
]


def __getattr__(name: str) -> object:
    """The YAML reader's limits, read from :mod:`.yaml_reader` when first asked for (importing
    it imports PyYAML, which importing the spec does not)."""
    if name in ("MAX_SPEC_BYTES", "MAX_YAML_NODES"):
        from . import yaml_reader

        return getattr(yaml_reader, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
