"""`pinstt batch` against one `pinstt run` process per spec (what `make -j2` runs), and on Dask.

Usage: python benchmarks/batch.py [--specs 200] [--big 1000] [--workers 2] [--skip make,dask,
big,heldout] [--rounds R] [--dask-profile] [--keep DIR]. Generates the specs (hard-task families
of benchmarks/hard_tasks.py, feasible and sealed, and variants of the example specs), then times,
in one run so the load is shared:

* `pinstt batch DIR --workers 2` over the N specs;
* the make -j2 equivalent: one `pinstt run SPEC --out ...` process per spec, two at a time;
* `pinstt batch --scheduler` on a 2-worker Dask LocalCluster (1 thread each, Dask's sampling
  profiler off as docs/scaling.md advises; `--dask-profile` leaves it on), alternating with the
  local batch `--rounds` times (medians), so both meet the same load;
* `pinstt batch` over `--big` specs (the same generators, more seeds), with each worker's peak RSS;
* a held-out folder: bad specs (exit 2 recorded), a spec whose training outlasts `--timeout`
  (a fleet of 240 against 4 s).

Every way must give the same statuses and the same tube content hashes (tube.sha256) per spec;
the table says whether they do. Reports use --no-figures on every side (tables only), so what is
compared is the pipeline and the process start-up, not matplotlib. Times are wall seconds and
CPU seconds (user + sys of every process of that way: the batch's workers, the `pinstt run`
processes, the Dask client, nannies and workers; the scheduler thread in this process is not
counted); the load average is printed with them (the machine is shared).
"""

from __future__ import annotations

import argparse
import concurrent.futures
import contextlib
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
import hard_tasks as ht  # noqa: E402  (benchmarks/ is no package)

PINSTT = str(Path(sys.executable).parent / "pinstt")
# cheap enough families (a few tenths of a second each in a warm process), feasible and sealed
FAMILIES = (("maze", True), ("tunnel", True), ("door", True), ("moving_gap", True),
            ("traffic", True), ("ring", True), ("maze", False), ("tunnel", False),
            ("door", False))  # fmt: skip
EXAMPLES = ("omnibot-dynamic", "patrol-waypoints", "quadrotor-static", "warehouse-boxes",
            "unicycle-crossing")  # fmt: skip


def load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def generate(folder: Path, count: int, dt: float = 0.005) -> list[Path]:
    """``count`` spec files: half hard-task families (seeds 0, 1, ...), half example variants
    (the horizon stretched by 0-40 % and another training seed). Every spec simulates one
    rollout at time step ``dt`` in one process: the example specs' 1 ms step makes the
    simulation of one rollout 0.5-2 s, which would be most of a spec's work."""
    import yaml

    folder.mkdir(parents=True, exist_ok=True)
    out: list[Path] = []
    seed = 0
    while len(out) < count // 2:
        for fam, feasible in FAMILIES:
            if len(out) >= count // 2:
                break
            task = ht.generate(fam, seed, feasible=feasible)
            task.spec["name"] = f"{fam}-{'ok' if feasible else 'sealed'}-{seed}"
            task.spec["simulation"] = {"dt": dt, "rollouts": 1}
            out.append(ht.write_spec(task, folder / f"{task.spec['name']}.yaml"))
        seed += 1
    i = 0
    while len(out) < count:
        name = EXAMPLES[i % len(EXAMPLES)]
        data = yaml.safe_load((ROOT / "specs" / f"{name}.yaml").read_text())
        k = i // len(EXAMPLES)
        data["name"] = f"{name}-v{k}"
        data["task"]["horizon"] = round(data["task"]["horizon"] * (1 + 0.1 * (k % 5)), 3)
        data.setdefault("tube", {})["seed"] = k
        data["simulation"] = {"dt": dt, "rollouts": 1}
        m = data["task"].get("map")
        if isinstance(m, dict) and "file" in m:
            m["file"] = str((ROOT / "specs" / m["file"]).resolve())
        p = folder / f"{data['name']}.yaml"
        p.write_text(yaml.safe_dump(data, sort_keys=False))
        out.append(p)
        i += 1
    return out


