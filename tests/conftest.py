"""What the test files share: one thread per xdist worker, and tubes trained once per session.

* ``make test`` runs one pytest-xdist worker per core. torch's and OpenBLAS's own threads on
  top of that oversubscribe the cores (their workers spin while the other pytest worker
  computes): each worker runs single-threaded unless the environment already says otherwise.
  A plain ``pytest`` (no workers) keeps the libraries' defaults.
* ``trained``: a spec trained with ``train(spec)`` (and verified with ``verify(tube)`` when a
  test asks for the certificate) once per session, that is once per xdist worker that needs
  it. What it returns is shared: read it, never change it (copy a file or a tube to change it).
"""

from __future__ import annotations

import functools
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

if os.environ.get("PYTEST_XDIST_WORKER"):  # before numpy and torch are imported
    for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(_var, "1")

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Trained:
    """A spec, what ``train(spec)`` gave for it, and (on first use) ``verify`` of its tube."""

    spec: Any
    result: Any  # TrainResult

    @property
    def tube(self) -> Any:
        return self.result.tube

    @functools.cached_property
    def certificate(self) -> Any:
        from pinstt_cli.proof.verification import verify

        return verify(self.tube)


@pytest.fixture(scope="session")
def trained() -> Any:
    """``trained(source)``: the :class:`Trained` of ``source``, a spec of specs/ by its stem
    ("stl-five-stage") or a spec's YAML text, trained once per session."""
    from pinstt_cli.learn.training import train
    from pinstt_cli.spec import load_spec, load_spec_text

    cache: dict[str, Trained] = {}

    def get(source: str) -> Trained:
        if source not in cache:
            if "\n" in source:
                spec = load_spec_text(source)
            else:
                spec = load_spec(ROOT / "specs" / f"{source}.yaml")
            cache[source] = Trained(spec, train(spec))
        return cache[source]

    return get
