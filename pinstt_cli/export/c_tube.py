"""The tube in C: one agent's weights, biases, ansatz constants and base curve as constant
tables, and the evaluator every agent shares (``pinstt_eval_``).

The evaluator repeats :func:`pinstt_cli.tube.forward` operation by operation, in the same
order: s = t / t_c; the network's layers z = (sum_i w_ji h_i) + b_j with forward-mode
derivatives dz = sum_i w_ji dh_i (the first layer's dh = 1); the activation and its
derivative as :func:`pinstt_cli.tube._act` writes them (tanh, as ``pinstt_tanh_``: 1 - h h;
softplus: max(z, 0) + ln(1 + exp(-|z|)) and 0.5 (1 + tanh(z / 2)), numpy's logaddexp; sin:
sin, cos);
then the ansatz: the straight line ((1 - s) c_S + s c_T) + g N_c, g = s (1 - s), or the base
curve's cubic Hermite piece (the piece of s found as numpy's searchsorted(side="right") - 1,
clipped) + g N_c, or the penalty form c = N_c; derivatives divided by t_c last. Only the
order of the dot products' sums may differ from numpy's BLAS (a few ulps).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .c_helpers import literal

ACTIVATION_CODES = {"tanh": 0, "softplus": 1, "sin": 2}
BOUNDARY_STRAIGHT, BOUNDARY_BASE, BOUNDARY_PENALTY = 0, 1, 2
PER_LINE = 4  # numbers per line in the tables


def _array(name: str, values: Any, precision: str, note: str = "") -> str:
    """``static const pinstt_real NAME[len] = {...};`` holding ``values`` rounded once to
    ``precision`` (exact in double)."""
    flat = np.asarray(values, dtype=np.float64).reshape(-1)
    if precision == "float":
        flat = flat.astype(np.float32).astype(np.float64)
    lits = [literal(float(v), precision) for v in flat]
    rows = [", ".join(lits[i : i + PER_LINE]) for i in range(0, len(lits), PER_LINE)]
    body = ",\n    ".join(rows)
    head = f"/* {note} */\n" if note else ""
    return f"{head}static const pinstt_real {name}[{max(len(lits), 1)}] = {{\n    {body}\n}};\n"


def tube_tables(tube: Any, index: int, precision: str) -> tuple[str, str]:
    """(C tables of agent ``index``'s tube, its ``pinstt_tube_data`` initializer)."""
    pre = f"pinstt_a{index}_"
    weights, biases = list(tube.weights), list(tube.biases)
    bc = tube.boundary
    sizes = [1, *(int(np.shape(w)[0]) for w in weights)]
    parts = [f"static const int {pre}sizes[{len(sizes)}] = {{{', '.join(map(str, sizes))}}};\n"]
    for i, (w, b) in enumerate(zip(weights, biases, strict=True)):
        w = np.asarray(w, dtype=np.float64)
        parts.append(
            _array(
                f"{pre}w{i}",
                w.T,
                precision,
                f"layer {i}: W transposed "
                f"({w.shape[1]} x {w.shape[0]}): W_ji at [i * {w.shape[0]} + j]",
            )
        )
        parts.append(_array(f"{pre}b{i}", b, precision))
    names = ", ".join(f"{pre}w{i}" for i in range(len(weights)))
    parts.append(f"static const pinstt_real *const {pre}w[{len(weights)}] = {{{names}}};\n")
    names = ", ".join(f"{pre}b{i}" for i in range(len(weights)))
    parts.append(f"static const pinstt_real *const {pre}b[{len(weights)}] = {{{names}}};\n")
    cs, ct, rs, rt = bc.c_start, bc.c_target, bc.r_start, bc.r_target
    if precision == "float":  # S and T as balls inside them (float32.inner_ball)
        from .float32 import boundary_f32

        cs, ct, rs, rt = boundary_f32(bc)
    parts.append(_array(f"{pre}cs", cs, precision, "start center c_S"))
    parts.append(_array(f"{pre}ct", ct, precision, "target center c_T"))
    if not bc.exact:
        mode, pieces, base = BOUNDARY_PENALTY, 0, ("0", "0", "0")
    elif bc.base is None:
        mode, pieces, base = BOUNDARY_STRAIGHT, 0, ("0", "0", "0")
    else:
        mode, pieces = BOUNDARY_BASE, bc.base.pieces
        parts.append(
            _array(
                f"{pre}knots",
                bc.base.knots,
                precision,
                f"base curve: {pieces} cubic Hermite pieces in s",
            )
        )
        values = bc.base.values
        if precision == "float":
            from .float32 import base_values_f32

            values = base_values_f32(bc)
        parts.append(
            _array(
                f"{pre}values", values, precision, "base curve values (center, radius) at the knots"
            )
        )
        parts.append(
            _array(f"{pre}slopes", bc.base.slopes, precision, "base curve slopes d/ds at the knots")
        )
        base = (f"{pre}knots", f"{pre}values", f"{pre}slopes")

    def lit(v: float) -> str:
        return literal(float(np.float32(v)) if precision == "float" else float(v), precision)

    init = (
        f"{{{len(weights)}, {pre}sizes, {pre}w, {pre}b, {ACTIVATION_CODES[tube.activation]}, "
        f"{mode}, {lit(bc.horizon)}, {pre}cs, {pre}ct, {lit(rs)}, {lit(rt)}, "
        f"{pieces}, {base[0]}, {base[1]}, {base[2]}}}"
    )
    return "".join(parts), init


EVALUATOR = r"""
/* ---- the tube: pinstt's forward() in C ---- */
typedef struct {
    int layers;                      /* linear layers L */
    const int *sizes;                /* L + 1 widths: 1, hidden..., n + 1 */
    const pinstt_real *const *w;     /* per layer, W transposed: (in x out) row-major */
    const pinstt_real *const *b;
    int activation;                  /* 0 tanh, 1 softplus, 2 sin */
    int boundary;                    /* 0 straight line, 1 base curve, 2 penalty (c = N_c) */
    pinstt_real horizon;             /* t_c [s] */
    const pinstt_real *c_start, *c_target;
    pinstt_real r_start, r_target;
    int pieces;                      /* base curve pieces m (0: none) */
    const pinstt_real *knots;        /* m + 1 */
    const pinstt_real *values;       /* (m + 1) x (n + 1) */
    const pinstt_real *slopes;       /* (m + 1) x (n + 1) */
} pinstt_tube_data;

static inline void pinstt_act_(int kind, pinstt_real z, pinstt_real *h, pinstt_real *dh)
{
    if (kind == 0) {
        *h = pinstt_tanh_(z);
        *dh = PINSTT_ONE - *h * *h;
    } else if (kind == 1) {
        pinstt_real a = z < 0 ? -z : z;
        *h = (z > 0 ? z : PINSTT_ZERO) + pinstt_log1p_(PINSTT_EXP(-a));
        *dh = PINSTT_HALF * (PINSTT_ONE + pinstt_tanh_(PINSTT_HALF * z));
    } else {
        pinstt_sincos_(z, h, dh);
    }
}

/* N(s) (n + 1 outputs) and, when dout is not null, dN/ds */
static inline void pinstt_network_(const pinstt_tube_data *d, pinstt_real s,
                                   pinstt_real *out, pinstt_real *dout)
{
    pinstt_real h[PINSTT_MAX_WIDTH], dh[PINSTT_MAX_WIDTH];
    pinstt_real z[PINSTT_MAX_WIDTH], dz[PINSTT_MAX_WIDTH];
    int l, i, j, in = 1;
    h[0] = s;
    dh[0] = PINSTT_ONE;
    for (l = 0; l < d->layers; ++l) {
        /* w is W transposed, (in x out): one column of W per input, so every output keeps
           its own running sum (in the input order, as before) and the sums run side by side */
        const pinstt_real *w = d->w[l], *b = d->b[l];
        int width = d->sizes[l + 1];
        for (j = 0; j < width; ++j) z[j] = w[j] * h[0];
        if (dout) {
            for (j = 0; j < width; ++j) dz[j] = w[j] * dh[0];
            for (i = 1; i < in; ++i) {
                const pinstt_real *col = w + i * width, hi = h[i], dhi = dh[i];
                for (j = 0; j < width; ++j) {
                    z[j] += col[j] * hi;
                    dz[j] += col[j] * dhi;
                }
            }
        } else {
            for (i = 1; i < in; ++i) {
                const pinstt_real *col = w + i * width, hi = h[i];
                for (j = 0; j < width; ++j) z[j] += col[j] * hi;
            }
        }
        for (j = 0; j < width; ++j) z[j] += b[j];
        if (l == d->layers - 1) {
            for (j = 0; j < width; ++j) {
                out[j] = z[j];
                if (dout) dout[j] = dz[j];
            }
            return;
        }
        for (j = 0; j < width; ++j) {
            pinstt_real da;
            pinstt_act_(d->activation, z[j], &h[j], &da);
            if (dout) dh[j] = da * dz[j];
        }
        in = width;
    }
}

/* the base curve B(s) and dB/ds (n + 1 each) */
static inline void pinstt_base_(const pinstt_tube_data *d, pinstt_real s,
                                pinstt_real *val, pinstt_real *der)
{
    const int m = d->pieces, n1 = PINSTT_DIM + 1;
    int lo = 0, hi = m + 1, k, i;
    pinstt_real s0, dk, tau, t2, t3, a0, a1, a2, a3, b0, b1, b2, b3;
    const pinstt_real *y0, *y1, *m0, *m1;
    while (lo < hi) {          /* lo = number of knots <= s (searchsorted, side right) */
        int mid = (lo + hi) / 2;
        if (d->knots[mid] <= s) lo = mid + 1; else hi = mid;
    }
    k = lo - 1;
    if (k < 0) k = 0;
    if (k > m - 1) k = m - 1;
    s0 = d->knots[k];
    dk = d->knots[k + 1] - d->knots[k];
    tau = (s - s0) / dk;
    t2 = tau * tau;
    t3 = tau * tau * tau;
    a0 = PINSTT_C(2.0) * t3 - PINSTT_C(3.0) * t2 + PINSTT_ONE;
    a1 = t3 - PINSTT_C(2.0) * t2 + tau;
    a2 = PINSTT_C(3.0) * t2 - PINSTT_C(2.0) * t3;
    a3 = t3 - t2;
    b0 = PINSTT_C(6.0) * t2 - PINSTT_C(6.0) * tau;
    b1 = PINSTT_C(3.0) * t2 - PINSTT_C(4.0) * tau + PINSTT_ONE;
    b2 = PINSTT_C(6.0) * tau - PINSTT_C(6.0) * t2;
    b3 = PINSTT_C(3.0) * t2 - PINSTT_C(2.0) * tau;
    y0 = d->values + k * n1;
    y1 = y0 + n1;
    m0 = d->slopes + k * n1;
    m1 = m0 + n1;
    for (i = 0; i < n1; ++i) {
        pinstt_real p0 = dk * m0[i], p1 = dk * m1[i];
        val[i] = a0 * y0[i] + a1 * p0 + a2 * y1[i] + a3 * p1;
        if (der) der[i] = (b0 * y0[i] + b1 * p0 + b2 * y1[i] + b3 * p1) / dk;
    }
}

/* c(t), r(t) and, when dc is not null, dc/dt, dr/dt: pinstt's forward() */
static inline int pinstt_eval_(const pinstt_tube_data *d, pinstt_real t, pinstt_real *c,
                               pinstt_real *r, pinstt_real *dc, pinstt_real *dr)
{
    pinstt_real out[PINSTT_DIM + 1], dout[PINSTT_DIM + 1];
    pinstt_real bv[PINSTT_DIM + 1], bd[PINSTT_DIM + 1];
    pinstt_real s = t / d->horizon, g, dg;
    const int n = PINSTT_DIM, want = dc != 0;
    int i;
    pinstt_network_(d, s, out, want ? dout : 0);
    if (d->boundary == 2) {
        for (i = 0; i < n; ++i) {
            c[i] = out[i];
            if (want) dc[i] = dout[i] / d->horizon;
        }
        *r = out[n];
        if (want) *dr = dout[n] / d->horizon;
    } else {
        g = s * (PINSTT_ONE - s);
        dg = PINSTT_ONE - PINSTT_C(2.0) * s;
        if (d->boundary == 1) {
            pinstt_base_(d, s, bv, want ? bd : 0);
            for (i = 0; i < n; ++i) {
                c[i] = bv[i] + g * out[i];
                if (want) dc[i] = (bd[i] + dg * out[i] + g * dout[i]) / d->horizon;
            }
            *r = bv[n] + g * out[n];
            if (want) *dr = (bd[n] + dg * out[n] + g * dout[n]) / d->horizon;
        } else {
            for (i = 0; i < n; ++i) {
                c[i] = (PINSTT_ONE - s) * d->c_start[i] + s * d->c_target[i] + g * out[i];
                if (want) dc[i] = ((d->c_target[i] - d->c_start[i]) + dg * out[i]
                                   + g * dout[i]) / d->horizon;
            }
            *r = (PINSTT_ONE - s) * d->r_start + s * d->r_target + g * out[n];
            if (want) *dr = ((d->r_target - d->r_start) + dg * out[n] + g * dout[n]) / d->horizon;
        }
    }
    return (t >= PINSTT_ZERO && t <= d->horizon) ? PINSTT_OK : PINSTT_OUTSIDE_HORIZON;
}
"""
