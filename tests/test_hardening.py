"""Hardening across commands: corrupt artifacts, kills and Ctrl-C, determinism, output paths,
honest reports of failures.

What the per-module tests already cover is not repeated here (bad specs: test_bad_specs;
single-file refusals: test_checkpoint, test_certificate, test_mcap_log; atomic writes of
synthetic data: test_atomic). This file drives the real commands on real artifacts of one tiny
task (1 s horizon, 17 collocation points, dt 0.01, 1 rollout), built once per module through
the library.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import re
import select
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from pinstt_cli.cli import app
from pinstt_cli.errors import ArtifactError
from pinstt_cli.learn.checkpoint import file_sha256, load_tube
from pinstt_cli.outputs.mcap_log import read_rollouts
from pinstt_cli.proof.certificate import load_certificate

SPEC_YAML = """\
version: 1
name: hard
task:
  horizon: 1.0
  workspace: {box: {lower: [0.0, 0.0], upper: [4.0, 4.0]}}
  start: {center: [0.5, 0.5], radius: 0.3}
  target: {center: [3.5, 3.5], radius: 0.3}
  min_radius: 0.1
  obstacles:
    - {name: rock, ball: {center: [2.0, 2.0], radius: 0.4}}
tube: {hidden: [8], collocation_points: 17, epochs: 400}
system: {plant: single_integrator}
simulation: {dt: 0.01, rollouts: 1}
"""
# The certificate fields that measure time rather than state a result (certificate.py:
# Certificate.elapsed_s; payload_sha256 is a digest over every field, elapsed_s included).
CERT_TIMING = ("elapsed_s", "payload_sha256")
# Training metadata that measures time (training.py, TrainResult.to_dict).
TRAIN_TIMING = ("wall_time_s", "optimization_time_s", "planning_time_s", "route_search_time_s")
PYTHON = [sys.executable, "-m", "pinstt_cli"]
runner = CliRunner()


@dataclass
class Artifacts:
    folder: Path
    spec: Path
    tube: Path
    cert: Path
    mcap: Path
    raw: dict[str, bytes] = field(default_factory=dict)
    reference: dict[tuple[str, str], tuple[int, Any]] = field(default_factory=dict)

    def __repr__(self) -> str:  # hypothesis prints the fixture with a failing example
        return f"Artifacts({self.folder})"


@pytest.fixture(scope="module")
def art(tmp_path_factory: pytest.TempPathFactory) -> Artifacts:
    """A converged tube, its certificate (certified) and a rollout log, via the library."""
    from pinstt_cli.learn.checkpoint import save_tube
    from pinstt_cli.learn.training import train
    from pinstt_cli.outputs.mcap_log import write_rollouts
    from pinstt_cli.proof.certificate import save_certificate
    from pinstt_cli.proof.verification import verify
    from pinstt_cli.sim.simulation import simulate
    from pinstt_cli.spec import load_spec

    folder = tmp_path_factory.mktemp("artifacts")
    spec_path = folder / "spec.yaml"
    spec_path.write_text(SPEC_YAML)
    spec = load_spec(spec_path)
    result = train(spec)
    assert result.converged
    tube = save_tube(result.tube, folder / "tube.pt")
    cert = verify(result.tube)
    assert cert.status == "certified"
    assert cert.tube_sha256 == result.tube.sha256 == load_tube(tube).sha256  # memory = file
    cert_path = save_certificate(cert, folder / "certificate.json")
    ro = simulate(result.tube, spec)
    mcap = write_rollouts(folder / "rollout.mcap", ro, result.tube, certificate_status=cert.status)
    out = Artifacts(folder, spec_path, tube, cert_path, mcap)
    out.raw = {p.name: p.read_bytes() for p in (tube, cert_path, mcap)}
    return out


def invoke(*args: Any) -> Any:
    res = runner.invoke(app, [str(a) for a in args])
    # CliRunner catches what would be a traceback for a user; SystemExit is a clean exit
    assert res.exception is None or isinstance(res.exception, SystemExit), res.output
    assert "Traceback" not in res.output and "internal error" not in res.output, res.output
    return res


def tree(folder: Path) -> dict[str, tuple[bool, int]]:
    """Every path under folder -> (is a directory, size): to prove nothing was written."""
    return {
        str(p.relative_to(folder)): (p.is_dir(), 0 if p.is_dir() else p.stat().st_size)
        for p in sorted(folder.rglob("*"))
    }


def strip_keys(obj: Any, prefixes: tuple[str, ...]) -> Any:
    """obj without the mapping keys that start with one of prefixes (at any depth)."""
    if isinstance(obj, dict):
        return {k: strip_keys(v, prefixes) for k, v in obj.items() if not k.startswith(prefixes)}
    if isinstance(obj, list):
        return [strip_keys(v, prefixes) for v in obj]
    return obj


def cert_content(path: Path) -> dict[str, Any]:
    """A certificate file's JSON without its timing fields."""
    return strip_keys(json.loads(path.read_text()), CERT_TIMING)


