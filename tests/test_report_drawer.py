"""The report built by a process forked before the artifacts are loaded (issue 31,
``pipeline.drawer``): the same report as built here; a drawer that raises, dies, is
interrupted or cannot be forked leaves the build here (its error raised here); bad input ends
it. Figures as digests (figure_helpers.stand_in_png): what is checked is who builds, not
pixels (test_figure_reuse checks two processes' real PNG bytes)."""

from __future__ import annotations

import errno
import gc
import multiprocessing
import multiprocessing.context
import os
from pathlib import Path

import pytest
from figure_helpers import stand_in_png
from process_helpers import run_python
from test_figure_reuse import TRAINING
from test_report import make_spec, straight_tube

from pinstt_cli.errors import InputError
from pinstt_cli.learn.checkpoint import save_tube
from pinstt_cli.outputs import report as report_module
from pinstt_cli.pipeline import artifacts, drawer, generate_report


@pytest.fixture
def run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    stand_in_png(monkeypatch)
    folder = tmp_path / "run"
    folder.mkdir()
    save_tube(straight_tube(make_spec(moving=False), training=dict(TRAINING)), folder / "tube.pt")
    return folder


@pytest.fixture
def answers(monkeypatch: pytest.MonkeyPatch) -> list[bool]:
    """One entry per Drawer.result asked for: whether the drawer gave the report."""
    seen: list[bool] = []
    real = drawer.Drawer.result

    def result(self):  # noqa: ANN001, ANN202
        rep = real(self)
        seen.append(rep is not None)
        return rep

    monkeypatch.setattr(drawer.Drawer, "result", result)
    return seen


def _files(folder: Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes()
            for p in sorted(folder.rglob("*")) if p.is_file()}  # fmt: skip


def _clean() -> None:
    """No drawer left running, the collector thawed."""
    assert multiprocessing.active_children() == []
    assert gc.get_freeze_count() == 0


def test_the_drawer_builds_the_report_built_here(run: Path, tmp_path: Path, answers) -> None:
    there, _ = generate_report(run, out_dir=tmp_path / "there", animate=False, workers=2)
    assert answers == [True]
    _clean()
    here, _ = generate_report(run, out_dir=tmp_path / "here", animate=False, workers=1)
    assert answers == [True]  # one process: no drawer
    assert there == here and len(here.figures) >= 3
    assert _files(tmp_path / "there") == _files(tmp_path / "here")


def test_a_drawer_that_raises_or_dies_leaves_the_build_here(
    run: Path, tmp_path: Path, answers, monkeypatch: pytest.MonkeyPatch
) -> None:
    parent = os.getpid()
    real = report_module.build_report
    here, _ = generate_report(run, out_dir=tmp_path / "ref", animate=False, workers=1)
    for how in ("raises", "dies"):

        def build_report(*args, how=how, **kwargs):  # noqa: ANN001, ANN002, ANN003, ANN202
            if os.getpid() != parent:
                if how == "dies":
                    os._exit(3)
                raise RuntimeError("the drawer's failure")
            return real(*args, **kwargs)

        monkeypatch.setattr(report_module, "build_report", build_report)
        rep, _ = generate_report(run, out_dir=tmp_path / how, animate=False, workers=2)
        assert rep == here
        _clean()
    assert answers == [False, False]

    def fails(*args, **kwargs):  # noqa: ANN002, ANN003, ANN202
        raise ValueError("the build's own error")

    monkeypatch.setattr(report_module, "build_report", fails)
    with pytest.raises(ValueError, match="the build's own error"):  # raised here, as without
        generate_report(run, out_dir=tmp_path / "fails", animate=False, workers=2)
    assert answers == [False, False, False]
    _clean()


def test_bad_input_ends_the_drawer(tmp_path: Path, answers) -> None:
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(InputError, match="no spec to report on"):
        generate_report(empty, out_dir=tmp_path / "out", workers=2)
    assert answers == [] and not (tmp_path / "out").exists()
    _clean()


def test_a_fork_that_fails_proves_beside_the_import(
    run: Path, tmp_path: Path, answers, monkeypatch: pytest.MonkeyPatch
) -> None:
    """No drawer (fork's EAGAIN): the report built here, the certificate's proof beside
    matplotlib's import as before the drawer (pipeline.beside), the collector thawed."""
    real_start = multiprocessing.context.ForkProcess.start

    def start(proc) -> None:  # noqa: ANN001
        if proc._target is drawer._draw:
            raise OSError(errno.EAGAIN, "Resource temporarily unavailable")
        real_start(proc)

    monkeypatch.setattr(multiprocessing.context.ForkProcess, "start", start)
    beside: list[object] = []
    real_recheck = artifacts.recheck_certificate

    def recheck(art, meanwhile=None):  # noqa: ANN001, ANN202
        beside.append(meanwhile)
        return real_recheck(art, meanwhile)

    monkeypatch.setattr(artifacts, "recheck_certificate", recheck)
    rep, _ = generate_report(run, out_dir=tmp_path / "out", animate=False, workers=2)
    assert answers == [] and len(beside) == 1 and beside[0] is not None
    assert len(rep.figures) >= 3
    _clean()


