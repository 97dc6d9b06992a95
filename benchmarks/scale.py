"""Scale benchmark: how train, verify and simulate grow with obstacles, horizon and dimension.

Generates seeded families of feasible T-RAS tasks (:func:`scene`) and runs each through the
library API (``train`` -> ``verify`` -> ``simulate``) in a fresh subprocess, so the peak
resident memory (``ru_maxrss``) is that case's own. Prints a markdown table, fits the growth
of each stage's time on a log-log scale (slope of log time vs log K and vs log t_c), and writes
everything as JSON to ``benchmarks/results/scale-<timestamp>.json`` (git-ignored).

Families (``--family``, default all):

* ``K2``: n = 2, t_c = 10 s, K in {1, 10, 50, 200, 500}: balls and boxes, half static, half
  moving (oscillating or linear);
* ``K3``: the same in 3-D;
* ``tc``: n = 2, K = 50, every obstacle moving, t_c in {10, 30, 100} s;
* ``n``: K = 10 (half moving), t_c = 10 s, single integrator, n in {2, 3, 6};
* ``mc``: Monte Carlo, 1000 rollouts of a 10 s double integrator at 1 kHz with 2 workers
  (and 1 worker for the ratio, ``--mc-baseline``).

Feasibility by construction: every task has a witness tube, a curved reference path from S to
T (a parabolic detour of 1 to 2 m sideways) with radius r_S; an obstacle is kept only when it is
clear of that witness by 0.15 m at 4001 times over [0, t_c] (moving obstacles included). Half
the obstacles are dropped near the straight segment S-T, so the straight tube is blocked and
the network must find the detour. Obstacle sizes shrink with K so that they cover about 8 % of
the workspace.

    .venv/bin/python benchmarks/scale.py                      # everything (a few minutes)
    .venv/bin/python benchmarks/scale.py --quick              # K in {1, 10, 50}, 2-D, no MC
    .venv/bin/python benchmarks/scale.py --family K2 --k 200  # one case
    .venv/bin/python benchmarks/scale.py --family tc --horizon 10 100
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import math
import os
import platform
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"

WORKSPACE = 10.0  # box [0, 10]^n
START_RADIUS = 0.3
MIN_RADIUS = 0.1
CLEARANCE = 0.15  # witness clearance demanded of every obstacle
OCCUPANCY = 0.08  # fraction of the workspace the obstacles cover (roughly)
NEAR_FRACTION = 0.5  # fraction of the obstacles dropped near the straight segment S-T
SPEED = 0.5  # moving obstacles: amplitudes 0.15-0.5 m (periods 3-8 s), speeds 0.01-0.05 m/s
CHECK_TIMES = 4001  # times at which the witness is checked against the obstacles

FAMILIES: dict[str, list[dict[str, Any]]] = {
    "K2": [{"k": k, "horizon": 10.0, "n": 2, "moving": 0.5} for k in (1, 10, 50, 200, 500)],
    "K3": [{"k": k, "horizon": 10.0, "n": 3, "moving": 0.5} for k in (1, 10, 50, 200, 500)],
    "tc": [{"k": 50, "horizon": h, "n": 2, "moving": 1.0} for h in (10.0, 30.0, 100.0)],
    "n": [{"k": 10, "horizon": 10.0, "n": n, "moving": 0.5} for n in (2, 3, 6)],
}
QUICK = {"K2": [1, 10, 50]}


# ----------------------------------------------------------------------------------------
# Task generation (pure: arrays and dicts, seeded)
def _unit_ball_volume(n: int) -> float:
    return math.pi ** (n / 2) / math.gamma(n / 2 + 1)


def witness(s: np.ndarray, c_s: np.ndarray, c_t: np.ndarray, side: np.ndarray) -> np.ndarray:
    """The reference path c(s) = c_S + s (c_T - c_S) + 4 s (1 - s) side: (T,) -> (T, n)."""
    s = np.asarray(s, float)[:, None]
    return c_s + s * (c_t - c_s) + 4.0 * s * (1.0 - s) * side


def _positions(ob: dict[str, np.ndarray], t: np.ndarray) -> np.ndarray:
    """Centers of candidate obstacles at times t (T,): (T, C, n)."""
    phase = t[:, None] * ob["omega"] + ob["phase"]  # (T, C)
    return (
        ob["center"][None]
        + np.sin(phase)[:, :, None] * ob["amp"][None]
        + t[:, None, None] * ob["velocity"][None]
    )


def _signed_distance(x: np.ndarray, pos: np.ndarray, half: np.ndarray, rad: np.ndarray):
    """Signed distance of x (T, n) to obstacles at pos (T, C, n): (T, C) (geometry's formula)."""
    q = np.abs(x[:, None, :] - pos) - half[None]
    out = np.sqrt((np.maximum(q, 0.0) ** 2).sum(axis=-1))
    return out + np.minimum(q.max(axis=-1), 0.0) - rad[None]


def _candidates(
    rng: np.random.Generator,
    count: int,
    n: int,
    size: float,
    moving: float,
    c_s: np.ndarray,
    c_t: np.ndarray,
    speed: float,
    near_fraction: float,
) -> dict[str, np.ndarray]:
    """``count`` random obstacles (balls or boxes, static, oscillating or linear)."""
    d = c_t - c_s
    near = rng.random(count) < near_fraction
    along = c_s + rng.uniform(0.15, 0.85, count)[:, None] * d
    noise = rng.normal(0.0, 0.6, (count, n))
    noise -= (noise @ d)[:, None] * d / (d @ d)  # perpendicular to the segment
    center = np.where(near[:, None], along + noise, rng.uniform(0.0, WORKSPACE, (count, n)))
    scale = size * rng.uniform(0.6, 1.4, count)
    is_box = rng.random(count) < 0.5
    half = np.where(is_box[:, None], scale[:, None] * rng.uniform(0.5, 1.0, (count, n)), 0.0)
    rad = np.where(is_box, 0.0, scale)
    kind = np.where(rng.random(count) < moving, rng.integers(1, 3, count), 0)  # 0 static
    amp = np.zeros((count, n))
    axis = rng.integers(0, n, count)
    amp[np.arange(count), axis] = rng.uniform(0.3, 1.0, count) * speed
    omega = 2.0 * math.pi / rng.uniform(3.0, 8.0, count)
    phase = rng.uniform(0.0, 2.0 * math.pi, count)
    direction = rng.normal(size=(count, n))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    velocity = direction * rng.uniform(0.02, 0.1, count)[:, None] * speed
    osc, lin = kind == 1, kind == 2
    return {
        "center": center,
        "half": half,
        "radius": rad,
        "is_box": is_box,
        "kind": kind,
        "axis": axis,
        "amp": np.where(osc[:, None], amp, 0.0),
        "omega": np.where(osc, omega, 0.0),
        "phase": np.where(osc, phase, 0.0),
        "velocity": np.where(lin[:, None], velocity, 0.0),
    }


def _batches(cand: dict[str, np.ndarray], size: int):
    count = len(cand["radius"])
    for a in range(0, count, size):
        yield {key: v[a : a + size] for key, v in cand.items()}


def scene(
    k: int,
    horizon: float,
    n: int,
    seed: int = 0,
    moving: float = 0.5,
    speed: float = SPEED,
    plant: str = "single_integrator",
    near: float = NEAR_FRACTION,
) -> dict[str, Any]:
    """A feasible spec (as plain data) with ``k`` obstacles in [0, 10]^n over [0, horizon].

    ``moving``: fraction of moving obstacles (half oscillating, half linear); ``speed`` scales
    their amplitudes and velocities; ``near``: fraction dropped near the segment S-T.
    Deterministic in its arguments. See :func:`scene_with_witness`.
    """
    return scene_with_witness(k, horizon, n, seed, moving, speed, plant, near)[0]


def scene_with_witness(
    k: int,
    horizon: float,
    n: int,
    seed: int = 0,
    moving: float = 0.5,
    speed: float = SPEED,
    plant: str = "single_integrator",
    near: float = NEAR_FRACTION,
) -> tuple[dict[str, Any], np.ndarray]:
    """:func:`scene` and its witness's sideways vector ``side`` (n,): the tube with center
    :func:`witness` and radius r_S clears every obstacle by CLEARANCE at CHECK_TIMES times.
    With the exact ansatz it is the network with a zero last layer and last bias
    [4 side, 0] (c = (1 - s) c_S + s c_T + s (1 - s) 4 side, r = r_S)."""
    rng = np.random.default_rng([int(seed), int(k), int(n), int(round(horizon * 1000))])
    c_s = np.full(n, 1.5)
    c_t = np.full(n, WORKSPACE - 1.5)
    d = c_t - c_s
    side = rng.normal(size=n)
    side -= (side @ d) * d / (d @ d)
    side *= rng.uniform(1.0, 2.0) / np.linalg.norm(side)
    t = np.linspace(0.0, horizon, CHECK_TIMES)
    path = witness(t / horizon, c_s, c_t, side)
    size = (OCCUPANCY * WORKSPACE**n / (max(k, 1) * _unit_ball_volume(n))) ** (1.0 / n)
    size = float(np.clip(size, 0.08, 1.0))
    kept: list[dict[str, np.ndarray]] = []
    have, tries = 0, 0
    while have < k:
        tries += 1
        if tries > 200:
            raise RuntimeError(f"scene: could not place {k} obstacles (placed {have})")
        cand = _candidates(rng, max(64, 2 * (k - have)), n, size, moving, c_s, c_t, speed, near)
        ok = np.concatenate([
            _signed_distance(path, _positions(part, t), part["half"], part["radius"]).min(axis=0)
            >= START_RADIUS + CLEARANCE
            for part in _batches(cand, 64)  # bounded memory: (times, 64, n) at a time
        ])  # fmt: skip
        idx = np.flatnonzero(ok)[: k - have]
        kept.append({key: v[idx] for key, v in cand.items()})
        have += idx.size
    ob = {key: np.concatenate([p[key] for p in kept]) for key in kept[0]} if kept else {}
    obstacles = []
    for j in range(k):
        c = ob["center"][j]
        if ob["is_box"][j]:
            h = ob["half"][j]
            entry: dict[str, Any] = {"box": {"lower": (c - h).tolist(), "upper": (c + h).tolist()}}
        else:
            entry = {"ball": {"center": c.tolist(), "radius": float(ob["radius"][j])}}
        if ob["kind"][j] == 1:
            a = int(ob["axis"][j])
            entry["motion"] = {
                "oscillate": {
                    "axis": a,
                    "amplitude": float(ob["amp"][j, a]),
                    "period": float(2.0 * math.pi / ob["omega"][j]),
                    "phase": float(ob["phase"][j]),
                }
            }
        elif ob["kind"][j] == 2:
            entry["motion"] = {"linear": {"velocity": ob["velocity"][j].tolist()}}
        entry["name"] = f"ob{j}"
        obstacles.append(entry)
    spec = {
        "version": 1,
        "name": f"scale-K{k}-n{n}-tc{horizon:g}-s{seed}",
        "description": "generated by benchmarks/scale.py (feasible by a witness tube)",
        "task": {
            "horizon": float(horizon),
            "workspace": {"box": {"lower": [0.0] * n, "upper": [WORKSPACE] * n}},
            "start": {"center": c_s.tolist(), "radius": START_RADIUS},
            "target": {"center": c_t.tolist(), "radius": START_RADIUS},
            "min_radius": MIN_RADIUS,
            "obstacles": obstacles,
        },
        "system": {"plant": plant},
    }
    return spec, side


# ----------------------------------------------------------------------------------------
# One case, in this process (called in a fresh subprocess by the driver)
def _rss_mb(children: bool = False) -> float:
    """Peak resident memory of this process (or of its largest finished child), MB."""
    import resource

    who = resource.RUSAGE_CHILDREN if children else resource.RUSAGE_SELF
    return resource.getrusage(who).ru_maxrss / 1024.0  # Linux: kB


def run_case(case: dict[str, Any]) -> dict[str, Any]:
    """Train, verify and simulate one generated task; timings, statuses and memory."""
    t0 = time.perf_counter()
    import torch  # noqa: F401  (imported before timing: the stages are timed, not imports)

    from pinstt_cli import simulate, train, verify
    from pinstt_cli.spec import spec_from_dict

    import_s = time.perf_counter() - t0
    out: dict[str, Any] = {"case": case, "import_s": import_s}
    t = time.perf_counter()
    if "spec_path" in case:  # generated by the driver, so that its memory is not counted here
        spec = spec_from_dict(json.loads(Path(case["spec_path"]).read_text()))
    else:
        spec = spec_from_dict(_case_scene(case))
    out["generate_s"] = time.perf_counter() - t
    out["rss_base_mb"] = _rss_mb()
    t = time.perf_counter()
    res = train(spec)
    out["train_s"] = time.perf_counter() - t
    out["rss_train_mb"] = _rss_mb()
    out.update(
        epochs=res.epochs,
        optimization_s=res.optimization_time_s,
        converged=res.converged,
        rounds=res.refinement_rounds,
        train_verified=res.verified,
        points=res.collocation_points,
        extra_points=res.extra_points,
        attempts=list(getattr(res, "attempts", ())),
    )
    t = time.perf_counter()
    cert = verify(res.tube)
    out["verify_s"] = time.perf_counter() - t
    out["rss_verify_mb"] = _rss_mb()
    out.update(status=cert.status, pieces=cert.pieces_evaluated, depth=cert.max_depth_reached)
    out["train_verify_s"] = out["train_s"] + out["verify_s"]
    if case.get("simulate", True):
        t = time.perf_counter()
        ro = simulate(
            res.tube,
            rollouts=case.get("rollouts", 1),
            dt=case.get("dt", 1e-3),
            record_every=100,
            workers=case.get("workers", 1),
        )
        out["simulate_s"] = time.perf_counter() - t
        out["rss_simulate_mb"] = _rss_mb()
        out["steps"] = ro.steps
        out["satisfied"] = int(ro.satisfied.sum())
        out["rollouts"] = ro.count
        out["controller_us"] = float(ro.controller_time.mean()) * 1e6
    out["peak_rss_mb"] = _rss_mb()
    return out


def run_mc(case: dict[str, Any]) -> dict[str, Any]:
    """Monte Carlo: many rollouts of one trained double-integrator tube, timed per worker count."""
    import torch  # noqa: F401

    from pinstt_cli import simulate, train
    from pinstt_cli.spec import spec_from_dict

    spec = spec_from_dict(scene(10, 10.0, 2, case.get("seed", 0), plant="double_integrator"))
    res = train(spec)
    out: dict[str, Any] = {"case": case, "converged": res.converged, "status": res.verified}
    for workers in case["workers"]:
        t = time.perf_counter()
        ro = simulate(
            res.tube,
            rollouts=case["rollouts"],
            dt=case.get("dt", 1e-3),
            record_every=0,
            workers=workers,
            seed=1,
        )
        out[f"simulate_w{workers}_s"] = time.perf_counter() - t
        out[f"satisfied_w{workers}"] = int(ro.satisfied.sum())
        out["steps"] = ro.steps
        out["controller_us"] = float(ro.controller_time.mean()) * 1e6
    out["rollouts"] = case["rollouts"]
    out["peak_rss_mb"] = _rss_mb()
    out["peak_rss_worker_mb"] = _rss_mb(children=True)  # the largest worker process
    return out


# ----------------------------------------------------------------------------------------
# Driver
def _case_scene(case: dict[str, Any]) -> dict[str, Any]:
    return scene(case["k"], case["horizon"], case["n"], case.get("seed", 0),
                 case.get("moving", 0.5), plant=case.get("plant", "single_integrator"))  # fmt: skip


def _subprocess(case: dict[str, Any], timeout: float) -> dict[str, Any]:
    """Run one case in a fresh interpreter (its own peak RSS); the task is generated here."""
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        if case.get("family") != "mc":
            path = Path(tmp) / "spec.json"
            path.write_text(json.dumps(_case_scene(case)))
            case = {**case, "spec_path": str(path)}
        cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", json.dumps(case)]
        env = dict(os.environ, PYTHONPATH=str(ROOT))
        try:
            p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env)
        except subprocess.TimeoutExpired:
            return {"case": case, "error": f"timeout after {timeout:g} s"}
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith("{")]
    if p.returncode != 0 or not lines:
        return {"case": case, "error": (p.stderr or p.stdout).strip().splitlines()[-3:]}
    return json.loads(lines[-1])


