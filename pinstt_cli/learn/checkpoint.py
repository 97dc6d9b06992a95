"""The tube checkpoint (``tube.pt``): one file, plain data only, loaded without executing code.

Format (schema_version 1, or 2 for a tube with a base curve): ``torch.save`` of one dict holding
only dict / list / str / int / float / bool / None and float64 tensors:

    format           "pinstt-tube"
    schema_version   1, or 2 when the tube has a base curve (older pinstt reads the others)
    pinstt_version   the version that wrote it
    spec             the full spec, canonical form (spec_to_dict: every default filled in)
    spec_sha256      spec_sha256 of that spec
    architecture     {input: 1, hidden: [...], output: n + 1, activation, boundary}: the layout
                     trained, which after escalation (``tube.escalate``, docs/train.md) may
                     differ from spec.tube's hidden / activation; the weights must fit it
    dtype            the training dtype ("float64" | "float32"); weights are stored float64
    converged        training met every constraint at every collocation point
    training         training statistics (epochs, final loss terms, loss history, no clock
                     readings: TIMING_KEYS are not written, so the bytes repeat;
                     collocation set, refinement rounds, verifier status, ...)
    weights, biases  lists of tensors, (out, in) and (out,) per layer, like torch.nn.Linear
    base_curve       (schema 2) the route's spline of the exact ansatz: {knots, values, slopes}
                     as lists of floats (exact: JSON floats round-trip), pinstt_cli.tube.BaseCurve
    target_end       (schema 6, only for a spec whose end training chose: task.target.any_of
                     or a free end) {member (index, or null: a free end), center, radius};
                     the embedded spec is the user's, this ball is put back in on loading
    payload_sha256   sha256 over everything above (canonical JSON + raw tensor bytes)

Loading reads the archive without importing torch (:mod:`.torch_zip`: an unpickler that
accepts only plain containers and float tensors, as ``torch.load(weights_only=True)`` does for
these files; tensors come back as numpy arrays), so a crafted file cannot run code, and a
report or a proof does not wait a second for torch. Then every field is
checked, and any problem (truncated or altered bytes, another format, an unknown
schema_version, a spec that does not match, shapes that do not fit the recorded architecture,
an architecture the spec cannot have produced, non-finite
weights) raises :class:`~pinstt_cli.errors.ArtifactError` (exit 2) naming the reason.
Written atomically (:mod:`pinstt_cli.atomic`).
"""

from __future__ import annotations

import hashlib
import io
import json
import sys
from functools import singledispatch
from pathlib import Path
from typing import Any

import numpy as np

from .._version import __version__
from ..atomic import atomic_open
from ..errors import ArtifactError, SpecError
from ..spec import Spec, spec_from_dict, spec_sha256, spec_to_dict
from ..tube import (
    ACTIVATIONS,
    BaseCurve,
    Boundary,
    FleetTube,
    Tube,
    architecture,
    architecture_shapes,
    tube_architecture,
)

FORMAT = "pinstt-tube"
SCHEMA_VERSION = 2  # the newest this pinstt writes (for a tube with a base curve)
READS = (1, 2, 3, 5, 6)  # 3: the base curve records the visits' times (task.visits); 5: and the
# member chosen for each any_of visit (visit_branches); 6: the end ball training chose
# (target_end: task.target.any_of or a free end; the base curve as in 1, 2, 3 or 5)
TARGET_END_SCHEMA = 6
FLEET_SCHEMA_VERSION = 4  # a fleet: one entry per agent, each a checkpoint dict of 1 to 3
MAX_CHECKPOINT_BYTES = 256 * 1024 * 1024  # a tube is kilobytes; refuse absurd files unread
_TENSOR_KEYS = ("weights", "biases")


def file_sha256(path: str | Path) -> str:
    """sha256 of a file's bytes (hex); what certificates and logs cite as ``tube_sha256``."""
    h = hashlib.sha256()
    try:
        with open(path, "rb") as fh:
            for chunk in iter(lambda: fh.read(1 << 20), b""):
                h.update(chunk)
    except OSError as exc:
        raise ArtifactError(f"{path}: cannot read: {exc.strerror or exc}") from None
    return h.hexdigest()


