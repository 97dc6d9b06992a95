"""The trust chain: a certificate vouches for one tube and one spec only (every reader checks
both hashes); an internal error is not bad input (exit 70); one ``pinstt run`` per folder.

The forged case: a tube whose own spec has a rock on its path (``verify`` finds it violated by
0.8 m) and the genuine, certified certificate of the same weights trained for the obstacle-free
spec. Before, ``simulate --certificate`` took it and logged ``certified: "true"``.
"""

from __future__ import annotations

import dataclasses
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner
from verify_helpers import make_spec, straight_tube

from pinstt_cli.cli import app
from pinstt_cli.errors import EXIT_INTERNAL
from pinstt_cli.learn.checkpoint import file_sha256, load_tube, save_tube
from pinstt_cli.outputs.mcap_log import read_rollouts
from pinstt_cli.pipeline import load_run, run_pipeline
from pinstt_cli.proof.certificate import load_certificate, payload_sha256, save_certificate
from pinstt_cli.proof.verification import verify
from pinstt_cli.spec import spec_sha256

ROCK = {"name": "rock", "ball": {"center": [5.0, 0.0], "radius": 0.6}}
SIM = ("--rollouts", "1", "--dt", "0.05")


@dataclasses.dataclass
class Forged:
    tube: Path  # the violated tube (its spec has the rock)
    cert: Path  # a genuine certified certificate of the same weights without the rock
    tube_sha: str
    cert_tube_sha: str


@pytest.fixture(scope="module")
def forged(tmp_path_factory: pytest.TempPathFactory) -> Forged:
    folder = tmp_path_factory.mktemp("forged")
    clear, rocky = straight_tube(make_spec()), straight_tube(make_spec(obstacles=[ROCK]))
    assert [w.tobytes() for w in clear.weights] == [w.tobytes() for w in rocky.weights]
    assert verify(rocky).status == "violated"
    good = verify(clear)
    assert good.status == "certified"
    tube = save_tube(rocky, folder / "rocky" / "tube.pt")
    cert = save_certificate(good, folder / "clear" / "certificate.json")
    return Forged(tube, cert, rocky.sha256, clear.sha256)


def invoke(*args: Any) -> Any:
    res = CliRunner().invoke(app, [str(a) for a in args])
    assert res.exception is None or isinstance(res.exception, SystemExit), res.output
    assert "Traceback" not in res.output, res.output
    return res


def said(res: Any) -> str:
    return " ".join(res.output.split())


def _as_old_certificate(src: Path, dst: Path, **changes: Any) -> Path:
    """A checksummed copy with fields changed (what an older pinstt or a hand edit wrote)."""
    data = json.loads(src.read_text())
    data.update(changes)
    data["payload_sha256"] = payload_sha256(data)
    dst.write_text(json.dumps(data))
    return dst


# ----------------------------------------------------------------------------------------
# simulate
def test_simulate_refuses_the_certificate_of_another_tube(forged: Forged, tmp_path: Path) -> None:
    out = tmp_path / "out" / "rollout.mcap"
    res = invoke("simulate", forged.tube, "--certificate", forged.cert, "-o", out, *SIM)
    assert res.exit_code == 2, res.output
    line = said(res)
    assert f"error: {forged.cert}: not a certificate of {forged.tube}" in line
    assert f"it certifies tube {forged.cert_tube_sha[:12]}" in line  # both tubes by hash
    assert f"not this tube {forged.tube_sha[:12]}" in line
    assert f"pinstt verify {forged.tube}" in line  # and what to do
    assert not out.parent.exists()  # nothing was simulated or written


