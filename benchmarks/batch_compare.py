"""Two kept batches of benchmarks/batch.py, run by run: are their results bit for bit the same?

Usage: python benchmarks/batch_compare.py DIR_BEFORE DIR_AFTER

Each DIR is a ``--keep`` folder of benchmarks/batch.py (its ``batch/index.jsonl`` and run
folders) or a ``--dir`` folder of benchmarks/batch_cost.py (``runs/index.jsonl``). Compared per
run: status and exit code, the tube hash, the bytes of ``tube.pt`` and ``certificate.json``,
and every message of ``rollout.mcap`` (topic, log time, bytes; the summary message as JSON
without its measured controller times, a clock reading). A log that differs is compared again
number by number (every message's JSON with its numbers read as floats): ``log within 1e-9``
counts those whose every number is within 1e-9 relative (1e-12 absolute near 0) of the
other's, with the same structure and text. Reports, run.json and index times hold clock
readings and are not compared. Prints the count of runs that differ in each and exits 1 when
any does (a log within 1e-9 counts as differing).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

SUMMARY_TOPIC = "/pinstt/summary"
KINDS = ("missing", "status", "tube hash", "tube.pt", "certificate", "log", "log within 1e-9")


def index(root: Path) -> dict[str, dict[str, Any]]:
    """The last record of each run folder name in ``root/index.jsonl``."""
    out = {}
    for line in (root / "index.jsonl").read_text(encoding="utf-8").splitlines():
        rec = json.loads(line)
        out[Path(rec["out_dir"]).name] = rec
    return out


def _timeless(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {k: _timeless(v) for k, v in obj.items() if "controller_time" not in k}
    if isinstance(obj, list):
        return [_timeless(v) for v in obj]
    return obj


def messages(path: Path) -> list[tuple[str, int, bytes]]:
    """Every message of an MCAP log; the summary's without its measured controller times."""
    from mcap.reader import make_reader

    out = []
    with open(path, "rb") as fh:
        for _schema, channel, msg in make_reader(fh).iter_messages():
            data = msg.data
            if channel.topic == SUMMARY_TOPIC:
                data = json.dumps(_timeless(json.loads(data)), sort_keys=True).encode()
            out.append((channel.topic, msg.log_time, data))
    return out


def _close(a: Any, b: Any, rel: float = 1e-9) -> bool:
    """The same JSON structure with every number within ``rel`` relative (or 1e-12 absolute)."""
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_close(a[k], b[k], rel) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_close(x, y, rel) for x, y in zip(a, b, strict=True))
    num = (int, float)
    if isinstance(a, num) and isinstance(b, num) and not isinstance(a, bool):
        return a == b or abs(a - b) <= max(rel * max(abs(a), abs(b)), 1e-12)
    return a == b


def close_logs(a: list[tuple[str, int, bytes]], b: list[tuple[str, int, bytes]]) -> bool:
    """Two logs' messages: the same topics and times, each payload's numbers within 1e-9."""
    if [m[:2] for m in a] != [m[:2] for m in b]:
        return False
    for (_t, _ns, x), (_t2, _ns2, y) in zip(a, b, strict=True):
        if x == y:
            continue
        try:
            if not _close(json.loads(x), json.loads(y)):
                return False
        except ValueError:  # not JSON (a binary payload): bytes only
            return False
    return True


def _same_file(a: Path, b: Path) -> bool:
    return a.exists() == b.exists() and (not a.exists() or a.read_bytes() == b.read_bytes())


def compare(before: Path, after: Path) -> dict[str, list[str]]:
    """Per kind of difference, the run folder names that differ."""
    ia, ib = index(before), index(after)
    diff: dict[str, list[str]] = {k: [] for k in KINDS}
    diff["missing"] = sorted(set(ia) ^ set(ib))
    for name in sorted(set(ia) & set(ib)):
        ra, rb = ia[name], ib[name]
        if (ra["status"], ra.get("exit_code")) != (rb["status"], rb.get("exit_code")):
            diff["status"].append(name)
        if ra.get("tube_sha256") != rb.get("tube_sha256"):
            diff["tube hash"].append(name)
        if not _same_file(before / name / "tube.pt", after / name / "tube.pt"):
            diff["tube.pt"].append(name)
        if not _same_file(before / name / "certificate.json", after / name / "certificate.json"):
            diff["certificate"].append(name)
        la, lb = before / name / "rollout.mcap", after / name / "rollout.mcap"
        if la.exists() != lb.exists():
            diff["log"].append(name)
        elif la.exists():
            ma, mb = messages(la), messages(lb)
            if ma != mb:
                diff["log"].append(name)
                if close_logs(ma, mb):
                    diff["log within 1e-9"].append(name)
    return diff


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2:
        print(__doc__.strip().splitlines()[2], file=sys.stderr)
        return 2
    before, after = (Path(a) / "batch" if (Path(a) / "batch").is_dir() else Path(a) / "runs"
                     for a in args)  # fmt: skip
    diff = compare(before, after)
    runs = len(index(before))
    for kind, names in diff.items():
        shown = ", ".join(names[:5]) + (" ..." if len(names) > 5 else "")
        print(f"{kind}: {len(names)} of {runs} runs differ" + (f" ({shown})" if names else ""))
    logs = sum((before / n / "rollout.mcap").exists() for n in index(before))
    same = logs - len(diff["log"])
    print(f"logs: {same} of {logs} byte-identical, {len(diff['log within 1e-9'])} within 1e-9")
    return 1 if any(diff.values()) else 0


if __name__ == "__main__":
    raise SystemExit(main())