def test_a_ctrl_c_in_the_drawer_ends_it_quietly(
    run: Path, tmp_path: Path, answers, monkeypatch: pytest.MonkeyPatch, capfd
) -> None:
    """A Ctrl-C reaches the drawer too (the terminal's process group): it ends without
    multiprocessing's traceback; this process goes on (here: builds the report itself)."""
    from pinstt_cli.outputs.figures import style

    parent = os.getpid()
    real = style.warm_up

    def warm_up() -> None:
        if os.getpid() != parent:
            raise KeyboardInterrupt
        real()

    monkeypatch.setattr(style, "warm_up", warm_up)
    rep, _ = generate_report(run, out_dir=tmp_path / "out", animate=False, workers=2)
    assert answers == [False] and len(rep.figures) >= 3
    assert "Traceback" not in capfd.readouterr().err
    _clean()


@pytest.mark.parametrize(
    ("argv", "env", "draws"),
    [
        (["/venv/bin/pinstt", "report", "runs/x"], {}, True),
        (["/src/pinstt_cli/__main__.py", "report", "runs/x", "-o", "out"], {}, True),
        (["/venv/bin/pinstt", "report", "runs/x", "--no-animation"], {}, True),
        (["/venv/bin/pinstt", "report", "runs/x", "--no-figures"], {}, False),
        (["/venv/bin/pinstt", "report", "--help"], {}, False),
        (["/venv/bin/pinstt", "report", "-h"], {}, False),
        (["/venv/bin/pinstt", "run", "spec.yaml"], {}, False),
        (["/venv/bin/pinstt"], {}, False),
        (["/venv/bin/pytest", "report"], {}, False),  # another program
        (["/venv/bin/pinstt", "report", "runs/x"], {"_PINSTT_COMPLETE": "complete_bash"}, False),
    ],
)
def test_which_command_lines_fork_the_drawer_early(argv, env, draws, monkeypatch) -> None:
    from pinstt_cli.cli import early

    for k, v in env.items():
        monkeypatch.setenv(k, v)
    assert early.draws(argv) is draws


