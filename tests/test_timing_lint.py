"""tools/check_timing_asserts.py (run by ``make lint``): tests never assert a wall-clock time."""

from __future__ import annotations

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("check", ROOT / "tools" / "check_timing_asserts.py")
check = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(check)  # type: ignore[union-attr]

FLAGGED = [
    "assert res.elapsed_s <= 3.0",
    "assert cert.elapsed_s < LIMIT, 'slow'",
    "assert time.perf_counter() - t0 < 2",
    "assert 10 > best_wall",
    "assert x == 1 and took < 5",
    "assert stats.search_time_s <= 1.0",
    "assert waited < 60",
]
KEPT = [
    "assert res.elapsed_s >= 0",  # a record's sanity, not a speed
    "assert s['elapsed_s'] > 0",
    "assert cert.pieces_evaluated < 1 << 16",  # work, not time
    "if time.monotonic() > deadline:\n    pytest.fail('hang')",  # a watchdog, not an assert
    "assert cert.status == 'certified'",
]


def test_timing_assertions_are_found_and_others_are_not() -> None:
    for src in FLAGGED:
        assert check.timing_asserts(src), src
    for src in KEPT:
        assert not check.timing_asserts(src), src


def test_the_suite_has_none() -> None:
    assert check.main([str(ROOT / "tests")]) == 0
