"""Benchmark ``verify``: certify each example spec's trained tube (target: under 0.2 s each).

Usage: .venv/bin/python benchmarks/verify.py [--tubes DIR] [--repeat N]

Trains every spec in specs/ with its defaults (pinstt_cli.training.train), or reads
DIR/<spec name>.pt when --tubes is given, then times ``verify(tube)`` (median and best of N
warm runs, with and without pruning; CPU time too, since the wall time on a shared machine
depends on its load) and prints a markdown table.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from pinstt_cli.proof.verification import verify  # noqa: E402
from pinstt_cli.spec import load_spec  # noqa: E402


def _tube(spec_path: Path, tubes: Path | None):
    spec = load_spec(spec_path)
    if tubes is not None:
        from pinstt_cli.learn.checkpoint import load_tube

        return load_tube(tubes / f"{spec.name}.pt"), None
    from pinstt_cli.learn.training import train

    t0 = time.perf_counter()
    result = train(spec)
    return result.tube, time.perf_counter() - t0


def _timed(tube, repeat: int, prune: bool):
    verify(tube, prune=prune)  # warm-up (imports, caches)
    times, cpu, cert = [], [], None
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        cert = verify(tube, prune=prune)
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return cert, times, cpu


def _fleet_row(path: Path, fleet, repeat: int, train_s) -> tuple[str, bool]:
    """A fleet's row: verify's status, pairs proved, time, the weakest pair."""
    verify(fleet)  # warm-up
    times, cert = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        cert = verify(fleet)
        times.append(time.perf_counter() - t0)
    med = statistics.median(times)
    w = cert.weakest_pair
    proved = sum(p.status == "proved" for p in cert.constraints)
    weakest = "-" if w is None else f"{w.min_margin:.4f} (separation {' '.join(w.agents)})"
    row = (
        f"| {path.stem} | {cert.status} | {len(fleet.agents)} agents, {proved} / "
        f"{len(cert.constraints)} pairs proved | - | {med * 1e3:.1f} ({min(times) * 1e3:.1f}) "
        f"| - | - | {weakest} | (per agent) | {'-' if train_s is None else f'{train_s:.1f}'} |"
    )
    return row, cert.status == "certified"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tubes", type=Path, default=None, help="folder with <spec name>.pt")
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    rows, ok = [], True
    for path in sorted((ROOT / "specs").glob("*.yaml")):
        tube, train_s = _tube(path, args.tubes)
        if tube.agents is not None:  # a fleet: every agent's proof and every pair's
            row, good = _fleet_row(path, tube, args.repeat, train_s)
            rows.append(row)
            ok &= good
            continue
        cert, times, cpu = _timed(tube, args.repeat, prune=True)
        _, times_np, _ = _timed(tube, args.repeat, prune=False)
        inner = [c for c in cert.constraints if c.kind not in ("start", "target")]
        worst = min(inner, key=lambda c: c.min_margin)
        med = statistics.median(times)
        ok &= cert.status == "certified" and med < 0.2
        lip = cert.lipschitz
        rows.append(
            f"| {path.stem} | {cert.status} | {cert.pieces_proved} / {cert.pieces_evaluated} "
            f"| {cert.max_depth_reached} | {med * 1e3:.1f} ({min(times) * 1e3:.1f}) "
            f"| {statistics.median(cpu) * 1e3:.1f} "
            f"| {statistics.median(times_np) * 1e3:.1f} | {worst.min_margin:.4f} ({worst.name}) "
            f"| {'holds' if lip.condition_holds else 'fails'} (L_c {lip.center_bound:.3g}, "
            f"eps {lip.epsilon:.3g}) | {'-' if train_s is None else f'{train_s:.1f}'} |"
        )
    print(f"verify benchmark: {platform.processor() or platform.machine()}, "
          f"python {platform.python_version()}, {args.repeat} warm runs each\n")  # fmt: skip
    print(
        "| spec | status | pieces proved / evaluated | depth | verify ms median (best) "
        "| CPU ms | ms, prune off | min proved margin (constraint) | route 2 (Lipschitz) "
        "| train s |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    print("\n".join(rows))
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
