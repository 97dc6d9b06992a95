"""The spec's field types and the base of its models: numbers strict (no "1.0" strings, no
booleans) and finite; every model frozen and refusing unknown keys."""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field

# ----------------------------------------------------------------------------------------
# Field types. Numbers are strict (no "1.0" strings, no booleans) and finite.
Real = Annotated[float, Field(strict=True, allow_inf_nan=False)]
PosReal = Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0)]
NonNegReal = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0)]
PosInt = Annotated[int, Field(strict=True, gt=0)]
NonNegInt = Annotated[int, Field(strict=True, ge=0)]
Vector = Annotated[tuple[Real, ...], Field(min_length=1)]
Name = Annotated[str, Field(strict=True, min_length=1, max_length=200)]


class _Model(BaseModel):
    # defer_build: each model's validator and serializer are built when first used, not at
    # import: built then for Spec once, its nested models with it, instead of once for each of
    # 29 models at import (0.05 s less to import the spec: `pinstt report` forks its drawer
    # after it). A model default is made by ``model_construct()`` (its fields' defaults, which
    # validate; ``FunnelSpec``'s check passes): calling the model would build it at import.
    model_config = ConfigDict(extra="forbid", frozen=True, defer_build=True)


class FieldErrors(ValueError):
    """A model validator's problems at fields below the model: ((field path, message), ...).

    Pydantic places a model validator's error at the model itself; :mod:`.messages` reports
    each of these at its own field (the line of ``task.agents``, not of ``task``)."""

    def __init__(self, problems: list[tuple[tuple[Any, ...], str]]) -> None:
        super().__init__("; ".join(f"{'.'.join(map(str, loc))}: {msg}" for loc, msg in problems))
        self.problems = problems


def _exactly_one(obj: Any, names: tuple[str, ...], what: str) -> None:
    given = [n for n in names if getattr(obj, n) is not None]
    if len(given) != 1:
        raise ValueError(f"{what} needs exactly one of {', '.join(names)} (got {len(given)})")