@pytest.mark.parametrize(
    ("changes", "expect"),
    [
        ({"tube_sha256": None}, "field 'tube_sha256' has the wrong type"),
        ({"schema_version": 1, "tube_sha256": None}, "schema_version 1 was written by an older"),
    ],
)
def test_simulate_refuses_a_certificate_that_names_no_tube(
    forged: Forged, tmp_path: Path, changes: dict[str, Any], expect: str
) -> None:
    """The measured hole: tube_sha256 null (an in-memory tube's certificate, or an older
    file) vouched for any tube."""
    cert = _as_old_certificate(forged.cert, tmp_path / "c.json", **changes)
    res = invoke("simulate", forged.tube, "--certificate", cert, "-o", tmp_path / "r.mcap", *SIM)
    assert res.exit_code == 2, res.output
    assert expect in said(res) and "pinstt verify TUBE" in said(res)
    assert not (tmp_path / "r.mcap").exists()


def test_a_certificate_without_checksum_is_refused(forged: Forged, tmp_path: Path) -> None:
    data = json.loads(forged.cert.read_text())
    del data["payload_sha256"]
    (tmp_path / "c.json").write_text(json.dumps(data))
    res = invoke("simulate", forged.tube, "--certificate", tmp_path / "c.json", *SIM)
    assert res.exit_code == 2 and "missing field 'payload_sha256'" in said(res), res.output


def test_the_log_never_says_certified_for_another_tube(forged: Forged, tmp_path: Path) -> None:
    """The certificate found next to the tube is advisory: a warning, and the log says
    for-another-tube; only the tube's own certificate makes it say certified."""
    tube = tmp_path / "tube.pt"
    shutil.copy(forged.tube, tube)
    shutil.copy(forged.cert, tmp_path / "certificate.json")
    res = invoke("simulate", tube, *SIM)
    assert res.exit_code in (0, 1), res.output
    assert f"not a certificate of this tube: it certifies tube {forged.cert_tube_sha[:12]}" in (
        said(res)
    )
    meta = read_rollouts(tmp_path / "rollout.mcap").metadata
    assert meta["certified"] == "false" and meta["certificate_status"] == "for-another-tube"
    assert meta["tube_sha256"] == forged.tube_sha != forged.cert_tube_sha
    own = verify(load_tube(tube))  # the tube's own certificate: honest, violated
    save_certificate(own, tmp_path / "certificate.json")
    invoke("simulate", tube, *SIM)
    meta = read_rollouts(tmp_path / "rollout.mcap").metadata
    assert meta["certified"] == "false" and meta["certificate_status"] == "violated"


# ----------------------------------------------------------------------------------------
# report
def test_report_marks_another_tubes_certificate_in_red(forged: Forged, tmp_path: Path) -> None:
    out = tmp_path / "rep"
    res = invoke("report", "--tube", forged.tube, "--certificate", forged.cert, "-o", out,
                 "--no-figures")  # fmt: skip
    assert res.exit_code == 0, res.output
    line = said(res)
    assert "not certified for this tube" in line and "· certified" not in line
    assert f"it certifies tube {forged.cert_tube_sha[:12]}" in line
    html = (out / "report.html").read_text()
    assert "<p class='warn' style='color:#b00020'>NOT CERTIFIED FOR THIS TUBE: " in html
    assert "NOT CERTIFIED FOR THIS TUBE (the file says CERTIFIED)" in html
    assert "headline bad" in html
    md = (out / "report.md").read_text()
    assert "NOT CERTIFIED FOR THIS TUBE" in md and "(min proved margin" not in md


def test_report_with_the_tubes_own_certificate_says_certified(tmp_path: Path) -> None:
    tube = straight_tube(make_spec())
    path = save_tube(tube, tmp_path / "tube.pt")
    save_certificate(verify(tube), tmp_path / "certificate.json")
    res = invoke("report", tmp_path, "--no-figures")
    assert res.exit_code == 0, res.output
    assert "not certified" not in said(res) and "certified (min proved margin" in said(res)
    assert load_certificate(tmp_path / "certificate.json").tube_sha256 == load_tube(path).sha256


