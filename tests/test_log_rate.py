"""The rollout log in time, not in control steps (issue 18): ``--log-rate`` (50 Hz by default),
``--log-start ISO8601``, the log's size in the summary, and memory flat in the messages."""

from __future__ import annotations

import datetime
import json
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from sim_helpers import tiny_run_yaml
from typer.testing import CliRunner

from pinstt_cli.cli import app
from pinstt_cli.cli.simulate import DEFAULT_LOG_RATE as CLI_DEFAULT
from pinstt_cli.outputs.mcap_log import DEFAULT_LOG_RATE, read_rollouts, write_rollouts

TINY = tiny_run_yaml(dt=0.001)


def invoke(*args: str) -> tuple[int, str, str]:
    result = CliRunner().invoke(app, list(args))
    assert "Traceback" not in result.stdout + result.stderr
    return result.exit_code, result.stdout, result.stderr


@pytest.fixture(scope="module")
def tube(tmp_path_factory: pytest.TempPathFactory) -> Path:
    base = tmp_path_factory.mktemp("lograte")
    spec = base / "tiny.yaml"
    spec.write_text(TINY)
    code, _, err = invoke("train", str(spec), "-o", str(base / "tube.pt"), "--quiet")
    assert code == 0, err
    return base / "tube.pt"


def test_the_default_is_50_hz_everywhere() -> None:
    assert CLI_DEFAULT == DEFAULT_LOG_RATE == 50.0


def test_default_log_is_50_hz_and_the_summary_says_its_size(tube: Path, tmp_path: Path) -> None:
    out = tmp_path / "r.mcap"
    code, stdout, _ = invoke("simulate", str(tube), "-o", str(out))
    assert code == 0
    log = read_rollouts(out)
    t0 = np.unique(log.t[log.rollout == 0])
    assert np.allclose(np.diff(t0), 0.02) and t0[-1] == pytest.approx(2.0)
    assert log.metadata["state_stride"] == "20"
    size = out.stat().st_size
    assert f"({size / 1e3:.0f} kB, states every 0.02 s)" in " ".join(stdout.split())
    # the metrics still use every step: the summary is that of the 1 kHz simulation
    assert log.summary["run"]["dt"] == pytest.approx(0.001)


def test_log_rate_and_log_every(tube: Path, tmp_path: Path) -> None:
    out = tmp_path / "r.mcap"
    code, stdout, _ = invoke("simulate", str(tube), "-o", str(out), "--log-rate", "10", "--json")
    doc = json.loads(stdout)
    assert code == 0 and doc["log_bytes"] == out.stat().st_size
    assert doc["log_state_period_s"] == pytest.approx(0.1)
    assert np.allclose(np.diff(np.unique(read_rollouts(out).t)), 0.1)
    code, _, _ = invoke("simulate", str(tube), "-o", str(out), "--log-every", "1")
    assert code == 0 and np.allclose(np.diff(np.unique(read_rollouts(out).t)), 0.001)


def test_log_start_sets_the_wall_clock_of_t0(tube: Path, tmp_path: Path) -> None:
    out = tmp_path / "r.mcap"
    code, _, err = invoke(
        "simulate", str(tube), "-o", str(out), "--log-start", "2026-01-31T12:00:00Z"
    )
    assert code == 0, err
    start = int(datetime.datetime(2026, 1, 31, 12, tzinfo=datetime.UTC).timestamp()) * 10**9
    log = read_rollouts(out)
    assert log.log_time[0] == start and log.metadata["log_start_ns"] == str(start)
    assert log.log_time[-1] == start + 2 * 10**9
    ns, scene = log.scenes[0]
    assert ns == start and scene["entities"][0]["timestamp"] == {"sec": start // 10**9, "nsec": 0}
    # an offset is honoured; a time without one is UTC
    invoke("simulate", str(tube), "-o", str(out), "--log-start", "2026-01-31T13:00:00+01:00")
    assert read_rollouts(out).log_time[0] == start
    invoke("simulate", str(tube), "-o", str(out), "--log-start", "2026-01-31T12:00:00")
    assert read_rollouts(out).log_time[0] == start


@pytest.mark.parametrize("bad", ["yesterday", "2026-13-01", "1969-12-31T00:00:00Z"])
def test_a_bad_log_start_is_refused_before_anything_is_written(
    tube: Path, tmp_path: Path, bad: str
) -> None:
    out = tmp_path / "new" / "r.mcap"
    code, _, err = invoke("simulate", str(tube), "-o", str(out), "--log-start", bad)
    assert code == 2 and "--log-start" in err and not out.parent.exists()


def test_writing_memory_does_not_grow_with_the_messages(tube: Path, tmp_path: Path) -> None:
    """The writer converts one time step at a time and streams: its peak allocation grows by
    far less than a message's bytes per extra message (it was proportional: every sample as
    Python lists). Four rollouts of 1 000 and 2 000 samples, every sample logged: 4 000 and
    8 000 state messages of some 250 bytes, peaks of 2.6 and 2.7 MB, 16-32 bytes more per
    extra message (the compact state blocks, which are proportional by design). A writer that
    held only each message's encoded bytes adds some 435 bytes per message (measured: 3.6 and
    5.4 MB); the bound of 70 bytes is stricter than the earlier ratio of 1.5 between 4 000 and
    16 000 messages (a writer keeping 55 bytes of each message failed that ratio, 1.53, and
    passed a bound of 100 at 95 bytes: a review's mutation), for half the messages (issue 23),
    and still twice the streaming writer's 16-32.
    One small log is written first, untraced, so that the first call's one-time allocations
    (imports, caches) are not in the first peak (they made it 0.3 MB larger: less sensitive).
    The smaller log has every fixed buffer full already (a 1 MiB chunk)."""
    from pinstt_cli.learn.checkpoint import load_tube
    from pinstt_cli.sim.simulation import simulate

    tb = load_tube(tube)
    write_rollouts(tmp_path / "warm.mcap", simulate(tb, tb.spec, rollouts=1, dt=0.01), tb)
    peaks, messages = [], []
    for dt in (0.002, 0.001):
        ro = simulate(tb, tb.spec, rollouts=4, dt=dt)
        tracemalloc.start()
        write_rollouts(tmp_path / f"{dt}.mcap", ro, tb)
        peaks.append(tracemalloc.get_traced_memory()[1])
        tracemalloc.stop()
        messages.append(int(sum(np.asarray(r.last).sum() + r.count for r in ro.agent_rollouts)))
    assert messages == [4 * 1001, 4 * 2001], messages  # every sample of every rollout
    per_message = (peaks[1] - peaks[0]) / (messages[1] - messages[0])
    assert per_message < 70, (peaks, per_message)