def log_content(path: Path) -> dict[str, Any]:
    """A rollout log as decoded data, without the controller's timing metrics."""
    log = read_rollouts(path)
    arrays = {
        name: (getattr(log, name).dtype.str, getattr(log, name).shape, getattr(log, name).tobytes())
        for name in (
            "t",
            "log_time",
            "rollout",
            "x",
            "y",
            "u",
            "center",
            "radius",
            "e1",
            "clearance",
        )
    }
    return {
        "metadata": dict(log.metadata),
        "schemas": dict(log.schemas),
        "arrays": arrays,
        "scenes": log.scenes,
        "summary": strip_keys(log.summary, ("controller_time",)),
    }


# ----------------------------------------------------------------------------------------
# 1. Fuzzing: mutated artifacts through every command that reads them
READERS = {
    "tube.pt": ("verify", "simulate", "report"),
    "certificate.json": ("report", "simulate"),
    "rollout.mcap": ("report",),
}


def run_reader(art: Artifacts, artifact: str, command: str, data: bytes) -> tuple[int, str, Any]:
    """Run a command on ``data`` as ``artifact`` in a fresh folder.

    -> (exit code, output, the normalized result: what was written, with the input's own
    path and sha256 replaced by placeholders; None when the command refused the input).
    """
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        given_file = tmp / artifact
        given_file.write_bytes(data)
        out = tmp / "out"
        if command == "verify":
            args: list[Any] = ["verify", given_file, "-o", out / "certificate.json"]
        elif command == "simulate" and artifact == "tube.pt":
            args = ["simulate", given_file, "-o", out / "rollout.mcap"]
        elif command == "simulate":
            args = ["simulate", art.tube, "--certificate", given_file, "-o", out / "rollout.mcap"]
        else:
            option = {"tube.pt": "--tube", "certificate.json": "--certificate"}
            args = ["report", option.get(artifact, "--rollout"), given_file, "-o", out]
            args += ["--no-figures"] + ([] if artifact == "tube.pt" else ["--spec", art.spec])
        before = tree(tmp)
        res = invoke(*args)
        if res.exit_code == 2:
            assert str(given_file) in res.output, res.output  # the message names the file
            assert tree(tmp) == before  # and nothing was written
            return 2, res.output, None
        sha = file_sha256(given_file)
        if command == "verify":
            result: Any = cert_content(out / "certificate.json")
            # the certificate names the tube it proves by content, the same as the reference's
            assert result["tube_sha256"] == load_tube(given_file).sha256
        elif command == "simulate":
            result = log_content(out / "rollout.mcap")
            if artifact == "tube.pt":
                assert result["metadata"]["tube_sha256"] == load_tube(given_file).sha256
        else:
            text = (out / "report.md").read_text()
            result = text.replace(str(given_file), "<input>").replace(sha[:12], "<input-sha>")
        return res.exit_code, res.output, result


def reference(art: Artifacts, artifact: str, command: str) -> tuple[int, Any]:
    """The result of the command on the unmodified artifact (computed once)."""
    key = (artifact, command)
    if key not in art.reference:
        code, output, result = run_reader(art, artifact, command, art.raw[artifact])
        assert code in (0, 1) and result is not None, output
        art.reference[key] = (code, result)
    return art.reference[key]


def mutations(size: int) -> st.SearchStrategy[tuple[str, Any]]:
    pos = st.integers(0, size - 1)
    return st.one_of(
        st.tuples(st.just("random"), st.binary(max_size=2048)),
        st.tuples(st.just("truncate"), pos),
        st.tuples(
            st.just("flip"), st.lists(st.tuples(pos, st.integers(0, 7)), min_size=1, max_size=4)
        ),
        st.tuples(
            st.just("insert"),
            st.lists(
                st.tuples(st.integers(0, size), st.binary(min_size=1, max_size=8)),
                min_size=1,
                max_size=3,
            ),
        ),
    )


def mutate(raw: bytes, mutation: tuple[str, Any]) -> bytes:
    kind, arg = mutation
    if kind == "random":
        return arg
    if kind == "truncate":
        return raw[:arg]
    data = bytearray(raw)
    if kind == "flip":
        for at, bit in arg:
            data[at] ^= 1 << bit
    else:
        for at, junk in sorted(arg, reverse=True):  # from the end: earlier offsets stay valid
            data[at:at] = junk
    return bytes(data)


