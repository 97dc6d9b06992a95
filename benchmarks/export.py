"""Benchmark ``pinstt export --to c``: one control step of the header (target: <= 2 us).

Usage: .venv/bin/python benchmarks/export.py [--tubes DIR] [--steps N] [--repeat R] [--cc CC]
       [--specs NAME ...]

Trains every spec in specs/ with its defaults (or reads DIR/<spec name>/tube.pt, as
``make examples`` writes them under runs/), exports its C header (double; float32 too), and
times in C, with clock_gettime around a loop of N calls cycling through 1000 states inside the
tube: ``pinstt_tube_eval`` (c, r), ``pinstt_tube_eval_all`` (with dc/dt, dr/dt) and
``pinstt_control_p`` (the tube, the funnel controller, actuate and the input limits: one step
of a robot's control loop). The header is compiled with ``-O2 -std=c99 -Wall -Wextra -Werror
-pedantic``. Prints a markdown table (median of R runs, ns per call) and writes
benchmarks/results/export.json. A fleet's row times agent 0. Wall times on a shared machine
vary with its load.
"""

from __future__ import annotations

import argparse
import json
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from pinstt_cli.export.c_header import c_header  # noqa: E402
from pinstt_cli.export.control import controller_setup, reference_funnel_p  # noqa: E402
from pinstt_cli.export.provenance import Found, provenance  # noqa: E402
from pinstt_cli.spec import load_spec  # noqa: E402

