"""``pinstt run`` / ``pinstt report`` end to end on a tiny spec (2 s horizon, dt 0.01, 1 rollout).

One real run is shared by the module (train, verify, simulate, report with every figure); the
other tests copy its folder and rerun what they change, mostly with ``figures=False``.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

import pytest
from figure_helpers import stand_in_png
from typer.testing import CliRunner

from pinstt_cli.cli import app
from pinstt_cli.errors import InputError
from pinstt_cli.learn.checkpoint import file_sha256, load_tube
from pinstt_cli.outputs.mcap_log import read_rollouts as read_log
from pinstt_cli.pipeline import (
    FIGURE_KEYS,
    STAGES,
    default_run_dir,
    generate_report,
    load_run,
    run_pipeline,
)
from pinstt_cli.pipeline.lock import folder_lock
from pinstt_cli.proof.certificate import payload_sha256
from pinstt_cli.spec import load_spec, spec_sha256

TINY = """\
version: 1
name: tiny
task:
  horizon: 2.0
  workspace:
    box: {lower: [0, 0], upper: [4, 4]}
  start: {center: [0.5, 0.5], radius: 0.3}
  target: {center: [3.5, 3.5], radius: 0.3}
  min_radius: 0.1
  obstacles:
    - name: bob
      ball: {center: [2.0, 2.0], radius: 0.4}
      motion:
        oscillate: {axis: 1, amplitude: 0.3, period: 2.0}
tube:
  hidden: [16, 16]
  epochs: 400
system:
  plant: single_integrator
  disturbance: {kind: constant, bound: 0.05}
simulation:
  dt: 0.01
  rollouts: 1