def test_report_refuses_an_older_certificate_saying_how_to_reverify(
    forged: Forged, tmp_path: Path
) -> None:
    old = _as_old_certificate(forged.cert, tmp_path / "old.json", schema_version=1)
    res = invoke("report", "--tube", forged.tube, "--certificate", old, "-o", tmp_path / "r")
    assert res.exit_code == 2, res.output
    assert "older pinstt" in said(res) and "pinstt verify TUBE" in said(res)


# ----------------------------------------------------------------------------------------
# pinstt run
SPEC = """\
version: 1
name: chain
task:
  horizon: 2.0
  workspace: {box: {lower: [0, 0], upper: [4, 4]}}
  start: {center: [0.5, 0.5], radius: 0.3}
  target: {center: [3.5, 3.5], radius: 0.3}
  min_radius: 0.1
tube: {hidden: [8], epochs: 300}
system: {plant: single_integrator}
simulation: {dt: 0.02, rollouts: 1}
"""


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    base = tmp_path_factory.mktemp("chain")
    spec = base / "chain.yaml"
    spec.write_text(SPEC)
    record = run_pipeline(spec, base / "run", figures=False)
    assert record.ok, record.to_json()
    return spec, base / "run"


def test_run_verifies_again_when_its_certificate_is_not_this_tubes(
    run_dir: tuple[Path, Path], tmp_path: Path
) -> None:
    """A folder whose run.json vouches for certificate.json (an older pinstt's, or one of
    another tube): the verify stage is not skipped, and the log is this tube's."""
    spec, src = run_dir
    for i, changes in enumerate(({"schema_version": 1}, {"tube_sha256": "0" * 64})):
        run = tmp_path / str(i) / "run"
        shutil.copytree(src, run)
        cert = run / "certificate.json"
        _as_old_certificate(cert, cert, **changes)
        data = json.loads((run / "run.json").read_text())
        for stage in data["stages"]:
            if stage["name"] == "verify":
                stage["outputs"]["certificate.json"] = file_sha256(cert)
        (run / "run.json").write_text(json.dumps(data))
        lines: list[str] = []
        record = run_pipeline(spec, run, figures=False, log=lines.append)
        assert record.ok and not record.stage("verify").skipped, lines
        assert any(line.startswith("verify: verifying again: ") for line in lines), lines
        fresh = load_certificate(cert)
        assert fresh.tube_sha256 == load_tube(run / "tube.pt").sha256
        assert fresh.spec_sha256 == spec_sha256(load_tube(run / "tube.pt").spec)


def test_run_compares_the_folders_tube_with_the_spec_file_it_was_given(
    run_dir: tuple[Path, Path], tmp_path: Path
) -> None:
    """A tube.pt of another spec, with run.json patched to vouch for it, is refused."""
    spec, src = run_dir
    run = tmp_path / "run"
    shutil.copytree(src, run)
    save_tube(straight_tube(make_spec()), run / "tube.pt")
    data = json.loads((run / "run.json").read_text())
    for stage in data["stages"]:
        if stage["name"] == "train":
            stage["outputs"]["tube.pt"] = file_sha256(run / "tube.pt")
    (run / "run.json").write_text(json.dumps(data))
    res = invoke("run", spec, "-o", run, "-q", "--no-figures")
    assert res.exit_code == 2, res.output
    assert "checkpoint was trained for spec" in said(res)


def _planted(spec_file: Path, tube_pt: Path, out: Path) -> Path:
    """``spec_file`` with an obstacle planted where the tube is at t = 1 s, written to ``out``."""
    import numpy as np
    import yaml

    c, _ = load_tube(tube_pt).evaluate(np.array([1.0]))
    raw = yaml.safe_load(spec_file.read_text())
    raw["task"]["obstacles"] = [
        {"name": "planted", "ball": {"center": c[0].tolist(), "radius": 0.2}}
    ]
    out.write_text(yaml.safe_dump(raw, sort_keys=False))
    return out


