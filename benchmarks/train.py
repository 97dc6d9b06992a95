"""Benchmark of ``pinstt train``: time to zero loss per example spec, over seeds.

Prints a markdown table per run: for each spec, the number of collocation points, the median
and worst optimization time (optimizer steps only, the issue's target: < 0.5 s median on the
paper's two specs), median epochs, how many seeds converged (zero loss) and how many the
verifier certified (verifier in the loop), the median train() call (verifier included) and
the wall and CPU time of a whole ``pinstt train`` process (target: < 4 s; importing torch takes
about 2.4 s of it). The machine's load average is printed: other work on the two cores
stretches wall times, not CPU times.

    .venv/bin/python benchmarks/train.py                 # 5 seeds, every spec in specs/
    .venv/bin/python benchmarks/train.py --seeds 20 --process-runs 3
    .venv/bin/python benchmarks/train.py --penalty       # also the paper's soft boundary mode
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from pinstt_cli.learn.training import auto_collocation_points, train  # noqa: E402
from pinstt_cli.spec import agent_spec, load_spec, spec_from_dict, spec_to_dict  # noqa: E402


def process_time(spec_path: Path, runs: int) -> tuple[float, float]:
    """Median wall time and CPU time (user + system) of ``pinstt train SPEC -q`` as a fresh
    process. On a machine shared with other work the CPU time is the steadier number: on an
    idle machine the wall time is about the CPU time (training runs on one thread)."""
    exe = Path(sys.executable).with_name("pinstt")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "pinstt_cli"]
    walls, cpus = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(runs):
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            subprocess.run(
                [*cmd, "train", str(spec_path), "-q", "-o", os.path.join(tmp, "tube.pt")],
                check=False,
                capture_output=True,
            )
            walls.append(time.perf_counter() - t0)
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpus.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
    return statistics.median(walls), statistics.median(cpus)


def bench(spec, seeds: int) -> dict:
    results = [train(spec, seed=s) for s in range(seeds)]
    opt = [r.optimization_time_s for r in results]
    return {
        # a fleet (task.agents): each agent's tube has its own collocation set; agent 0's
        "points": auto_collocation_points(agent_spec(spec, 0) if spec.task.is_fleet else spec),
        "opt_med": statistics.median(opt),
        "opt_max": max(opt),
        "epochs": statistics.median(r.epochs for r in results),
        "converged": sum(r.converged for r in results),
        "certified": sum(r.verified == "certified" for r in results),
        "verified": any(r.verified is not None for r in results),
        "rounds": sum(r.refinement_rounds for r in results),
        "wall_med": statistics.median(r.wall_time_s for r in results),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--process-runs", type=int, default=1, help="0 skips the process timing")
    ap.add_argument("--penalty", action="store_true", help="also run tube.boundary: penalty")
    ap.add_argument("specs", nargs="*", type=Path, help="default: specs/*.yaml")
    args = ap.parse_args()
    paths = args.specs or sorted((ROOT / "specs").glob("*.yaml"))

    import torch

    print(
        f"pinstt train benchmark: {args.seeds} seeds per spec; {platform.processor() or 'cpu'}, "
        f"{os.cpu_count()} cores, torch {torch.__version__}, python {platform.python_version()}, "
        f"load average {os.getloadavg()[0]:.1f}"
    )
    modes = ["exact"] + (["penalty"] if args.penalty else [])
    for mode in modes:
        print(f"\n### tube.boundary: {mode}\n")
        print(
            "| spec | M | opt. time median (s) | opt. time max (s) | epochs median | converged "
            "| certified | refinement rounds | train() median (s) | `pinstt train` wall (s) "
            "| `pinstt train` CPU (s) |"
        )
        print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
        for path in paths:
            spec = load_spec(path)
            if mode != "exact":
                data = spec_to_dict(spec)
                data["tube"]["boundary"] = mode
                spec = spec_from_dict(data)
            b = bench(spec, args.seeds)
            proc = "- | -"
            if args.process_runs and mode == "exact":
                wall, cpu = process_time(path, args.process_runs)
                proc = f"{wall:.2f} | {cpu:.2f}"
            cert = f"{b['certified']}/{args.seeds}" if b["verified"] else "n/a"
            print(
                f"| {spec.name} | {b['points']} | {b['opt_med']:.3f} | {b['opt_max']:.3f} "
                f"| {b['epochs']:.0f} | {b['converged']}/{args.seeds} | {cert} | {b['rounds']} "
                f"| {b['wall_med']:.3f} | {proc} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
