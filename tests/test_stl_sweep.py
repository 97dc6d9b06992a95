"""What issue 27's held-out sweep (benchmarks/stlpy_sweep.py) found, each as a tiny spec.

* a dwell whose region cannot be reached by the window's end b is proved infeasible (the
  speed test used to allow the whole [a, b + hold]); the closed form: the start is 7.85 m from
  the region's ball centres at L_c = 1, so b = 7.84 is refused and b = 7.86 is not.
"""

from __future__ import annotations

import pytest

from pinstt_cli.errors import TaskInfeasible
from pinstt_cli.learn.planning import deadline_check
from pinstt_cli.spec import load_spec_text
from pinstt_cli.spec.visits import speed_conflicts

LATE_DWELL = """
task:
  horizon: 20
  workspace: {box: {lower: [0, 0], upper: [10, 4]}}
  start: {center: [1, 2], radius: 0.1}
  target: {center: [9.3, 2], radius: 0.3}
  min_radius: 0.05
  visits:
    - {name: far, box: {lower: [8.8, 1.5], upper: [9.8, 2.5]}, within: [0, B], hold: 8}
tube: {lipschitz: {center: 1.0}}
system: {plant: single_integrator}
"""


@pytest.mark.parametrize(("end", "refused"), [(7.84, True), (7.86, False), (6.0, True)])
def test_a_dwell_that_cannot_begin_by_the_windows_end_is_refused(end, refused) -> None:
    # the region's ball centres begin at x = 8.85: 7.85 m from the start at speed 1;
    # the old window [0, b + 8] would allow every b here (7.85 / (b + 8) < 1)
    spec = load_spec_text(LATE_DWELL.replace("B]", f"{end}]"))
    reason = speed_conflicts(spec)
    assert (reason is not None) == refused
    if refused:
        assert "visit far (t in [0, " in reason and "7.85 m apart" in reason
        with pytest.raises(TaskInfeasible):
            deadline_check(spec)
    else:
        deadline_check(spec)  # nothing proved: a tube may exist


def test_the_end_of_a_hold_is_a_condition_too() -> None:
    # reached late enough (τ >= 12: 7.85 m at speed 1 needs 7.85 s from t = 0) the dwell's end
    # τ + 8 >= 20 = t_c leaves no time to reach a target 5 m away: refused by the hold's end
    text = LATE_DWELL.replace("within: [0, B]", "within: [12, 12]").replace(
        "target: {center: [9.3, 2], radius: 0.3}", "target: {center: [4.3, 2], radius: 0.3}"
    )
    reason = speed_conflicts(load_spec_text(text))
    assert reason is not None and "at the end of its hold" in reason