def test_the_early_drawer_builds_the_report(
    run: Path, tmp_path: Path, answers, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Forked as the command line starts (cli.early), with the workers decided then (a
    count taken later would count the drawer: here, one process): generate_report takes it,
    the same report as built here."""
    from pinstt_cli.cli import early
    from pinstt_cli.pipeline import cores

    monkeypatch.setattr(cores, "figure_workers", lambda: 2)
    early.start_report_drawer(["pinstt", "report", str(run)])
    assert len(drawer._EARLY) == 1
    monkeypatch.setattr(artifacts, "figure_workers", lambda: 1)
    there, _ = generate_report(run, out_dir=tmp_path / "there", animate=False)
    assert answers == [True] and drawer.take_early() is None
    _clean()
    here, _ = generate_report(run, out_dir=tmp_path / "here", animate=False)
    assert answers == [True] and there == here
    assert _files(tmp_path / "there") == _files(tmp_path / "here")


@pytest.mark.parametrize(("arg", "says"), [("--bogus", "No such option"), (None, "not a folder")])
def test_an_early_drawer_not_used_is_ended(tmp_path: Path, arg, says) -> None:
    """Bad input: exit 2 with the reason, no traceback, and the process ends. An option the
    command line refuses (the drawer never taken: multiprocessing's exit handler would wait
    for a child it did not end, so the drawer is ended before) or a folder that is none (taken,
    then ended by generate_report)."""

    code = (
        "import sys; sys.argv = ['pinstt', 'report', sys.argv[1]]\n"
        "from pinstt_cli.pipeline import cores, drawer\n"
        "cores.figure_workers = lambda: 2\n"
        "from pinstt_cli.cli import main\n"
        "assert len(drawer._EARLY) == 1\n"
        "main()\n"
    )
    res = run_python(code, arg or tmp_path / "nothing")
    assert res.returncode == 2, res.stderr
    assert says in res.stdout + res.stderr
    assert "Traceback" not in res.stderr


def test_a_drawer_whose_parent_dies_ends(tmp_path: Path) -> None:
    """A parent gone without a word (killed: no handler runs) closes the drawer's pipe: the
    drawer ends after its warm-up (none here). Before, the drawer held its own copy of the
    parent's end of that pipe, and waited on it for ever."""
    import time

    code = (
        "import os\n"
        "from pinstt_cli.outputs.figures import style\n"
        "style.warm_up = lambda: None\n"  # (matplotlib's import: not what is tested)
        "from pinstt_cli.pipeline.drawer import Drawer\n"
        "d = Drawer.start()\n"
        "print(d._proc.pid, flush=True)\n"
        "os._exit(0)\n"
    )
    res = run_python(code)
    pid = int(res.stdout.split()[0])
    for _ in range(1200):  # up to a minute, in steps (a bound, not a timing)
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return
        time.sleep(0.05)
    os.kill(pid, 9)
    raise AssertionError(f"the drawer {pid} outlived its parent")


def test_a_certificate_the_proof_does_not_give_is_built_here(
    tmp_path: Path, answers, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The drawer builds the report of the certificate as its file says while it is proved
    again here; a file edited into "certified" (consistent, re-hashed) is refused by the
    proof, so the drawer's report is not used (never asked for) and the one built here says
    "not certified for this tube", as with one process."""
    import json

    from verify_helpers import forged_certified
    from verify_helpers import make_spec as verify_spec
    from verify_helpers import straight_tube as verify_tube

    from pinstt_cli.proof.verification import verify

    stand_in_png(monkeypatch)
    rock = {"name": "rock", "ball": {"center": [5.0, 0.0], "radius": 0.6}}
    tube = verify_tube(verify_spec(obstacles=[rock]))
    cert = verify(tube)
    assert cert.status == "violated"
    tube_path = save_tube(tube, tmp_path / "tube.pt")
    data = json.loads(cert.to_json())
    forged = forged_certified(data)
    cert_path = tmp_path / "forged.json"
    cert_path.write_text(json.dumps(forged))
    reports = {}
    for workers in (2, 1):
        out = tmp_path / f"w{workers}"
        reports[workers], _ = generate_report(tube=tube_path, certificate=cert_path, out_dir=out,
                                              animate=False, workers=workers)  # fmt: skip
        _clean()
    assert answers == []  # the guess was wrong: the drawer's report never asked for
    assert reports[2] == reports[1]
    assert any("not certified for this tube" in w for w in reports[2].warnings)
    assert _files(tmp_path / "w2") == _files(tmp_path / "w1")


def test_one_blas_thread_before_numpy_unless_chosen() -> None:
    """`pinstt report` starts OpenBLAS with one thread (its threads' start cost the drawer's
    core about 0.1 s of CPU a process), set before numpy is first imported: importing the
    package imports no numpy; a value the user set is kept; with numpy already imported
    nothing is changed (too late to mean anything)."""

    code = (
        "import sys; sys.argv = ['pinstt', 'report', sys.argv[1]]\n"
        "import pinstt_cli\n"
        "assert 'numpy' not in sys.modules, 'numpy imported with the package'\n"
        "import pinstt_cli.cli, os\n"
        "print(os.environ.get('OPENBLAS_NUM_THREADS'))\n"
        "os.environ.pop('OPENBLAS_NUM_THREADS', None)\n"
        "pinstt_cli.cli.early.one_blas_thread()\n"
        "print(os.environ.get('OPENBLAS_NUM_THREADS'))\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    for chosen, says in ((None, ["1", "None"]), ("4", ["4", "None"])):
        res = run_python(
            code,
            "/nonexistent-run",
            env=env if chosen is None else {**env, "OPENBLAS_NUM_THREADS": chosen},
        )
        assert res.returncode == 0, res.stderr
        assert res.stdout.split() == says


def test_the_drawer_is_forked_before_the_artifacts_loading_is_imported(tmp_path: Path) -> None:
    """cli.early forks the drawer with what both processes need imported (numpy, the spec,
    the tube: inherited) and not what only this one does (the artifacts' loading, the stages,
    PyYAML, typer): the drawer's path to drawing is shorter by them (the spec imports PyYAML
    only to read or write a YAML text)."""

    code = (
        "import sys; sys.argv = ['pinstt', 'report', sys.argv[1]]\n"
        "from pinstt_cli.pipeline import cores, drawer\n"
        "cores.figure_workers = lambda: 2\n"
        "seen = []\n"
        "start = drawer.Drawer.start\n"
        "def noted(workers=2):\n"
        "    seen.append(sorted(m for m in ('numpy', 'pinstt_cli.spec', 'pinstt_cli.tube',\n"
        "        'pinstt_cli.pipeline.artifacts', 'pinstt_cli.pipeline.stages', 'typer', 'yaml')\n"
        "        if m in sys.modules))\n"
        "    return start(workers)\n"
        "drawer.Drawer.start = noted\n"
        "import pinstt_cli.cli\n"
        "print(*seen[0])\n"
    )
    res = run_python(code, tmp_path / "nothing")
    assert res.returncode == 0, res.stderr
    assert res.stdout.split() == ["numpy", "pinstt_cli.spec", "pinstt_cli.tube"]