def check_mutation(art: Artifacts, artifact: str, mutation: tuple[str, Any]) -> None:
    data = mutate(art.raw[artifact], mutation)
    for command in READERS[artifact]:
        code, output, result = run_reader(art, artifact, command, data)
        if code == 2:
            continue  # refused, with the file named and nothing written (run_reader checks)
        # accepted: then it must be the very same artifact, giving the very same result
        ref_code, ref_result = reference(art, artifact, command)
        assert code == ref_code, (command, mutation, output)
        assert result == ref_result, (command, mutation, "silently different result")


# 25 mutations per artifact: each kind (random bytes, truncation, bit flips, insertions) about
# six times, through every command that reads it. Single bit flips are swept below (every byte
# of a certificate; a log's first and last 2 KB and every 17th byte) and in test_checkpoint.py
# (every 23rd byte of a checkpoint).
FUZZ = settings(
    max_examples=25,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)


@FUZZ
@given(data=st.data())
@pytest.mark.parametrize("artifact", sorted(READERS))
def test_mutated_artifacts_are_refused_or_give_the_same_result(
    art: Artifacts, artifact: str, data: st.DataObject
) -> None:
    check_mutation(art, artifact, data.draw(mutations(len(art.raw[artifact]))))


@pytest.mark.parametrize("artifact", sorted(READERS))
def test_the_harmless_mutations_give_the_same_result(art: Artifacts, artifact: str) -> None:
    """The 'accepted' branch of the fuzz check is exercised, not only refusals."""
    raw = art.raw[artifact]
    harmless = {
        "certificate.json": ("truncate", len(raw) - 1),  # the final newline only
        "tube.pt": ("insert", []),  # the file itself
        "rollout.mcap": ("insert", []),
    }[artifact]
    check_mutation(art, artifact, harmless)
    if artifact == "certificate.json":  # JSON whitespace: the same certificate
        check_mutation(art, artifact, ("insert", [(raw.index(b'"status"'), b"  \n\t")]))


def flipped_in_place(path: Path, raw: bytes, positions: Iterable[int]) -> Iterator[tuple[int, int]]:
    """For each position: ``path`` holds ``raw`` with bit ``pos % 8`` of byte ``pos`` flipped
    (what ``mutate(raw, ("flip", [(pos, pos % 8)]))`` gives) while the loop's body reads it;
    yields (pos, bit). The one byte is written in place and put back: writing the whole file
    anew for every flip was a third of these sweeps' CPU (issue 23). Every 500th file is
    read back and compared with ``mutate``'s bytes, and the file is ``raw`` again at the end."""
    path.write_bytes(raw)
    with open(path, "r+b", buffering=0) as fh:
        for n, pos in enumerate(positions):
            bit = pos % 8
            fh.seek(pos)
            fh.write(bytes([raw[pos] ^ (1 << bit)]))
            if n % 500 == 0:
                assert path.read_bytes() == mutate(raw, ("flip", [(pos, bit)]))
            yield pos, bit
            fh.seek(pos)
            fh.write(raw[pos : pos + 1])
    assert path.read_bytes() == raw


def test_every_single_flip_of_a_certificate_is_refused_or_harmless(art: Artifacts) -> None:
    """A certificate has no room for a silent change: a flipped digit of a margin or of a
    sha256 is refused (payload_sha256), not read as a different certificate."""
    raw = art.raw["certificate.json"]
    ref = load_certificate(art.cert)
    refused = 0
    with tempfile.TemporaryDirectory() as tmp:
        p = Path(tmp) / "certificate.json"
        for pos, bit in flipped_in_place(p, raw, range(len(raw))):
            try:
                got = load_certificate(p)
            except ArtifactError as exc:
                assert str(p) in str(exc)
                refused += 1
                continue
            assert got == ref, f"byte {pos} bit {bit}: a silently different certificate"
    assert refused > 0.9 * len(raw)


def test_every_single_flip_of_a_rollout_log_is_refused_or_harmless(art: Artifacts) -> None:
    """Every byte of the log is under a CRC: the metadata record (certified, warning,
    tube_sha256) as much as the compressed chunks."""
    raw = art.raw["rollout.mcap"]
    ref = log_content(art.mcap)
    with tempfile.TemporaryDirectory() as tmp:
        p = Path(tmp) / "rollout.mcap"
        # every byte of the first 2 KB (header, schemas, channels, the metadata record) and of
        # the last 2 KB (summary, footer), every 17th byte of the chunks in between
        positions = sorted(set(range(2048)) | set(range(len(raw) - 2048, len(raw)))
                           | set(range(0, len(raw), 17)))  # fmt: skip
        for pos, bit in flipped_in_place(p, raw, positions):
            try:
                got = log_content(p)
            except ArtifactError as exc:
                assert str(p) in str(exc)
                continue
            assert got == ref, f"byte {pos} bit {bit}: a silently different rollout log"


