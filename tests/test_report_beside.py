"""The certificate proved again on a forked process while the report imports matplotlib
(issue 31, ``pipeline.beside``): the same certificate, the same refusal of an edited one, and
an error of the proof raised here as without the fork."""

from __future__ import annotations

import errno
import gc
import json
import multiprocessing.context
import os
import time
from pathlib import Path

import pytest
from verify_helpers import forged_certified, make_spec, straight_tube

from pinstt_cli.learn.checkpoint import save_tube
from pinstt_cli.pipeline import artifacts
from pinstt_cli.pipeline import beside as beside_module
from pinstt_cli.pipeline.beside import beside
from pinstt_cli.proof.verification import verify


def test_beside_gives_the_childs_result_and_redoes_a_failure_here() -> None:
    parent = os.getpid()
    seen: list[int] = []
    assert beside(lambda: (os.getpid() != parent, [1.5, (2, "x")]), lambda: seen.append(1)) == (
        True,
        [1.5, (2, "x")],
    )  # computed in the child, pickled back; meanwhile() ran here
    assert seen == [1]

    def fails_there() -> str:
        if os.getpid() != parent:
            raise RuntimeError("the child's failure")
        return "done here"

    assert beside(fails_there, lambda: None) == "done here"

    def fails() -> str:
        raise ValueError("the proof's own error")

    with pytest.raises(ValueError, match="the proof's own error"):
        beside(fails, lambda: None)


def test_a_silent_child_is_ended_and_the_work_done_here(monkeypatch) -> None:
    """A child that hangs (a stand-in that sleeps far past the limit, made tiny here) is ended
    and the work done here: before, the report waited for it for ever. Counted in work: the
    work runs once here, the child is not left running, the collector is thawed."""
    monkeypatch.setattr(beside_module, "LIMIT_S", 0.05)
    parent = os.getpid()
    here: list[int] = []
    children: list[object] = []
    real_start = multiprocessing.context.ForkProcess.start

    def start(proc) -> None:
        children.append(proc)
        real_start(proc)

    monkeypatch.setattr(multiprocessing.context.ForkProcess, "start", start)

    def hangs_there() -> str:
        if os.getpid() != parent:
            time.sleep(600)  # ended by the parent long before
        here.append(1)
        return "done here"

    assert beside(hangs_there, lambda: None) == "done here"
    assert here == [1] and len(children) == 1 and not children[0].is_alive()
    assert children[0].exitcode is not None and children[0].exitcode < 0  # terminated
    assert gc.get_freeze_count() == 0


def test_a_fork_that_fails_leaves_both_to_be_done_here(monkeypatch) -> None:
    """proc.start() raising OSError (fork's EAGAIN or ENOMEM): the collector thawed again,
    meanwhile() and the work both done here, no error; before, the OSError was raised with
    every object still frozen out of the collector."""

    def no_fork(proc) -> None:
        raise OSError(errno.EAGAIN, "Resource temporarily unavailable")

    monkeypatch.setattr(multiprocessing.context.ForkProcess, "start", no_fork)
    parent = os.getpid()
    seen: list[str] = []
    assert beside(lambda: (os.getpid() == parent, 7), lambda: seen.append("meanwhile")) == (
        True,
        7,
    )
    assert seen == ["meanwhile"] and gc.get_freeze_count() == 0


ROCK = {"name": "rock", "ball": {"center": [5.0, 0.0], "radius": 0.6}}


@pytest.fixture(scope="module")
def rocky(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, dict]:
    """A straight tube through a rock, its honest certificate (violated) and that data."""
    folder = tmp_path_factory.mktemp("beside")
    tube = straight_tube(make_spec(obstacles=[ROCK]))
    cert = verify(tube)
    assert cert.status == "violated"
    tube_path = save_tube(tube, folder / "tube.pt")
    cert_path = folder / "certificate.json"
    cert_path.write_text(cert.to_json())
    return tube_path, cert_path, json.loads(cert.to_json())


@pytest.mark.parametrize("forked", [False, True])
def test_the_certificate_proved_again_beside_as_here(rocky, tmp_path: Path, forked) -> None:
    """Its own certificate: the same dict either way; one edited into "certified" (consistent,
    re-hashed): refused either way, with the proof's reason."""
    tube_path, cert_path, data = rocky
    warmed: list[int] = []
    meanwhile = (lambda: warmed.append(1)) if forked else None
    art = artifacts.load_artifacts(tube=tube_path, certificate=cert_path)
    artifacts.recheck_certificate(art, meanwhile=meanwhile)
    here = artifacts.load_artifacts(tube=tube_path, certificate=cert_path)
    artifacts.recheck_certificate(here)
    assert art.certificate_problem is None and art.certificate == here.certificate
    assert art.certificate["status"] == "violated" and warmed == ([1] if forked else [])
    forged = forged_certified(data)
    path = tmp_path / "forged.json"
    path.write_text(json.dumps(forged))
    art = artifacts.load_artifacts(tube=tube_path, certificate=path)
    assert art.certificate["status"] == "certified"  # the file alone cannot tell
    artifacts.recheck_certificate(art, meanwhile=meanwhile)
    assert "the proof run again gives otherwise" in str(art.certificate_problem)
    assert any("not certified for this tube" in w for w in art.warnings)


def test_a_ctrl_c_in_a_forked_process_ends_it_quietly(capfd: pytest.CaptureFixture) -> None:
    """A Ctrl-C reaches the forked processes too (the terminal's process group): they end
    without multiprocessing's traceback, and this process goes on (here: does the work, or
    draws the job, itself). Before, each printed a KeyboardInterrupt traceback."""
    from pinstt_cli.outputs.report.render import render_jobs

    parent = os.getpid()

    def interrupted_there() -> bytes:
        if os.getpid() != parent:
            raise KeyboardInterrupt
        return b"here"

    assert beside(interrupted_there, lambda: None) == b"here"
    jobs = [interrupted_there, interrupted_there, interrupted_there]
    assert render_jobs(jobs, 2) == [b"here"] * 3
    assert "Traceback" not in capfd.readouterr().err