"""
ARTIFACTS = ("tube.pt", "certificate.json", "rollout.mcap", "report.html", "report.md", "run.json")


@pytest.fixture(scope="module")
def first(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, list[str], object]:
    """(spec path, run folder, log lines, RunRecord) of one complete run with every figure."""
    base = tmp_path_factory.mktemp("pipeline")
    spec = base / "tiny.yaml"
    spec.write_text(TINY)
    lines: list[str] = []
    record = run_pipeline(spec, base / "run", log=lines.append)
    return spec, base / "run", lines, record


def copy_run(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


def statuses(record: object) -> dict[str, tuple[str, bool]]:
    return {s.name: (s.status, s.skipped) for s in record.stages}


def test_first_run_writes_every_artifact(first: tuple) -> None:
    spec_path, out, _lines, record = first
    assert record.ok and record.exit_code == 0
    assert statuses(record) == {name: ("ok", False) for name in STAGES}
    for name in ARTIFACTS:
        assert (out / name).is_file(), name
    cert = json.loads((out / "certificate.json").read_text())
    assert cert["status"] == "certified"
    assert cert["tube_sha256"] == load_tube(out / "tube.pt").sha256
    meta = read_log(out / "rollout.mcap").metadata
    assert meta["tube_sha256"] == cert["tube_sha256"] and meta["certified"] == "true"
    # no stray files: the run lock went away with the run
    assert sorted(p.name for p in out.iterdir() if p.name.startswith(".")) == []


def test_the_certificate_training_proved_is_the_one_verify_writes(
    first: tuple, tmp_path: Path
) -> None:
    """The verify stage takes training's proof of the very tube (same content hash): its file
    is byte for byte what proving the saved tube again writes."""
    from pinstt_cli.proof.certificate import save_certificate
    from pinstt_cli.proof.verification import verify

    _spec, out, _lines, _record = first
    save_certificate(verify(load_tube(out / "tube.pt")), tmp_path / "again.json")
    assert (tmp_path / "again.json").read_bytes() == (out / "certificate.json").read_bytes()


def test_run_json_records_inputs_outputs_status_and_time(first: tuple) -> None:
    spec_path, out, _lines, record = first
    data = json.loads((out / "run.json").read_text())
    assert data["schema_version"] == 5 and data["status"] == "ok" and data["exit_code"] == 0
    assert data["spec_file"] == str(Path(spec_path).resolve())  # as typed: spec_path
    assert [s["name"] for s in data["stages"]] == list(STAGES)
    sha = spec_sha256(load_spec(spec_path))
    assert data["spec_sha256"] == sha
    by = {s["name"]: s for s in data["stages"]}
    tube_sha = file_sha256(out / "tube.pt")
    assert by["train"]["inputs"]["spec"] == sha
    assert by["train"]["outputs"] == {"tube.pt": tube_sha}
    assert by["verify"]["inputs"]["tube.pt"] == tube_sha
    assert by["simulate"]["inputs"]["tube.pt"] == tube_sha
    assert by["verify"]["outputs"] == {"certificate.json": file_sha256(out / "certificate.json")}
    assert by["simulate"]["outputs"] == {"rollout.mcap": file_sha256(out / "rollout.mcap")}
    for name in ("tube.pt", "certificate.json", "rollout.mcap"):
        assert by["report"]["inputs"][name] == file_sha256(out / name)
    assert by["report"]["outputs"]["report.html"] == file_sha256(out / "report.html")
    for s in data["stages"]:
        assert s["status"] == "ok" and s["skipped"] is False
        assert s["elapsed_s"] > 0 and s["started_at"]
    assert by["verify"]["summary"]["status"] == "certified"
    assert by["simulate"]["summary"]["all_satisfied"] is True
    assert load_run(out / "run.json").to_dict() == record.to_dict()  # the file is the record


def test_html_contains_every_figure(first: tuple) -> None:
    _spec, out, _lines, _record = first
    html = (out / "report.html").read_text()
    for key in FIGURE_KEYS:
        assert f"id='fig-{key}'" in html, key
        assert (out / "figures" / f"{key}.png").is_file()
    assert "data:image/gif;base64," in html and (out / "figures" / "frames.gif").is_file()
    assert not re.search(r"(src|href)=['\"]?(https?:|file:|figures/)", html)  # self-contained
    md = (out / "report.md").read_text()
    for key in FIGURE_KEYS:
        assert f"(figures/{key}.png)" in md
    assert "certified" in md and "1/1 rollouts satisfy the task" in md


def test_second_run_skips_every_stage(first: tuple) -> None:
    spec_path, out, _lines, _record = first
    before = {name: (out / name).stat().st_mtime_ns for name in ARTIFACTS[:-1]}
    lines: list[str] = []
    record = run_pipeline(spec_path, out, log=lines.append)
    assert record.exit_code == 0
    assert statuses(record) == {name: ("ok", True) for name in STAGES}
    assert [ln.split(":")[0] for ln in lines if "skipped (inputs unchanged" in ln] == list(STAGES)
    assert {name: (out / name).stat().st_mtime_ns for name in ARTIFACTS[:-1]} == before
    assert all(s["skipped"] for s in json.loads((out / "run.json").read_text())["stages"])


def test_force_reruns_every_stage(first: tuple, tmp_path: Path) -> None:
    spec_path, out, _lines, _record = first
    run = copy_run(out, tmp_path / "run")
    record = run_pipeline(spec_path, run, force=True, figures=False)
    assert statuses(record) == {name: ("ok", False) for name in STAGES}
    assert record.force and json.loads((run / "run.json").read_text())["force"] is True


def test_changed_spec_reruns_everything(first: tuple, tmp_path: Path) -> None:
    _spec, out, _lines, _record = first
    run = copy_run(out, tmp_path / "run")
    changed = tmp_path / "tiny.yaml"
    changed.write_text(TINY.replace("rollouts: 1", "rollouts: 1\n  seed: 7"))
    record = run_pipeline(changed, run, figures=False)
    assert statuses(record) == {name: ("ok", False) for name in STAGES}
    assert record.stage("train").inputs["spec"] == spec_sha256(load_spec(changed))
    cert = json.loads((run / "certificate.json").read_text())
    assert cert["tube_sha256"] == load_tube(run / "tube.pt").sha256
    assert cert["spec_sha256"] == spec_sha256(load_spec(changed))


def test_an_edited_output_is_not_trusted(first: tuple, tmp_path: Path) -> None:
    """Only the stage whose output changed, and the report that reads it, run again."""
    spec_path, out, _lines, _record = first
    run = copy_run(out, tmp_path / "run")
    cert = run / "certificate.json"
    cert.write_text(cert.read_text().replace('"certified"', '"violated"', 1))
    record = run_pipeline(spec_path, run, figures=False)
    assert statuses(record) == {
        "train": ("ok", True),
        "verify": ("ok", False),
        "simulate": ("ok", True),
        "report": ("ok", False),
    }
    assert json.loads(cert.read_text())["status"] == "certified"


def test_a_corrupt_run_json_means_everything_reruns(first: tuple, tmp_path: Path) -> None:
    spec_path, out, _lines, _record = first
    run = copy_run(out, tmp_path / "run")
    (run / "run.json").write_text("{not json")
    lines: list[str] = []
    record = run_pipeline(spec_path, run, log=lines.append, figures=False)
    assert any("ignoring the previous run record" in ln for ln in lines)
    assert not any(s.skipped for s in record.stages)


def test_failed_training_stops_and_still_reports(tmp_path: Path) -> None:
    spec = tmp_path / "fail.yaml"
    spec.write_text(TINY.replace("epochs: 400", "epochs: 1"))
    result = CliRunner().invoke(app, ["run", str(spec), "--out", str(tmp_path / "run"),
                                      "--no-figures", "--quiet", "--no-route"])  # fmt: skip
    assert result.exit_code == 1, result.output
    data = json.loads((tmp_path / "run" / "run.json").read_text())
    st = {s["name"]: s["status"] for s in data["stages"]}
    assert st == {"train": "failed", "verify": "not_run", "simulate": "not_run", "report": "ok"}
    assert data["status"] == "failed" and data["exit_code"] == 1
    assert not (tmp_path / "run" / "certificate.json").exists()
    html = (tmp_path / "run" / "report.html").read_text()
    assert "NOT converged" in html and "certificate: stage verify: not_run" in html
    # running again retries the failed stage (it never succeeded), not skipping it
    again = run_pipeline(spec, tmp_path / "run", figures=False, route=False)
    assert again.stage("train").skipped is False and again.exit_code == 1


def test_report_from_a_folder_with_only_a_tube(
    first: tuple, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """pinstt report on a folder with only tube.pt: what is missing, and the figures a tube
    alone gives (built, and given their digests: figure_helpers.stand_in_png; without a
    certificate and rollouts each draws a part of what the first run's report renders)."""
    stand_in_png(monkeypatch)
    _spec, out, _lines, _record = first
    only = tmp_path / "only"
    only.mkdir()
    shutil.copy(out / "tube.pt", only / "tube.pt")
    result = CliRunner().invoke(app, ["report", str(only), "--no-animation"])
    assert result.exit_code == 0, result.output
    said = " ".join(result.output.split())
    assert "missing: certificate:" in said and "missing: rollouts:" in said  # piped: plain lines
    html = (only / "report.html").read_text()
    assert "Not available" in html and "rollout.mcap not found" in html
    for key in ("overview", "tube", "clearance", "loss"):
        assert f"id='fig-{key}'" in html
    assert "id='fig-e1'" not in html
    assert "certificate.json not found" in (only / "report.md").read_text()


def test_report_refuses_to_pass_off_another_tubes_certificate(first: tuple, tmp_path: Path) -> None:
    _spec, out, _lines, _record = first
    other = copy_run(out, tmp_path / "other")
    cert = json.loads((other / "certificate.json").read_text())
    cert["tube_sha256"] = "0" * 64
    cert["payload_sha256"] = payload_sha256(cert)  # a genuine certificate of another tube
    (other / "certificate.json").write_text(json.dumps(cert))
    rep, _files = generate_report(other, figures=False)
    assert rep.ok is False and rep.warnings
    assert "not certified for this tube" in rep.warnings[0]
    assert "it certifies tube 000000000000" in rep.warnings[0]
    assert "certified" not in rep.headline.replace("not certified for this tube", "")
    html = (other / "report.html").read_text()
    assert "WARNING" in html and "class='warn'" in html and "NOT CERTIFIED FOR THIS TUBE" in html
    assert "NOT CERTIFIED FOR THIS TUBE (the file says CERTIFIED)" in html  # status row


def test_bad_input_exits_2_without_traceback(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text(TINY.replace("horizon: 2.0", "horizon: -2.0"))
    result = CliRunner().invoke(app, ["run", str(bad), "--out", str(tmp_path / "run")])
    assert result.exit_code == 2
    assert "Traceback" not in result.output and "task.horizon" in result.output
    assert not (tmp_path / "run").exists()
    result = CliRunner().invoke(app, ["report"])
    assert result.exit_code == 2 and "nothing to report" in result.output
    result = CliRunner().invoke(app, ["report", "--tube", str(tmp_path / "nope.pt")])
    assert result.exit_code == 2 and "no such tube file" in result.output
    out = tmp_path / "never" / "made"
    args = ["report", "--certificate", str(tmp_path / "nope.json"), "--spec", str(bad)]
    result = CliRunner().invoke(app, [*args, "--out", str(out)])
    assert result.exit_code == 2 and "Traceback" not in result.output, result.output
    assert not (tmp_path / "never").exists()  # bad input creates no output folder


def test_default_run_folder_is_one_safe_name(tmp_path: Path) -> None:
    spec = tmp_path / "my spec.yaml"
    spec.write_text(TINY.replace("name: tiny", "name: ../omni bot/x"))
    assert default_run_dir(load_spec(spec), spec) == Path("runs/omni-bot-x")
    spec.write_text(TINY.replace("name: tiny\n", ""))
    assert default_run_dir(load_spec(spec), spec) == Path("runs/my-spec")


def test_one_run_per_folder_at_a_time(first: tuple, tmp_path: Path) -> None:
    """In one process (tests/test_trust_chain.py has two real ones): the folder's lock names
    its owner; it is gone after the run, and a stale file of a killed run does not block."""
    spec_path, out, _lines, _record = first
    run = copy_run(out, tmp_path / "run")
    with folder_lock(run):
        said = f"run folder {run} is in use (pid {os.getpid()})"
        with pytest.raises(InputError, match=re.escape(said)):
            run_pipeline(spec_path, run, figures=False)
    assert not (run / ".run.lock").exists()
    (run / ".run.lock").write_text("12345\n")  # left by a run killed with SIGKILL: no lock held
    assert run_pipeline(spec_path, run, figures=False).ok
    assert not (run / ".run.lock").exists()


def test_cli_run_says_what_it_skipped(first: tuple) -> None:
    spec_path, out, _lines, _record = first
    result = CliRunner().invoke(app, ["run", str(spec_path), "--out", str(out), "--quiet"])
    assert result.exit_code == 0, result.output
    assert result.output.count("skipped (inputs unchanged") == len(STAGES)
    assert str(out / "report.html") in result.output.replace("\n", "")
    # each skipped stage says once what its run found: on its skip line, not again below
    record = json.loads((out / "run.json").read_text())
    for stage in record["stages"]:
        if stage["message"]:
            assert result.output.count(stage["message"][:40]) == 1, stage["name"]


CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
# before the page's own scripts: count console errors and uncaught errors; after load: count
# the images and those that did not load, and write both into the DOM that --dump-dom prints
PROBE_HEAD = """<script>window.__errors = [];
const __err = console.error.bind(console);
console.error = (...a) => { window.__errors.push(a.map(String).join(' ')); __err(...a); };
window.addEventListener('error', e => window.__errors.push(String(e.message || e.type)), true);
</script>"""
PROBE_TAIL = """<script>window.addEventListener('load', () => {
const imgs = [...document.images];
const bad = imgs.filter(i => !(i.complete && i.naturalWidth > 0)).map(i => i.alt);
const out = document.createElement('pre'); out.id = 'pinstt-probe';
out.textContent = JSON.stringify({images: imgs.length, broken: bad, errors: window.__errors});
document.body.appendChild(out); });</script>"""


def _chromium(*args: str, profile: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
         "--no-first-run", "--disable-background-networking", "--disable-component-update",
         "--disable-sync", f"--user-data-dir={profile}", *args],
        check=True, capture_output=True, text=True, timeout=120,
        env={**os.environ, "HOME": profile},
    )  # fmt: skip


def test_chromium_renders_the_report(first: tuple, tmp_path: Path) -> None:
    """Load report.html headless, as a person would open it: every image loads, no console
    error, and the screenshot is not blank. CI (.ci/run installs Debian's chromium) fails
    without Chromium; elsewhere the test skips and says how to install it. One Chromium
    process prints the DOM and takes the screenshot (a second one cost 1.1 s of CPU): the
    page shot is the report with the probe's two scripts, which draw nothing, and its one
    line of results appended after the report's last section."""
    from PIL import Image, ImageStat

    if CHROMIUM is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is not installed in CI (.ci/run installs Debian's chromium)")
        pytest.skip("chromium is not installed: apt-get install chromium (CI installs it)")
    _spec, out, _lines, _record = first
    page = (out / "report.html").read_text(encoding="utf-8")
    probed = tmp_path / "probed.html"
    probed.write_text(
        page.replace("<head>", "<head>" + PROBE_HEAD, 1).replace("</body>", PROBE_TAIL + "</body>")
    )
    png = tmp_path / "report.png"
    with tempfile.TemporaryDirectory() as profile:
        dom = _chromium("--virtual-time-budget=20000", "--dump-dom", f"--screenshot={png}",
                        "--window-size=1280,2400", probed.as_uri(), profile=profile)  # fmt: skip
    found = re.search(r"<pre id=\"pinstt-probe\">(.*?)</pre>", dom.stdout, re.S)
    assert found, "the probe did not run: the page did not finish loading"
    probe = json.loads(found.group(1).replace("&quot;", '"').replace("&amp;", "&"))
    assert probe["images"] >= len(FIGURE_KEYS) - 2, probe  # figures (and the animation)
    assert probe["broken"] == [] and probe["errors"] == [], probe
    im = Image.open(png).convert("RGB")
    assert im.size == (1280, 2400)
    stat = ImageStat.Stat(im)
    assert max(stat.stddev) > 20  # figures and text, not an empty page
    # the first figure is drawn near the top: its region is far from uniform
    assert max(ImageStat.Stat(im.crop((0, 150, 1280, 800))).stddev) > 20


def test_a_proved_infeasible_task_ends_the_run_and_still_reports(tmp_path: Path) -> None:
    spec = tmp_path / "sealed.yaml"  # the deadline needs 10 m/s, L_c is 5 m/s
    spec.write_text(TINY.replace("horizon: 2.0", "horizon: 0.1"))
    result = CliRunner().invoke(app, ["run", str(spec), "--out", str(tmp_path / "run"),
                                      "--no-figures", "--quiet"])  # fmt: skip
    assert result.exit_code == 1, result.output
    data = json.loads((tmp_path / "run" / "run.json").read_text())
    assert data["status"] == "infeasible" and data["exit_code"] == 1
    train = next(s for s in data["stages"] if s["name"] == "train")
    assert train["summary"]["infeasible"] is True and "L_c" in train["summary"]["reason"]
    assert not (tmp_path / "run" / "tube.pt").exists()
    html = (tmp_path / "run" / "report.html").read_text()
    assert "infeasible (proved)" in html and "needs a speed of at least" in html
    assert "INFEASIBLE (proved)" in " ".join(result.output.split())


def test_a_rerun_report_reuses_its_figures_and_a_changed_input_redraws(
    first: tuple, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The report stage run again on unchanged inputs (here: its report.html lost) reads the
    figures of figures/manifest.json instead of drawing them; another input (the figures
    without the animation) draws them again: every figure goes through the renderer again
    (given its digest here, figure_helpers.stand_in_png: this part counts what is drawn, the
    first part compares the real PNG files)."""
    spec_path, out, _lines, _record = first
    run = copy_run(out, tmp_path / "run")
    before = {p.name: p.read_bytes() for p in (run / "figures").glob("*.png")}
    (run / "report.html").unlink()
    lines: list[str] = []
    record = run_pipeline(spec_path, run, log=lines.append)
    rep = record.stage("report")
    assert not rep.skipped and rep.summary["figures"] == len(before) >= 5
    assert rep.summary["figures_reused"] == len(before)
    assert any(ln.endswith(f"({len(before)} figures reused)") for ln in lines)
    assert {p.name: p.read_bytes() for p in (run / "figures").glob("*.png")} == before
    assert (run / "report.html").is_file() and (run / "figures" / "frames.gif").is_file()

    drawn: list[int] = []
    stand_in_png(monkeypatch, drawn)
    record = run_pipeline(spec_path, run, animate=False)
    assert record.stage("report").summary["figures_reused"] == 0
    assert len(drawn) == len(before)  # each figure drawn again, none read
    assert not (run / "figures" / "frames.gif").exists()
