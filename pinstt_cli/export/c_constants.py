"""Exact constants for the generated C code: ln 2 and pi/2 split into parts, 1/k! and
1/(2k+1), each rounded once to the target precision (float64 or float32).

The exact values come from series in rational arithmetic (ln 2 = sum 1/(k 2^k), Machin's
pi = 16 atan(1/5) - 4 atan(1/239)), so no constant is copied by hand. A "split" writes a
number as hi + mid + ... where the leading parts have few significant bits: k * hi is then
exact for the integers k the range reductions use (Cody and Waite).
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np

BITS = 200  # precision of the rational series (far beyond any part's)


def _atan_inv(m: int, terms: int) -> Fraction:
    """atan(1/m) by its alternating series."""
    x, out = Fraction(1, m), Fraction(0)
    for k in range(terms):
        out += (-1) ** k * x ** (2 * k + 1) / (2 * k + 1)
    return out


def exact_ln2() -> Fraction:
    return sum((Fraction(1, k * 2**k) for k in range(1, BITS + 1)), Fraction(0))


def exact_pi() -> Fraction:
    return 16 * _atan_inv(5, 90) - 4 * _atan_inv(239, 30)


def round_to(x: Fraction, precision: str) -> float:
    """x rounded to nearest in float64 ("double") or float32 ("float"), as a Python float."""
    v = float(x)  # correctly rounded to float64
    if precision == "float":
        v32 = float(np.float32(v))
        # double rounding is harmless here but make it exact: pick the nearer float32 neighbour
        lo, hi = sorted(
            (v32, float(np.nextafter(np.float32(v32), np.float32(np.inf if v32 < v else -np.inf))))
        )
        v = lo if abs(Fraction(lo) - x) <= abs(Fraction(hi) - x) else hi
    return v


def _round_bits(x: Fraction, bits: int) -> Fraction:
    """x rounded to ``bits`` significant bits (a number k * hi stays exact for small k)."""
    if x == 0:
        return Fraction(0)
    e = 0
    a = abs(x)
    while a >= 2:
        a /= 2
        e += 1
    while a < 1:
        a *= 2
        e -= 1
    scaled = x / Fraction(2) ** (e - bits + 1)
    return Fraction(round(scaled)) * Fraction(2) ** (e - bits + 1)


def split(x: Fraction, bits: tuple[int, ...], precision: str) -> tuple[float, ...]:
    """x = p_0 + p_1 + ... + tail: p_i with ``bits[i]`` significant bits, the tail rounded to
    ``precision``; every part is exactly representable in that precision."""
    parts, rest = [], x
    for b in bits:
        p = _round_bits(rest, b)
        parts.append(round_to(p, precision))
        assert Fraction(parts[-1]) == p
        rest -= p
    parts.append(round_to(rest, precision))
    return tuple(parts)


def inverse_factorials(count: int, precision: str) -> list[float]:
    """1/0!, 1/1!, ..., 1/(count - 1)! rounded to ``precision``."""
    out, f = [], Fraction(1)
    for k in range(count):
        if k:
            f /= k
        out.append(round_to(f, precision))
    return out


def inverse_odds(count: int, precision: str) -> list[float]:
    """1/1, 1/3, 1/5, ..., 1/(2 count - 1) rounded to ``precision``."""
    return [round_to(Fraction(1, 2 * k + 1), precision) for k in range(count)]


# The splits the generated code uses (see c_helpers): k * hi exact for |k| < 2^20 (double,
# 33 bits) or 2^12 (float, 12 bits) in the trigonometric reduction; k * ln2_hi exact for
# every exponent k a float can have.
PIO2_BITS = {"double": (33, 33, 33), "float": (12, 12, 12)}
LN2_BITS = {"double": (32,), "float": (16,)}
