"""Helpers of tests/test_export.py: a C harness around an exported header, and the errors
the tests measure (no timing here; the C step time is benchmarks/export.py's)."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np

CFLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic")

# Reads doubles from IN, writes doubles to OUT. Modes: tube (t -> c, r, dc, dr, rc),
# control (t, x, p -> u, rc), funnel (x0 -> p), helpers (x -> log1p|x|, atanh(x/(1+|x|)),
# sin, cos, atan). FLEET: the fleet API with agent AGENT.
HARNESS = r"""
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include HEADER

#ifdef FLEET
#define EVAL(t, c, r, dc, dr) PREFIX(fleet_tube_eval_all)(agent, t, c, r, dc, dr)
#define CONTROL(t, x, p, u) PREFIX(fleet_control_p)(agent, t, x, p, u)
#define FUNNEL(x, p) PREFIX(fleet_funnel_init)(agent, x, p)
#else
#define EVAL(t, c, r, dc, dr) PREFIX(tube_eval_all)(t, c, r, dc, dr)
#define CONTROL(t, x, p, u) PREFIX(control_p)(t, x, p, u)
#define FUNNEL(x, p) PREFIX(funnel_init)(x, p)
#endif

static double get(FILE *f) { double v = 0; if (fread(&v, sizeof v, 1, f) != 1) exit(3); return v; }
static void put(FILE *f, double v) { fwrite(&v, sizeof v, 1, f); }

