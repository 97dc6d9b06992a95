"""A proved bound on the rounding error of the float32 header's tube, for ``--float32``.

The float32 header evaluates c(t) and r(t) in float (``pinstt_real`` = float, weights and
constants rounded once to float32). Its result is not the certified tube, so it is written
only when the difference is proved smaller than what the certificate leaves free: for every
float32 time t in [0, t_c],

    eps(t) = ||c_f32(t) - c(t)||_2 + |r_f32(t) - r(t)| <= eps,

and eps < the weakest proved margin (per agent; a pair of agents i, j needs eps_i + eps_j
below the pair's margin). Then B(c_f32, r_f32) lies in B(c, r + eps) and contains
B(c, r - eps), so every constraint proved with margin m >= eps still holds for the float32
tube. (The exact ansatz makes the start and target margins 0: Gamma(0) = S and
Gamma(t_c) = T exactly, which no rounded evaluation keeps, so a tube with the exact boundary
is always refused; see docs/export.md.)

How eps is proved: the header computes s_f = fl(t / fl(t_c)) and then the tube at s_f, so

    c_f32(t) - c(s) = [c_f32 at s_f  -  c(s_f)]  +  [c(s_f) - c(s)],

the rounding error of the evaluation at a given float input, plus the input's own rounding
times the slope, |c(s_f) - c(s)| <= sup |dc/ds| |s_f - s| (the mean value theorem; c is C^1
in s, base curves included, and the header's piece search picks exactly the piece of s_f).
Both are enclosed with interval arithmetic over pieces of [0, 1] aligned with the base
curve's knots. For the first, every quantity of the C code carries an enclosure X of its
exact value and an enclosure E of the error of its float32 evaluation (computed = exact + e,
e in E): each float operation fl(a o b) = (a o b)(1 + delta), |delta| <= u = 2^-24, plus an
absolute 2^-125 (underflow, also flushed to zero); a dot product of k terms with its bias is
within gamma_{k+1} (sum |w_i||h_i| + |b|) of its rounded-operand value, in any summation
order or with FMA; the rounded weights' errors are exact (w_f32 - w is a float64). expf is
assumed within 256 float ulps (2^-15 relative) plus 2^-19 absolute, the float64 proof's
assumption for libm scaled to float (:mod:`pinstt_cli.proof.intervals`), and so are the
header's own ln(1 + x) and sin/cos (tested to a few ulps). The header's tanh is
(1 - e) / (1 + e), e = expf(-2|z|): |dh/de| = 2 / (1 + e)^2 and e <= 1 give an error of at most
R / 2 + 2 A (e's error R e + A) plus 3.1 u for its three roundings, in absolute terms. Through
an activation e_h = act'(xi) e_z,
act' enclosed over the hull of the exact and computed ranges (mean value theorem), plus the
function's own error. The slope comes from the network's interval enclosure with its
forward-mode derivative (:func:`~pinstt_cli.proof.intervals.network_bounds`) and the base
curve's derivative. All bound arithmetic is outward rounded.

Only c and r are covered: the float32 derivatives (a unicycle's feedforward) and the float32
controller are not part of the bound.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np

from ..proof.intervals import (
    Iv,
    abs_hi,
    activation_bounds,
    add_hi,
    div_hi,
    div_lo,
    iv_add,
    iv_mul,
    iv_sub,
    linear,
    mul_hi,
    mul_lo,
    network_bounds,
    norm_hi,
    sanitize,
    up,
)

U32 = 2.0**-24  # unit roundoff of float32
ETA = 2.0**-125  # absolute slack of one operation (underflow, flush to zero)
ELEM32_REL = 2.0**-15  # expf, the header's log1p and sin/cos: 256 float ulps
ELEM32_ABS = 2.0**-19
TRIG32_MAX = 6000.0  # the float header reduces sin/cos arguments exactly below ~6434
PIECES = 256  # pieces of [0, 1] (each base-curve piece: at least one)


def f32(x: Any) -> np.ndarray:
    return np.asarray(x, dtype=np.float64).astype(np.float32).astype(np.float64)


def inner_ball(center: Any, radius: float) -> tuple[np.ndarray, float]:
    """A float32 ball inside B(center, radius): the centre rounded to nearest, the radius the
    largest float32 r' with ||c' - c|| + r' <= r (exact rational arithmetic). The float32
    header's start and target are these, so Gamma_f32(0) and Gamma_f32(t_c) lie in S and T."""
    c = np.asarray(center, dtype=np.float64)
    c32 = f32(c)
    d2 = sum((Fraction(float(a)) - Fraction(float(b))) ** 2 for a, b in zip(c32, c, strict=True))
    r = Fraction(float(radius))
    r32 = np.float32(radius)
    while r32 > 0 and (Fraction(float(r32)) > r or (r - Fraction(float(r32))) ** 2 < d2):
        r32 = np.nextafter(r32, np.float32(0.0))
    return c32, float(r32)