def children_cpu() -> float:
    """CPU seconds (user + sys) of this process's waited-for children so far."""
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def batch(specs: Path, out: Path, workers: int, extra: list[str] = ()) -> tuple[float, dict]:
    """Wall seconds of one `pinstt batch` and its --json document (``cpu_s`` added: the CPU of
    the command and its workers)."""
    c0, t0 = children_cpu(), time.perf_counter()
    res = subprocess.run(
        [PINSTT, "batch", str(specs), "--out", str(out), "--workers", str(workers),
         "--no-figures", "--quiet", "--json", *extra],
        capture_output=True, text=True,
    )  # fmt: skip
    wall = time.perf_counter() - t0
    try:
        doc = json.loads(res.stdout)
    except json.JSONDecodeError:
        sys.exit(f"pinstt batch failed (exit {res.returncode}): {res.stderr[-2000:]}")
    doc["cpu_s"] = children_cpu() - c0
    return wall, doc


def make_j(specs: list[Path], out: Path, jobs: int) -> tuple[float, float, dict[str, int]]:
    """One `pinstt run` process per spec, ``jobs`` at a time (what make -jN runs): wall and CPU
    seconds, exit codes."""

    def one(p: Path) -> tuple[str, int]:
        r = subprocess.run([PINSTT, "run", str(p), "--out", str(out / p.stem), "--quiet",
                            "--no-figures"], capture_output=True, text=True)  # fmt: skip
        if not (out / p.stem / "run.json").exists():  # refused before its folder: say why
            tail = (r.stderr.strip().splitlines() or ["-"])[-1][:160]
            print(f"  pinstt run {p.name}: exit {r.returncode}, no run.json: {tail}", flush=True)
        return p.stem, r.returncode

    c0, t0 = children_cpu(), time.perf_counter()
    with concurrent.futures.ThreadPoolExecutor(jobs) as ex:
        codes = dict(ex.map(one, specs))
    return time.perf_counter() - t0, children_cpu() - c0, codes


def outcome(folder: Path) -> tuple[str, str | None]:
    """(run status, tube content hash) of a run folder."""
    from pinstt_cli.errors import ArtifactError
    from pinstt_cli.learn.checkpoint import load_tube
    from pinstt_cli.pipeline import load_run

    try:
        status = load_run(folder / "run.json").status
    except ArtifactError:
        return "no run.json", None
    try:
        sha = load_tube(folder / "tube.pt").sha256 if (folder / "tube.pt").exists() else None
    except ArtifactError:
        sha = "unreadable"
    return status, sha


def compare(a: Path, b: Path, names: list[str]) -> tuple[int, list[str]]:
    """How many of the specs' folders agree (status and tube hash), and those that do not."""
    bad = [n for n in names if outcome(a / n) != outcome(b / n)]
    return len(names) - len(bad), bad


def dask_batch(specs: Path, out: Path, workers: int, profile: bool = False) -> tuple[float, dict]:
    """`pinstt batch --scheduler` on a fresh LocalCluster of ``workers`` 1-thread workers,
    Dask's sampling profiler off unless ``profile`` (it samples the task thread's stack every
    10 ms: 43 % more CPU in one measurement, docs/scaling.md). The CPU adds the nannies' and
    workers' (not waited for by this process: read with psutil, which distributed needs)."""
    import dask
    import psutil
    from distributed import LocalCluster

    env = dict(os.environ)  # LocalCluster leaves its pre-spawn-environ in ours: restored below
    with (
        dask.config.set({"distributed.worker.profile.enabled": bool(profile)}),
        LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                     dashboard_address=None) as cluster,
    ):  # fmt: skip
        procs = psutil.Process().children(recursive=True)
        before = {p.pid: sum(p.cpu_times()[:2]) for p in procs}
        wall, doc = batch(specs, out, workers, ["--scheduler", cluster.scheduler_address])
        for p in procs:
            with contextlib.suppress(psutil.Error):  # a restarted worker: its CPU is lost
                doc["cpu_s"] += sum(p.cpu_times()[:2]) - before[p.pid]
    os.environ.clear()  # (OPENBLAS_NUM_THREADS=1, MALLOC_TRIM_THRESHOLD_: the next local
    os.environ.update(env)  # batch would run with them, and its rollouts differ in the last bits)
    return wall, doc


