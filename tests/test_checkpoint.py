"""tube.pt: round trip, integrity checks, refusal of corrupt, foreign and malicious files."""

from __future__ import annotations

import hashlib
import os
import pickle
from pathlib import Path

import numpy as np
import pytest
import torch
import typer
from train_helpers import random_tube, tiny_spec
from typer.testing import CliRunner

from pinstt_cli.cli.common import handle_errors
from pinstt_cli.errors import ArtifactError
from pinstt_cli.learn import checkpoint
from pinstt_cli.learn.checkpoint import _digest, file_sha256, load_tube, save_tube, tube_to_dict
from pinstt_cli.tube import Tube

TIMES = np.linspace(0.0, 2.0, 101)


def _tube(**tube_fields) -> Tube:
    spec = tiny_spec(**tube_fields)
    t = random_tube(spec, seed=5)
    meta = {
        "training": {
            "converged": True,
            "epochs": 12,
            "final_terms": {"workspace": 0.0, "obstacle": 0.0},
            "history": {"epoch": [0.0, 12.0], "loss": [3.5, 0.0]},
            "collocation_times": np.linspace(0, 2, 33),  # numpy arrays become lists
            "verified": None,
            "dtype": "float64",
        }
    }
    return Tube(t.spec, t.weights, t.biases, t.activation, meta)


def _write(obj: dict, path: Path) -> Path:
    torch.save(obj, path)
    return path


def _resign(obj: dict) -> dict:
    obj["payload_sha256"] = _digest(obj)
    return obj


def test_round_trip_gives_identical_evaluations(tmp_path):
    tube = _tube()
    path = save_tube(tube, tmp_path / "tube.pt")
    back = load_tube(path)
    for a, b in zip(tube.evaluate(TIMES) + tube.derivative(TIMES),
                    back.evaluate(TIMES) + back.derivative(TIMES), strict=True):  # fmt: skip
        np.testing.assert_array_equal(a, b)
    assert back.spec == tube.spec
    assert back.activation == tube.activation
    assert all(w.dtype == np.float64 for w in back.weights + back.biases)
    tr = back.metadata["training"]
    assert tr["converged"] is True and back.converged
    assert tr["epochs"] == 12 and tr["history"]["loss"] == [3.5, 0.0]
    assert tr["collocation_times"] == np.linspace(0, 2, 33).tolist()
    assert back.metadata["checkpoint"]["schema_version"] == 1
    assert back.metadata["architecture"]["hidden"] == [8]


def test_saved_file_holds_the_documented_fields(tmp_path):
    path = save_tube(_tube(), tmp_path / "tube.pt")
    obj = torch.load(path, weights_only=True, map_location="cpu")
    assert obj["format"] == "pinstt-tube" and obj["schema_version"] == 1
    for key in ("pinstt_version", "spec", "spec_sha256", "architecture", "dtype", "converged",
                "training", "weights", "biases", "payload_sha256"):  # fmt: skip
        assert key in obj
    assert obj["spec"]["task"]["horizon"] == 2.0
    assert [tuple(w.shape) for w in obj["weights"]] == [(8, 1), (3, 8)]


def test_file_sha256(tmp_path):
    path = save_tube(_tube(), tmp_path / "tube.pt")
    assert file_sha256(path) == hashlib.sha256(path.read_bytes()).hexdigest()


def test_save_is_atomic_and_leaves_no_temporary(tmp_path, monkeypatch):
    path = save_tube(_tube(), tmp_path / "tube.pt")
    before = path.read_bytes()

    def boom(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(torch, "save", boom)
    with pytest.raises(KeyboardInterrupt):
        save_tube(_tube(hidden=[4]), path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tube.pt"]


def test_spec_mismatch_is_refused(tmp_path):
    path = save_tube(_tube(), tmp_path / "tube.pt")
    other = tiny_spec(margin=0.05)
    with pytest.raises(ArtifactError) as err:
        load_tube(path, spec=other)
    from pinstt_cli.spec import spec_sha256

    a, b = spec_sha256(tiny_spec())[:12], spec_sha256(other)[:12]
    assert f"checkpoint was trained for spec {a}, not {b}" in str(err.value)
    assert load_tube(path, spec=tiny_spec()).spec == tiny_spec()  # the same spec is fine


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (lambda o: o.update(schema_version=99), "unsupported schema_version 99"),
        (lambda o: o.update(schema_version=4), "missing field(s): agent_names, agents"),
        (lambda o: o.update(schema_version=True), "unsupported schema_version True"),
        (lambda o: o.update(format="something-else"), "format marker is 'something-else'"),
        (lambda o: o.pop("biases"), "missing field(s): biases"),
        (
            lambda o: o["weights"].__setitem__(0, torch.zeros(9, 1, dtype=torch.float64)),
            "layer 0: shapes (9, 1)",
        ),  # fmt: skip
        (lambda o: o["weights"].pop(), "1 weight and 2 bias tensors"),
        (lambda o: o["weights"][1].__setitem__((0, 0), float("nan")), "not finite"),
        (lambda o: o["biases"].__setitem__(0, o["biases"][0].float()), "must be float64"),
        (lambda o: o["spec"]["tube"].update(margin=0.5), "does not match its recorded sha256"),
        (lambda o: o["spec"]["task"].update(horizon=-1.0), "embedded spec is invalid"),
        (lambda o: o["architecture"].update(activation="sin"), "does not match its spec"),
        (lambda o: o.update(converged="yes"), "converged must be true or false"),
    ],
)
def test_inconsistent_checkpoints_are_refused(tmp_path, mutate, message):
    obj = tube_to_dict(_tube())
    mutate(obj)
    path = _write(_resign(obj) if "payload_sha256" in obj and "biases" in obj else obj,
                  tmp_path / "bad.pt")  # fmt: skip
    with pytest.raises(ArtifactError) as err:
        load_tube(path)
    assert message in str(err.value)
    assert str(path) in str(err.value)