TARGET_NS = 2000.0
CASES = 1000
FLAGS = ["-O2", "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]

BENCH_C = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include HEADER

#ifdef FLEET
#define EVAL(t, c, r) pinstt_fleet_tube_eval(0, t, c, r)
#define EVAL_ALL(t, c, r, dc, dr) pinstt_fleet_tube_eval_all(0, t, c, r, dc, dr)
#define CONTROL(t, x, p, u) pinstt_fleet_control_p(0, t, x, p, u)
#else
#define EVAL(t, c, r) pinstt_tube_eval(t, c, r)
#define EVAL_ALL(t, c, r, dc, dr) pinstt_tube_eval_all(t, c, r, dc, dr)
#define CONTROL(t, x, p, u) pinstt_control_p(t, x, p, u)
#endif

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int main(int argc, char **argv)
{
    static pinstt_real t[CASES], x[CASES][PINSTT_STATE_DIM], p[CASES][PINSTT_FUNNEL_SIZE];
    pinstt_real c[PINSTT_DIM], r, dc[PINSTT_DIM], dr, u[PINSTT_INPUT_DIM];
    volatile double sink = 0;
    long steps, k;
    int i;
    double t0, a, b, e;
    FILE *in;
    if (argc != 3) return 2;
    steps = atol(argv[2]);
    in = fopen(argv[1], "rb");
    if (!in) return 2;
    for (k = 0; k < CASES; ++k) {
        double v;
        if (fread(&v, sizeof v, 1, in) != 1) return 3;
        t[k] = (pinstt_real)v;
        for (i = 0; i < PINSTT_STATE_DIM; ++i) {
            if (fread(&v, sizeof v, 1, in) != 1) return 3;
            x[k][i] = (pinstt_real)v;
        }
        for (i = 0; i < PINSTT_FUNNEL_SIZE; ++i) {
            if (fread(&v, sizeof v, 1, in) != 1) return 3;
            p[k][i] = (pinstt_real)v;
        }
    }
    t0 = now();
    for (k = 0; k < steps; ++k) { EVAL(t[k % CASES], c, &r); sink += r; }
    a = now() - t0;
    t0 = now();
    for (k = 0; k < steps; ++k) { EVAL_ALL(t[k % CASES], c, &r, dc, &dr); sink += dr; }
    b = now() - t0;
    t0 = now();
    for (k = 0; k < steps; ++k) {
        sink += CONTROL(t[k % CASES], x[k % CASES], p[k % CASES], u);
        sink += u[0];
    }
    e = now() - t0;
    printf("%.3f %.3f %.3f %g\n", 1e9 * a / steps, 1e9 * b / steps, 1e9 * e / steps, (double)sink);
    return 0;
}
"""


def _tube(spec_path: Path, tubes: Path | None):
    spec = load_spec(spec_path)
    if tubes is not None:
        from pinstt_cli.learn.checkpoint import load_tube

        for cand in (tubes / spec_path.stem / "tube.pt", tubes / f"{spec.name}.pt"):
            if cand.exists():
                return load_tube(cand)
    from pinstt_cli.learn.training import train

    return train(spec).tube


def _cases(tube, rng: np.random.Generator) -> np.ndarray:
    """CASES rows (t, x, p): the output at half the radius from the centre, inner stages at
    their virtual commands (pinstt's chain), headings in [-pi, pi], p from x(0) = x."""
    from pinstt_cli.sim.controller import FunnelController

    setup = controller_setup(tube.spec)
    plant, n, order = setup.plant, setup.n, setup.order
    t = np.sort(rng.uniform(0.0, tube.horizon, CASES))
    c, r = tube.evaluate(t)
    d = rng.normal(size=(CASES, n))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    x = np.zeros((CASES, plant.state_dim))
    x[:, :n] = c + 0.5 * r[:, None] * d
    x[:, n * order :] = rng.uniform(-np.pi, np.pi, (CASES, plant.state_dim - n * order))
    p = np.ones((CASES, max((order - 1) * n, 1)))
    if order > 1:
        p = reference_funnel_p(setup, tube, x)
        ctrl = FunnelController(setup.config, n)
        for i in range(CASES):
            ps = [p[i : i + 1, j * n : (j + 1) * n] for j in range(order - 1)]
            for k in range(2, order + 1):
                st = [x[i : i + 1, (m - 1) * n : m * n] for m in range(1, k)]
                x[i, (k - 1) * n : k * n] = ctrl.control(
                    float(t[i]), st, c[i], float(r[i]), ps, upto=k
                ).command[0]
    return np.concatenate([t[:, None], x, p], axis=1)


def _run(cc: str, header: Path, fleet: bool, cases: Path, steps: int, repeat: int, tmp: Path):
    src = tmp / f"{header.stem}.c"
    src.write_text(
        f'#define CASES {CASES}\n#define HEADER "{header}"\n'
        + ("#define FLEET 1\n" if fleet else "")
        + BENCH_C
    )
    exe = tmp / header.stem
    subprocess.run([cc, *FLAGS, str(src), "-o", str(exe), "-lm"], check=True)
    runs = []
    for _ in range(repeat):
        out = subprocess.run(
            [str(exe), str(cases), str(steps)], check=True, capture_output=True, text=True
        ).stdout.split()
        runs.append([float(v) for v in out[:3]])
    return [statistics.median(col) for col in zip(*runs, strict=True)]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tubes", type=Path, default=None, help="folder with <spec>/tube.pt")
    ap.add_argument("--steps", type=int, default=200_000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--cc", default=shutil.which("cc") or "cc")
    ap.add_argument("--specs", nargs="*", default=None, help="spec names (default: all)")
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    rows, results = [], []
    with tempfile.TemporaryDirectory() as folder:
        tmp = Path(folder)
        for path in sorted((ROOT / "specs").glob("*.yaml")):
            if args.specs and path.stem not in args.specs:
                continue
            t0 = time.perf_counter()
            tube = _tube(path, args.tubes)
            train_s = time.perf_counter() - t0
            names = list(tube.agents) if tube.agents is not None else [None]
            prov = provenance(tube, Found("absent", None), True)
            agent = tube.agent_tubes[0]
            cases = tmp / f"{path.stem}.cases"
            _cases(agent, rng).astype("<f8").tofile(cases)
            row = {
                "spec": path.stem,
                "plant": agent.spec.system.plant,
                "network": "x".join(str(w.shape[0]) for w in agent.weights[:-1]),
                "activation": agent.activation,
                "base_pieces": 0 if agent.base is None else agent.base.pieces,
            }
            for precision in ("double", "float"):
                header = tmp / f"{path.stem}_{precision}.h"
                header.write_text(
                    c_header(list(tube.agent_tubes), names, prov, precision=precision)
                )
                ev, ev_all, ctl = _run(
                    args.cc, header, tube.agents is not None, cases, args.steps, args.repeat, tmp
                )
                row[precision] = {
                    "tube_eval_ns": ev,
                    "tube_eval_all_ns": ev_all,
                    "control_step_ns": ctl,
                }
            row["train_s"] = train_s
            results.append(row)
            d, f = row["double"], row["float"]
            rows.append(
                f"| {path.stem} | {row['plant']} | {row['network']} {row['activation']}"
                f" | {row['base_pieces']} | {d['tube_eval_ns']:.0f} | "
                f"{d['tube_eval_all_ns']:.0f} | **{d['control_step_ns']:.0f}** | "
                f"{f['control_step_ns']:.0f} |"
            )
    cc_version = subprocess.run([args.cc, "--version"], capture_output=True, text=True).stdout
    print(
        f"export benchmark: {platform.processor() or platform.machine()}, "
        f"{cc_version.splitlines()[0] if cc_version else args.cc} {' '.join(FLAGS)}, "
        f"{args.steps} calls x {args.repeat} runs (median)\n"
    )
    print(
        "| spec | plant | hidden | base pieces | tube_eval ns | tube_eval_all ns "
        "| control step ns (double) | control step ns (float) |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    print("\n".join(rows))
    worst = max(r["double"]["control_step_ns"] for r in results)
    print(f"\nslowest control step (double): {worst:.0f} ns (target <= {TARGET_NS:.0f} ns)")
    out = ROOT / "benchmarks" / "results" / "export.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(
        json.dumps(
            {
                "flags": FLAGS,
                "cc": cc_version.splitlines()[:1],
                "steps": args.steps,
                "repeat": args.repeat,
                "specs": results,
            },
            indent=2,
        )
        + "\n"
    )
    return 0 if worst <= TARGET_NS else 1


if __name__ == "__main__":
    raise SystemExit(main())