def boundary_f32(bc: Any) -> tuple[np.ndarray, np.ndarray, float, float]:
    """(c_S, c_T, r_S, r_T) as the float32 header holds them (:func:`inner_ball`)."""
    cs, rs = inner_ball(bc.c_start, bc.r_start)
    ct, rt = inner_ball(bc.c_target, bc.r_target)
    return cs, ct, rs, rt


def base_values_f32(bc: Any) -> np.ndarray:
    """The base curve's values as the float32 header holds them: the first and last rows
    (the start and target balls) from :func:`boundary_f32`, the others rounded to nearest."""
    v = f32(bc.base.values)
    cs, ct, rs, rt = boundary_f32(bc)
    v[0] = np.concatenate([cs, [rs]])
    v[-1] = np.concatenate([ct, [rt]])
    return v


def held(exact: Any, stored: Any) -> EV:
    """A constant the header stores as ``stored`` (float32) for the exact value ``exact``:
    the error stored - exact (exact by Sterbenz's lemma; widened by an ulp all the same)."""
    exact = np.asarray(exact, dtype=np.float64)
    e = np.asarray(stored, dtype=np.float64) - exact
    slack = np.abs(e) * 2.0**-52 + 1e-300
    return EV((exact, exact), (e - slack, e + slack))


@dataclass(frozen=True)
class EV:
    """An exact value's enclosure ``x`` and its float32 evaluation's error enclosure ``e``."""

    x: Iv
    e: Iv

    @property
    def computed(self) -> Iv:
        return iv_add(self.x, self.e)

    def hull(self) -> Iv:
        c = self.computed
        return np.minimum(self.x[0], c[0]), np.maximum(self.x[1], c[1])


def _pm(a: Iv, m: np.ndarray) -> Iv:
    """a + [-m, m] outward."""
    return sanitize(-add_hi(-a[0], m), add_hi(a[1], m))


def _rounded(x: Iv, raw: Iv) -> EV:
    """The result of one float operation whose exact result is in ``x`` and whose operands'
    error contributes ``raw``: the rounding of the computed value is added."""
    mag = abs_hi(iv_add(x, raw))
    return EV(x, _pm(raw, up(mag * U32 + ETA)))


def const(v: Any) -> EV:
    """A constant of the C code: the exact value v, rounded to nearest float32."""
    return held(v, f32(v))


def add(a: EV, b: EV) -> EV:
    return _rounded(iv_add(a.x, b.x), iv_add(a.e, b.e))


def sub(a: EV, b: EV) -> EV:
    return _rounded(iv_sub(a.x, b.x), iv_sub(a.e, b.e))


def mul(a: EV, b: EV) -> EV:
    raw = iv_add(iv_add(iv_mul(a.x, b.e), iv_mul(b.x, a.e)), iv_mul(a.e, b.e))
    return _rounded(iv_mul(a.x, b.x), raw)


def div_exact(a: EV, d: np.ndarray) -> EV:
    """a / d for d > 0 exact in float32 (a knot difference)."""
    x = (div_lo(a.x[0], d), div_hi(a.x[1], d))
    return _rounded(x, (div_lo(a.e[0], d), div_hi(a.e[1], d)))


def _gamma(m: int) -> float:
    return float(up(m * U32 / (1.0 - m * U32)))


def dense(h: EV, w: np.ndarray, b: np.ndarray) -> EV:
    """z = W h + b as the C loop computes it: (P, k) -> (P, m)."""
    k = w.shape[1]
    w32, b32 = f32(w), f32(b)
    z = linear(h.x, w, b)
    e = iv_add(linear(h.x, w32 - w, None), linear(h.e, w32, None))
    e = iv_add(e, (b32 - b, b32 - b))
    mag = (abs_hi(h.computed) @ np.abs(w32).T + np.abs(b32)) * (1.0 + 2.0**-40)
    e = _pm(e, up(_gamma(k + 1) * up(mag) + (k + 1) * ETA))
    return EV(z, e)


