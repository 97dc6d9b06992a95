"""A certificate file's claim, proved again before anyone writes it down.

A certificate file is a record, not evidence: ``payload_sha256`` catches damage, not edits
(anyone can change "violated" to "certified" and hash the file again), and a file that agrees
with itself (:mod:`.consistency`) may still not be what the proof gives. The proof is cheap and
deterministic (its default budgets are counted in pieces, not seconds), so ``simulate``,
``report`` and ``run`` run it again (:func:`recheck`) and write only what it gives now.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from ..errors import ArtifactError, InputError
from .verification import verify

REVERIFY = "verify the tube again: pinstt verify TUBE"


def _budgets(cert: Any) -> dict[str, Any]:
    """The work budgets the file was made with (``settings``), never its clock."""
    settings = getattr(cert, "settings", None) or {}
    out: dict[str, Any] = {}
    depth = settings.get("max_depth")
    if isinstance(depth, int) and not isinstance(depth, bool) and 0 <= depth <= 60:
        out["max_depth"] = depth
    pieces = settings.get("max_pieces", 0)
    if pieces is None or (isinstance(pieces, int) and not isinstance(pieces, bool) and pieces > 0):
        out["max_pieces"] = pieces
    return out


def recheck(cert: Any, tube: Any, *, exact: bool = False) -> Any:
    """``tube``'s certificate proved again with the budgets ``cert`` records (its depth and
    pieces; no time budget), for a ``cert`` already matched to ``tube``
    (:func:`~.certificate.certificate_mismatch`). Returns the fresh certificate; raises
    ArtifactError when the file claims a status (of the whole, or of any constraint, speed
    limit or pair) the proof does not give: the file was edited, or made by a pinstt that
    proved something else. ``exact``: refuse any other status too, also a weaker one (a run
    folder's certificate is then simply written again).
    """
    fresh = verify(tube, **_budgets(cert))
    why = _disagreement(cert, fresh, exact)
    if why is not None:
        raise ArtifactError(
            f"the certificate says {why}, but the proof run again gives otherwise (it was "
            f"edited, or made by another pinstt); {REVERIFY}"
        )
    return fresh


CLAIMS = ("certified", "violated", "proved")  # what a file asserts; "inconclusive" and
# "unproved" assert nothing (a run cut short by a clock may be proved in full now)


def _disagreement(old: Any, new: Any, exact: bool = False) -> str | None:
    """What ``old`` claims that ``new`` does not (statuses only: the numbers of a proof may
    differ in the last bits between machines), or None. Only claims count: a certificate
    "inconclusive" (say, stopped by --time-budget) that the proof now certifies is taken, and
    what is written is the proof's "certified"."""
    if (exact or old.status in CLAIMS) and old.status != new.status:
        return f"{old.status!r} ({new.status!r} now)"
    mine, theirs = old.rows(), new.rows()  # every row's status by name: agents, pairs
    for name, st in mine.items():
        if (exact or st in CLAIMS) and name in theirs and theirs[name] != st:
            return f"{name} is {st!r} ({theirs[name]!r} now)"
    if set(mine) != set(theirs) and getattr(old, "proves_speed", True):
        extra = sorted(set(mine) ^ set(theirs))
        return f"other rows than the proof has ({extra[0]})"
    return None


# ----------------------------------------------------------------------------------------
# The certificate of a tube file, as simulate and export find it
@dataclass(frozen=True)
class Found:
    """A tube's certificate as found: the status (the proof's once :func:`prove_found` ran:
    certified | violated | inconclusive; or absent | unreadable | for-another-tube |
    not-reproduced), the certificate (None unless it is this tube's, and once proved, what the
    proof gives), the warnings for the user, where it was and whether it was given."""

    status: str
    certificate: Any
    warnings: tuple[str, ...] = ()
    path: Path | None = None
    explicit: bool = False


def find_certificate(tube: Any, tube_path: Path, cert_path: Path | None) -> Found:
    """The certificate given (``cert_path``), else ``certificate.json`` next to TUBE, read and
    matched to ``tube`` (both hashes), not yet proved (:func:`prove_found`, long work, comes
    after the outputs are checked). A given certificate that is missing, unreadable or another
    tube's is bad input; the one next to TUBE only warns."""
    from .certificate import certificate_mismatch, load_certificate

    explicit = cert_path is not None
    path = cert_path if cert_path is not None else tube_path.parent / "certificate.json"
    if not path.exists():
        if explicit:
            raise InputError(f"{path}: no such certificate")
        return Found("absent", None, (), path, explicit)
    try:
        cert = load_certificate(path)
    except ArtifactError as exc:
        if explicit:
            raise
        return Found("unreadable", None, (f"ignoring {exc}",), path, explicit)
    why = certificate_mismatch(cert, tube)
    if why is not None:
        if explicit:
            raise InputError(f"{path}: not a certificate of {tube_path}: {why}; verify this "
                             f"tube: pinstt verify {tube_path}")  # fmt: skip
        warn = f"ignoring {path}: not a certificate of this tube: {why}"
        return Found("for-another-tube", None, (warn,), path, explicit)
    return Found(str(cert.status), cert, (), path, explicit)


def prove_found(found: Found, tube: Any) -> Found:
    """``found``'s claim proved again (:func:`recheck`): the status and certificate become the
    proof's. A claim that does not reproduce is bad input when the certificate was given, else
    a warning and the status "not-reproduced"."""
    if found.certificate is None:
        return found
    try:
        fresh = recheck(found.certificate, tube)
    except ArtifactError as exc:
        if found.explicit:
            raise ArtifactError(f"{found.path}: {exc}") from None
        warn = f"ignoring {found.path}: {exc}"
        return replace(found, status="not-reproduced", certificate=None, warnings=(warn,))
    return replace(found, status=str(fresh.status), certificate=fresh)
