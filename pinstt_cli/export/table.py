"""``pinstt export --to csv`` and ``--to json``: the tube sampled at ``--rate``.

Both hold t, c(t), r(t), dc/dt and dr/dt for every sample (SI units: s, m, m/s), pinstt's
own float64 values written with the shortest decimal that reads back to the same float
(Python's repr), so a file round-trips exactly. The header names the units, the spec and
the tube by hash, and the certificate's status as the proof gives it.

CSV: ``#`` comment lines (the provenance), then one header row, then one row per sample; a
fleet in one file has an ``agent`` column first (long format). pandas reads it with
``pd.read_csv(path, comment="#")``, MATLAB with ``readtable(path, "CommentStyle", "#")``.

JSON: one object, ``format`` "pinstt-tube-samples", ``schema_version`` 1, the provenance,
``units``, and ``agents``: a list of {name, tube_sha256, t, c, r, dc, dr} (one robot: one
entry whose name is null).
"""

from __future__ import annotations

import json
from typing import Any

from .provenance import Provenance
from .sampling import Samples, axis_names

JSON_FORMAT = "pinstt-tube-samples"
JSON_SCHEMA_VERSION = 1
UNITS = {"t": "s", "c": "m", "r": "m", "dc": "m/s", "dr": "m/s"}


def columns(n: int, fleet: bool) -> list[str]:
    ax = axis_names(n)
    return [
        *(["agent"] if fleet else []),
        "t_s",
        *(f"c_{a}_m" for a in ax),
        "r_m",
        *(f"dc_{a}_dt_m_per_s" for a in ax),
        "dr_dt_m_per_s",
    ]


def csv_text(samples: list[Samples], names: list[str | None], prov: Provenance) -> str:
    fleet = names[0] is not None
    n = samples[0].c.shape[1]
    head = [
        *prov.lines(),
        f"rate: {_rate(samples[0])} samples/s; t_c = {samples[0].t[-1]!r} s",
        "units: t [s], c [m], r [m], dc/dt [m/s], dr/dt [m/s]; coordinates of the spec",
        "read: pandas.read_csv(path, comment='#'); MATLAB readtable(path, 'CommentStyle', '#')",
    ]
    out = [f"# {line}" for line in head]
    out.append(",".join(columns(n, fleet)))
    for name, s in zip(names, samples, strict=True):
        pre = [_csv_cell(str(name))] if fleet else []
        for k in range(s.t.size):
            vals = [s.t[k], *s.c[k], s.r[k], *s.dc[k], s.dr[k]]
            out.append(",".join([*pre, *(repr(float(v)) for v in vals)]))
    return "\n".join(out) + "\n"


def _csv_cell(text: str) -> str:
    if any(ch in text for ch in ',"\n\r'):
        return '"' + text.replace('"', '""') + '"'
    return text


def _rate(s: Samples) -> str:
    if s.t.size < 3:
        return "-"
    return f"{1.0 / (s.t[1] - s.t[0]):.6g}"


def json_text(
    samples: list[Samples], names: list[str | None], prov: Provenance, tube_hashes: list[str]
) -> str:
    doc: dict[str, Any] = {"format": JSON_FORMAT, "schema_version": JSON_SCHEMA_VERSION}
    doc.update(prov.to_dict())
    doc["header"] = prov.lines()
    doc["units"] = UNITS
    doc["dim"] = int(samples[0].c.shape[1])
    doc["horizon_s"] = float(samples[0].t[-1])
    doc["agents"] = [
        {
            "name": name,
            "tube_sha256": sha,
            "t": s.t.tolist(),
            "c": s.c.tolist(),
            "r": s.r.tolist(),
            "dc": s.dc.tolist(),
            "dr": s.dr.tolist(),
        }
        for name, s, sha in zip(names, samples, tube_hashes, strict=True)
    ]
    return json.dumps(doc, allow_nan=False, separators=(",", ":")) + "\n"
