"""Where a warm batch worker's time goes, per spec: CPU seconds by stage and part.

Usage: python benchmarks/batch_cost.py [--specs 30] [--of M --every K] [--dir DIR]
[--profile FILE] [--per-spec [--top N]] [--gc]

Generates the specs of benchmarks/batch.py (its first N: hard-task families and example
variants, one rollout at 5 ms), warms this process up as a batch worker does, then runs them
one after another through ``run_job`` (exactly a worker's loop, into ``DIR/runs``) and prints
each part's CPU time (user + sys of this process, ``time.process_time``: it does not move with
the load as wall time does), the fsyncs and their wall time, and a digest of the runs' statuses
and tube hashes (equal digests: the same results). ``--profile FILE`` writes a cProfile of the
loop (CPU clock) for ``python -m pstats FILE``. ``--of M --every K`` generates M specs (those of
``batch.py --big M``) and runs every K-th, up to ``--specs`` of them (a sample of the big set);
``--dir DIR`` keeps the run folders and their records in ``DIR/runs/index.jsonl`` (compare two
with ``benchmarks/batch_compare.py``); ``--per-spec`` prints each family's CPU per spec by stage
(median, max), a histogram and the ``--top`` costliest specs (8 by default); ``--gc`` counts
the garbage collector's collections of each generation over the loop and their CPU time
(``gc.callbacks``).
"""

from __future__ import annotations

import argparse
import cProfile
import functools
import gc
import hashlib
import importlib
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
import batch as bench  # noqa: E402  (benchmarks/ is no package)

PARTS = (  # (module, function, label): each timed where the pipeline looks it up
    ("pinstt_cli.pipeline.stages", "load_spec", "load_spec (parse, validate)"),
    ("pinstt_cli.pipeline.stages", "_train_stage", "train stage"),
    ("pinstt_cli.pipeline.stages", "_verify_stage", "verify stage"),
    ("pinstt_cli.pipeline.stages", "_simulate_stage", "simulate stage"),
    ("pinstt_cli.sim.simulation", "simulate", "  simulate()"),
    ("pinstt_cli.outputs.mcap_log", "write_rollouts", "  write_rollouts()"),
    ("pinstt_cli.pipeline.stages", "_report_stage", "report stage"),
    ("pinstt_cli.learn.checkpoint", "load_tube", "load_tube (record's tube hash)"),
    ("pinstt_cli.learn.checkpoint", "checkpoint_sha256", "checkpoint_sha256 (record's tube hash)"),
)


def instrument(acc: dict[str, float]) -> None:
    """Wrap each part (and os.fsync) to add its CPU (fsync: wall) seconds to ``acc``."""

    def wrap(mod: Any, name: str, label: str, clock: Any = time.process_time) -> None:
        f = getattr(mod, name)

        @functools.wraps(f)
        def timed(*a: Any, **k: Any) -> Any:
            c = clock()
            try:
                return f(*a, **k)
            finally:
                acc[label] = acc.get(label, 0.0) + clock() - c

        setattr(mod, name, timed)

    for modname, name, label in PARTS:
        mod = importlib.import_module(modname)
        if hasattr(mod, name):  # an older tree may lack a part
            wrap(mod, name, label)
    stages = importlib.import_module("pinstt_cli.pipeline.stages")
    for key in list(stages._STAGE_FUNCS):  # the runner calls them through this table
        stages._STAGE_FUNCS[key] = getattr(stages, f"_{key}_stage")
    wrap(os, "fsync", "fsync (wall)", time.perf_counter)
    real = os.fsync
    os.fsync = lambda fd: (acc.__setitem__("fsyncs", acc.get("fsyncs", 0) + 1), real(fd))[1]


def count_gc(acc: dict[int, list[float]]) -> None:
    """Add each collection's CPU seconds to ``acc[generation]`` (``gc.callbacks``)."""
    start: list[float] = []

    def callback(phase: str, info: dict[str, int]) -> None:
        if phase == "start":
            start[:] = [time.process_time()]
        elif start:
            acc.setdefault(info["generation"], []).append(time.process_time() - start[0])

    gc.callbacks.append(callback)


def family(key: str) -> str:
    """A generated spec's family: its name without the seed or variant number."""
    return key.rsplit("-", 1)[0]