def test_a_certificate_without_payload_sha256_is_refused(art: Artifacts, tmp_path: Path) -> None:
    """Every certificate carries its checksum: one without it (a hand-made or edited file) is
    refused, saying how to make a real one. A number JSON cannot write back (1e999 reads as
    inf) is refused, not hashed."""
    data = json.loads(art.cert.read_text())
    del data["payload_sha256"]
    hand = tmp_path / "hand.json"
    hand.write_text(json.dumps(data))
    with pytest.raises(ArtifactError, match="missing field 'payload_sha256'.*pinstt verify TUBE"):
        load_certificate(hand)
    huge = tmp_path / "huge.json"
    huge.write_text(art.cert.read_text().replace('"horizon": 1.0,', '"horizon": 1e999,'))
    with pytest.raises(ArtifactError, match="unreadable content"):
        load_certificate(huge)


def test_pinstt_writes_a_data_section_crc_and_reads_logs_without_one(
    art: Artifacts, tmp_path: Path
) -> None:
    """A CRC of 0 means 'not computed' (MCAP spec; logs of pinstt before it wrote one)."""
    raw = bytearray(art.raw["rollout.mcap"])
    summary_start = struct.unpack_from("<Q", raw, len(raw) - 8 - 29 + 9)[0]
    assert raw[summary_start - 13] == 0x0F  # the DataEnd record, just before the summary
    assert raw[summary_start - 4 : summary_start] != bytes(4)  # its CRC is written
    raw[summary_start - 4 : summary_start] = bytes(4)
    old = tmp_path / "old.mcap"
    old.write_bytes(bytes(raw))
    assert log_content(old) == log_content(art.mcap)


# ----------------------------------------------------------------------------------------
# 2. Interruptions: SIGKILL in the middle of a large MCAP write (SIGINT during training: 3.)
POSIX = pytest.mark.skipif(os.name != "posix", reason="POSIX signals and terminals")


@POSIX
def test_sigkill_during_a_large_mcap_write_keeps_the_previous_log(
    art: Artifacts, tmp_path: Path
) -> None:
    logs = tmp_path / "logs"
    logs.mkdir()
    out = logs / "out.mcap"
    shutil.copy(art.mcap, out)
    before = out.read_bytes()
    # 60 rollouts x 2001 steps: 120k state messages, seconds of writing (the kill comes first)
    cmd = [*PYTHON, "simulate", str(art.tube), "-o", str(out), "--rollouts", "60",
           "--dt", "0.0005"]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    tmp: list[Path] = []
    try:
        deadline = time.monotonic() + 60
        while proc.poll() is None and time.monotonic() < deadline:
            tmp = list(logs.glob(".out.mcap.*.tmp"))
            if tmp and tmp[0].stat().st_size > 0:  # writing, with data already on disk
                break
            if out.stat().st_size != len(before):  # writing over the previous log itself
                break
            time.sleep(0.002)
    finally:
        proc.kill()  # SIGKILL
        _, err = proc.communicate(timeout=30)
    assert proc.returncode == -signal.SIGKILL, f"simulate finished before the kill: {err!r}"
    assert out.read_bytes() == before  # the previous log, byte for byte
    assert tmp, "the temporary file never appeared"
    assert read_rollouts(out).metadata["certified"] == "true"  # and still readable
    others = sorted(p.name for p in logs.iterdir() if p != out)
    assert others == [tmp[0].name]  # only the temporary (docs/errors.md: delete it)
    assert re.fullmatch(r"\.out\.mcap\..+\.tmp", others[0])


ANSI = re.compile(r"\x1b\[[0-9;?]*[A-Za-z]|\r")


