"""Pydantic validation errors as short messages a user can act on, at a field path and line.

``task.obstacles[2].ball.radius: must be > 0 (got -0.5)``; unknown keys get a "did you mean";
the branches of a union field are merged into one message. Used by
:func:`pinstt_cli.spec.load_spec`.
"""

from __future__ import annotations

import datetime
import difflib
import json
import typing
from typing import Any

from pydantic import BaseModel, ValidationError

from .field_paths import path_part, path_str
from .model import SPEC_VERSION, FieldErrors, Spec


def line_for(lines: dict[tuple[Any, ...], int], loc: tuple[Any, ...]) -> int | None:
    """The line of the field at ``loc``, or of its nearest written ancestor."""
    for k in range(len(loc), -1, -1):
        if tuple(loc[:k]) in lines:
            return lines[tuple(loc[:k])]
    return None


def _clean_loc(data: Any, loc: tuple[Any, ...]) -> tuple[tuple[Any, ...], bool]:
    """The field path of a pydantic error location, and whether union branch tags were cut.

    Pydantic puts the names of union branches into locations (``constrained-int``,
    ``literal['auto']``, ``[key]``); they are not fields a user wrote. A part is kept when it
    is a key or index present in the data, or a field of the model there (a missing field).
    """
    out: list[Any] = []
    cur: Any = data
    present = True
    cut = False
    for part in loc:
        if present and isinstance(cur, dict):
            try:
                found = part in cur
            except TypeError:
                found = False
            if found:
                out.append(path_part(part))
                cur = cur[part]
                continue
        if present and isinstance(cur, list | tuple) and type(part) is int and 0 <= part < len(cur):
            out.append(part)
            cur = cur[part]
            continue
        owner = _model_at(tuple(out))
        if isinstance(part, str) and owner is not None and part in owner.model_fields:
            out.append(part)
            present = False
            continue
        cut = True
    return tuple(out), cut


def _model_at(loc: tuple[Any, ...]) -> type[BaseModel] | None:
    """The pydantic model that owns the field at ``loc`` (for "did you mean" suggestions)."""
    model: Any = Spec
    for part in loc:
        if isinstance(part, int) or model is None:
            continue
        field = model.model_fields.get(part)
        if field is None:
            return None
        model = inner_model(field.annotation)
    return model if isinstance(model, type) and issubclass(model, BaseModel) else None