def per_spec_table(per: list[tuple[str, float, dict[str, float]]], top: int = 8) -> None:
    """Per family: specs, CPU per spec (median, max) and each stage's median (ms); then a
    histogram of CPU per spec (100 ms bins)."""
    import statistics

    fams: dict[str, list] = {}
    for key, cpu, parts in per:
        fams.setdefault(family(key), []).append((cpu, parts))
    labels = ("train stage", "  simulate()", "  write_rollouts()", "verify stage")
    print("| family | specs | CPU ms median | max | " + " | ".join(labels) + " |")
    print("|---|---|---|---|" + "---|" * len(labels))
    for fam, rows in sorted(fams.items()):
        cpus = [1000 * c for c, _ in rows]
        meds = [1000 * statistics.median(p.get(lab, 0.0) for _, p in rows) for lab in labels]
        print(f"| {fam} | {len(rows)} | {statistics.median(cpus):.0f} | {max(cpus):.0f} | "
              + " | ".join(f"{m:.0f}" for m in meds) + " |")  # fmt: skip
    bins: dict[int, int] = {}
    for _, cpu, _p in per:
        bins[int(cpu * 10)] = bins.get(int(cpu * 10), 0) + 1
    print("CPU per spec (s): " + ", ".join(f"[{b / 10:.1f}, {(b + 1) / 10:.1f}) {n}"
                                          for b, n in sorted(bins.items())))  # fmt: skip
    worst = sorted(per, key=lambda r: -r[1])[:top]
    print("costliest: " + ", ".join(f"{k} {1000 * c:.0f} ms" for k, c, _ in worst))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--specs", type=int, default=30)
    ap.add_argument("--dir", type=Path, default=None, help="work here (default: a temp folder)")
    ap.add_argument("--profile", type=Path, default=None, help="write a cProfile here")
    ap.add_argument("--of", type=int, default=0, help="generate this many (default: --specs)")
    ap.add_argument("--every", type=int, default=1, help="run every K-th generated spec")
    ap.add_argument("--per-spec", action="store_true", help="CPU per spec by family and stage")
    ap.add_argument("--top", type=int, default=8, help="--per-spec: list this many costliest")
    ap.add_argument("--gc", action="store_true", help="count the collections of each generation")
    args = ap.parse_args(argv)
    tmp = args.dir or Path(tempfile.mkdtemp(prefix="pinstt-batch-cost-"))
    shutil.rmtree(tmp / "runs", ignore_errors=True)
    specs = bench.generate(tmp / "specs", max(args.of, args.specs))[:: args.every][: args.specs]
    from pinstt_cli.pipeline.batch import worker
    from pinstt_cli.pipeline.batch.jobs import Job
    from pinstt_cli.pipeline.batch.worker import run_job, warm_up

    # as worker_main does (a tree from before the freeze, timed as a baseline: nothing)
    keep_frozen = getattr(worker, "keep_frozen", lambda: None)
    warm_up()
    keep_frozen()
    acc: dict[str, float] = {}
    instrument(acc)
    jobs = [Job(spec_path=str(p), out_dir=str(tmp / "runs" / p.stem), key=p.stem,
                options={"figures": False}) for p in specs]  # fmt: skip
    prof = cProfile.Profile(time.process_time) if args.profile else None
    collections: dict[int, list[float]] = {}
    if args.gc:
        count_gc(collections)
    c0, t0 = time.process_time(), time.perf_counter()
    if prof is not None:
        prof.enable()
    recs, per = [], []
    for j in jobs:
        before, c = dict(acc), time.process_time()
        recs.append(run_job(j))
        keep_frozen()
        per.append((j.key, time.process_time() - c,
                    {k: v - before.get(k, 0.0) for k, v in acc.items()}))  # fmt: skip
    if prof is not None:
        prof.disable()
        prof.dump_stats(str(args.profile))
    cpu, wall, n = time.process_time() - c0, time.perf_counter() - t0, len(jobs)
    load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    print(f"{n} specs: CPU {cpu:.2f} s ({1000 * cpu / n:.0f} ms/spec), wall {wall:.2f} s, "
          f"load {load}")  # fmt: skip
    print("| part | CPU s | ms/spec |\n|---|---|---|")
    for label, v in acc.items():
        if label != "fsyncs":
            print(f"| {label} | {v:.2f} | {1000 * v / n:.0f} |")
    print(f"| fsyncs (count) | {acc.get('fsyncs', 0)} | {acc.get('fsyncs', 0) / n:.1f} per spec |")
    for gen, secs in sorted(collections.items()):
        print(f"| gc generation {gen}: {len(secs)} collections | {sum(secs):.2f} | "
              f"{1000 * sum(secs) / n:.1f} |")  # fmt: skip
    if args.gc:
        print(f"gc: {gc.get_freeze_count()} objects frozen (gc.freeze) at the end")
    if args.per_spec:
        per_spec_table(per, args.top)
    outcome = sorted((Path(r["out_dir"]).name, r["status"], r.get("tube_sha256")) for r in recs)
    digest = hashlib.sha256(json.dumps(outcome).encode()).hexdigest()[:16]
    print(f"statuses: {sorted({r['status'] for r in recs})}; digest of (run, status, tube hash): "
          f"{digest}")  # fmt: skip
    if args.dir is None:
        shutil.rmtree(tmp, ignore_errors=True)
    else:  # the records, for benchmarks/batch_compare.py DIR_BEFORE DIR_AFTER
        lines = "".join(json.dumps(r) + "\n" for r in recs)
        (tmp / "runs" / "index.jsonl").write_text(lines, encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
