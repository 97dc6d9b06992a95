"""The log's states attachment (schema_version 6) against its messages: the same file read
both ways gives the same arrays and the same rollouts (one robot, stopped rollouts, a subsampled
log, non-finite values, a fleet); a log without the attachment (an older one) reads from its
messages; a damaged attachment is refused."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from sim_helpers import sim_spec, straight_tube, wavy_tube
from test_fleet import _fleet_yaml, _straight_fleet

from pinstt_cli.errors import ArtifactError
from pinstt_cli.outputs import state_arrays
from pinstt_cli.outputs.mcap_log import read_rollouts, write_rollouts
from pinstt_cli.sim.simulation import simulate
from pinstt_cli.spec import load_spec_text

FIELDS = ("t", "log_time", "rollout", "x", "y", "u", "center", "radius", "e1", "clearance",
          "agent")  # fmt: skip
GRID = ("rollout_ids", "t", "x", "u", "e1", "clearance", "center", "radius", "last")


def _same_both_ways(path) -> None:  # noqa: ANN001
    fast, slow = read_rollouts(path), read_rollouts(path, messages=True)
    assert fast.grids is not None and slow.grids is None
    assert "x" not in vars(fast)  # the messages' view is built when first read (a report never)
    for name in FIELDS:
        a, b = getattr(fast, name), getattr(slow, name)
        assert a.shape == b.shape and a.dtype.kind == b.dtype.kind, name
        np.testing.assert_array_equal(a, b, err_msg=name)  # NaN == NaN here
    for ra, rb in zip(fast.agent_rollouts(), slow.agent_rollouts(), strict=True):
        for name in GRID:
            np.testing.assert_array_equal(getattr(ra, name), getattr(rb, name), err_msg=name)
        assert ra.summary() == rb.summary()
    # the same scene messages, byte for byte, so the same ``scenes`` (json.loads of each):
    # parsing a fleet's 300 scenes twice was most of the CPU of this check
    raw = [log.scene_data() if callable(log.scene_data) else log.scene_data
           for log in (fast, slow)]  # fmt: skip
    assert raw[0] == raw[1] and len(raw[0]) > 0
    assert fast.summary == slow.summary


def test_one_robot_with_stopped_rollouts_and_a_subsampled_log(tmp_path) -> None:
    spec = sim_spec("single_integrator", disturbance={"kind": "constant", "bound": 9.0},
                    gains=[0.1])  # fmt: skip
    tube = straight_tube(spec)
    ro = simulate(tube, rollouts=3)
    assert (ro.last < ro.steps).all() and len(set(ro.last.tolist())) > 1
    _same_both_ways(write_rollouts(tmp_path / "all.mcap", ro, tube))
    _same_both_ways(write_rollouts(tmp_path / "sub.mcap", ro, tube, log_rate=7.0))


def test_non_finite_values_read_as_the_json_gives_them(tmp_path) -> None:
    spec = sim_spec("omnidirectional_robot")
    tube = wavy_tube(spec, amplitude=0.3)
    ro = simulate(tube, rollouts=2, seed=1)
    x, e1 = ro.x.copy(), ro.e1.copy()
    x[1, 3, 0], e1[0, 2] = np.nan, np.inf  # JSON null: NaN in a vector, inf as a scalar
    bad = dataclasses.replace(ro, x=x, e1=e1)
    path = write_rollouts(tmp_path / "nan.mcap", bad, tube)
    _same_both_ways(path)
    back = read_rollouts(path).rollouts
    assert np.isnan(back.x[1, 3, 0]) and back.e1[0, 2] == np.inf


def test_a_fleet(tmp_path) -> None:
    spec = load_spec_text(_fleet_yaml([([-5, 1], [5, 1], 0.3), ([5, -1], [-5, -1], 0.3),
                                       ([0, -5], [0, 5], 0.3)], 0.1))  # fmt: skip
    fleet = _straight_fleet(spec)
    # three agents, two rollouts, a subsampled log (5 Hz of a 100 Hz simulation): what the
    # two readings must agree on is the agents' interleaving and names, not the step size
    # (the default 1 kHz cost ten times the steps and four times the messages)
    ro = simulate(fleet, rollouts=2, seed=3, dt=0.01)
    path = write_rollouts(tmp_path / "fleet.mcap", ro, fleet, log_rate=5.0)
    _same_both_ways(path)
    assert set(read_rollouts(path).agent.tolist()) == set(spec.task.agent_names)


def test_an_older_log_reads_from_its_messages_and_a_bad_attachment_is_refused(
    tmp_path, monkeypatch
) -> None:
    spec = sim_spec()
    tube = straight_tube(spec)
    ro = simulate(tube, rollouts=2)
    new = read_rollouts(write_rollouts(tmp_path / "new.mcap", ro, tube))
    monkeypatch.setattr(state_arrays, "encode", lambda *a: None)  # as schema_version 5 wrote
    old = read_rollouts(write_rollouts(tmp_path / "old.mcap", ro, tube))
    assert old.grids is None
    np.testing.assert_array_equal(old.rollouts.x, new.rollouts.x)
    monkeypatch.setattr(state_arrays, "encode", lambda *a: iter([b"not zstd at all"]))
    with pytest.raises(ArtifactError, match="states attachment"):
        read_rollouts(write_rollouts(tmp_path / "bad.mcap", ro, tube))
