"""The fleet benchmark (issue 17): whole `pinstt train` and `pinstt verify` per fleet task.

Usage::

    .venv/bin/python benchmarks/fleet.py [--seeds N]
        [--families swap,quad_corners,hall,scale,corridor] [--agents 2 4 8 16 32 64]
        [--timeout S] [-o results.json] [--keep DIR]

Each task (from benchmarks/fleet_tasks.py) is written to a temporary folder, then
``pinstt train SPEC -o CKPT -q`` runs in a fresh process (imports included, as a user sees it:
wall time and that process's peak RSS, from wait4), then ``pinstt verify CKPT -o CERT --json``
(wall time; the certificate's ``status``). A train that exits 2 or 70 (bad input, internal
error: e.g. a pinstt without fleet training) gives an ``error (exit N)`` row and no verify; one
that exits 1 (not converged) is still verified. Prints one line per run, then a table per
family (certified k/N, median and worst train wall time, median verify time, peak RSS) and the
A-scaling table of ``scale``. ``corridor`` tasks are infeasible (but ``feasible`` ones): their
column is "not certified" k/N, which must be N/N (no certificate for an impossible fleet).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
import fleet_tasks as ft  # noqa: E402  (benchmarks/ is no package)

PINSTT = [sys.executable, "-m", "pinstt_cli"]
AGENTS = (2, 4, 8, 16, 32, 64)


def run_process(cmd: list[str], timeout: float, cwd: Path) -> dict[str, Any]:
    """Run ``cmd``; its exit code (124 on timeout), wall seconds, peak RSS (MB, this child's
    own, from wait4) and output (stdout + stderr)."""
    out_path = cwd / "out.txt"
    with out_path.open("w") as out:
        t0 = time.perf_counter()
        p = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, cwd=str(ROOT))
        code, ru, killed = None, None, False
        while code is None:
            pid, status, ru = os.wait4(p.pid, os.WNOHANG)
            if pid:
                code = os.waitstatus_to_exitcode(status)
                break
            if time.perf_counter() - t0 > timeout and not killed:
                p.kill()
                killed = True
            time.sleep(0.01)
        wall = time.perf_counter() - t0
        p.returncode = code  # reaped by wait4
    rss = ru.ru_maxrss / 1024.0 if ru is not None else float("nan")  # KiB on Linux
    return {
        "code": 124 if killed else code, "wall": wall, "rss_mb": rss,
        "output": out_path.read_text(errors="replace"),
    }  # fmt: skip


def run_task(text: str, info: dict[str, Any], folder: Path, timeout: float) -> dict[str, Any]:
    spec = folder / f"{info['name']}.yaml"
    spec.write_text(text, encoding="utf-8")
    ckpt, cert = folder / f"{info['name']}.pt", folder / f"{info['name']}.cert.json"
    row: dict[str, Any] = {
        "name": info["name"], "family": info["family"], "seed": info["seed"],
        "feasible": info["feasible"], "agents": len(info["spec"]["task"]["agents"]),
    }  # fmt: skip
    tr = run_process([*PINSTT, "train", str(spec), "-o", str(ckpt), "-q"], timeout, folder)
    row.update(train_code=tr["code"], train_s=tr["wall"], train_rss_mb=tr["rss_mb"])
    if tr["code"] not in (0, 1) or not ckpt.exists():
        tail = tr["output"].strip().splitlines()[-1:] or [""]
        row.update(status=f"error (exit {tr['code']})", verify_s=None, detail=tail[0][:200])
        return row
    ve = run_process([*PINSTT, "verify", str(ckpt), "-o", str(cert), "--json"], timeout, folder)
    row.update(verify_code=ve["code"], verify_s=ve["wall"], verify_rss_mb=ve["rss_mb"])
    try:
        row["status"] = json.loads(cert.read_text())["status"]
    except (OSError, ValueError, KeyError):
        row["status"] = f"error (verify exit {ve['code']})"
    return row


def tasks(families: list[str], seeds: int, agents: list[int]):
    for fam in families:
        for seed in range(seeds):
            if fam == "scale":
                for a in agents:
                    yield ft.scale(seed, agents=a)
            elif fam == "corridor":
                yield ft.corridor(seed, variant="lane")
                yield ft.corridor(seed, variant="deadline")
                yield ft.corridor(seed, variant="deadline", feasible=True)
            else:
                yield ft.generate(fam, seed)


def _med(xs: list[float]) -> str:
    return f"{statistics.median(xs):.2f}" if xs else "–"


def _max(xs: list[float], fmt: str = ".2f") -> str:
    return format(max(xs), fmt) if xs else "–"


def table(rows: list[dict[str, Any]], key, title: str) -> None:
    print(f"\n{title}")
    print(
        "| group | runs | certified | not certified (infeasible tasks) | errors | "
        "train median s | train worst s | verify median s | peak RSS MB |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    groups: dict[Any, list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault(key(r), []).append(r)
    for g, sel in groups.items():
        fe = [r for r in sel if r["feasible"]]
        inf = [r for r in sel if not r["feasible"]]
        ok = [r for r in sel if not r["status"].startswith("error")]
        tw = [r["train_s"] for r in ok]
        vw = [r["verify_s"] for r in ok if r.get("verify_s") is not None]
        rss = [r["train_rss_mb"] for r in sel] + [r.get("verify_rss_mb", 0.0) for r in ok]
        cert = sum(r["status"] == "certified" for r in fe)
        honest = sum(r["status"] != "certified" for r in inf)
        errs = [r["status"] for r in sel if r["status"].startswith("error")]
        print(
            f"| {g} | {len(sel)} | {cert}/{len(fe)} | {honest}/{len(inf) if inf else 0} | "
            f"{len(errs)}{' (' + ', '.join(sorted(set(errs))) + ')' if errs else ''} | "
            f"{_med(tw)} | {_max(tw)} | {_med(vw)} | {_max(rss, '.0f')} |"
        )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--families", default="swap,quad_corners,hall,scale,corridor")
    ap.add_argument("--agents", type=int, nargs="+", default=list(AGENTS), help="scale: A")
    ap.add_argument("--timeout", type=float, default=600.0, help="seconds per process")
    ap.add_argument("-o", "--output", type=Path, help="write every run as JSON")
    ap.add_argument("--keep", type=Path, help="keep specs, checkpoints and certificates here")
    args = ap.parse_args(argv)
    fams = [f for f in args.families.split(",") if f]
    for f in fams:
        if f not in ft.FAMILIES:
            ap.error(f"unknown family {f!r} (known: {', '.join(ft.FAMILIES)})")
    rows: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = args.keep or Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        for text, info in tasks(fams, args.seeds, args.agents):
            r = run_task(text, info, folder, args.timeout)
            rows.append(r)
            vs = f"{r['verify_s']:.2f}" if r.get("verify_s") is not None else "–"
            print(
                f"{r['name']:44s} A={r['agents']:<3d} feasible={r['feasible']!s:5s} "
                f"{r['status']:24s} train {r['train_s']:7.2f} s (exit {r['train_code']}) "
                f"verify {vs} s  {r['train_rss_mb']:.0f} MB",
                flush=True,
            )
    load = os.getloadavg()[0]
    cpu = resource.getrusage(resource.RUSAGE_CHILDREN)
    print(
        f"\nload average at the end: {load:.1f}; children's CPU {cpu.ru_utime + cpu.ru_stime:.1f} s"
    )
    table(rows, lambda r: r["family"], "Per family")
    sc = [r for r in rows if r["family"] == "scale"]
    if sc:
        table(sorted(sc, key=lambda r: r["agents"]), lambda r: f"A = {r['agents']}", "scale vs A")
    if args.output is not None:
        args.output.parent.mkdir(parents=True, exist_ok=True)
        args.output.write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