def _report_of_a_copy(src: Path, tmp: Path) -> Path:
    """A copy of the run folder whose run.json names a copy of its spec file."""
    run = tmp / "run"
    shutil.copytree(src, run)
    data = json.loads((run / "run.json").read_text())
    shutil.copy(data["spec_path"], tmp / "spec.yaml")
    data["spec_path"] = data["spec_file"] = str(tmp / "spec.yaml")
    (run / "run.json").write_text(json.dumps(data))
    return run


def test_report_says_when_the_runs_spec_file_was_edited_since(
    run_dir: tuple[Path, Path], tmp_path: Path
) -> None:
    """The run's spec file edited in place after the run (an obstacle on the tube's path): the
    report warns and never names the edited file as the spec it shows and certifies."""
    run = _report_of_a_copy(run_dir[1], tmp_path)
    res = invoke("report", run, "--no-figures")
    assert res.exit_code == 0 and "warning" not in said(res), res.output
    assert "changed since this run" not in (run / "report.md").read_text()
    spec = _planted(tmp_path / "spec.yaml", run / "tube.pt", tmp_path / "spec.yaml")
    res = invoke("report", run, "--no-figures")
    assert res.exit_code == 0, res.output
    assert f"the spec file {spec} now holds another spec" in said(res)
    assert f"`pinstt run {spec}` again" in said(res)
    md = (run / "report.md").read_text()
    assert f"spec {spec} (changed since this run: not the spec shown)" in md
    assert "WARNING: artifacts do not belong together" in md
    bad = invoke("verify", run / "tube.pt", "--spec", spec, "-o", tmp_path / "c.json")
    assert bad.exit_code == 2  # the edited file is not the tube's spec: the report's is