@contextlib.contextmanager
def _sigint_as_in_a_foreground_job() -> Any:
    """Start children with SIGINT at its default, as an interactive shell starts a foreground
    command (the one a user can Ctrl-C). A suite started as a background job of a shell
    without job control (``make test &`` in a script, a CI step) runs with SIGINT ignored
    (POSIX), every child inherits that, and Python installs no KeyboardInterrupt handler
    where SIGINT is ignored: the child trained on through the SIGINT (killed after 30 s, in
    the suite runs of issue 23). This process's own disposition is restored at once."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        if previous is not None:  # None: a handler set outside Python, not restorable here
            signal.signal(signal.SIGINT, previous)


def _ignores_sigint(pid: int) -> bool:
    """Whether process ``pid`` ignores SIGINT (its SigIgn mask in /proc, where there is one)."""
    with contextlib.suppress(OSError):
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("SigIgn:"):
                return bool(int(line.split()[1], 16) >> (signal.SIGINT - 1) & 1)
    return False


# ----------------------------------------------------------------------------------------
# 3. A fresh process: determinism across processes, and a real Ctrl-C during training. One
# child serves both (issue 23: a fresh interpreter with torch costs 2-2.5 s of CPU before its
# first epoch; two children paid it twice). The determinism half pairs this process (long-lived,
# after whatever tests ran in it before) with the child, a fresh interpreter with another
# PYTHONHASHSEED (the orders of sets of strings differ between them, as between two runs): the
# pair is as demanding as two fresh ones. The child then runs ``pinstt train`` as ``python -m
# pinstt_cli`` runs it, on a terminal, and gets a real SIGINT in its training loop.
CTRL_C_PART = "the Ctrl-C test's training starts"
PIPELINE = """
import pathlib, runpy, sys, time
from pinstt_cli.cli import app

def pipeline(spec, own, shared, out):
    def pinstt(*args):
        code = app(list(args), prog_name="pinstt", standalone_mode=False)
        with open(out + "/codes.txt", "a") as fh:  # a file: the child's terminal has more
            fh.write(f"{args[0]} {code}\\n")

    pinstt("train", spec, "-o", own, "--seed", "7", "-q")
    deadline = time.monotonic() + 60
    while not pathlib.Path(shared).exists() and time.monotonic() < deadline:
        time.sleep(0.01)  # both processes verify and simulate the first one's tube file
    pinstt("verify", shared, "-o", out + "/certificate.json")
    # its own certificate: the one next to the shared tube is the other process's, written when
    # it gets there (simulate records the certificate's status: "absent" had raced "certified")
    pinstt("simulate", shared, "-o", out + "/rollout.mcap", "--rollouts", "3", "--seed", "4",
           "--certificate", out + "/certificate.json")

if __name__ == "__main__":  # the child: SPEC OWN SHARED OUT, then pinstt train's arguments
    pathlib.Path(sys.argv[4], "hash.txt").write_text(str(hash("pinstt-hash-probe")))
    pipeline(*sys.argv[1:5])
    print("\\n" + CTRL_C_PART, flush=True)
    sys.argv = ["pinstt", "train", *sys.argv[5:]]
    runpy.run_module("pinstt_cli", run_name="__main__", alter_sys=True)  # python -m pinstt_cli