def test_content_change_without_resigning_is_refused(tmp_path):
    obj = tube_to_dict(_tube())
    obj["weights"][0][0, 0] += 1e-12
    with pytest.raises(ArtifactError, match="checksum mismatch"):
        load_tube(_write(obj, tmp_path / "t.pt"))
    obj = tube_to_dict(_tube())
    obj["training"]["converged"] = False
    with pytest.raises(ArtifactError, match="checksum mismatch"):
        load_tube(_write(obj, tmp_path / "t2.pt"))


def test_truncated_random_and_empty_files_are_refused(tmp_path):
    raw = save_tube(_tube(), tmp_path / "tube.pt").read_bytes()
    cases = {
        "empty.pt": b"",
        "random.pt": np.random.default_rng(0).bytes(4096),
        "text.pt": b"hello, I am not a checkpoint\n",
    }
    for cut in (10, len(raw) // 3, len(raw) // 2, len(raw) - 30, len(raw) - 1):
        cases[f"cut{cut}.pt"] = raw[:cut]
    for name, data in cases.items():
        p = tmp_path / name
        p.write_bytes(data)
        with pytest.raises(ArtifactError, match="not a valid pinstt tube checkpoint"):
            load_tube(p)
    with pytest.raises(ArtifactError, match="no such file"):
        load_tube(tmp_path / "missing.pt")
    with pytest.raises(ArtifactError, match="is a directory"):
        load_tube(tmp_path)


def test_bit_flips_never_load_silently_wrong(tmp_path):
    tube = _tube()
    raw = save_tube(tube, tmp_path / "tube.pt").read_bytes()
    ref = tube.evaluate(TIMES)
    ref_meta = load_tube(tmp_path / "tube.pt").metadata
    # a flip inside the weights' bytes must be refused
    at = raw.find(np.ascontiguousarray(tube.weights[1]).tobytes()[:16])
    assert at > 0
    flipped = bytearray(raw)
    flipped[at + 3] ^= 0x10
    (tmp_path / "w.pt").write_bytes(bytes(flipped))
    with pytest.raises(ArtifactError):
        load_tube(tmp_path / "w.pt")
    # any single flip: refused, or (a flip in padding) the very same tube
    refused = 0
    for pos in range(0, len(raw), 23):
        flipped = bytearray(raw)
        flipped[pos] ^= 1 << (pos % 8)
        p = tmp_path / "f.pt"
        p.write_bytes(bytes(flipped))
        try:
            back = load_tube(p)
        except ArtifactError:
            refused += 1
            continue
        for a, b in zip(ref, back.evaluate(TIMES), strict=True):
            np.testing.assert_array_equal(a, b)
        assert back.metadata == ref_meta
    assert refused > 0


class _Evil:
    def __init__(self, marker: Path):
        self.marker = str(marker)

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def test_crafted_pickle_is_refused_without_running_code(tmp_path):
    marker = tmp_path / "pwned"
    obj = tube_to_dict(_tube())
    obj["training"] = _Evil(marker)
    torch.save(obj, tmp_path / "evil.pt")  # a zip checkpoint with a code-running object
    (tmp_path / "evil.pkl").write_bytes(pickle.dumps(_Evil(marker)))  # a bare pickle
    with pytest.raises(ArtifactError, match="could run code"):
        load_tube(tmp_path / "evil.pt")
    with pytest.raises(ArtifactError, match="not a torch zip archive"):
        load_tube(tmp_path / "evil.pkl")  # refused before any unpickler sees it
    assert not marker.exists()


def test_random_bytes_are_not_called_code(tmp_path):
    (tmp_path / "r.pt").write_bytes(np.random.default_rng(0).bytes(4000))
    with pytest.raises(ArtifactError, match="not a torch zip archive"):
        load_tube(tmp_path / "r.pt")


def test_metadata_must_be_plain_data(tmp_path):
    tube = _tube()
    bad = Tube(tube.spec, tube.weights, tube.biases, tube.activation, {"training": {"x": object()}})
    with pytest.raises(TypeError, match="cannot be stored"):
        save_tube(bad, tmp_path / "t.pt")
    assert not (tmp_path / "t.pt").exists()


def test_tiny_tube_without_metadata_saves_as_not_converged(tmp_path):
    tube = random_tube(tiny_spec())
    back = load_tube(save_tube(tube, tmp_path / "t.pt"))
    assert back.converged is False


# ----------------------------------------------------------------------------------------
# The command line: a corrupt checkpoint is bad input (exit 2), with a message, no traceback
def _loader_app() -> typer.Typer:
    app = typer.Typer()

    @app.command()
    @handle_errors
    def show(path: Path) -> None:
        tube = checkpoint.load_tube(path)
        typer.echo(f"ok {tube.dim}")

    return app


def test_cli_refuses_corrupt_checkpoint_with_exit_2(tmp_path):
    raw = save_tube(_tube(), tmp_path / "tube.pt").read_bytes()
    (tmp_path / "cut.pt").write_bytes(raw[: len(raw) // 2])
    runner = CliRunner()
    ok = runner.invoke(_loader_app(), [str(tmp_path / "tube.pt")])
    assert ok.exit_code == 0 and "ok 2" in ok.output
    bad = runner.invoke(_loader_app(), [str(tmp_path / "cut.pt")])
    assert bad.exit_code == 2
    assert "not a valid pinstt tube checkpoint" in bad.output
    assert "Traceback" not in bad.output


def test_pinstt_verify_refuses_corrupt_checkpoint(tmp_path):
    from pinstt_cli.cli import app

    names = {c.name or (c.callback.__name__ if c.callback else "") for c in app.registered_commands}
    if "verify" not in names:
        pytest.skip("pinstt verify is not registered yet")
    raw = save_tube(_tube(), tmp_path / "tube.pt").read_bytes()
    (tmp_path / "cut.pt").write_bytes(raw[:-40])
    res = CliRunner().invoke(app, ["verify", str(tmp_path / "cut.pt"), "-o",
                                   str(tmp_path / "c.json")])  # fmt: skip
    assert res.exit_code == 2
    assert "not a valid pinstt tube checkpoint" in res.output
    assert not (tmp_path / "c.json").exists()


@pytest.mark.parametrize("source", ["random", "stl-five-stage", "fleet-swap-8"])
def test_checkpoint_sha256_is_the_loaded_tubes_hash(tmp_path, trained, source):
    """What checkpoint_sha256 remembers of a file is what loading it gives (a tube with a
    base curve and a fleet too), and a file whose bytes change is read and checked again."""
    tube = _tube() if source == "random" else trained(source).tube
    path = save_tube(tube, tmp_path / "tube.pt")
    remembered = checkpoint.checkpoint_sha256(path)
    assert checkpoint._CONTENT_BY_BYTES  # remembered by its bytes
    assert remembered == checkpoint.checkpoint_sha256(path)  # from memory
    checkpoint._CONTENT_BY_BYTES.clear()
    assert remembered == checkpoint.checkpoint_sha256(path) == load_tube(path).sha256
    assert remembered == tube.sha256


def test_checkpoint_sha256_refuses_a_saved_tube_that_loading_refuses(tmp_path):
    """A tube this process built and saved with NaN weights (a diverged training) gets no
    hash: checkpoint_sha256 refuses it as load_tube does (saving remembers nothing)."""
    tube = _tube()
    tube.weights[0][0, 0] = float("nan")
    path = save_tube(tube, tmp_path / "tube.pt")
    with pytest.raises(ArtifactError, match="not finite"):
        load_tube(path)
    with pytest.raises(ArtifactError, match="not finite"):
        checkpoint.checkpoint_sha256(path)


def test_checkpoint_sha256_of_a_changed_file_is_its_own(tmp_path):
    path = save_tube(_tube(), tmp_path / "tube.pt")
    before = checkpoint.checkpoint_sha256(path)  # remembered
    obj = tube_to_dict(_tube())
    obj["weights"][0][0, 0] += 1e-3
    _write(_resign(obj), path)  # another valid tube under the same name (a stale record's)
    assert checkpoint.checkpoint_sha256(path) == load_tube(path).sha256 != before
    _write(tube_to_dict(_tube()) | {"payload_sha256": "0" * 64}, path)  # tampered
    with pytest.raises(ArtifactError, match="checksum mismatch"):
        checkpoint.checkpoint_sha256(path)
    path.write_bytes(b"")
    with pytest.raises(ArtifactError, match="empty"):
        checkpoint.checkpoint_sha256(path)
    with pytest.raises(ArtifactError, match="no such file"):
        checkpoint.checkpoint_sha256(tmp_path / "none.pt")