NUMERIC = ("train_s", "verify_s", "train_verify_s", "simulate_s", "optimization_s", "epochs",
           "rounds", "points", "extra_points", "pieces", "controller_us", "import_s")  # fmt: skip


def aggregate(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """One table row from the runs of a case (seeds x repeats): medians over the certified
    runs (over all runs when none certified), the largest peak memory, status counts."""
    ok = [r for r in runs if "error" not in r]
    if not ok:
        return {**runs[0], "runs": runs}
    good = [r for r in ok if r.get("status") == "certified"] or ok
    row: dict[str, Any] = {"case": {**ok[0]["case"], "seed": runs[0]["case"]["seed"]}}
    for key in NUMERIC:
        vals = [r[key] for r in good if r.get(key) is not None]
        row[key] = float(np.median(vals)) if vals else None
    row["peak_rss_mb"] = max(r["peak_rss_mb"] for r in ok)
    row["certified"] = sum(r.get("status") == "certified" for r in ok)
    row["count"] = len(runs)
    row["errors"] = len(runs) - len(ok)
    statuses = sorted({str(r.get("status")) for r in ok})
    row["status"] = statuses[0] if len(runs) == 1 else f"{row['certified']}/{len(runs)} certified"
    row["satisfied"] = sum(r.get("satisfied", 0) for r in ok)
    row["rollouts"] = sum(r.get("rollouts", 0) for r in ok)
    row["runs"] = runs
    return row


def slope(x: list[float], y: list[float]) -> float | None:
    """Least-squares slope of log y against log x (None with fewer than 2 usable points)."""
    pts = [(math.log(a), math.log(b)) for a, b in zip(x, y, strict=True) if a > 0 and b > 0]
    if len(pts) < 2 or len({p[0] for p in pts}) < 2:
        return None
    lx, ly = np.array(pts).T
    return float(np.polyfit(lx, ly, 1)[0])


STAGES = ("train_s", "verify_s", "train_verify_s", "simulate_s")


def slopes(rows: list[dict[str, Any]], family: str, var: str, lo: float = 0.0):
    """log-log slopes of each stage's time vs ``var`` over the rows of a family (var >= lo)."""
    sel = [r for r in rows if r["case"].get("family") == family and "error" not in r]
    sel = [r for r in sel if r["case"][var] >= lo]
    x = [float(r["case"][var]) for r in sel]
    return {s: slope(x, [float(r.get(s) or 0.0) for r in sel]) for s in STAGES}


def _fmt(v: Any, digits: int = 3) -> str:
    if v is None:
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.{digits}g}" if abs(v) < 1000 else f"{v:.0f}"
    return str(v)