""".replace("CTRL_C_PART", repr(CTRL_C_PART))
STAGES = ["train 0", "verify 0", "simulate 0"]


@POSIX
def test_a_fresh_process_gives_identical_artifacts_and_a_ctrl_c_exits_130(
    art: Artifacts, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Two checks on one fresh child process.

    Determinism: two processes at once, this one and the child with another hash seed, run
    the same code (PIPELINE): each trains its own tube (seed 7), then verifies and simulates
    this process's tube file. Fails when a tube's weights or values, the training record, the
    certificate (all but its timing) or the rollout log (states bitwise, scenes, metadata)
    differ between the processes, or when seed 7 gives seed 0's weights.

    Ctrl-C: then the child runs ``pinstt train`` (``python -m pinstt_cli``'s module) on a
    terminal, on a spec that trains until stopped, and gets a real SIGINT once the progress
    bar shows a loss. Fails unless it exits 130 with the one error line, no traceback, the
    previous tube.pt byte for byte and no temporary file left."""
    import pty

    tubes = [tmp_path / "a" / "tube.pt", tmp_path / "b" / "tube.pt"]
    outs = [tmp_path / "a", tmp_path / "b"]
    for out in outs:
        out.mkdir()
    # cannot converge (the start radius leaves 0.2 < margin 0.5) and trains until stopped: at
    # horizon 2 a route is found, so the whole epoch budget is given; at the module's horizon 1
    # no route is found (5.07 m/s > L_c) and the short undecided budget (200 epochs, about 1 s)
    # ended training by itself before a SIGINT that a loaded machine delayed (exit 1, not 130)
    spec = tmp_path / "long.yaml"
    spec.write_text(
        SPEC_YAML.replace("epochs: 400", "epochs: 1000000, margin: 0.5").replace(
            "horizon: 1.0", "horizon: 2.0"
        )
    )
    kept = tmp_path / "runs" / "tube.pt"
    kept.parent.mkdir()
    shutil.copy(art.tube, kept)
    before = kept.read_bytes()
    # a hash seed other than this process's (a set's order differs: the probe hashes differ)
    child_seed = str(int(os.environ.get("PYTHONHASHSEED", "0").replace("random", "0")) + 1)
    env = {**os.environ, "PYTHONHASHSEED": child_seed, "TERM": "xterm", "COLUMNS": "120"}
    args = [str(art.spec), str(tubes[1]), str(tubes[0]), str(outs[1]), str(spec), "-o", str(kept)]
    master, slave = pty.openpty()
    with _sigint_as_in_a_foreground_job():
        proc = subprocess.Popen([sys.executable, "-c", PIPELINE, *args], stdin=subprocess.DEVNULL,
                                stdout=slave, stderr=slave, env=env)  # fmt: skip
    os.close(slave)
    seen = b""

    def read(timeout: float) -> bytes:
        if select.select([master], [], [], timeout)[0]:
            with contextlib.suppress(OSError):  # EIO: the child closed the terminal
                return os.read(master, 65536)
        return b""

    def training_shows_a_loss() -> bool:
        at = seen.find(CTRL_C_PART.encode())
        return at >= 0 and re.search(rb"loss \d", seen[at:]) is not None

    try:
        here: dict[str, Any] = {"__name__": "here"}
        exec(compile(PIPELINE, "PIPELINE", "exec"), here)  # noqa: S102 - the child's own code
        here["pipeline"](str(art.spec), str(tubes[0]), str(tubes[0]), str(outs[0]))
        capsys.readouterr()
        deadline = time.monotonic() + 120
        # the progress bar shows a loss once the training loop has reported an epoch
        while not training_shows_a_loss() and time.monotonic() < deadline:
            assert proc.poll() is None, ANSI.sub("", seen.decode(errors="replace"))
            seen += read(0.1)
        assert training_shows_a_loss(), "training never started"
        assert not _ignores_sigint(proc.pid), "the child was started with SIGINT ignored"
        proc.send_signal(signal.SIGINT)
        deadline = time.monotonic() + 30
        while proc.poll() is None and time.monotonic() < deadline:
            seen += read(0.05)  # keep reading: a full terminal buffer would block the child
        drain = time.monotonic() + 10  # bounded: a child that ignores SIGINT never stops
        while (chunk := read(0.2)) and time.monotonic() < drain:
            seen += chunk
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        os.close(master)
    text = ANSI.sub("", seen.decode(errors="replace"))
    assert "Traceback" not in text and "KeyboardInterrupt" not in text, text

    # determinism: both processes ran every stage, with different hash seeds
    for out in outs:
        assert (out / "codes.txt").read_text().splitlines() == STAGES, (out, text)
    assert int((outs[1] / "hash.txt").read_text()) != hash("pinstt-hash-probe")
    ta, tb = (load_tube(p) for p in tubes)
    for x, y in zip(ta.weights + ta.biases, tb.weights + tb.biases, strict=True):
        assert x.tobytes() == y.tobytes()
    t = np.linspace(0.0, 1.0, 4001)
    for x, y in zip(ta.evaluate(t) + ta.derivative(t), tb.evaluate(t) + tb.derivative(t),
                    strict=True):  # fmt: skip
        assert x.tobytes() == y.tobytes()  # bitwise, on a dense grid
    ma, mb = (strip_keys(m.metadata["training"], TRAIN_TIMING) for m in (ta, tb))
    assert ma == mb and ma["seed"] == 7
    assert load_tube(art.tube).weights[0].tobytes() != ta.weights[0].tobytes()  # seed 0 differs
    ca, cb = (json.loads((o / "certificate.json").read_text()) for o in outs)
    assert ca["status"] == "certified" and ca["tube_sha256"] == load_tube(tubes[0]).sha256
    assert strip_keys(ca, CERT_TIMING) == strip_keys(cb, CERT_TIMING)  # all but the timing
    la, lb = (log_content(o / "rollout.mcap") for o in outs)
    assert la == lb  # states bitwise, scenes, metadata and metrics (but the controller's timing)
    assert len(la["arrays"]["t"][2]) == 8 * 3 * 51  # 3 rollouts x 51 samples (50 Hz), float64

    # the Ctrl-C: 130, one error line, the previous tube kept
    ctrl_c = text[text.index(CTRL_C_PART) :]
    assert proc.returncode == 130, ctrl_c
    errors = [m.strip() for m in re.findall(r"error[^\n]*", ctrl_c)]
    assert errors == ["error: interrupted; no partial artifact was written"], ctrl_c  # one line
    assert kept.read_bytes() == before  # the previous tube is intact
    assert sorted(p.name for p in kept.parent.iterdir()) == ["tube.pt"]  # no temporary left