def activate(name: str, z: EV) -> EV:
    """h = act(z) in float32: the mean value theorem over the hull, plus the function's own
    error (softplus: expf, the header's log1p and one addition)."""
    hull = z.hull()
    with np.errstate(over="ignore", invalid="ignore"):
        exact, _ = activation_bounds(name, z.x, derivative=False)
        around, slope = activation_bounds(name, hull, derivative=True)
    assert slope is not None
    own = up(ELEM32_REL * abs_hi(around) + ELEM32_ABS)
    if name == "tanh":  # the header's (1 - e) / (1 + e), e = expf(-2|z|)
        own = np.full_like(own, float(up(ELEM32_REL / 2 + 2 * ELEM32_ABS + 3.1 * U32)))
    elif name == "softplus":  # max(z, 0) + log1p(expf(-|z|)): expf, log1p, one addition
        own = up(3.0 * own + U32 * abs_hi(around))
    e = _pm(iv_mul(slope, z.e), own)
    if name == "sin":
        far = np.maximum(np.abs(hull[0]), np.abs(hull[1])) > TRIG32_MAX
        e = (np.where(far, -np.inf, e[0]), np.where(far, np.inf, e[1]))
    return EV(exact, sanitize(*e))


def network(tube: Any, s: EV) -> EV:
    """N(s) of the float32 header: (P, n + 1)."""
    h = EV((s.x[0][:, None], s.x[1][:, None]), (s.e[0][:, None], s.e[1][:, None]))
    weights, biases = list(tube.weights), list(tube.biases)
    for i, (w, b) in enumerate(zip(weights, biases, strict=True)):
        z = dense(h, np.asarray(w, float), np.asarray(b, float))
        if i == len(weights) - 1:
            return z
        h = activate(tube.activation, z)
    raise ValueError("a network needs at least one layer")


def input_error(lo: np.ndarray, hi: np.ndarray, horizon: float) -> Iv:
    """Enclosure of s_f - s for float32 times t = s t_c, s in [lo, hi]: the header's
    s_f = fl(t / fl(t_c)) against the exact t / t_c."""
    h32 = float(np.float32(horizon))
    t = (mul_lo(lo, horizon), mul_hi(hi, horizon))
    q = (Fraction(horizon) - Fraction(h32)) / (Fraction(horizon) * Fraction(h32))  # 1/h32 - 1/h
    qf = float(q)
    slack = abs(qf) * 2.0**-50 + 1e-300
    raw = iv_mul(t, (np.full_like(lo, qf - slack), np.full_like(lo, qf + slack)))
    mag = up(np.maximum(np.abs(t[0]), np.abs(t[1])) / h32 * (1.0 + 2.0**-50))
    return _pm(raw, up(mag * U32 + ETA))


def _col(ev: EV) -> EV:
    return EV((ev.x[0][:, None], ev.x[1][:, None]), (ev.e[0][:, None], ev.e[1][:, None]))


def _hermite(bc: Any, s: EV, k: np.ndarray) -> EV:
    """The base curve's piece k (P,) at s as the header computes it: (P, n + 1)."""
    base = bc.base
    s0 = base.knots[k]
    dk = base.knots[k + 1] - s0  # exact in float64 and float32 (multiples of 2^-24 in [0, 1])
    tau = _col(div_exact(sub(s, const(s0)), dk))
    t2 = mul(tau, tau)
    t3 = mul(mul(tau, tau), tau)
    two, three = const(2.0), const(3.0)
    a0 = add(sub(mul(two, t3), mul(three, t2)), const(1.0))
    a1 = add(sub(t3, mul(two, t2)), tau)
    a2 = sub(mul(three, t2), mul(two, t3))
    a3 = sub(t3, t2)
    d = const(dk[:, None])
    p0, p1 = mul(d, const(base.slopes[k])), mul(d, const(base.slopes[k + 1]))
    v32 = base_values_f32(bc)
    y0, y1 = held(base.values[k], v32[k]), held(base.values[k + 1], v32[k + 1])
    return add(add(add(mul(a0, y0), mul(a1, p0)), mul(a2, y1)), mul(a3, p1))


