"""What the test files share: one thread per xdist worker, the plants' entry points read once,
and tubes trained once per session.

* ``make test`` runs one pytest-xdist worker per core. torch's and OpenBLAS's own threads on
  top of that oversubscribe the cores (their workers spin while the other pytest worker
  computes): each worker runs single-threaded unless the environment already says otherwise.
  A plain ``pytest`` (no workers) keeps the libraries' defaults.
* The ``pinstt.plants`` entry points are read once per session (see
  :func:`_read_plant_entry_points_once`), and Typer's click command of an app is built once
  (see :func:`_build_each_cli_once`).
* ``trained``: a spec trained with ``train(spec)`` (and verified with ``verify(tube)`` when a
  test asks for the certificate) once per session, for every xdist worker together: the
  first worker that needs a source trains it under a file lock in the session's shared
  temporary folder and pickles the result; the others wait for that file and load it
  (training is deterministic given the spec: the same tube, hash for hash, as training it
  again). What it returns is shared: read it, never change it (copy a file or a tube to
  change it).
"""

from __future__ import annotations

import fcntl
import functools
import hashlib
import os
import pickle
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

if sys.dont_write_bytecode and sys.pycache_prefix is None:
    # PYTHONDONTWRITEBYTECODE keeps __pycache__ folders out of the work tree; without any cache
    # every worker re-rewrites the test modules' asserts and every process compiles pinstt
    # again (3 s per worker, 0.25 s per subprocess). The cache goes to a temporary folder
    # instead, for this process and the processes the tests start.
    sys.pycache_prefix = os.path.join(tempfile.gettempdir(), f"pinstt-pycache-{os.getuid()}")
    sys.dont_write_bytecode = False
    os.environ["PYTHONPYCACHEPREFIX"] = sys.pycache_prefix
    os.environ.pop("PYTHONDONTWRITEBYTECODE", None)

if os.environ.get("PYTEST_XDIST_WORKER"):  # before numpy and torch are imported
    for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(_var, "1")

ROOT = Path(__file__).resolve().parents[1]


def _read_plant_entry_points_once() -> None:
    """pinstt reads its plants' entry points on every spec validation (plants.plant_names): a
    scan of every installed distribution, 5 ms in the dev environment, 4400 times a session
    (a tenth of the suite's CPU). The distributions do not change during a session, so that
    one group is read once; every other group, and a test that replaces
    ``importlib.metadata.entry_points`` itself (test_plants), get the real function."""
    import importlib.metadata as md

    real = md.entry_points
    found: list[Any] = []

    @functools.wraps(real)
    def entry_points(**params: Any) -> Any:
        plants = sys.modules.get("pinstt_cli.plants")
        if plants is None or params != {"group": plants.ENTRY_POINT_GROUP}:
            return real(**params)
        if not found:
            found.append(real(**params))
        return found[0]

    md.entry_points = entry_points


_read_plant_entry_points_once()


def _build_each_cli_once() -> None:
    """Typer builds the click command of an app (every command's parameters from its type
    hints) on every ``CliRunner.invoke`` and every in-process ``app([...])``: 6 ms, some 1500
    times a session. A process builds it once: ``pinstt`` itself builds it once per run, and
    the commands are registered when pinstt_cli.cli is imported. The build is kept per app
    and per what it is built from (the app's registered commands and groups, and the one
    environment variable Typer's completion options read); the same click command parses each
    invocation afresh, as a second call of ``app()`` in one process would."""
    import typer.main
    import typer.testing

    real = typer.main.get_command
    built: dict[tuple[Any, ...], tuple[Any, Any]] = {}

    @functools.wraps(real)
    def get_command(typer_instance: Any) -> Any:
        key = (
            id(typer_instance),
            tuple(map(id, typer_instance.registered_commands)),
            tuple(map(id, typer_instance.registered_groups)),
            id(typer_instance.registered_callback),
            os.environ.get("_TYPER_COMPLETE_TEST_DISABLE_SHELL_DETECTION"),
        )
        if key not in built:  # the app is kept with its build: its id is not reused
            built[key] = (typer_instance, real(typer_instance))
        return built[key][1]

    typer.main.get_command = get_command
    typer.testing._get_command = get_command  # CliRunner.invoke's own name for it


_build_each_cli_once()


@dataclass(frozen=True)
class Trained:
    """A spec, what ``train(spec)`` gave for it, and (on first use) ``verify`` of its tube:
    once per session for every xdist worker together when ``folder`` is the session's shared
    folder (verify is deterministic but for its timing fields: the same certificate)."""

    spec: Any
    result: Any  # TrainResult
    folder: Path | None = None

    @property
    def tube(self) -> Any:
        return self.result.tube

    @functools.cached_property
    def certificate(self) -> Any:
        from pinstt_cli.proof.verification import verify

        if self.folder is None:
            return verify(self.tube)
        return _train_once(self.folder, f"verify\n{self.tube.sha256}", lambda: verify(self.tube))


def _shared_folder(factory: pytest.TempPathFactory) -> Path:
    """A folder every xdist worker of this session sees (the workers' base temporary folders
    share their parent); the session's own base folder without workers."""
    base = factory.getbasetemp()
    shared = (base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base) / "trained"
    shared.mkdir(exist_ok=True)
    return shared


def _train_once(folder: Path, source: str, make: Any) -> Any:
    """``make()``'s result for ``source``, computed by one worker of the session (under an
    exclusive lock on a file named by the source's hash) and pickled for the others."""
    key = hashlib.sha256(source.encode()).hexdigest()[:24]
    done = folder / f"{key}.pickle"
    with open(folder / f"{key}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes
        if done.exists():
            return pickle.loads(done.read_bytes())
        result = make()
        tmp = done.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_bytes(pickle.dumps(result))
        tmp.replace(done)
        return result


@pytest.fixture(scope="session")
def trained(tmp_path_factory: pytest.TempPathFactory) -> Any:
    """``trained(source)``: the :class:`Trained` of ``source``, a spec of specs/ by its stem
    ("stl-five-stage") or a spec's YAML text, trained once per session (all workers)."""
    from pinstt_cli.learn.training import train
    from pinstt_cli.spec import load_spec, load_spec_text

    cache: dict[str, Trained] = {}
    folder = _shared_folder(tmp_path_factory)

    def get(source: str) -> Trained:
        if source not in cache:
            if "\n" in source:
                spec = load_spec_text(source)
            else:
                spec = load_spec(ROOT / "specs" / f"{source}.yaml")
            text = source if "\n" in source else f"specs/{source}.yaml\n" + spec.model_dump_json()
            cache[source] = Trained(spec, _train_once(folder, text, lambda: train(spec)), folder)
        return cache[source]

    return get


@pytest.fixture(scope="session")
def made_once(tmp_path_factory: pytest.TempPathFactory) -> Any:
    """``made_once(name, make)``: ``make()`` once per session for every xdist worker together
    (as ``trained``: under a file lock, pickled for the others), by ``name``; for what several
    test files only read (a report drawn from the same inputs). Read it, never change it."""
    cache: dict[str, Any] = {}
    folder = _shared_folder(tmp_path_factory)

    def get(name: str, make: Any) -> Any:
        if name not in cache:
            cache[name] = _train_once(folder, f"made_once\n{name}", make)
        return cache[name]

    return get