# ----------------------------------------------------------------------------------------
# 4. Output paths: refused before any long work, nothing written; missing folders created
LONG_WORK = (
    ("pinstt_cli.learn.training", "train"),
    ("pinstt_cli.proof.verification", "verify"),
    ("pinstt_cli.sim.simulation", "simulate"),
    ("pinstt_cli.outputs.report", "build_report"),
)


@pytest.fixture
def no_long_work(monkeypatch: pytest.MonkeyPatch) -> Iterator[list[str]]:
    """Replace training, verification, simulation and report building by a recorder.

    A module first imported while they are replaced binds the recorder under its own name
    for good (proof/recheck.py imports ``verify`` at import time): every later test of the
    process then failed with "verify started before the output path was checked" (seen
    under xdist, where a worker can reach these tests before any test imported recheck).
    After the test every pinstt module's binding of a recorder is put back."""
    import importlib

    called: list[str] = []
    real: dict[int, Any] = {}
    for module, name in LONG_WORK:

        def record(*args: Any, _name: str = name, **kwargs: Any) -> Any:
            called.append(_name)
            raise RuntimeError(f"{_name} started before the output path was checked")

        mod = importlib.import_module(module)
        real[id(record)] = getattr(mod, name)
        monkeypatch.setattr(mod, name, record)
    yield called
    for mod in list(sys.modules.values()):
        if getattr(mod, "__name__", "").startswith("pinstt_cli"):
            for attr, value in list(vars(mod).items()):
                if id(value) in real and getattr(value, "__name__", "") == "record":
                    setattr(mod, attr, real[id(value)])


def command_args(art: Artifacts, command: str, out: Path) -> list[Any]:
    return {
        "train": ["train", art.spec, "-o", out, "-q"],
        "verify": ["verify", art.tube, "-o", out],
        "simulate": ["simulate", art.tube, "-o", out],
        "report": ["report", "--tube", art.tube, "-o", out, "--no-figures"],
        "run": ["run", art.spec, "-o", out, "-q", "--no-figures"],
        "schema": ["schema", "-o", out],
    }[command]


# report and run take a folder: the files they write in it (any of them may be a folder)
FOLDER_COMMANDS = {
    "report": ("report.html", "report.md"),
    "run": ("run.json", "tube.pt", "certificate.json", "rollout.mcap", "report.md"),
}
COMMANDS = ("train", "verify", "simulate", "report", "run", "schema")
PATH_CASES = [
    *((c, "directory", name) for c in COMMANDS for name in FOLDER_COMMANDS.get(c, ("",))),
    *((c, where, "") for c in COMMANDS for where in ("under-a-file", "deep-under-a-file")),
    ("report", "figures-is-a-file", "figures"),
    ("run", "figures-is-a-file", "figures"),
]


@pytest.mark.parametrize(("command", "where", "blocked"), PATH_CASES)
def test_bad_output_paths_exit_2_before_any_work(
    art: Artifacts,
    tmp_path: Path,
    no_long_work: list[str],
    command: str,
    where: str,
    blocked: str,
) -> None:
    (tmp_path / "file.txt").write_text("a file\n")
    if where == "directory":
        out = tmp_path / "taken"
        (out / blocked).mkdir(parents=True)  # the path to write (or a file in the folder)
        (out / blocked / "keep").write_text("x")
        expect = "is an existing directory"
    elif where == "figures-is-a-file":
        out = tmp_path / "taken"
        out.mkdir()
        (out / "figures").write_text("not a folder\n")
        expect = "figures is not a folder|cannot create folder"
    else:
        out = tmp_path / "file.txt" / ("out" if where == "under-a-file" else "sub/out")
        expect = "cannot create folder|is not a folder"
    before = tree(tmp_path)
    args = command_args(art, command, out)
    if where == "figures-is-a-file":
        args.remove("--no-figures")
    res = invoke(*args)
    assert res.exit_code == 2, res.output
    assert re.search(expect, res.output), res.output
    assert str(out) in res.output
    assert no_long_work == []  # refused before training, verifying, simulating, reporting
    assert tree(tmp_path) == before  # nothing written, no folder created


@pytest.mark.parametrize("command", COMMANDS)
def test_missing_output_folders_are_created(art: Artifacts, tmp_path: Path, command: str) -> None:
    out = tmp_path / "new" / "deeper" / ("folder" if command in FOLDER_COMMANDS else "artifact")
    res = invoke(*command_args(art, command, out))
    assert res.exit_code == 0, res.output
    written = out / FOLDER_COMMANDS[command][0] if command in FOLDER_COMMANDS else out
    assert written.is_file() and written.stat().st_size > 0
    assert not list(out.parent.rglob(".*.tmp"))


