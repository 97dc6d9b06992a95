"""A report of unchanged inputs reuses its figures (figures/manifest.json); a changed input, an
edited figure or a lost manifest draws them again."""

from __future__ import annotations

import json

import numpy as np
import pytest
from figure_helpers import stand_in_png
from test_report import make_spec, straight_tube

from pinstt_cli.learn.checkpoint import save_tube
from pinstt_cli.pipeline import generate_report
from pinstt_cli.pipeline.figure_reuse import MANIFEST
from pinstt_cli.tube import Tube


@pytest.fixture
def drawn(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """The number of figures rendered to PNG so far (one entry per render). What is checked
    here is which figures are reused and which drawn again, not their pixels: each figure is
    built as a report builds it and given its digest (figure_helpers.stand_in_png: the same
    inputs the same bytes, a changed tube other bytes) instead of Agg's PNG, four fifths of a
    figure's CPU. The figures are rendered for real in the full reports of test_report and
    test_pipeline, and the reuse of real PNG files by ``pinstt run`` is checked there too."""
    calls: list[int] = []
    stand_in_png(monkeypatch, calls)
    return calls


TRAINING = {"converged": True, "epochs": 12, "hidden": [4], "activation": "tanh",
            "history": {"epoch": [0, 5, 10, 12], "loss": [3.0, 1.0, 0.1, 0.0]}}  # fmt: skip


def _tube(spec) -> Tube:  # noqa: ANN001
    """test_report's straight tube, with the record of its (small) network, as a file holds."""
    return straight_tube(spec, training=dict(TRAINING))


def _folder(tmp_path, tube: Tube):  # noqa: ANN001, ANN202
    save_tube(tube, tmp_path / "tube.pt")
    return tmp_path


def _pngs(folder) -> dict[str, bytes]:  # noqa: ANN001
    return {p.name: p.read_bytes() for p in sorted((folder / "figures").glob("*.png"))}


def test_unchanged_report_reuses_and_changed_inputs_redraw(tmp_path, drawn) -> None:
    spec = make_spec(moving=False)
    run = _folder(tmp_path, _tube(spec))
    rep, _ = generate_report(run, animate=False)
    first = len(drawn)
    assert first == len(rep.figures) >= 3
    man = json.loads((run / "figures" / MANIFEST).read_text())
    assert set(man["files"]) == {f"{f.key}.png" for f in rep.figures}
    before = _pngs(run)

    rep2, _ = generate_report(run, animate=False)  # the same inputs: nothing drawn
    assert len(drawn) == first
    assert _pngs(run) == before
    assert [f.png for f in rep2.figures] == [f.png for f in rep.figures]

    # another tube (its radius bias moved): every figure drawn again, and they differ
    tube = _tube(spec)
    b = [np.array(x) for x in tube.biases]
    b[-1][-1] += 0.4
    save_tube(Tube(spec, tube.weights, tuple(b), tube.activation, tube.metadata), run / "tube.pt")
    generate_report(run, animate=False)
    assert len(drawn) == 2 * first
    changed = _pngs(run)
    assert changed["tube.png"] != before["tube.png"]

    # an edited figure file: its hash no longer matches the manifest, so all are drawn
    (run / "figures" / "tube.png").write_bytes(b"not a png")
    generate_report(run, animate=False)
    assert len(drawn) == 3 * first
    assert _pngs(run) == changed

    # the animation asked for where none was drawn: drawn again (the key names it)
    generate_report(run, animate=True)
    assert len(drawn) == 4 * first


def test_no_figures_removes_the_manifest(tmp_path, drawn) -> None:
    run = _folder(tmp_path, _tube(make_spec(moving=False)))
    generate_report(run, animate=False)
    assert (run / "figures" / MANIFEST).is_file()
    generate_report(run, figures=False)
    assert not (run / "figures" / MANIFEST).exists()


def test_figures_drawn_on_two_processes_are_the_same_bytes(made_once) -> None:
    """build_report(workers=2) renders the figures (the GIF too) on a fork pool: the same
    figures, in the same order, byte for byte, as drawn one after another in one process
    (test_report's full report of the same inputs, drawn once per session, maybe by another
    xdist worker)."""
    from test_report import full_inputs, full_report

    from pinstt_cli.outputs.report import build_report

    one = full_report(made_once).figures
    inputs = full_inputs()
    two = build_report(inputs.pop("spec"), workers=2, **inputs).figures
    assert [f.key for f in two] == [f.key for f in one] and len(one) >= 6
    assert any(f.gif for f in one)
    for a, b in zip(one, two, strict=True):
        assert a.png == b.png and a.gif == b.gif and a.png.startswith(b"\x89PNG")


def test_two_figure_processes_only_with_a_core_free_now(tmp_path, monkeypatch) -> None:
    """figure_workers: 2 when, at this moment, at most cores - 1 tasks are runnable (this
    process included), whatever the one-minute load average says; else 1; one core: 1."""
    from pinstt_cli.pipeline import cores

    loadavg = tmp_path / "loadavg"
    loadavg.write_text("1.70 1.20 0.90 1/523 4242\n")
    assert cores._running_now(path=str(loadavg)) == 1
    loadavg.write_text("0.10 0.20 0.30 3/523 4242\n")
    assert cores._running_now(path=str(loadavg)) == 3
    assert cores._running_now(path=str(tmp_path / "none")) is None
    monkeypatch.setattr(cores.os, "sched_getaffinity", lambda pid: {0, 1})
    monkeypatch.setattr(cores.os, "getloadavg", lambda: (1.7, 1.2, 0.9))
    for running, workers in ((1, 2), (2, 1), (5, 1)):
        monkeypatch.setattr(cores, "_running_now", lambda running=running: running)
        assert cores.figure_workers() == workers
    monkeypatch.setattr(cores, "_running_now", lambda: None)  # no /proc: the load average
    assert cores.figure_workers() == 1
    monkeypatch.setattr(cores.os, "getloadavg", lambda: (0.4, 0.5, 0.5))
    assert cores.figure_workers() == 2
    monkeypatch.setattr(cores.os, "sched_getaffinity", lambda pid: {0})
    monkeypatch.setattr(cores, "_running_now", lambda: 1)
    assert cores.figure_workers() == 1


def test_the_report_process_ends_without_teardown_yet_says_everything(
    tmp_path, monkeypatch, capsys
) -> None:
    """``pinstt report`` (the console script's main) leaves at once when done (no interpreter
    teardown, cli.leave_when_done): its piped output is whole, its files written, exit 0 (a
    process of its own: what os._exit leaves behind is the point); a bad input still exits 2
    the ordinary way. The bad input goes through the same ``cli.main`` in this process, with
    ``_leave_now`` made to fail the test if main took the quick exit for it (a second process
    cost 0.7 s of CPU to import pinstt again and checked no more: exit 2 and the message are
    what main returns here, the quick exit is the only thing main could add)."""
    import subprocess
    import sys

    from pinstt_cli import cli

    run = _folder(tmp_path, _tube(make_spec(moving=False)))
    cmd = [sys.executable, "-m", "pinstt_cli", "report", str(run), "--no-figures"]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    last = res.stdout.strip().splitlines()[-1]
    assert last == f"wrote {run / 'report.html'} and {run / 'report.md'} (0 figures)"
    assert (run / "report.html").read_text().rstrip().endswith("</html>")

    def no_quick_exit(code: int) -> None:
        raise AssertionError(f"a bad input left through _leave_now({code})")

    monkeypatch.setattr(cli, "_leave_now", no_quick_exit)
    monkeypatch.setattr(sys, "argv", ["pinstt", "report", str(tmp_path / "none")])
    with pytest.raises(SystemExit) as bad:
        cli.main()
    assert bad.value.code == 2 and "not a folder" in capsys.readouterr().err


def test_jobs_shared_by_this_process_and_a_worker_in_order_a_failed_one_drawn_here() -> None:
    """render_jobs on two processes: every job's bytes in the jobs' order, whoever drew it; a
    job that fails in the worker is drawn again here; one that fails here raises here."""
    import os

    from pinstt_cli.outputs.report.render import render_jobs

    parent = os.getpid()

    def only_here() -> bytes:
        if os.getpid() != parent:
            raise RuntimeError("a worker's failure")
        return b"drawn here"

    jobs = [(lambda k=k: bytes([k]) * (70_000 * (k % 3))) for k in range(7)]
    jobs.insert(3, only_here)
    out = render_jobs(jobs, 2)
    assert out == [job() for job in jobs] and out[3] == b"drawn here"

    def fails() -> bytes:
        raise ValueError("no figure")

    with pytest.raises(ValueError, match="no figure"):
        render_jobs([jobs[0], fails], 2)


def test_jobs_taken_the_costliest_first() -> None:
    """With their costs the jobs are taken the costliest first (ties in order), and their
    bytes come back in the jobs' order whoever drew them."""
    from pinstt_cli.outputs.report.render import render_jobs, taking_order

    costs = [1.0, 0.7, 3.5, 1.4, 3.0, 0.7]
    assert taking_order(len(costs), costs) == [2, 4, 3, 0, 1, 5]
    assert taking_order(3, None) == [0, 1, 2]
    jobs = [(lambda k=k: bytes([k]) * (50_000 * (k % 3))) for k in range(len(costs))]
    assert render_jobs(jobs, 2, costs) == [job() for job in jobs]