def inner_model(annotation: Any) -> Any:
    """The pydantic model inside an annotation (``X | None``, ``tuple[X, ...]``), or None."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in typing.get_args(annotation):
        found = inner_model(arg)
        if found is not None:
            return found
    return None


def _got(value: Any) -> str:
    """The offending value as the user wrote it in YAML (null, true, [1, 2]), shortened."""
    if value is None or isinstance(value, bool):
        text = json.dumps(value)
    elif isinstance(value, dict | list | tuple):
        text = json.dumps(value, default=str, ensure_ascii=False)
    elif isinstance(value, datetime.date):
        text = f"the date {value.isoformat()}"
    else:
        text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _bound(value: Any) -> str:
    if isinstance(value, int | float) and not isinstance(value, bool):
        return f"{value:g}"
    return repr(value)


def _message(err: dict[str, Any], loc: tuple[Any, ...]) -> str:
    """A short message for one pydantic error at the (cleaned) field path ``loc``."""
    kind, ctx, value = err["type"], err.get("ctx") or {}, err.get("input")
    if kind == "extra_forbidden":
        key = str(loc[-1]) if loc else "?"
        owner = _model_at(loc[:-1])
        valid = sorted(owner.model_fields) if owner is not None else []
        close = difflib.get_close_matches(key, valid, n=1, cutoff=0.6)
        hint = (
            f" (did you mean '{close[0]}'?)"
            if close
            else (f" (valid: {', '.join(valid)})" if valid else "")
        )
        return f"unknown key '{key}'{hint}"
    if kind == "missing":
        return "required field is missing"
    if kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        op = {
            "greater_than": ">",
            "greater_than_equal": ">=",
            "less_than": "<",
            "less_than_equal": "<=",
        }[kind]
        bound = _bound(next(iter(ctx.values()))) if ctx else "?"
        return f"must be {op} {bound} (got {_got(value)})"
    if kind == "finite_number":
        return f"must be a finite number (got {_got(value)})"
    if kind in ("float_type", "int_type", "float_parsing", "int_parsing", "int_from_float"):
        want = "a number" if kind.startswith("float") else "an integer"
        hint = ""
        if isinstance(value, str):
            try:
                float(value)
                hint = "; write it without quotes"
            except ValueError:
                pass
        return f"must be {want} (got {_got(value)}{hint})"
    if kind in ("tuple_type", "list_type"):
        return f"must be a list (got {_got(value)})"
    if kind in ("model_type", "model_attributes_type", "dict_type"):
        return f"must be a mapping (got {_got(value)})"
    if kind in ("string_type",):
        return f"must be a string (got {_got(value)})"
    if kind in ("bool_type", "bool_parsing"):
        return f"must be true or false (got {_got(value)})"
    if kind == "literal_error" and loc == ("version",):
        return f"unsupported spec version {_got(value)} (this pinstt reads version {SPEC_VERSION})"
    if kind == "literal_error":
        return f"must be one of {ctx.get('expected', '?')} (got {_got(value)})"
    if kind == "too_short":
        return f"needs at least {ctx.get('min_length')} item(s) (got {ctx.get('actual_length')})"
    if kind == "too_long":
        return f"allows at most {ctx.get('max_length')} item(s) (got {ctx.get('actual_length')})"
    if kind == "value_error":
        return str(ctx.get("error", err["msg"]))
    msg = str(err["msg"]) or kind
    return f"{msg[0].lower()}{msg[1:]} (got {_got(value)})"


def _merge(messages: list[str]) -> str:
    """One message for the alternatives of a union: 'must be > 0, or one of 'auto' (got -1)'."""
    if len(messages) == 1:
        return messages[0]
    got = ""
    parts = []
    for k, m in enumerate(messages):
        if " (got " in m and m.endswith(")"):
            m, tail = m.rsplit(" (got ", 1)
            got = got or f" (got {tail}"
        parts.append(m.removeprefix("must be ") if k and messages[0].startswith("must be ") else m)
    return ", or ".join(parts) + got


_STRUCTURAL = {"tuple_type", "list_type", "model_type", "model_attributes_type", "dict_type"}


def pydantic_problems(
    exc: ValidationError, data: Any, source: str, lines: dict[tuple[Any, ...], int]
) -> list[tuple[str, int | None, str, str]]:
    """One problem per field; the alternatives of a union field merged into one message.

    For a union (``FunnelSpec | list of FunnelSpec``) pydantic reports every branch. A branch
    whose *shape* does not fit ("must be a list") is dropped when another branch fits the
    shape and fails on a value, here or deeper: that failure is the real problem.
    """
    grouped: dict[tuple[Any, ...], list[tuple[str, str]]] = {}
    union: set[tuple[Any, ...]] = set()
    for err in exc.errors(include_url=False):
        loc, cut = _clean_loc(data, tuple(err["loc"]))
        fields = (err.get("ctx") or {}).get("error")
        if isinstance(fields, FieldErrors):  # a model validator's problems at its fields
            for sub, msg in fields.problems:
                grouped.setdefault((*loc, *sub), []).append((msg, "value_error"))
            continue
        entry = (_message(err, loc), err["type"])
        if cut:
            union.add(loc)
        if entry not in grouped.setdefault(loc, []):
            grouped[loc].append(entry)
    problems = []
    typos = _typos(grouped, lines)
    for loc, entries in sorted(grouped.items(), key=lambda kv: kv[0] not in typos.values()):
        if any(o != loc and o[: len(loc)] == loc for o in grouped):
            # pydantic counts only the items that validated: "at least 1 item (got 0)" next
            # to the items' own errors is noise
            entries = [e for e in entries if e[1] != "too_short"]
        if loc in union:
            fits = [e for e in entries if e[1] not in _STRUCTURAL]
            deeper = any(o != loc and o[: len(loc)] == loc for o in union)
            if not fits and deeper:
                continue
            entries = [(_merge([m for m, _ in (fits or entries)]), "")]
        line = line_for(lines, loc)
        if loc in typos:  # the likely cause is the misspelt key: said first, on its line
            line = line_for(lines, typos[loc])
            entries = [(f"{m} (written '{typos[loc][-1]}'?)", k) for m, k in entries]
        for msg, _ in entries:  # (an emptied list of entries reports nothing here)
            problems.append((source, line, path_str(loc), msg))
    return problems


def _typos(
    grouped: dict[tuple[Any, ...], list[tuple[str, str]]], lines: dict[tuple[Any, ...], int]
) -> dict[tuple[Any, ...], tuple[Any, ...]]:
    """{missing field: the unknown key beside it whose "did you mean" names it}: the
    ``required field is missing`` of ``radius`` is the consequence of ``raduis``, so the
    unknown key is printed first and the missing field on its line after it."""
    out: dict[tuple[Any, ...], tuple[Any, ...]] = {}
    for loc, entries in grouped.items():
        for msg, kind in entries:
            if kind != "extra_forbidden" or not loc or "(did you mean '" not in msg:
                continue
            meant = msg.split("(did you mean '", 1)[1].split("'", 1)[0]
            missing = (*loc[:-1], meant)
            if any(k == "missing" for _, k in grouped.get(missing, ())):
                out[missing] = loc
    return out