def test_report_checks_the_spec_file_the_run_resolved_not_one_found_from_here(
    run_dir: tuple[Path, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """run.json keeps spec_path as typed (``spec.yaml``) and, since schema 5, spec_file as
    resolved then: reported from another folder holding an unrelated spec.yaml, no tamper
    warning (review F5: there was one); the real file edited, reported from there, a warning
    (there was none). An older run.json (no spec_file) with a relative path is checked only
    when the file found from here is the run's spec; otherwise a note says it could not be."""
    from pinstt_cli.pipeline import load_artifacts

    run = _report_of_a_copy(run_dir[1], tmp_path)
    data = json.loads((run / "run.json").read_text())
    assert data["schema_version"] == 5 and Path(data["spec_file"]).is_absolute()
    data["spec_path"] = "spec.yaml"
    (run / "run.json").write_text(json.dumps(data))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    _planted(tmp_path / "spec.yaml", run / "tube.pt", elsewhere / "spec.yaml")  # unrelated
    monkeypatch.chdir(elsewhere)
    art = load_artifacts(run)
    assert art.warnings == [] and art.run is not None and art.run["spec_path"] == "spec.yaml"
    old = {k: v for k, v in data.items() if k != "spec_file"}
    (run / "run.json").write_text(json.dumps({**old, "schema_version": 4}))
    art = load_artifacts(run)  # the older record: that spec.yaml proves nothing
    assert art.warnings == [] and any("could not be checked" in m for m in art.missing)
    assert art.run is not None and "not checked" in art.run["spec_path"]
    shutil.copy(tmp_path / "spec.yaml", elsewhere / "spec.yaml")  # the run's spec found here
    art = load_artifacts(run)
    assert art.warnings == [] and art.missing == [] and art.run["spec_path"] == "spec.yaml"
    (run / "run.json").write_text(json.dumps(data))
    _planted(tmp_path / "spec.yaml", run / "tube.pt", tmp_path / "spec.yaml")  # edited
    (elsewhere / "spec.yaml").unlink()
    art = load_artifacts(run)
    assert any(f"the spec file {tmp_path / 'spec.yaml'} now holds" in w for w in art.warnings)
    assert art.run is not None and art.run["spec_path"].startswith("spec.yaml (changed since")


def test_report_never_counts_rollouts_of_another_tube_or_spec(
    run_dir: tuple[Path, Path], tmp_path: Path
) -> None:
    """tube.pt replaced by the same weights under a spec with an obstacle on its path: the
    log's rollouts are of another tube, so no "rollouts satisfy the task" for the task shown;
    without a tube, a log of another spec than --spec's likewise."""
    from pinstt_cli.pipeline import load_artifacts
    from pinstt_cli.spec import load_spec

    src = run_dir[1]
    own = load_artifacts(src)
    assert own.warnings == [] and own.rollouts is not None
    run = _report_of_a_copy(src, tmp_path)
    planted = _planted(tmp_path / "spec.yaml", run / "tube.pt", tmp_path / "planted.yaml")
    save_tube(load_tube(run / "tube.pt").with_spec(load_spec(planted)), run / "tube.pt")
    art = load_artifacts(run)
    assert art.rollouts is None and any(m.endswith("(stale)") for m in art.missing)
    res = invoke("report", run, "--no-figures")
    assert res.exit_code == 0, res.output
    assert "were made with another tube" in said(res) and "rollouts satisfy" not in said(res)
    md = (run / "report.md").read_text()
    headline = next(line for line in md.splitlines() if line.startswith("**"))
    assert "satisfy" not in headline and "not certified for this tube" in headline
    assert "not counted as satisfying this task" in md
    for spec, stale in ((tmp_path / "spec.yaml", False), (planted, True)):
        art = load_artifacts(rollout=src / "rollout.mcap", spec=spec)
        assert (art.rollouts is None) is stale, art.warnings
        assert any("were made for another spec" in w for w in art.warnings) is stale
    # the log rewritten without its tube hash (review F1: it was taken as this tube's, and
    # the headline said "1/1 rollouts satisfy the task"); without its spec hash, tube-less
    _without(src / "rollout.mcap", run / "rollout.mcap", "tube_sha256")
    art = load_artifacts(run)
    assert art.rollouts is None and any(m.endswith("(stale)") for m in art.missing)
    res = invoke("report", run, "--no-figures")
    assert "record no tube hash" in said(res) and "rollouts satisfy" not in said(res)
    md = (run / "report.md").read_text()
    headline = next(line for line in md.splitlines() if line.startswith("**"))
    assert "satisfy" not in headline
    stripped = _without(src / "rollout.mcap", tmp_path / "nospec.mcap", "spec_sha256")
    for spec in (tmp_path / "spec.yaml", planted):
        art = load_artifacts(rollout=stripped, spec=spec)
        assert art.rollouts is None and any("record no spec hash" in w for w in art.warnings)
    # with its own tube, the tube hash (which covers the spec) ties it: still counted
    assert load_artifacts(src, rollout=stripped).warnings == []


def _without(log: Path, out: Path, *keys: str) -> Path:
    """A copy of the MCAP ``log`` whose metadata lacks ``keys`` (what another writer, or a
    hand edit, could leave)."""
    from mcap.records import Attachment, Channel, Header, Message, Metadata, Schema
    from mcap.stream_reader import StreamReader
    from mcap.writer import Writer

    schemas: dict[int, int] = {}
    channels: dict[int, int] = {}
    with open(log, "rb") as f, open(out, "wb") as g:
        w = Writer(g)
        for r in StreamReader(f).records:
            if isinstance(r, Header):
                w.start(r.profile, r.library)
            elif isinstance(r, Schema) and r.id not in schemas:
                schemas[r.id] = w.register_schema(r.name, r.encoding, r.data)
            elif isinstance(r, Channel) and r.id not in channels:
                sid = schemas.get(r.schema_id, 0)
                channels[r.id] = w.register_channel(r.topic, r.message_encoding, sid, r.metadata)
            elif isinstance(r, Message):
                w.add_message(channels[r.channel_id], r.log_time, r.data, r.publish_time)
            elif isinstance(r, Attachment):
                w.add_attachment(r.create_time, r.log_time, r.name, r.media_type, r.data)
            elif isinstance(r, Metadata):
                w.add_metadata(r.name, {k: v for k, v in r.metadata.items() if k not in keys})
        w.finish()
    return out


# ----------------------------------------------------------------------------------------
# internal errors: exit 70, one line, the traceback in the temporary folder
def _deliberate_failure(*_args: Any, **_kwargs: Any) -> Any:
    raise RuntimeError("deliberate failure\nin two lines")


def _saved_traceback(stderr: str, tmp: Path, where: str = "_deliberate_failure") -> Path:
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert len(lines) == 1, stderr  # one line
    m = re.fullmatch(
        r"internal error: RuntimeError: deliberate failure in two lines \(a bug in pinstt\); "
        r"traceback saved to (\S+)",
        lines[0],
    )
    assert m, lines[0]
    path = Path(m.group(1))
    assert path.parent == tmp and path.name.startswith("pinstt-internal-error-")
    text = path.read_text()
    assert "Traceback (most recent call last)" in text and where in text
    return path


def test_an_internal_error_exits_70_with_one_line_and_the_traceback_in_tmp(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    monkeypatch.setattr("pinstt_cli.proof.verification.verify", _deliberate_failure)
    tube = straight_tube(make_spec(), {"training": {"converged": True}})
    path = save_tube(tube, tmp_path / "t" / "tube.pt")
    res = CliRunner().invoke(app, ["verify", str(path)])
    assert res.exit_code == EXIT_INTERNAL == 70, res.output
    assert "internal error" not in res.stdout
    _saved_traceback(res.stderr, tmp)
    assert sorted(p.name for p in path.parent.iterdir()) == ["tube.pt"]


def test_an_internal_error_in_a_run_exits_70_and_leaves_no_stray_file(
    run_dir: tuple[Path, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """`pinstt run` with simulate replaced by a deliberate failure: exit 70, one line, the
    traceback in the temporary folder, the run recorded as an error, no stray file. In this
    process, as the verify case above (issue 23: a process of its own was 0.7 s of CPU; the
    exit code is the SystemExit's, what the entry point passes on)."""
    spec, src = run_dir
    run = tmp_path / "run"
    shutil.copytree(src, run)
    (run / "rollout.mcap").unlink()  # the simulate stage must run
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    monkeypatch.setattr("pinstt_cli.sim.simulation.simulate", _deliberate_failure)
    before = sorted(p.name for p in run.iterdir())
    res = CliRunner().invoke(app, ["run", str(spec), "-o", str(run), "-q", "--no-figures"])
    assert res.exit_code == EXIT_INTERNAL == 70, res.output
    assert "Traceback" not in res.stdout
    _saved_traceback(res.stderr, tmp)
    record = load_run(run / "run.json")
    assert record.status == "error" and record.exit_code == 70
    assert "internal error (RuntimeError" in record.stage("simulate").message
    after = sorted(p.name for p in run.iterdir())
    assert after == [n for n in before if n != "rollout.mcap"]  # nothing new: no lock, no log


# ----------------------------------------------------------------------------------------
# one run per folder: a real first process, the second run refused
HOLD = """\
import pathlib, sys, time
import pinstt_cli.pipeline.stages as stages
real, release = stages._STAGE_FUNCS["train"], pathlib.Path(sys.argv[1])
def held(*args, **kwargs):  # the train stage (called when skipped too) waits until released
    while not release.exists():
        time.sleep(0.02)
    return real(*args, **kwargs)
stages._STAGE_FUNCS["train"] = held
from pinstt_cli.cli import app
app(sys.argv[2:], prog_name="pinstt")
"""


def test_a_second_run_on_the_same_folder_is_refused_at_once(
    run_dir: tuple[Path, Path], tmp_path: Path
) -> None:
    """A first run is held in its train stage (HOLD, until released) and must hold the
    folder's lock there; a second ``pinstt run`` on the folder exits 2 at once, naming the
    first's pid, and leaves it be. The folder is a copy of a finished run (its stages are up
    to date): the train stage is called when skipped too, so the lock is checked to cover it
    without the first run training again (issue 23: it trained, verified and simulated the
    spec anew, 4 s of CPU). A run that took the lock only around a later stage fails here."""
    spec, src = run_dir
    run, release = tmp_path / "run", tmp_path / "release"
    shutil.copytree(src, run)
    args = ["run", str(spec), "-o", str(run), "-q", "--no-figures"]
    env = {**os.environ, "TMPDIR": str(tmp_path)}  # a traceback file, if any, stays here
    first = subprocess.Popen(
        [sys.executable, "-c", HOLD, str(release), *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    try:
        lock = run / ".run.lock"
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            if lock.is_file() and lock.read_text().strip() == str(first.pid):
                break
            assert first.poll() is None, first.communicate()
            time.sleep(0.05)
        else:
            pytest.fail("the first run never took the folder's lock")
        # the second run in this process: the lock is the first process's, this one is another
        # (an interpreter start is 0.5 s of CPU; the first run is the real other process)
        second = CliRunner().invoke(app, args)
        assert second.exit_code == 2, second.output
        assert f"error: run folder {run} is in use (pid {first.pid})" in second.stderr
        assert "Traceback" not in second.output, second.output
        assert second.exception is None or isinstance(second.exception, SystemExit)
        # at once: the first run holds the lock until released, so a second run that waited
        # for it would never return (the test would hang until pytest's or CI's timeout)
        assert first.poll() is None  # the first run is still going, untouched
    finally:
        release.write_text("go")
        stdout, stderr = first.communicate(timeout=300)
    assert first.returncode == 0, stdout + stderr
    assert not (run / ".run.lock").exists()  # no stray files in the run folder
    names = sorted(p.name for p in run.iterdir())
    assert names == sorted(
        ["run.json", "tube.pt", "certificate.json", "rollout.mcap", "report.html", "report.md"]
    ), names


# ----------------------------------------------------------------------------------------
# rollout logs: schema_version 2 names the tube by content, 1 by the checkpoint file
def test_report_checks_a_logs_tube_by_the_hash_its_version_used(
    forged: Forged, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from pinstt_cli.outputs import mcap_log
    from pinstt_cli.pipeline import load_artifacts
    from pinstt_cli.sim.simulation import simulate

    tube = load_tube(forged.tube)
    ro = simulate(tube, tube.spec, rollouts=1, dt=0.05)
    new = mcap_log.write_rollouts(tmp_path / "new.mcap", ro, tube)
    assert read_rollouts(new).metadata["tube_sha256"] == tube.sha256
    assert load_artifacts(tube=forged.tube, rollout=new).warnings == []
    monkeypatch.setattr(mcap_log, "SCHEMA_VERSION", 1)  # what an older pinstt wrote
    old = mcap_log.write_rollouts(
        tmp_path / "old.mcap", ro, tube, tube_sha256=file_sha256(forged.tube)
    )
    assert read_rollouts(old).metadata["schema_version"] == "1"  # still read
    assert load_artifacts(tube=forged.tube, rollout=old).warnings == []
    other = mcap_log.write_rollouts(tmp_path / "other.mcap", ro, tube, tube_sha256="0" * 64)
    (warning,) = load_artifacts(tube=forged.tube, rollout=other).warnings
    assert "made with another tube" in warning


def test_the_exit_code_contract_lists_internal_errors() -> None:
    root = Path(__file__).resolve().parent.parent
    readme = " ".join((root / "README.md").read_text().split())
    assert "70 for an internal error (a bug in pinstt" in readme
    errors = (root / "docs" / "errors.md").read_text()
    assert "| `70` | Internal error" in errors and "## Internal errors (exit 70)" in errors
    assert "`internal error: MESSAGE (a bug in pinstt); traceback saved to PATH`" in errors
    assert "`run folder DIR is in use (pid N)`" in errors
    res = invoke("--help")
    assert "70 internal error" in said(res)
