"""The generated header's own elementary functions, in plain arithmetic.

The header calls no libm function beyond exp and sqrt (issue 28 allows tanh, exp, sqrt):
tanh, ln(1 + x), artanh, sin, cos and atan are computed here, from exact constants
(:mod:`.c_constants`), in the header's precision (``pinstt_real``: double, or float for
--float32):

* ``pinstt_tanh_(z)`` = (1 - e) / (1 + e), e = exp(-2|z|), with z's sign: within ~1 ulp of 1
  in absolute terms (not relative: near 0 the subtraction cancels), which is what the
  network's weighted sums see, and half the cost of glibc's tanh (benchmarks/export.py).
* ``pinstt_log1p_(x)``, x >= 0: 1 + x = w 2^k with w in (sqrt(2)/2, sqrt(2)] (exact halving;
  x <= sqrt(2) - 1 skips the reduction), then ln(w) = 2 artanh(y), y = (w - 1) / (w + 1),
  |y| <= 0.172, by its series; k ln 2 in two parts.
* ``pinstt_atanh_(e)``, |e| < 1: as glibc, 0.5 log1p(2|e| + 2|e||e|/(1 - |e|)) below 1/2,
  0.5 log1p(2|e|/(1 - |e|)) above, with e's sign.
* ``pinstt_sincos_(x, &s, &c)``: x = k pi/2 + r with pi/2 in three short parts and a tail
  (Cody-Waite; exact products for |k| < 2^20 in double, 2^12 in float), |r| <= pi/4, Taylor
  series to r^17 / r^18 (double) or r^9 / r^10 (float), the quadrant from k mod 4.
* ``pinstt_atan_(x)``: |x| > 1 through pi/2 - atan(1/|x|); two half-angle steps
  a / (1 + sqrt(1 + a^2)) bring the argument to |a| <= tan(pi/16) = 0.199, then the series.

Each is accurate to a few units in the last place (tests/test_export.py compares them with
numpy over wide ranges); the tube and the controller need them to agree with pinstt to 1e-12.
"""

from __future__ import annotations

from fractions import Fraction

from .c_constants import (
    LN2_BITS,
    PIO2_BITS,
    exact_ln2,
    exact_pi,
    inverse_factorials,
    inverse_odds,
    round_to,
    split,
)

SQRT2 = Fraction(
    "1.41421356237309504880168872420969807857"
)  # thresholds only: any nearby value works

# series lengths: the first omitted term is below half an ulp of the result
LOG_TERMS = {"double": 12, "float": 6}  # 2 y sum_{j < J} y^(2j) / (2j + 1), y^2 <= 0.0295
ATAN_TERMS = {"double": 13, "float": 7}  # a^2 <= 0.0396
SIN_TERMS = {"double": 9, "float": 5}  # r^(2j+1) / (2j+1)!, j < J, |r| <= pi/4 (+ tiny)


def literal(value: float, precision: str) -> str:
    """A C literal holding exactly ``value`` (already representable in ``precision``):
    a hexadecimal floating constant, with the ``f`` suffix for float."""
    text = float(value).hex()
    if text in ("inf", "-inf", "nan"):
        raise ValueError(f"not a finite number: {value}")
    return text + ("f" if precision == "float" else "")


def _horner(var: str, coefs: list[float], precision: str) -> str:
    """c_0 + var (c_1 + var (c_2 + ...)) as C text."""
    lits = [literal(c, precision) for c in coefs]
    out = lits[-1]
    for c in reversed(lits[:-1]):
        out = f"{c} + {var} * ({out})"
    return out


