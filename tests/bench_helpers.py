"""The benchmark modules (benchmarks/*.py) for the tests, loaded by path: benchmarks/ is no
package."""

from __future__ import annotations

import functools
import importlib.util
import sys
from pathlib import Path
from types import ModuleType

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


def load_benchmark(name: str) -> ModuleType:
    """benchmarks/<name>.py as the module ``name`` (registered in sys.modules, which its
    dataclasses need; loaded once per process)."""
    if name in sys.modules and getattr(sys.modules[name], "__file__", None) == str(
        BENCHMARKS / f"{name}.py"
    ):
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, BENCHMARKS / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


@functools.cache
def _generator():
    """benchmarks/hard_tasks.py's ``generate`` as loaded (kept: a test may patch the
    module's name with :func:`generated_task`)."""
    return load_benchmark("hard_tasks").generate


def generated_task(family: str, seed: int, feasible: bool = True):
    """benchmarks/hard_tasks.py's ``generate(family, seed, feasible)``, made once per process:
    the generator is a pure function of its arguments (tests/test_hard_tasks.py's
    test_same_seed_same_spec_and_seeds_differ calls it afresh to check that), and the tests
    that share a task only read it."""
    return _task(str(family), int(seed), bool(feasible))


@functools.cache
def _task(family: str, seed: int, feasible: bool):
    return _generator()(family, seed, feasible=feasible)