def table(rows: list[dict[str, Any]]) -> str:
    head = (
        "family",
        "K",
        "t_c",
        "n",
        "M",
        "epochs",
        "rounds",
        "status",
        "train s",
        "verify s",
        "train+verify s",
        "sim s",
        "sim ok",
        "ctrl µs/step",
        "peak MB",
    )
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        c = r["case"]
        if "error" in r:
            out.append(
                f"| {c.get('family')} | {c['k']} | {c['horizon']:g} | {c['n']} | "
                f"error: {r['error']} |" + " |" * (len(head) - 5)
            )
            continue
        vals = (
            c.get("family"),
            c["k"],
            f"{c['horizon']:g}",
            c["n"],
            f"{r['points']:.0f}+{r['extra_points']:.0f}",
            r["epochs"],
            r["rounds"],
            r["status"],
            r["train_s"],
            r["verify_s"],
            r["train_verify_s"],
            r.get("simulate_s"),
            f"{r.get('satisfied', 0)}/{r.get('rollouts', 0)}" if r.get("rollouts") else None,
            r.get("controller_us"),
            r["peak_rss_mb"],
        )
        out.append("| " + " | ".join(_fmt(v) for v in vals) + " |")
    return "\n".join(out)


def mc_table(rows: list[dict[str, Any]]) -> str:
    out = ["| rollouts | steps | workers | wall s | satisfied | ctrl µs/step/rollout | "
           "peak MB (main / worker) |", "|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in rows:
        if "error" in r:
            out.append(f"| error: {r['error']} | | | | | | |")
            continue
        for w in r["case"]["workers"]:
            out.append(
                f"| {r['rollouts']} | {r['steps']} | {w} | {r[f'simulate_w{w}_s']:.3g} | "
                f"{r[f'satisfied_w{w}']} | {r['controller_us']:.3g} | {r['peak_rss_mb']:.0f} / "
                f"{r['peak_rss_worker_mb']:.0f} |"
            )
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    ap.add_argument("--family", nargs="*", choices=[*FAMILIES, "mc"], help="default: all")
    ap.add_argument("--quick", action="store_true", help="K in {1, 10, 50}, 2-D only, no MC")
    ap.add_argument("--k", nargs="*", type=int, help="only these obstacle counts")
    ap.add_argument("--horizon", nargs="*", type=float, help="only these horizons")
    ap.add_argument("--dim", nargs="*", type=int, help="only these dimensions")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--seeds", type=int, default=1, help="task seeds per case (seed, seed+1, ...)")
    ap.add_argument("--repeat", type=int, default=1, help="runs per seed (timing noise)")
    ap.add_argument("--no-simulate", action="store_true")
    ap.add_argument("--rollouts", type=int, default=1, help="rollouts per case")
    ap.add_argument("--mc-rollouts", type=int, default=1000)
    ap.add_argument("--mc-baseline", action="store_true", help="MC with 1 worker too")
    ap.add_argument("--timeout", type=float, default=600.0, help="seconds per case")
    ap.add_argument("-o", "--output", type=Path, help="JSON path (default benchmarks/results/)")
    args = ap.parse_args(argv)
    if args.worker:
        case = json.loads(args.worker)
        res = run_mc(case) if case.get("family") == "mc" else run_case(case)
        print(json.dumps(res))
        return 0

    families = args.family or ([*FAMILIES, "mc"] if not args.quick else ["K2"])
    cases = []
    for fam in families:
        if fam == "mc":
            continue
        for c in FAMILIES[fam]:
            if args.quick and fam in QUICK and c["k"] not in QUICK[fam]:
                continue
            if args.k and c["k"] not in args.k:
                continue
            if args.horizon and c["horizon"] not in args.horizon:
                continue
            if args.dim and c["n"] not in args.dim:
                continue
            cases.append(
                {
                    **c,
                    "family": fam,
                    "seed": args.seed,
                    "simulate": not args.no_simulate,
                    "rollouts": args.rollouts,
                }
            )
    import torch

    print(
        f"pinstt scale benchmark: {platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}, torch {torch.__version__}, "
        f"python {platform.python_version()}\n"
    )
    rows = []
    for case in cases:
        runs = [
            _subprocess({**case, "seed": case["seed"] + i}, args.timeout)
            for i in range(max(1, args.seeds))
            for _ in range(max(1, args.repeat))
        ]
        rows.append(aggregate(runs))
        print(table([rows[-1]]).splitlines()[-1], flush=True)
    print()
    print(table(rows))
    growth = {}
    for fam, var in (("K2", "k"), ("K3", "k"), ("tc", "horizon")):
        if any(r["case"].get("family") == fam for r in rows):
            growth[f"{fam} vs {var}"] = slopes(rows, fam, var)
            if var == "k":
                growth[f"{fam} vs {var} (K >= 10)"] = slopes(rows, fam, var, lo=10)
    if growth:
        print("\nlog-log slope of each stage's time (1 = linear growth):\n")
        print("| family | " + " | ".join(STAGES) + " |")
        print("|---|" + "---|" * len(STAGES))
        for name, s in growth.items():
            print(f"| {name} | " + " | ".join(_fmt(s[k], 2) for k in STAGES) + " |")
    mc_rows = []
    if "mc" in families:
        workers = [1, 2] if args.mc_baseline else [2]
        mc = {"family": "mc", "rollouts": args.mc_rollouts, "workers": workers, "seed": args.seed,
              "k": 10, "horizon": 10.0, "n": 2}  # fmt: skip
        mc_rows.append(_subprocess(mc, args.timeout))
        print("\nMonte Carlo (double integrator, 10 s at 1 kHz):\n")
        print(mc_table(mc_rows))
    RESULTS.mkdir(parents=True, exist_ok=True)
    path = args.output or RESULTS / f"scale-{_dt.datetime.now():%Y%m%d-%H%M%S}.json"
    payload = {
        "schema_version": 1,
        "command": " ".join([Path(sys.argv[0]).name, *(argv or sys.argv[1:])]),
        "machine": {"cpus": os.cpu_count(), "load": os.getloadavg(),
                    "torch": torch.__version__, "python": platform.python_version()},
        "cases": rows,
        "slopes": growth,
        "monte_carlo": mc_rows,
    }  # fmt: skip
    path.write_text(json.dumps(payload, indent=1))
    print(f"\nwrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
