"""BLAS calls single-threaded for the proof's small products (OpenBLAS, through ctypes)."""

from __future__ import annotations

import contextlib
import functools
from collections.abc import Iterator
from typing import Any


@functools.cache
def _openblas_set_threads_local() -> Any:
    """OpenBLAS's thread-local ``openblas_set_num_threads_local`` (ctypes), or None."""
    try:
        import ctypes

        with open("/proc/self/maps", encoding="utf-8", errors="replace") as fh:
            paths = sorted({ln.split()[-1] for ln in fh if "openblas" in ln.lower() and "/" in ln})
        for path in paths:
            fn = getattr(ctypes.CDLL(path), "openblas_set_num_threads_local", None)
            if fn is not None:
                fn.restype, fn.argtypes = ctypes.c_int, [ctypes.c_int]
                return fn
    except (OSError, AttributeError, IndexError, ValueError):
        pass
    return None


@contextlib.contextmanager
def single_threaded_blas() -> Iterator[None]:
    """Run this thread's BLAS calls single-threaded (restored afterwards).

    The products here are small ((pieces, 32) @ (32, 32)); OpenBLAS's worker threads cost far
    more than they save and, on a busy machine, slow each product down by 50x or more.
    """
    fn = _openblas_set_threads_local()
    if fn is None:
        yield
        return
    prev = fn(1)
    try:
        yield
    finally:
        fn(prev)