def rss(doc: dict) -> float:
    return max((r.get("worker_max_rss_mb") or 0) for r in doc["runs"])


def heldout(tmp: Path, workers: int) -> list[str]:
    """Bad specs and a spec whose training outlasts --timeout, among good ones."""
    folder = tmp / "heldout"
    generate(folder, 4)
    (folder / "broken-yaml.yaml").write_text("task: [unclosed\n")
    (folder / "no-plant.yaml").write_text("version: 1\ntask: {horizon: 3}\n")
    (folder / "bad-field.yaml").write_text(
        (ROOT / "specs" / "omnibot-dynamic.yaml").read_text().replace("horizon:", "horizn:", 1)
    )
    big = ht.generate("warehouse", 0, columns=14, rows=10)  # about 1000 boxes: 1-2 s, ok
    big.spec["name"] = "slow-warehouse"
    ht.write_spec(big, folder / "slow-warehouse.yaml")
    # the spec that outlasts the timeout: a fleet of 240 (about 10 s of training in a warm
    # worker, where every other spec here takes under 2 s); the 1000-box warehouse, the
    # timeout's spec until training got faster, now certifies within it
    import fleet_tasks as ft

    text, _ = ft.generate("scale", 0, agents=240)
    (folder / "slow-fleet-240.yaml").write_text(text)
    wall, doc = batch(folder, tmp / "heldout-runs", workers, ["--timeout", "4"])
    lines = [f"held-out folder: {len(doc['runs'])} runs in {wall:.1f} s (load {load()}), "
             f"batch exit {doc['exit_code']}"]  # fmt: skip
    for r in sorted(doc["runs"], key=lambda r: r["spec_path"]):
        msg = (r.get("message") or "").splitlines()[0][:90] if r.get("message") else ""
        lines.append(f"  {Path(r['spec_path']).name:28s} {r['status']:10s} exit "
                     f"{r['exit_code']}  {msg}")  # fmt: skip
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--specs", type=int, default=200, help="0: only --big (and held-out)")
    ap.add_argument("--big", type=int, default=1000)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--dt", type=float, default=0.005, help="simulation.dt of every spec")
    ap.add_argument("--skip", default="", help="comma list of: make, dask, big, heldout")
    ap.add_argument(
        "--rounds",
        type=int,
        default=1,
        help="local batch and Dask alternately this many times each (medians)",
    )
    ap.add_argument(
        "--dask-profile",
        action="store_true",
        help="leave Dask's sampling profiler on (its default)",
    )
    ap.add_argument("--keep", type=Path, default=None, help="work here and keep the folders")
    args = ap.parse_args(argv)
    skip = set(filter(None, args.skip.split(",")))
    tmp = args.keep or Path(tempfile.mkdtemp(prefix="pinstt-batch-bench-"))

    class _Rows(list):
        def append(self, row: tuple[str, Any, str, str]) -> None:  # printed as it comes, too
            print("  ".join(map(str, row)), flush=True)
            super().append(row)

    rows = _Rows()
    try:
        if args.specs:
            specs = generate(tmp / "specs", args.specs, args.dt)
            names = [p.stem for p in specs]
            print(f"{len(specs)} specs in {tmp / 'specs'}; load {load()}", flush=True)
            if "dask" not in skip:
                import distributed  # noqa: F401  (fail now, not after the other ways)
            t_b, doc = batch(tmp / "specs", tmp / "batch", args.workers)
            rows.append((f"pinstt batch --workers {args.workers}", f"{t_b:.1f}",
                         f"{doc['cpu_s']:.1f}", load()))  # fmt: skip
            rows.append(("  counts, peak RSS per worker (MB)", json.dumps(doc["counts"]),
                         f"{rss(doc):.0f}", ""))  # fmt: skip
        else:
            skip |= {"make", "dask"}
        if "make" not in skip:
            t_m, c_m, _codes = make_j(specs, tmp / "make", args.workers)
            same, bad = compare(tmp / "batch", tmp / "make", names)
            rows.append((f"pinstt run per spec, {args.workers} at a time (make -j)",
                         f"{t_m:.1f}", f"{c_m:.1f}", load()))  # fmt: skip
            rows.append(("  ratio make / batch", f"{t_m / t_b:.2f}x", "", ""))
            rows.append(("  same status and tube hash", f"{same}/{len(names)}", "",
                         ", ".join(bad)))  # fmt: skip
        if "dask" not in skip:
            walls = {"batch": [t_b], "dask": []}
            cpus = {"batch": [doc["cpu_s"]], "dask": []}
            for r in range(args.rounds):
                if r:  # the local batch again, into a fresh folder, between the Dask runs
                    shutil.rmtree(tmp / "batch-again", ignore_errors=True)
                    t, d = batch(tmp / "specs", tmp / "batch-again", args.workers)
                    walls["batch"].append(t)
                    cpus["batch"].append(d["cpu_s"])
                    rows.append((f"  pinstt batch again (round {r + 1})", f"{t:.1f}",
                                 f"{d['cpu_s']:.1f}", load()))  # fmt: skip
                shutil.rmtree(tmp / "dask", ignore_errors=True)
                t_d, doc_d = dask_batch(tmp / "specs", tmp / "dask", args.workers,
                                        args.dask_profile)  # fmt: skip
                walls["dask"].append(t_d)
                cpus["dask"].append(doc_d["cpu_s"])
                same, bad = compare(tmp / "batch", tmp / "dask", names)
                prof = "on" if args.dask_profile else "off"
                rows.append((f"pinstt batch --scheduler (LocalCluster, {args.workers} workers, "
                             f"profiler {prof}; round {r + 1})", f"{t_d:.1f}",
                             f"{doc_d['cpu_s']:.1f}", load()))  # fmt: skip
                rows.append(("  same status and tube hash", f"{same}/{len(names)}", "",
                             ", ".join(bad)))  # fmt: skip
            med = {k: statistics.median(v) for k, v in walls.items()}
            cmed = {k: statistics.median(v) for k, v in cpus.items()}
            rows.append((f"  ratio dask / batch (medians of {args.rounds} each)",
                         f"{med['dask'] / med['batch']:.2f}x",
                         f"{cmed['dask'] / cmed['batch']:.2f}x", ""))  # fmt: skip
        if "big" not in skip:
            generate(tmp / "big", args.big, args.dt)
            t_big, doc_big = batch(tmp / "big", tmp / "big-runs", args.workers)
            rows.append((f"pinstt batch, {args.big} specs", f"{t_big:.1f}",
                         f"{doc_big['cpu_s']:.1f}", load()))  # fmt: skip
            rows.append(("  peak RSS per worker (MB)", f"{rss(doc_big):.0f}", "", ""))
            rows.append(("  counts", json.dumps(doc_big["counts"]), "", ""))
        print()
        print("| what | wall s | CPU s (user+sys) | load average (1, 5, 15 min) |")
        print("|---|---|---|---|")
        for what, value, cpu, extra in rows:
            print(f"| {what} | {value} | {cpu} | {extra} |")
        if "heldout" not in skip:
            print()
            print("\n".join(heldout(tmp, args.workers)))
    finally:
        if args.keep is None:
            shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
