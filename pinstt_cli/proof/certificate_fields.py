"""The field readers every certificate file shares (one robot's and a fleet's): canonical
payload hashing and strict, typed access to JSON fields (a malformed one raises _Bad)."""

from __future__ import annotations

import hashlib
import json
import math
from typing import Any


class _Bad(Exception):
    """A malformed field while reading a certificate (becomes ArtifactError)."""


def payload_sha256(data: dict[str, Any]) -> str:
    """sha256 (hex) of a certificate's JSON data without ``payload_sha256``: canonical JSON
    (sorted keys, no spaces, ASCII), the same for the written file and for what it reads as."""
    body = {k: v for k, v in data.items() if k != "payload_sha256"}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("ascii")).hexdigest()


def _num_out(x: float | None) -> float | None:
    """A JSON-safe number: non-finite values become null."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


_REQUIRED = object()


def _num_in(d: dict[str, Any], key: str, *, none: Any = _REQUIRED) -> Any:
    """A number field; ``null`` maps to ``none`` (refused when ``none`` is not given)."""
    if key not in d:
        raise _Bad(f"missing field '{key}'")
    v = d[key]
    if v is None:
        if none is _REQUIRED:
            raise _Bad(f"field '{key}' must be a number (got null)")
        return none
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise _Bad(f"field '{key}' must be a number (got {type(v).__name__})")
    return float(v)


def _get(
    d: dict[str, Any], key: str, types: type | tuple[type, ...], nullable: bool = False
) -> Any:
    if key not in d:
        raise _Bad(f"missing field '{key}'")
    v = d[key]
    if v is None and nullable:
        return None
    if isinstance(v, bool) and bool not in (types if isinstance(types, tuple) else (types,)):
        raise _Bad(f"field '{key}' has the wrong type (bool)")
    if not isinstance(v, types):
        raise _Bad(f"field '{key}' has the wrong type ({type(v).__name__})")
    return v


def _choice(d: dict[str, Any], key: str, allowed: tuple[str, ...]) -> str:
    v = _get(d, key, str)
    if v not in allowed:
        raise _Bad(f"field '{key}' must be one of {', '.join(allowed)} (got {v!r})")
    return v


def _sha(d: dict[str, Any], key: str, nullable: bool = False) -> str | None:
    v = _get(d, key, str, nullable=nullable)
    if v is not None and not (len(v) == 64 and all(ch in "0123456789abcdef" for ch in v)):
        raise _Bad(f"field '{key}' must be a sha256 (64 lowercase hex digits)")
    return v


def _no_extra(d: dict[str, Any], allowed: set[str], where: str) -> None:
    extra = sorted(set(d) - allowed)
    if extra:
        raise _Bad(f"{where}: unknown field(s) {', '.join(extra)}")


def check_payload(d: dict[str, Any], require: bool, hint: str = "") -> None:
    """Refuse a certificate's data whose ``payload_sha256`` is not a sha256 or not the hash
    of the rest; with ``require``, also one without it (``hint`` ends that message)."""
    if require and "payload_sha256" not in d:
        raise _Bad(f"missing field 'payload_sha256' (every certificate has one){hint}")
    if "payload_sha256" in d:
        want = _sha(d, "payload_sha256")
        try:
            got = payload_sha256(d)
        except (TypeError, ValueError) as exc:  # 1e999 parses as inf: not canonical JSON
            raise _Bad(f"unreadable content ({exc})") from None
        if got != want:
            raise _Bad("checksum mismatch (payload_sha256): the content was altered or damaged")