def _plain(obj: Any, where: str = "metadata") -> Any:
    """Plain, torch.load(weights_only=True)-safe data: numpy scalars and tuples converted."""
    if type(obj) is float:  # most of a training record (its histories): kept as it is
        return obj
    if obj is None or isinstance(obj, bool | str):
        return obj
    if isinstance(obj, int | np.integer):
        return int(obj)
    if isinstance(obj, float | np.floating):
        return float(obj)
    if isinstance(obj, dict):
        return {str(k): _plain(v, f"{where}.{k}") for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        inner = f"{where}[]"
        return [v if type(v) is float else _plain(v, inner) for v in obj]
    if isinstance(obj, np.ndarray):
        return _plain(obj.tolist(), where)
    raise TypeError(f"{where}: {type(obj).__name__} cannot be stored in a checkpoint")


# The training record's clock readings: not written, so the same spec, seed and pinstt give
# the same file bytes (Make, DVC and CI caches key on them). The times stay in the trained
# tube's metadata in memory, in ``train --json`` and in run.json's train stage.
TIMING_KEYS = frozenset(
    {"wall_time_s", "optimization_time_s", "planning_time_s", "route_search_time_s",
     "time_s", "search_s", "proof_s", "elapsed_s"}
)  # fmt: skip


def timeless(record: Any) -> Any:
    """``record`` (plain data) without the :data:`TIMING_KEYS`, at any depth."""
    if isinstance(record, dict):
        return {k: timeless(v) for k, v in record.items() if k not in TIMING_KEYS}
    if isinstance(record, list):
        return [v if type(v) is float else timeless(v) for v in record]
    return record


def _digest(obj: dict[str, Any]) -> str:
    """sha256 over the checkpoint's content except ``payload_sha256`` itself (tensors as torch
    tensors, when saving, or as the numpy arrays :mod:`.torch_zip` reads: the same digest)."""
    h = hashlib.sha256()
    meta = {k: v for k, v in obj.items() if k not in (*_TENSOR_KEYS, "payload_sha256")}
    h.update(json.dumps(meta, sort_keys=True, separators=(",", ":")).encode("utf-8"))
    for key in _TENSOR_KEYS:
        for t in obj[key]:
            if not _is_tensor(t):
                raise ArtifactError(f"{key} must be tensors (found {type(t).__name__})")
            a = _array(t)
            h.update(f"{key}|torch.{a.dtype.name}|{tuple(a.shape)}|".encode())
            h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


def _is_tensor(t: Any) -> bool:
    """A tensor as read (a numpy array) or as written (a torch tensor, torch then imported)."""
    if isinstance(t, np.ndarray):
        return True
    torch = sys.modules.get("torch")
    return torch is not None and isinstance(t, torch.Tensor)


def _array(t: Any) -> np.ndarray:
    return t if isinstance(t, np.ndarray) else t.detach().cpu().contiguous().numpy()


def _schema_of(base: BaseCurve | None) -> int:
    """1 without a base curve, 2 with one, 3 with visit times, 5 with any_of choices too."""
    if base is None:
        return 1
    if base.visit_times is None:
        return 2
    return 3 if base.visit_branches is None else 5


def tube_to_dict(tube: Tube) -> dict[str, Any]:
    """The checkpoint dict of a tube (what :func:`save_tube` writes)."""
    import torch

    meta = tube.metadata if isinstance(tube.metadata, dict) else {}
    training = timeless(_plain(meta.get("training", {}), "training"))
    end = tube.spec.task.end_choice
    obj: dict[str, Any] = {
        "format": FORMAT,
        "schema_version": _schema_of(tube.base) if end is None else TARGET_END_SCHEMA,
        "pinstt_version": __version__,
        "spec": spec_to_dict(tube.spec),
        "spec_sha256": spec_sha256(tube.spec),
        "architecture": tube_architecture(tube),
        "dtype": str(training.get("dtype", "float64")),
        "converged": bool(training.get("converged", False)),
        "training": training,
        "weights": [torch.tensor(np.asarray(w, dtype=np.float64)) for w in tube.weights],
        "biases": [torch.tensor(np.asarray(b, dtype=np.float64)) for b in tube.biases],
    }
    if tube.base is not None:
        obj["base_curve"] = tube.base.to_dict()
    if end is not None:  # the end ball training chose (learn/target_end.py)
        obj["target_end"] = target_end_record(tube.spec)
    obj["payload_sha256"] = _digest(obj)
    return obj


def target_end_record(spec: Spec) -> dict[str, Any]:
    """The end ball of a spec whose end training chose: {member (index or null: a free
    end), center, radius}."""
    end, tg = spec.task.end_choice, spec.task.target
    return {"member": end[1], "center": [float(x) for x in tg.center],
            "radius": float(tg.radius)}  # fmt: skip


def _target_end(rec: Any, spec: Spec, bad: Any) -> Spec:
    """The embedded spec with its recorded end ball, checked: an any_of member by index
    (the ball is the member's), or a free end (no target, with visits: a finite ball)."""
    task = spec.task
    if not isinstance(rec, dict) or set(rec) != {"member", "center", "radius"}:
        raise bad("target_end must be a mapping with center, member, radius")
    member, center, radius = rec["member"], rec["center"], rec["radius"]
    if not task.end_open:
        raise bad("target_end is recorded, but the embedded spec has a target ball of its own")
    if not (isinstance(center, list) and len(center) == task.dim
            and all(isinstance(x, float) and np.isfinite(x) for x in center)
            and isinstance(radius, float) and np.isfinite(radius) and radius > 0):  # fmt: skip
        raise bad(f"target_end needs a center of {task.dim} finite numbers and a radius > 0")
    if task.target is None:
        if member is not None:
            raise bad("target_end.member must be null for a free end (the spec has no target)")
        return spec.with_end(center, radius, None)
    members = task.target.any_of
    if type(member) is not int or not 0 <= member < len(members):
        raise bad(f"target_end.member must index task.target.any_of (0 to {len(members) - 1})")
    ball = members[member]
    if [float(x) for x in ball.center] != center or float(ball.radius) != radius:
        raise bad(f"target_end is not task.target.any_of[{member}]")
    return spec.with_end(None, 0.0, member)


def save_tube(tube: Tube | FleetTube, path: str | Path) -> Path:
    """Write ``tube`` (or a fleet) to ``path`` atomically (a partial file never appears under
    that name)."""
    import torch

    obj = checkpoint_dict(tube)
    buf = io.BytesIO()
    torch.save(obj, buf)
    with atomic_open(path, "wb") as fh:
        fh.write(buf.getvalue())
    # not remembered for checkpoint_sha256: only bytes that loading accepted are (a tube this
    # process built may still be one load_tube refuses, e.g. a diverged training's NaN weights)
    return Path(path)


# tube.sha256 of the checkpoints this process read and accepted, by the sha256 of their bytes
# (a function of the bytes; any other file, tampered or stale, misses and is checked in full)
_CONTENT_BY_BYTES: dict[str, str] = {}
_REMEMBERED = 256  # a batch worker's recent runs; the oldest dropped first


def _remember(bytes_sha: str, content_sha: str) -> None:
    _CONTENT_BY_BYTES.pop(bytes_sha, None)
    _CONTENT_BY_BYTES[bytes_sha] = content_sha
    while len(_CONTENT_BY_BYTES) > _REMEMBERED:
        del _CONTENT_BY_BYTES[next(iter(_CONTENT_BY_BYTES))]


def checkpoint_sha256(path: str | Path) -> str:
    """``load_tube(path).sha256`` (the tube's content hash, what certificates name), without
    building the tube again when this process read and accepted these very bytes before: the
    file is read and its bytes hashed each time, so a changed file is never given an old
    hash, and a file loading refuses is never given one.
    Raises ArtifactError as :func:`load_tube` does."""
    raw = _read_checkpoint(Path(path))
    key = hashlib.sha256(raw).hexdigest()
    sha = _CONTENT_BY_BYTES.get(key)
    if sha is None:
        sha = tube_from_bytes(raw, source=str(path)).sha256
        _remember(key, sha)
    return sha


def load_tube(path: str | Path, spec: Spec | None = None) -> Any:
    """Read and check a tube checkpoint; with ``spec``, refuse a tube trained for another spec.

    Returns a :class:`~pinstt_cli.tube.Tube`, or a :class:`~pinstt_cli.tube.FleetTube` for
    a fleet's checkpoint (schema_version 4).

    Raises ArtifactError (exit 2) with the reason for anything that is not a valid pinstt
    tube; never executes code from the file.
    """
    return tube_from_bytes(_read_checkpoint(Path(path)), source=str(path), spec=spec)


def _read_checkpoint(p: Path) -> bytes:
    """A checkpoint's bytes; ArtifactError when missing, a folder, too large or unreadable."""
    if not p.exists():
        raise ArtifactError(f"{p}: no such file")
    if p.is_dir():
        raise ArtifactError(f"{p}: is a directory, not a tube checkpoint")
    try:
        size = p.stat().st_size
        if size > MAX_CHECKPOINT_BYTES:
            raise ArtifactError(
                f"{p}: too large for a tube checkpoint ({size} bytes > {MAX_CHECKPOINT_BYTES})"
            )
        raw = p.read_bytes()
    except OSError as exc:
        raise ArtifactError(f"{p}: cannot read: {exc.strerror or exc}") from None
    return raw


def tube_from_bytes(raw: bytes, source: str = "<checkpoint>", spec: Spec | None = None) -> Any:
    """Parse and check checkpoint bytes (see :func:`load_tube`)."""
    try:
        return _tube_from_bytes(raw, source, spec)
    except ArtifactError:
        raise
    except Exception as exc:  # noqa: BLE001 - odd content that slipped past the checks
        raise ArtifactError(
            f"{source}: not a valid pinstt tube checkpoint: unreadable content ({_short(exc)})"
        ) from None


def _tube_from_bytes(raw: bytes, source: str, spec: Spec | None) -> Any:
    from .torch_zip import Refused, load_plain

    def bad(reason: str) -> ArtifactError:
        return ArtifactError(f"{source}: not a valid pinstt tube checkpoint: {reason}")

    if not raw:
        raise bad("the file is empty")
    if not raw.startswith(b"PK\x03\x04"):  # torch.save always writes a zip archive
        raise bad("not a torch zip archive (pinstt never writes any other format)")
    try:
        obj = load_plain(raw)
    except Refused:
        raise bad(
            "it holds Python objects other than plain data (loading it could run code); refused"
        ) from None
    except Exception as exc:  # noqa: BLE001 - any failure to parse is a corrupt file
        raise bad(f"the file is corrupt or truncated ({_short(exc)})") from None

    if not isinstance(obj, dict):
        raise bad(f"expected a mapping, found {type(obj).__name__}")
    if obj.get("format") != FORMAT:
        raise bad(f"format marker is {obj.get('format')!r}, not {FORMAT!r}")
    if obj.get("schema_version") == FLEET_SCHEMA_VERSION and not isinstance(
        obj.get("schema_version"), bool
    ):
        return _fleet_from_obj(obj, source, spec, bad)
    return _tube_from_obj(obj, source, spec, bad)


def _tube_from_obj(obj: dict[str, Any], source: str, spec: Spec | None, bad: Any) -> Tube:
    """One robot's tube from a loaded checkpoint dict (or a fleet's agent entry), checked."""
    version = obj.get("schema_version")
    if version not in READS or isinstance(version, bool):
        raise bad(
            f"unsupported schema_version {version!r} (this pinstt {__version__} reads "
            f"schema_version {' and '.join(map(str, READS))}; retrain with `pinstt train`)"
        )
    required = (
        "pinstt_version",
        "spec",
        "spec_sha256",
        "architecture",
        "dtype",
        "converged",
        "training",
        "weights",
        "biases",
        "payload_sha256",
    )
    if version in (2, 3, 5):
        required = (*required, "base_curve")
    if version == TARGET_END_SCHEMA:
        required = (*required, "target_end")
    missing = [k for k in required if k not in obj]
    if missing:
        raise bad(f"missing field(s): {', '.join(missing)}")
    for key in _TENSOR_KEYS:
        if not isinstance(obj[key], list) or not all(isinstance(t, np.ndarray) for t in obj[key]):
            raise bad(f"{key} must be a list of tensors")
    try:
        digest = _digest(obj)
    except (TypeError, ValueError, ArtifactError) as exc:
        raise bad(f"unreadable content ({_short(exc)})") from None
    if digest != obj["payload_sha256"]:
        raise bad("checksum mismatch: the content was altered or damaged")

    embedded, sha = _embedded_spec(obj, source, bad)
    _check_given_spec(spec, sha, source)
    if version == TARGET_END_SCHEMA:
        embedded = _target_end(obj["target_end"], embedded, bad)
    elif embedded.task.end_open:
        raise bad("the embedded spec leaves the end ball to training, but no target_end "
                  "is recorded")  # fmt: skip
    arch = _recorded_architecture(obj["architecture"], embedded, obj["training"], bad)
    weights, biases = obj["weights"], obj["biases"]
    shapes = architecture_shapes(arch)
    if len(weights) != len(shapes) or len(biases) != len(shapes):
        raise bad(
            f"{len(weights)} weight and {len(biases)} bias tensors, but the recorded "
            f"architecture has {len(shapes)} layers"
        )
    for i, (w, b, (out, inp)) in enumerate(zip(weights, biases, shapes, strict=True)):
        if tuple(w.shape) != (out, inp) or tuple(b.shape) != (out,):
            raise bad(
                f"layer {i}: shapes {tuple(w.shape)} and {tuple(b.shape)}, but the recorded "
                f"architecture needs {(out, inp)} and {(out,)}"
            )
        if w.dtype != np.float64 or b.dtype != np.float64:
            raise bad(
                f"layer {i}: tensors must be float64 (found torch.{w.dtype}, torch.{b.dtype})"
            )
        if not (np.isfinite(w).all() and np.isfinite(b).all()):
            raise bad(f"layer {i}: weights are not finite (NaN or infinity)")
    if version == TARGET_END_SCHEMA:  # the base curve of any earlier form, or none
        rec = obj.get("base_curve")
        form = 1 if rec is None else 2 if not isinstance(rec, dict) or "visit_times" not in rec \
            else 5 if "visit_branches" in rec else 3  # fmt: skip
        base = None if rec is None else _base_curve(rec, embedded, bad, form)
    else:
        base = _base_curve(obj.get("base_curve"), embedded, bad, version) if version > 1 else None
    training = obj["training"] if isinstance(obj["training"], dict) else {}
    if not isinstance(obj["converged"], bool):
        raise bad("converged must be true or false")
    metadata = {
        "architecture": arch,
        "training": {**training, "converged": obj["converged"]},
        "checkpoint": {
            "schema_version": int(version),
            "pinstt_version": str(obj["pinstt_version"]),
            "spec_sha256": sha,
            "dtype": str(obj["dtype"]),
        },
    }
    return Tube(
        embedded,
        tuple(np.array(w, np.float64) for w in weights),
        tuple(np.array(b, np.float64) for b in biases),
        arch["activation"],
        metadata,
        base,
    )


def _base_curve(rec: Any, spec: Spec, bad: Any, version: int = 2) -> BaseCurve:
    """The recorded base curve, checked: finite, knots on the 2^-24 grid, exact ends; in
    schema 3 also the visits' times (one per task.visits entry, a number or null)."""
    keys = {"knots", "values", "slopes"} | ({"visit_times"} if version in (3, 5) else set())
    keys |= {"visit_branches"} if version == 5 else set()
    if not isinstance(rec, dict) or set(rec) != keys:
        raise bad("base_curve must be a mapping with " + ", ".join(sorted(keys)))
    vb = rec.get("visit_branches")
    visits = spec.task.visit_list
    if vb is not None and (
        not isinstance(vb, list)
        or len(vb) != len(visits)
        or not all(
            (x is None and v.any_of is None)
            or (type(x) is int and v.any_of is not None and 0 <= x < len(v.any_of))
            for x, v in zip(vb, visits, strict=False)
        )
    ):
        raise bad("base_curve.visit_branches must list, per task.visits entry, the index of "
                  "the chosen any_of member (null for a visit without any_of)")  # fmt: skip
    vt = rec.get("visit_times")
    if vt is not None and (
        not isinstance(vt, list)
        or len(vt) != len(spec.task.visit_list)
        or not all(x is None or (isinstance(x, float) and np.isfinite(x)) for x in vt)
    ):
        raise bad("base_curve.visit_times must list one number or null per task.visits entry")
    try:
        base = BaseCurve.from_arrays(rec["knots"], rec["values"], rec["slopes"], vt, vb)
    except (TypeError, ValueError) as exc:
        raise bad(f"base_curve is not numeric ({_short(exc)})") from None
    if spec.tube.boundary != "exact":
        raise bad("a base curve needs tube.boundary: exact")
    problems = base.problems(Boundary.from_spec(spec))
    if problems:
        raise bad("base_curve: " + "; ".join(problems))
    return base


def _recorded_architecture(rec: Any, spec: Spec, training: Any, bad: Any) -> dict[str, Any]:
    """The checkpoint's recorded architecture, checked against its embedded spec.

    Input, output and boundary must be the spec's; hidden widths and activation may differ
    from ``spec.tube`` only when the spec allows escalation (``tube.escalate``), because then
    training may have restarted with a wider network or another activation (docs/train.md),
    and then only as the training record says (``training.hidden`` / ``.activation``, which
    must agree whenever present). The weights are then checked against these shapes.
    """
    want = architecture(spec)
    if not isinstance(rec, dict) or set(rec) != set(want):
        raise bad(f"architecture {rec} is not a layout like {want}")
    hidden = rec["hidden"]
    if (
        not isinstance(hidden, list)
        or not 1 <= len(hidden) <= 16
        or not all(isinstance(h, int) and not isinstance(h, bool) and h > 0 for h in hidden)
    ):
        raise bad(f"architecture hidden {hidden!r} must be 1 to 16 positive integers")
    if rec["activation"] not in ACTIVATIONS:
        raise bad(f"architecture activation {rec['activation']!r} is not one of {ACTIVATIONS}")
    arch = architecture(spec, hidden, rec["activation"])
    if rec != arch:
        raise bad(f"architecture {rec} does not match its spec ({want})")
    if arch != want and not spec.tube.escalate:
        raise bad(
            f"architecture {rec} differs from its spec's ({want}) although the spec does not "
            "allow escalation (tube.escalate: false)"
        )
    training = training if isinstance(training, dict) else {}
    said = (training.get("hidden"), training.get("activation"))
    if said == (None, None) and arch == want:
        return arch  # a tube not made by train() (or an older file): the spec's network
    if said != (arch["hidden"], arch["activation"]):
        raise bad(
            f"architecture {rec} does not match its spec ({want}) nor the network its "
            f"training record says was trained (hidden {said[0]}, activation {said[1]})"
        )
    return arch


def _short(exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= 160 else text[:157] + "..."


# ----------------------------------------------------------------------------------------
# Fleets (schema_version 4)
def fleet_to_dict(fleet: FleetTube) -> dict[str, Any]:
    """The checkpoint dict of a fleet: the fleet spec, its training record and one entry per
    agent, each the checkpoint dict of that agent's tube (:func:`tube_to_dict`)."""
    meta = fleet.metadata if isinstance(fleet.metadata, dict) else {}
    training = timeless(_plain(meta.get("training", {}), "training"))
    obj: dict[str, Any] = {
        "format": FORMAT,
        "schema_version": FLEET_SCHEMA_VERSION,
        "pinstt_version": __version__,
        "spec": spec_to_dict(fleet.spec),
        "spec_sha256": spec_sha256(fleet.spec),
        "agent_names": list(fleet.agents),
        "converged": bool(training.get("converged", False)),
        "training": training,
        "agents": [tube_to_dict(t) for t in fleet.tubes],
    }
    obj["payload_sha256"] = _fleet_digest(obj)
    return obj


# The checkpoint dict of a task's tube, by its kind (a method per type: functools'
# single dispatch): a Tube's (schema 1-3, 5, 6) or a FleetTube's (schema 4).
checkpoint_dict = singledispatch(tube_to_dict)
checkpoint_dict.register(FleetTube, fleet_to_dict)


def _fleet_digest(obj: dict[str, Any]) -> str:
    """sha256 over a fleet's fields and its agents' own payload hashes (which cover them)."""
    h = hashlib.sha256()
    meta = {k: v for k, v in obj.items() if k not in ("agents", "payload_sha256")}
    h.update(json.dumps(meta, sort_keys=True, separators=(",", ":")).encode("utf-8"))
    for a in obj["agents"]:
        h.update(str(a.get("payload_sha256") if isinstance(a, dict) else None).encode())
    return h.hexdigest()


def _embedded_spec(obj: dict[str, Any], source: str, bad: Any) -> tuple[Spec, str]:
    """The checkpoint's embedded spec, checked against its recorded sha256, and that sha256."""
    try:
        embedded = spec_from_dict(obj["spec"], source=f"{source}: embedded spec")
    except SpecError as exc:
        raise bad(f"the embedded spec is invalid:\n{exc}") from None
    sha = spec_sha256(embedded)
    if sha != obj["spec_sha256"]:
        raise bad("the embedded spec does not match its recorded sha256")
    return embedded, sha


def _check_given_spec(spec: Spec | None, sha: str, source: str) -> None:
    """ArtifactError when a ``spec`` is given and it is not the embedded one (``sha``)."""
    if spec is not None:
        other = spec_sha256(spec)
        if other != sha:
            raise ArtifactError(
                f"{source}: checkpoint was trained for spec {sha[:12]}, not {other[:12]} "
                "(the given spec differs from the one embedded in the tube)"
            )


def _fleet_from_obj(obj: dict[str, Any], source: str, spec: Spec | None, bad: Any) -> FleetTube:
    from ..spec.agents import agent_spec

    missing = [k for k in ("pinstt_version", "spec", "spec_sha256", "agent_names", "converged",
                           "training", "agents", "payload_sha256") if k not in obj]  # fmt: skip
    if missing:
        raise bad(f"missing field(s): {', '.join(missing)}")
    if not isinstance(obj["agents"], list) or not all(isinstance(a, dict) for a in obj["agents"]):
        raise bad("agents must be a list of agent checkpoints")
    try:
        digest = _fleet_digest(obj)
    except (TypeError, ValueError) as exc:
        raise bad(f"unreadable content ({_short(exc)})") from None
    if digest != obj["payload_sha256"]:
        raise bad("checksum mismatch: the content was altered or damaged")
    embedded, sha = _embedded_spec(obj, source, bad)
    if not embedded.task.is_fleet:
        raise bad("schema_version 4 is a fleet's, but the embedded spec has no task.agents")
    _check_given_spec(spec, sha, source)
    names = embedded.task.agent_names or ()
    if obj["agent_names"] != list(names) or len(obj["agents"]) != len(names):
        raise bad(f"the checkpoint's agents do not match the spec's ({', '.join(names)})")
    tubes = []
    for i, rec in enumerate(obj["agents"]):
        if rec.get("format") != FORMAT:
            raise bad(f"agent {names[i]}: not a tube entry")
        tubes.append(_tube_from_obj(rec, f"{source}: agent {names[i]}", agent_spec(embedded, i),
                                    bad))  # fmt: skip
    if not isinstance(obj["converged"], bool):
        raise bad("converged must be true or false")
    training = obj["training"] if isinstance(obj["training"], dict) else {}
    meta = {
        "training": {**training, "converged": obj["converged"]},
        "checkpoint": {"schema_version": FLEET_SCHEMA_VERSION,
                       "pinstt_version": str(obj["pinstt_version"]), "spec_sha256": sha},
    }  # fmt: skip
    return FleetTube(embedded, tuple(tubes), meta)