def _cat(a: EV, b: EV) -> EV:
    j = lambda u, v: np.concatenate([u, v], axis=1)  # noqa: E731
    return EV((j(a.x[0], b.x[0]), j(a.x[1], b.x[1])), (j(a.e[0], b.e[0]), j(a.e[1], b.e[1])))


def rounding_error(tube: Any, lo: np.ndarray, hi: np.ndarray, k: np.ndarray | None) -> Iv:
    """Enclosure of (header's value at s_f) - (exact tube at s_f) for float inputs s_f in
    [lo, hi] (P,) (base curve: inside piece k): (P, n + 1), centre then radius."""
    bc = tube.boundary
    zero = np.zeros_like(lo)
    s = EV((lo, hi), (zero, zero))  # a given float input: no error of its own
    out = network(tube, s)
    if not bc.exact:
        return out.e
    sc = _col(s)
    one = const(1.0)
    g = mul(sc, sub(one, sc))
    if bc.base is not None:
        base = _hermite(bc, s, k)
    else:
        cs, ct, rs, rt = boundary_f32(bc)
        line_c = add(
            mul(sub(one, sc), held(bc.c_start[None], cs[None])),
            mul(sc, held(bc.c_target[None], ct[None])),
        )
        line_r = add(
            mul(sub(one, sc), held([[bc.r_start]], [[rs]])), mul(sc, held([[bc.r_target]], [[rt]]))
        )
        base = _cat(line_c, line_r)
    return add(base, mul(g, out)).e


def _quad_range(a2: float, a1: float, a0: float, tau: Iv) -> Iv:
    """The exact range of a2 t^2 + a1 t + a0 over t in tau (endpoints and the vertex), widened
    for rounding (small integer coefficients, |t| <= 2)."""
    f = lambda t: (a2 * t + a1) * t + a0  # noqa: E731
    lo_t, hi_t = tau
    vals = [f(lo_t), f(hi_t)]
    if a2 != 0.0:
        v = -a1 / (2.0 * a2)
        inside = (lo_t <= v) & (v <= hi_t)
        fv = f(np.full_like(lo_t, v))
        vals.append(np.where(inside, fv, vals[0]))
    lo, hi = np.minimum.reduce(vals), np.maximum.reduce(vals)
    slack = 2.0**-40 * (np.abs(lo) + np.abs(hi) + 8.0)
    return lo - slack, hi + slack


def _hermite_slope(base: Any, lo: np.ndarray, hi: np.ndarray, k: np.ndarray) -> Iv:
    """Enclosure of dB/ds over s in [lo, hi] on piece k (exact arithmetic): (P, n + 1),
    written as (6 t (1 - t) (y1 - y0) + (3t^2 - 4t + 1) D m0 + (3t^2 - 2t) D m1) / D, which
    keeps the cancellation of y0 and y1 out of the intervals."""
    s0 = base.knots[k]
    dk = base.knots[k + 1] - s0
    tau = (div_lo(lo - s0, dk)[:, None], div_hi(hi - s0, dk)[:, None])
    dy = base.values[k + 1] - base.values[k]
    dy = (dy - np.abs(dy) * 2.0**-52 - 1e-300, dy + np.abs(dy) * 2.0**-52 + 1e-300)
    m0, m1 = base.slopes[k], base.slopes[k + 1]
    c = lambda v: (np.asarray(v, float), np.asarray(v, float))  # noqa: E731
    total = iv_add(
        iv_div_pos_rows(iv_mul(_quad_range(-6.0, 6.0, 0.0, tau), dy), dk),
        iv_add(
            iv_mul(_quad_range(3.0, -4.0, 1.0, tau), c(m0)),
            iv_mul(_quad_range(3.0, -2.0, 0.0, tau), c(m1)),
        ),
    )
    return sanitize(*total)


def iv_div_pos_rows(a: Iv, d: np.ndarray) -> Iv:
    """a / d for d > 0 per row (P,)."""
    dd = d[:, None]
    return div_lo(a[0], dd), div_hi(a[1], dd)