# ----------------------------------------------------------------------------------------
# 5. Never silently wrong: a tube that did not converge, a tube that is not certified
def test_a_tube_that_did_not_converge_is_verified_honestly(art: Artifacts, tmp_path: Path) -> None:
    tube = tmp_path / "t" / "tube.pt"
    res = invoke("train", art.spec, "-o", tube, "--epochs", 1, "-q", "--no-route")
    assert res.exit_code == 1 and "not converged" in res.output, res.output
    assert load_tube(tube).converged is False  # written, and marked
    res = invoke("verify", tube)
    cert = load_certificate(tube.parent / "certificate.json")
    assert res.exit_code == (0 if cert.status == "certified" else 1), res.output
    assert cert.status in res.output
    assert cert.status == "violated"  # one epoch from the straight line: it crosses the rock
    assert "warning: this tube's training did not converge" in res.output
    assert "did not converge" not in invoke("verify", art.tube, "-o", tmp_path / "c.json").output
    # simulate warns: the certificate beside the tube says violated
    res = invoke("simulate", tube, "-o", tmp_path / "r.mcap")
    assert "warning: the tube is not certified (certificate violated)" in res.output
    meta = read_rollouts(tmp_path / "r.mcap").metadata
    assert meta["certified"] == "false" and meta["certificate_status"] == "violated"
    assert "not certified (certificate violated)" in meta["warning"]


def _other_tubes_certificate(art: Artifacts, path: Path) -> None:
    from pinstt_cli.proof.certificate import save_certificate
    from pinstt_cli.proof.verification import verify

    cert = verify(load_tube(art.tube))  # a genuine certificate, of another tube
    save_certificate(dataclasses.replace(cert, tube_sha256="0" * 64), path)


@pytest.mark.parametrize("beside", ["certified", "none", "truncated", "another-tube"])
def test_simulate_warns_when_the_tube_is_not_certified(
    art: Artifacts, tmp_path: Path, beside: str
) -> None:
    tube = tmp_path / "tube.pt"
    shutil.copy(art.tube, tube)
    cert = tmp_path / "certificate.json"
    if beside == "certified":
        shutil.copy(art.cert, cert)
    elif beside == "truncated":
        cert.write_bytes(art.raw["certificate.json"][:100])
    elif beside == "another-tube":
        _other_tubes_certificate(art, cert)
    status = {"certified": "certified", "none": "absent", "truncated": "unreadable"}.get(
        beside, "for-another-tube"
    )
    res = invoke("simulate", tube)
    assert res.exit_code == 0, res.output  # a certificate found beside the tube is advisory
    meta = read_rollouts(tmp_path / "rollout.mcap").metadata
    assert meta["certificate_status"] == status
    if beside == "certified":
        assert "warning" not in res.output and "warning" not in meta
        assert meta["certified"] == "true"
        return
    said = f"warning: the tube is not certified (certificate {status})"
    assert said in res.output and "evidence, not a proof" in res.output
    assert meta["certified"] == "false" and f"(certificate {status})" in meta["warning"]
    if beside == "truncated":
        assert f"warning: ignoring {cert}" in res.output
    if beside == "another-tube":  # both tubes named by hash
        said = " ".join(res.output.split())
        assert "not a certificate of this tube: it certifies tube 000000000000" in said
        assert f"not this tube {load_tube(tube).sha256[:12]}" in said


# ----------------------------------------------------------------------------------------
# 6. Truncated certificates and logs given explicitly: exit 2, the file named
@pytest.mark.parametrize("keep", [0, 1, 0.5, -2])
@pytest.mark.parametrize("how", ["report --certificate", "simulate --certificate",
                                 "report --rollout"])  # fmt: skip
def test_truncated_certificate_or_log_given_explicitly_exits_2(
    art: Artifacts, tmp_path: Path, how: str, keep: float
) -> None:
    name = "rollout.mcap" if "rollout" in how else "certificate.json"
    raw = art.raw[name]
    cut = int(keep * len(raw)) if isinstance(keep, float) else keep % len(raw)
    bad = tmp_path / "in" / name
    bad.parent.mkdir()
    bad.write_bytes(raw[:cut])
    out = tmp_path / "out"
    if how.startswith("report"):
        args = ["report", how.split()[1], bad, "--spec", art.spec, "-o", out, "--no-figures"]
    else:
        args = ["simulate", art.tube, "--certificate", bad, "-o", out / "r.mcap"]
    res = invoke(*args)
    assert res.exit_code == 2, res.output
    line = " ".join(res.output.split())
    assert f"error: {bad}: " in line
    what = "MCAP|rollout log" if name.endswith("mcap") else "certificate"
    assert re.search(f"(truncated|not|corrupt).*({what})|({what}).*truncated", line), line
    assert not out.exists()