def helpers(precision: str) -> str:
    """The C text of the helpers for ``precision`` ("double" or "float")."""
    lit = lambda v: literal(v, precision)  # noqa: E731
    r = lambda v: literal(round_to(v, precision), precision)  # noqa: E731
    ln2_hi, ln2_lo = split(exact_ln2(), LN2_BITS[precision], precision)
    p1, p2, p3, p4 = split(exact_pi() / 2, PIO2_BITS[precision], precision)
    pio2_hi, pio2_lo = split(exact_pi() / 2, (24 if precision == "float" else 53,), precision)
    fact = inverse_factorials(2 * SIN_TERMS[precision] + 2, precision)
    sin_c = [(-1) ** j * fact[2 * j + 1] for j in range(1, SIN_TERMS[precision])]
    cos_c = [(-1) ** j * fact[2 * j] for j in range(2, SIN_TERMS[precision] + 1)]
    log_c = inverse_odds(LOG_TERMS[precision], precision)
    atan_c = [(-1) ** j * c for j, c in enumerate(inverse_odds(ATAN_TERMS[precision], precision))]
    big = "0x1p62" + ("f" if precision == "float" else "")
    huge = "0x1p32" + ("f" if precision == "float" else "")
    tiny = "0x1p-32" + ("f" if precision == "float" else "")
    return f"""
/* ---- elementary functions from exp, sqrt and arithmetic (no other libm function) ---- */
static inline pinstt_real pinstt_log1p_(pinstt_real x)
{{
    /* ln(1 + x) for x >= 0 (NaN for NaN, +inf for +inf) */
    pinstt_real w, y, y2;
    int k = 0;
    if (x != x || x > PINSTT_REAL_MAX) return x;
    if (x <= {r(SQRT2 - 1)}) {{
        y = x / ({lit(2.0)} + x);
    }} else {{
        w = {lit(1.0)} + x;
        while (w > {huge}) {{ w *= {tiny}; k += 32; }}
        while (w > {r(SQRT2)}) {{ w *= {lit(0.5)}; k += 1; }}
        y = (w - {lit(1.0)}) / (w + {lit(1.0)});
    }}
    y2 = y * y;
    return (pinstt_real)k * {lit(ln2_hi)}
        + ((pinstt_real)k * {lit(ln2_lo)} + {lit(2.0)} * y * ({_horner("y2", log_c, precision)}));
}}

static inline pinstt_real pinstt_tanh_(pinstt_real z)
{{
    /* tanh(z) = (1 - e) / (1 + e), e = exp(-2|z|): within a few units of 1e-16 (double) of
       tanh in absolute terms, which is what the network's weighted sums see; twice as fast
       as libm's tanh on the benchmark machine */
    pinstt_real a = z < 0 ? -z : z, e = PINSTT_EXP(-(a + a));
    pinstt_real h = ({lit(1.0)} - e) / ({lit(1.0)} + e);
    return z < 0 ? -h : h;
}}

static inline pinstt_real pinstt_atanh_(pinstt_real e)
{{
    /* artanh(e) = 0.5 ln((1 + e) / (1 - e)) for |e| < 1, odd as glibc's */
    pinstt_real a = e < 0 ? -e : e, t, out;
    if (a < {lit(0.5)}) {{
        t = a + a;
        out = {lit(0.5)} * pinstt_log1p_(t + t * a / ({lit(1.0)} - a));
    }} else {{
        out = {lit(0.5)} * pinstt_log1p_((a + a) / ({lit(1.0)} - a));
    }}
    return e < 0 ? -out : out;
}}

static inline void pinstt_sincos_(pinstt_real x, pinstt_real *s, pinstt_real *c)
{{
    /* sin(x) and cos(x): x = k pi/2 + r, |r| <= pi/4 */
    pinstt_real kf = x * {r(2 / exact_pi())}, k, rr, r2, sr, cr;
    long long ki;
    int q;
    if (!(kf < {big} && kf > -{big})) {{ *s = NAN; *c = NAN; return; }}
    ki = (long long)(kf >= 0 ? kf + {lit(0.5)} : kf - {lit(0.5)});
    k = (pinstt_real)ki;
    rr = (((x - k * {lit(p1)}) - k * {lit(p2)}) - k * {lit(p3)}) - k * {lit(p4)};
    r2 = rr * rr;
    sr = rr + rr * r2 * ({_horner("r2", sin_c, precision)});
    cr = {lit(1.0)} - {lit(0.5)} * r2 + r2 * r2 * ({_horner("r2", cos_c, precision)});
    q = (int)(((ki % 4) + 4) % 4);
    if (q == 0) {{ *s = sr; *c = cr; }}
    else if (q == 1) {{ *s = cr; *c = -sr; }}
    else if (q == 2) {{ *s = -sr; *c = -cr; }}
    else {{ *s = -cr; *c = sr; }}
}}

static inline pinstt_real pinstt_atan_(pinstt_real x)
{{
    /* atan(x) */
    pinstt_real a = x < 0 ? -x : x, a2, out;
    int flip = a > {lit(1.0)};
    if (x != x) return x;
    if (flip) a = {lit(1.0)} / a;
    a = a / ({lit(1.0)} + PINSTT_SQRT({lit(1.0)} + a * a));
    a = a / ({lit(1.0)} + PINSTT_SQRT({lit(1.0)} + a * a));
    a2 = a * a;
    out = {lit(4.0)} * (a * ({_horner("a2", atan_c, precision)}));
    if (flip) out = ({lit(pio2_hi)} - out) + {lit(pio2_lo)};
    return x < 0 ? -out : out;
}}
"""