int main(int argc, char **argv)
{
    FILE *in, *out;
    long count, k;
    int i, agent;
    if (argc != 5) return 2;
    agent = atoi(argv[2]);
    (void)agent;
    in = fopen(argv[3], "rb");
    out = fopen(argv[4], "wb");
    if (!in || !out) return 2;
    count = (long)get(in);
    for (k = 0; k < count; ++k) {
        if (!strcmp(argv[1], "tube")) {
            REAL c[DIM], r, dc[DIM], dr;
            int rc = EVAL((REAL)get(in), c, &r, dc, &dr);
            for (i = 0; i < DIM; ++i) put(out, c[i]);
            put(out, r);
            for (i = 0; i < DIM; ++i) put(out, dc[i]);
            put(out, dr);
            put(out, rc);
#ifdef CONTROLLER
        } else if (!strcmp(argv[1], "control")) {
            REAL t = (REAL)get(in), x[STATE_DIM], p[FUNNEL_SIZE], u[INPUT_DIM];
            int rc;
            for (i = 0; i < STATE_DIM; ++i) x[i] = (REAL)get(in);
            for (i = 0; i < FUNNEL_LEN; ++i) p[i] = (REAL)get(in);
            rc = CONTROL(t, x, p, u);
            for (i = 0; i < INPUT_DIM; ++i) put(out, u[i]);
            put(out, rc);
        } else if (!strcmp(argv[1], "funnel")) {
            REAL x[STATE_DIM], p[FUNNEL_SIZE];
            for (i = 0; i < STATE_DIM; ++i) x[i] = (REAL)get(in);
            FUNNEL(x, p);
            for (i = 0; i < FUNNEL_LEN; ++i) put(out, p[i]);
#endif
        } else if (!strcmp(argv[1], "helpers")) {
            REAL x = (REAL)get(in), s, c, a = x < 0 ? -x : x;
            HELPER(sincos_)(x, &s, &c);
            put(out, HELPER(log1p_)(a));
            put(out, HELPER(atanh_)(x / (1 + a)));
            put(out, s);
            put(out, c);
            put(out, HELPER(atan_)(x));
        } else {
            return 2;
        }
    }
    fclose(out);
    return 0;
}
"""


def compiler() -> str | None:
    """The system C compiler (cc, gcc or clang), None when there is none."""
    for name in ("cc", "gcc", "clang"):
        path = shutil.which(name)
        if path:
            return path
    return None


def compile_harness(
    header: Path,
    folder: Path,
    *,
    prefix: str = "pinstt",
    fleet: bool = False,
    controller: bool = True,
    opt: str = "-O0",
) -> Path:
    """An executable of HARNESS around ``header``, compiled with CFLAGS (warnings are
    errors: the header must compile cleanly under them)."""
    cc = compiler()
    assert cc is not None
    src = folder / f"harness_{header.stem}.c"
    up = prefix.upper()
    defs = [
        f'#define HEADER "{header.resolve()}"',
        f"#define PREFIX(name) {prefix}_##name",
        f"#define HELPER(name) {prefix}_##name",
        f"#define REAL {prefix}_real",
        f"#define DIM {up}_DIM",
    ]
    if controller:
        defs += [
            "#define CONTROLLER 1",
            f"#define STATE_DIM {up}_STATE_DIM",
            f"#define INPUT_DIM {up}_INPUT_DIM",
            f"#define FUNNEL_LEN {up}_FUNNEL_LEN",
            f"#define FUNNEL_SIZE {up}_FUNNEL_SIZE",
        ]
    if fleet:
        defs.append("#define FLEET 1")
    src.write_text("\n".join(defs) + "\n" + HARNESS)
    exe = folder / f"harness_{header.stem}"
    done = subprocess.run(
        [cc, *CFLAGS, opt, str(src), "-o", str(exe), "-lm"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    return exe


def run_harness(exe: Path, mode: str, rows: np.ndarray, width: int, agent: int = 0) -> np.ndarray:
    """Run ``exe`` in ``mode`` on ``rows`` (K, m) of inputs: (K, width) outputs."""
    rows = np.atleast_2d(np.asarray(rows, dtype=np.float64))
    folder = exe.parent
    src, dst = folder / f"{mode}.in", folder / f"{mode}.out"
    np.concatenate([[float(rows.shape[0])], rows.reshape(-1)]).astype("<f8").tofile(src)
    done = subprocess.run(
        [str(exe), mode, str(agent), str(src), str(dst)], capture_output=True, timeout=120
    )
    assert done.returncode == 0, done
    return np.fromfile(dst, dtype="<f8").reshape(rows.shape[0], width)


def relative_error(got: np.ndarray, want: np.ndarray) -> float:
    """max |got - want| / max |want| over all entries (the normwise relative error of the
    whole sample; 0 for two zero arrays)."""
    got, want = np.asarray(got, float), np.asarray(want, float)
    scale = float(np.max(np.abs(want))) if want.size else 0.0
    diff = float(np.max(np.abs(got - want))) if want.size else 0.0
    return diff / scale if scale > 0 else diff


def controller_cases(
    setup,
    tube,
    rng: np.random.Generator,
    times: int = 100,
    per: int = 100,
    e1_max: float | None = None,
    ek_max: float | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """times x per (t, x, p) inside the tube and the funnels: t (K,), x (K, state_dim) with
    e_1 < E1_MAX and |e_k| < EK_MAX, internal states (headings) in [-pi, pi], p (K, (N - 1) n)
    from random x(0) in Gamma(0) (pinstt's funnel_p)."""
    from pinstt_cli.export.control import reference_funnel_p
    from pinstt_cli.sim.controller import FunnelController

    plant, n, order = setup.plant, setup.n, setup.order
    e1_max = E1_MAX if e1_max is None else e1_max
    ek_max = EK_MAX if ek_max is None else ek_max
    ctrl = FunnelController(setup.config, n)
    ts, xs, ps = [], [], []
    grid = np.sort(rng.uniform(0.0, tube.horizon, times))
    grid[0] = 0.0
    for t in grid:
        c, r = tube.evaluate(np.array([t]))
        x = np.zeros((per, plant.state_dim))
        x[:, n * order :] = rng.uniform(-np.pi, np.pi, (per, plant.state_dim - n * order))
        x0 = np.zeros_like(x)
        c0, r0 = tube.evaluate(np.array([0.0]))
        for dst, cc, rr in ((x, c[0], r[0]), (x0, c0[0], r0[0])):
            d = rng.normal(size=(per, n))
            d /= np.linalg.norm(d, axis=1, keepdims=True)
            dst[:, :n] = cc + (rr * rng.uniform(0.0, e1_max, (per, 1))) * d
        x0[:, n:] = rng.normal(scale=0.3, size=(per, plant.state_dim - n))
        p = reference_funnel_p(setup, tube, x0)
        stages = [x[:, :n]]
        for k in range(2, order + 1):
            ps_k = [p[:, j * n : (j + 1) * n] for j in range(order - 1)]
            rk = ctrl.control(
                float(t),
                stages + [x[:, (i - 1) * n : i * n] for i in range(2, k)],
                c[0],
                float(r[0]),
                ps_k,
                upto=k,
            ).command
            j = k - 2
            gamma = (ps_k[j] - setup.config.q[j]) * np.exp(
                -setup.config.mu[j] * t
            ) + setup.config.q[j]
            x[:, (k - 1) * n : k * n] = rk + gamma * rng.uniform(-ek_max, ek_max, (per, n))
            stages.append(x[:, (k - 1) * n : k * n])
        ts.append(np.full(per, t))
        xs.append(x)
        ps.append(p)
    return np.concatenate(ts), np.concatenate(xs), np.concatenate(ps)


# The states the controller is compared at: inside the tube and the funnels, away from their
# walls. There the funnel law amplifies the last bits of its inputs (c(t): dot products summed
# in another order than numpy's BLAS; artanh: the header's and glibc's differ by an ulp) by
# about 1/(1 - e^2)^2 per stage: at e_1 = 0.95 and |e_2| = 0.9 one ulp of c moves a double
# integrator's u by ~1e-12, and a chain of 3 stages at |e_k| = 0.8 by ~5e-12
# (docs/export.md, "How close").
E1_MAX = 0.9
EK_MAX = 0.8
DEEP_MAX = 0.5  # e_1 and |e_k| of chains of N >= 3 stages (3.7e-13; 1.7e-12 at e_1 = 0.9)
