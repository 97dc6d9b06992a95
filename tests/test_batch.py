"""pinstt batch: sweeps, the summary's boundaries, the run folders pinstt run makes, the index
and resuming, a crash, a timeout, Ctrl-C, and a Dask LocalCluster."""

from __future__ import annotations

import json
import multiprocessing
import re
import shutil
from pathlib import Path

import pytest
from batch_helpers import fake_worker
from sim_helpers import tiny_run_yaml
from typer.testing import CliRunner

from pinstt_cli.cli import app
from pinstt_cli.errors import InputError
from pinstt_cli.learn.checkpoint import load_tube
from pinstt_cli.pipeline import load_run, run_pipeline
from pinstt_cli.pipeline.batch import (
    append_record,
    find_specs,
    make_jobs,
    parse_sweep,
    read_index,
    run_batch,
    summarize,
    summary_lines,
)
from pinstt_cli.spec import load_spec, spec_sha256

H2 = "task.horizon=2"  # the certified variant's folder name


def batch(*args: str) -> tuple[int, dict]:
    result = CliRunner().invoke(app, ["batch", *args, "--json"])
    assert "Traceback" not in result.stdout + result.stderr
    return result.exit_code, json.loads(result.stdout)


# ----------------------------------------------------------------------------------------
# sweeps and the summary: pure
def test_sweep_values_and_refusals() -> None:
    s = parse_sweep("tube.lipschitz.center=0.4:1.2:0.1")
    assert s.path == "tube.lipschitz.center"
    assert s.values == (0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2)  # exact, b included
    assert parse_sweep("tube.seed=0:4:2").values == (0, 2, 4)  # integers stay integers
    assert parse_sweep("task.horizon=8,10,12.5").values == (8, 10, 12.5)
    assert parse_sweep("task.obstacles.0.ball.radius=0.3,0.4").values == (0.3, 0.4)
    for bad, words in (
        ("task.horizn=1,2", "did you mean 'horizon'"),
        ("task.horizon=2:1:1", "a <= b"),
        ("task.horizon", "PATH=a:b:step"),
        ("task.horizon=1,1", "repeated"),
        ("task.obstacles.ball=1,2", "is a list"),
    ):
        with pytest.raises(InputError, match=words):
            parse_sweep(bad)


def test_summary_finds_the_boundary_on_each_slice() -> None:
    """Certified exactly when horizon * speed >= 10: along the horizon at speed 5 the boundary
    is (1, 2), at speed 1 none certifies; along the speed at horizon 2 it is (1, 5); three seeds
    per point, one of which fails at (4, 5)."""
    recs = []
    for h in (1, 2, 4):
        for v in (1, 5):
            for seed in range(3):
                ok = h * v >= 10 and not (h == 4 and v == 5 and seed == 1)
                recs.append({"spec_path": "a.yaml", "spec_name": "a", "status": "ok" if ok else
                             "failed", "certified": ok, "seed": seed,
                             "variant": {"task.horizon": h, "speed": v}})  # fmt: skip
    (s,) = summarize(recs)
    assert (s["runs"], s["certified"]) == (18, 2 * 3 - 1)
    horizon = {tuple(sl["others"].values()): sl for sl in s["axes"][0]["slices"]}
    assert horizon[(5,)]["boundaries"] == [
        {"below": 1, "above": 2, "certified_side": "above"},
        {"below": 2, "above": 4, "certified_side": "below"},  # a seed fails at 4
    ]
    assert [v["certified"] for v in horizon[(5,)]["values"]] == [0, 3, 2]
    assert horizon[(1,)]["boundaries"] == []
    speed = {tuple(sl["others"].values()): sl for sl in s["axes"][1]["slices"]}
    assert speed[(2,)]["boundaries"] == [{"below": 1, "above": 5, "certified_side": "above"}]
    text = "\n".join(summary_lines([s]))
    assert "task.horizon (with speed=1): 1 0/3, 2 0/3, 4 0/3\n    certifies at no value" in text
    assert "boundary between 1 and 5 (certifies at 5, not at 1)" in text


def test_spec_files_folders_and_a_torn_index_line(tmp_path: Path) -> None:
    root = Path(__file__).resolve().parents[1]
    found = find_specs([root / "specs"])
    assert "maps" not in {p.parent.name for p in found}  # a map_server YAML is no spec
    assert {p.stem for p in found} >= {"omnibot-dynamic", "fleet-swap-8"}
    (tmp_path / "a.yaml").write_text("name: 'same'  # a comment\ntask: {}\n")
    (tmp_path / "b.yaml").write_text('{"name": "same", "task": {}}')
    jobs = make_jobs([tmp_path / "a.yaml", tmp_path / "b.yaml"], tmp_path, [], 1, {})
    names = [Path(j.out_dir).name for j in jobs]
    assert names[0].startswith("same-") and names[1].startswith("same-") and len(set(names)) == 2
    index = tmp_path / "index.jsonl"
    append_record(index, {"schema_version": 1, "key": "k1"})
    with index.open("a") as fh:
        fh.write('{"schema_version": 1, "key": "torn"')  # an append cut short
    append_record(index, {"schema_version": 1, "key": "k2"})
    assert [r["key"] for r in read_index(index)] == ["k1", "k2"]


