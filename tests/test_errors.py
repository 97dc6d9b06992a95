"""pinstt's errors pickle whole (a process pool or a Dask worker sends them between
processes): an exception is otherwise remade from its message, which SpecError's and
TaskInfeasible's constructors do not take."""

from __future__ import annotations

import pickle

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from pinstt_cli.errors import ArtifactError, InputError, SpecError, TaskInfeasible, TaskUndecided

_problem = st.tuples(st.text(max_size=20), st.none() | st.integers(1, 10_000),
                     st.text(max_size=20), st.text(max_size=40))  # fmt: skip


@given(st.lists(_problem, max_size=5))
def test_a_spec_error_pickles_with_its_problems(problems: list) -> None:
    err = SpecError(problems)
    back = pickle.loads(pickle.dumps(err))
    assert type(back) is SpecError and back.problems == err.problems and str(back) == str(err)
    assert back.exit_code == err.exit_code


def test_an_infeasibility_pickles_with_its_reason_boxes_and_record() -> None:
    boxes = np.arange(12.0).reshape(3, 2, 2)
    err = TaskInfeasible("the target is sealed", blocking=("wall",), record={"search_s": 0.5},
                         blocked_boxes=boxes, reachable_boxes=None)  # fmt: skip
    back = pickle.loads(pickle.dumps(err))
    assert type(back) is TaskInfeasible and str(back) == str(err)
    assert back.reason == err.reason and back.blocking == ("wall",)
    assert back.record == {"search_s": 0.5} and back.reachable_boxes is None
    assert np.array_equal(back.blocked_boxes, boxes)


def test_the_other_errors_pickle_as_exceptions_do() -> None:
    for err in (InputError("a bad flag"), ArtifactError("tube.pt: corrupt"), TaskUndecided("x")):
        back = pickle.loads(pickle.dumps(err))
        assert type(back) is type(err) and str(back) == str(err)