def slope(tube: Any, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Upper bounds of |dc_i/ds| and |dr/ds| over s in [lo, hi] (P,): (P, n + 1)."""
    bc = tube.boundary
    with np.errstate(over="ignore", invalid="ignore"):
        out, dout = network_bounds(tube.weights, tube.biases, tube.activation, (lo, hi))
        assert dout is not None
        if not bc.exact:
            return abs_hi(dout)
        s = (lo[:, None], hi[:, None])
        g = iv_mul(s, iv_sub((np.ones_like(s[0]), np.ones_like(s[0])), s))
        dg = iv_sub((np.ones_like(s[0]), np.ones_like(s[0])), iv_add(s, s))
        if bc.base is None:
            d = np.concatenate([bc.c_target - bc.c_start, [bc.r_target - bc.r_start]])
            dbase: Iv = (d[None] - np.abs(d[None]) * 2.0**-50, d[None] + np.abs(d[None]) * 2.0**-50)
        else:
            b = bc.base
            k_lo, k_hi = b.piece_of(lo), b.piece_of(hi)
            dbase = None
            for k in range(int(k_lo.min()), int(k_hi.max()) + 1):  # every piece [lo, hi] meets
                a = np.clip(lo, b.knots[k], b.knots[k + 1])
                z = np.clip(hi, b.knots[k], b.knots[k + 1])
                meets = (k_lo <= k) & (k <= k_hi)
                part = _hermite_slope(b, a, z, np.full(lo.size, k))
                part = (
                    np.where(meets[:, None], part[0], np.inf),
                    np.where(meets[:, None], part[1], -np.inf),
                )
                dbase = (
                    part
                    if dbase is None
                    else (np.minimum(dbase[0], part[0]), np.maximum(dbase[1], part[1]))
                )
        total = iv_add(iv_add(dbase, iv_mul(dg, out)), iv_mul(g, dout))
        return abs_hi(sanitize(*total))


@dataclass(frozen=True)
class Float32Bound:
    """Proved sup over float32 t in [0, t_c]: ||c_f32 - c||_2, |r_f32 - r|, and their sum."""

    center: float
    radius: float
    total: float
    reason: str | None = None  # why there is no finite bound (total is then inf)


def _partition(tube: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Pieces [lo, hi] of [0, 1] (a base curve's: inside one piece each, k)."""
    bc = tube.boundary
    if not bc.exact or bc.base is None:
        edges = np.linspace(0.0, 1.0, PIECES + 1)
        return edges[:-1], edges[1:], None
    b = bc.base
    lo, hi, ks = [], [], []
    for k in range(b.pieces):
        a, z = b.knots[k], b.knots[k + 1]
        parts = max(1, math.ceil((z - a) * PIECES))
        e = np.linspace(a, z, parts + 1)
        e[0], e[-1] = a, z
        lo.append(e[:-1])
        hi.append(e[1:])
        ks.append(np.full(parts, k))
    return np.concatenate(lo), np.concatenate(hi), np.concatenate(ks)


def float32_bound(tube: Any) -> Float32Bound:
    """The proved bound for one robot's tube (see the module doc)."""
    lo, hi, k = _partition(tube)
    h32 = float(np.float32(tube.horizon))
    # the last pieces also hold the float inputs just above 1 (t <= t_c, fl(t_c) < t_c)
    top = float(np.nextafter(np.float32(1.0), np.float32(2.0))) * (
        tube.horizon / h32 if h32 < tube.horizon else 1.0
    )
    hi = hi.copy()
    hi[-1] = max(hi[-1], up(top * (1 + 2.0**-40)))
    with np.errstate(over="ignore", invalid="ignore"):
        es = input_error(lo, hi, tube.horizon)
        ds = abs_hi(es)
        if np.any(ds >= np.minimum(hi - lo, 1.0) / 4):
            return Float32Bound(
                math.inf, math.inf, math.inf, "the pieces are too short for the float32 input error"
            )
        ra = abs_hi(rounding_error(tube, lo, hi, k))  # (P, n + 1)
        # an input in piece i rounds into piece i - 1, i or i + 1
        near = np.maximum(ra, np.maximum(np.roll(ra, 1, axis=0), np.roll(ra, -1, axis=0)))
        near[0] = np.maximum(ra[0], ra[1]) if len(ra) > 1 else ra[0]
        near[-1] = np.maximum(ra[-1], ra[-2]) if len(ra) > 1 else ra[-1]
        sl = slope(tube, np.maximum(lo - ds, 0.0), hi + ds)  # the hull of s and s_f
        total = up(near + up(sl * ds[:, None] * (1.0 + 2.0**-40)))
        n = total.shape[1] - 1
        ec = norm_hi((-total[:, :n], total[:, :n]))
        er = total[:, n]
        both = up(ec + er)
    if not np.all(np.isfinite(both)):
        return Float32Bound(
            math.inf,
            math.inf,
            math.inf,
            "an activation's argument leaves the range the bound covers",
        )
    return Float32Bound(float(np.max(ec)), float(np.max(er)), float(np.max(both)))


@dataclass(frozen=True)
class Float32Decision:
    """Whether the float32 header may be written, with both numbers."""

    accepted: bool
    bounds: tuple[Float32Bound, ...]  # per agent
    message: str


BOUNDARY_KINDS = ("start", "target")


def _boundary_holds(tube: Any) -> str | None:
    """Why the float32 header's Gamma(0) and Gamma(t_c) might leave S and T, or None.

    With the exact ansatz they are exactly the float32 balls of :func:`boundary_f32` (at s = 0
    and s = 1 the factor s (1 - s) and every other Hermite term are exactly 0 in float too),
    which lie in S and T; s = 1 needs t_c to be a float32 number."""
    bc = tube.boundary
    if not bc.exact:
        return "the penalty form's start and target are network outputs"
    if float(np.float32(bc.horizon)) != bc.horizon:
        return f"t_c = {bc.horizon!r} s is not a float32 number, so s = 1 is never evaluated"
    cs, ct, rs, rt = boundary_f32(bc)
    for c32, r32, c, r in ((cs, rs, bc.c_start, bc.r_start), (ct, rt, bc.c_target, bc.r_target)):
        d2 = sum(
            (Fraction(float(x)) - Fraction(float(y))) ** 2 for x, y in zip(c32, c, strict=True)
        )
        if not (
            Fraction(r32) <= Fraction(float(r)) and d2 <= (Fraction(float(r)) - Fraction(r32)) ** 2
        ):
            return "a float32 start or target ball does not fit in S or T"
    return None


def float32_decision(tubes: list[Any], prov: Any) -> Float32Decision:
    """Accept the float32 header when, for every agent, the proved rounding bound eps stays
    below every proved margin that rounding can eat (the start and target inclusions of the
    exact ansatz are kept exactly instead, :func:`_boundary_holds`), and every pair's
    eps_i + eps_j below the pair's margin."""
    bounds = tuple(float32_bound(t) for t in tubes)
    if prov.min_margin is None:
        return Float32Decision(
            False,
            bounds,
            "--float32 needs a certificate: its bound is "
            "compared with the proved margins, and there is none",
        )
    worst = None  # (slack, bound, margin, where, reason)
    for tube, b, a in zip(tubes, bounds, prov.agents, strict=True):
        who = f"agent {a.name}: " if a.name is not None else ""
        exact = _boundary_holds(tube) is None
        rows = [r for r in a.constraints if not (exact and r[1] in BOUNDARY_KINDS)]
        if not rows:
            rows = [(str(a.weakest), "", -math.inf if a.min_margin is None else a.min_margin)]
        name, _, margin = min(rows, key=lambda r: r[2])
        cand = (margin - b.total, b.total, margin, f"{who}constraint {name}", b.reason)
        worst = cand if worst is None or cand[0] < worst[0] else worst
    names = [a.name for a in prov.agents]
    for (i, j), margin in prov.pair_margins.items():
        bi, bj = bounds[names.index(i)].total, bounds[names.index(j)].total
        cand = (margin - (bi + bj), bi + bj, margin, f"pair {i} / {j}", None)
        worst = cand if cand[0] < worst[0] else worst
    assert worst is not None
    slack, bound, margin, where, reason = worst
    nums = (
        f"the proved bound on the float32 tube's rounding error (||c_f32 - c|| + "
        f"|r_f32 - r|), {bound:.3g} m, against the weakest proved margin it must fit in, "
        f"{margin:.3g} m ({where})"
    )
    kept = (
        "; the start and target are kept exactly (float32 balls inside S and T)"
        if all(_boundary_holds(t) is None for t in tubes)
        else ""
    )
    if slack > 0:
        return Float32Decision(True, bounds, f"float32 accepted: {nums}{kept}")
    why = f"; {reason}" if reason else ""
    return Float32Decision(False, bounds, f"--float32 refused: {nums}{why}")