# ----------------------------------------------------------------------------------------
# a real batch: one certified variant, one proved infeasible, a bad spec twice
@pytest.fixture(scope="module")
def real_batch(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, dict]:
    """The four jobs on one real worker process (spawned, pinstt imported: 2.5 s of CPU a
    worker before its first job): the bad spec's two jobs come first (find_specs sorts), so the
    same worker goes on after them to the tiny spec's. A pool of two workers, its records in
    the order they finish and its index, is checked on the stand-in workers below."""
    base = tmp_path_factory.mktemp("batch")
    specs = base / "specs"
    specs.mkdir()
    (specs / "tiny.yaml").write_text(tiny_run_yaml(dt=0.02))
    (specs / "bad.yaml").write_text("version: 1\ntask:\n  horizon: -1\n")
    out = base / "runs"
    code, doc = batch(str(specs), "--out", str(out), "-j", "1", "--sweep", "task.horizon=0.3,2",
                      "--no-figures")  # fmt: skip
    return specs, out, {"code": code, "doc": doc}


@pytest.fixture(scope="module")
def cluster() -> object:
    """A Dask LocalCluster in this process (one worker thread): run_job here, no process to
    start and import pinstt in."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as c:  # fmt: skip
        yield c


def test_batch_records_every_run_and_goes_on_after_a_bad_spec(real_batch) -> None:
    _specs, out, res = real_batch
    assert res["code"] == 2  # a bad spec is the worst outcome here
    order = [(Path(r["spec_path"]).stem, r["variant"]["task.horizon"]) for r in res["doc"]["runs"]]
    assert order[:2] == [("bad", 0.3), ("bad", 2)]  # the worker went on after them
    assert len({r["worker_pid"] for r in res["doc"]["runs"]}) == 1
    runs = {
        (Path(r["spec_path"]).stem, r["variant"]["task.horizon"]): r for r in res["doc"]["runs"]
    }
    assert len(runs) == 4 and res["doc"]["counts"]["bad_input"] == 2
    bad = runs[("bad", 2)]
    assert bad["exit_code"] == 2 and bad["status"] == "error" and bad["run_json"] is None
    assert re.search(r"bad/task.horizon=2/spec.yaml:\d+: system: required field is missing",
                     bad["message"])  # file:line: field  # fmt: skip
    late = runs[("tiny", 0.3)]
    assert (late["status"], late["exit_code"], late["certified"]) == ("infeasible", 1, None)
    ok = runs[("tiny", 2)]
    assert (ok["status"], ok["exit_code"], ok["certified"]) == ("ok", 0, True)
    assert ok["stages"] == dict.fromkeys(("train", "verify", "simulate", "report"), "ok")
    assert ok["weakest_margin"] > 0 and ok["worker_max_rss_mb"] > 0
    lines = (out / "index.jsonl").read_text().splitlines()
    assert [json.loads(x)["key"] for x in lines] == [r["key"] for r in res["doc"]["runs"]]


def test_a_variant_is_its_own_spec_and_pinstt_run_reproduces_its_folder(real_batch, tmp_path):
    _specs, out, res = real_batch
    folder = out / "tiny" / H2
    rec = next(r for r in res["doc"]["runs"] if r["out_dir"] == str(folder))
    spec = load_spec(folder / "spec.yaml")
    assert spec.task.horizon == 2 and spec.name == "tiny"
    assert spec_sha256(spec) == rec["spec_sha256"] == load_run(folder / "run.json").spec_sha256
    # pinstt run of the same spec elsewhere: the same files, the same tube and verdicts (the
    # files' own sha256 cover training and proof times)
    shutil.copy(folder / "spec.yaml", tmp_path / "spec.yaml")
    alone = run_pipeline(tmp_path / "spec.yaml", tmp_path, figures=False)
    assert rec["tube_sha256"] == load_tube(tmp_path / "tube.pt").sha256
    batched = load_run(folder / "run.json")
    for a, b in zip(alone.stages, batched.stages, strict=True):
        assert (a.name, a.status, sorted(a.outputs)) == (b.name, b.status, sorted(b.outputs))
    assert alone.stage("verify").summary["min_margin"] == rec["weakest_margin"]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in folder.iterdir())
    # pinstt run on the batch's folder: every stage up to date
    again = run_pipeline(folder / "spec.yaml", folder, figures=False)
    assert all(s.skipped for s in again.stages)


def test_rerun_resumes_and_redoes_only_what_is_missing(real_batch, cluster) -> None:
    """The jobs the index holds as done with their folders intact are not run again, and the
    one whose report.md was lost reruns its report stage only. The rerun goes to the
    in-process Dask cluster (run_batch decides what is pending before it picks local workers
    or a cluster, and a job runs run_job either way): no worker process to start and import
    pinstt in. The local pool's resume is checked on the stand-in workers below."""
    specs, out, first = real_batch
    args = (str(specs), "--out", str(out), "--sweep", "task.horizon=0.3,2", "--no-figures",
            "--scheduler", cluster.scheduler_address)  # fmt: skip
    (out / "tiny" / H2 / "report.md").unlink()
    before = read_index(out / "index.jsonl")
    code, doc = batch(*args)
    assert code == 2 and len(doc["runs"]) == 4
    # what ran again is what the rerun appended to the index (its records' finished_at, to
    # the second, may equal the first run's: both can end within one second)
    rerun = read_index(out / "index.jsonl")[len(before) :]
    assert [r["out_dir"] for r in rerun] == [str(out / "tiny" / H2)]
    assert {r["key"] for r in doc["runs"]} == set(_by_key(first))  # the same four jobs
    stages = load_run(out / "tiny" / H2 / "run.json").stages
    assert [s.skipped for s in stages] == [True, True, True, False]  # only the report again
    assert len(read_index(out / "index.jsonl")) == 5  # appended, never rewritten


def _by_key(res: dict) -> dict:
    return {r["key"]: r for r in res["doc"]["runs"]}


# ----------------------------------------------------------------------------------------
# the pool itself, on stand-in workers: a crash, a timeout, Ctrl-C and a resume
def _jobs(tmp_path: Path, names: list[str]) -> list:
    for n in names:
        (tmp_path / f"{n}.yaml").write_text(f"name: {n}\n")
    return make_jobs([tmp_path / f"{n}.yaml" for n in names], tmp_path / "runs", [], 1, {})


def test_a_crash_and_a_timeout_are_recorded_and_the_rest_go_on(tmp_path: Path) -> None:
    jobs = _jobs(tmp_path, ["crash", "hang", "a", "b", "c"])
    res = run_batch(jobs, tmp_path / "runs", workers=2, timeout=2.0, worker_target=fake_worker)
    got = {Path(r["spec_path"]).stem: (r["status"], r["exit_code"]) for r in res.records}
    assert got == {"crash": ("crashed", 70), "hang": ("timeout", 1), "a": ("error", 2),
                   "b": ("error", 2), "c": ("error", 2)}  # fmt: skip
    assert res.exit_code == 70 and not multiprocessing.active_children()
    # two workers answer (and their replacements): the index holds the records as they came
    assert len({r["worker_pid"] for r in res.records}) >= 2
    index = read_index(tmp_path / "runs" / "index.jsonl")
    assert [r["key"] for r in index] == [r["key"] for r in res.records]
    # a rerun takes the crash and the timeout again, not the runs the index holds as done
    again = run_batch(jobs, tmp_path / "runs", workers=1, timeout=1.5, worker_target=fake_worker)
    assert sorted(Path(r["spec_path"]).stem for r in again.records) == ["crash", "hang"]
    assert len(again.resumed) == 3


def test_interrupt_stops_the_workers_and_a_rerun_resumes(tmp_path: Path) -> None:
    jobs = _jobs(tmp_path, ["a", "b", "c", "d"])
    seen: list[dict] = []

    def stop_after_first(rec: dict) -> None:
        seen.append(rec)
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_batch(jobs, tmp_path / "runs", workers=2, on_record=stop_after_first,
                  worker_target=fake_worker)  # fmt: skip
    assert not multiprocessing.active_children()
    assert [r["key"] for r in read_index(tmp_path / "runs" / "index.jsonl")] == [seen[0]["key"]]
    res = run_batch(jobs, tmp_path / "runs", workers=2, worker_target=fake_worker)
    assert len(res.resumed) == 1 and len(res.records) == 3


# ----------------------------------------------------------------------------------------
# Dask
def test_dask_local_cluster_gives_the_same_tube(real_batch, cluster, tmp_path: Path) -> None:
    specs, out, res = real_batch
    code, doc = batch(str(specs / "tiny.yaml"), "--out", str(tmp_path), "--sweep",
                      "task.horizon=2", "--no-figures", "--scheduler",
                      cluster.scheduler_address)  # fmt: skip
    assert code == 0
    (rec,) = doc["runs"]
    local = next(r for r in res["doc"]["runs"] if r["out_dir"] == str(out / "tiny" / H2))
    assert rec["tube_sha256"] == local["tube_sha256"] and rec["spec_sha256"] == local["spec_sha256"]
    assert rec["certified"] and rec["weakest_margin"] == local["weakest_margin"]
