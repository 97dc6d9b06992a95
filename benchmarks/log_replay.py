"""The rollout log's writing cost alone: record ``write_rollouts`` calls once, replay them.

Usage:
  python benchmarks/log_replay.py record DIR [--specs 25] [--of 1000] [--every 40]
  python benchmarks/log_replay.py replay DIR [--repeat 20]

``record`` runs a sample of the generated specs of ``benchmarks/batch.py`` (those of
``batch_cost.py --specs N --of M --every K``) through a warm worker's loop, keeping every
``write_rollouts`` call's arguments (pickled, ``DIR/calls/*.pkl``) and the sha256 of the log
it wrote. ``replay`` loads them and writes each log ``--repeat`` times into a temporary file
under ``time.process_time`` (CPU of this process: user + sys), prints the CPU per log
(median over the repeats of the mean over the logs, and the min), and checks each log's bytes
against the recorded sha256 (exit 1 when one differs): the same bytes, whatever the tree.

To compare two trees, replay alternately with each on ``PYTHONPATH`` (the recording holds
only plain objects of the package: a tree whose classes pickle alike reads it).
"""

from __future__ import annotations

import argparse
import hashlib
import pickle
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))


def record(out: Path, specs: int, of: int, every: int) -> int:
    import batch_cost

    from pinstt_cli.outputs import mcap_log

    calls = out / "calls"
    calls.mkdir(parents=True, exist_ok=True)
    real = mcap_log.write_rollouts
    count = [0]

    def keep(path: Any, *a: Any, **k: Any) -> Any:
        got = real(path, *a, **k)
        digest = hashlib.sha256(Path(path).read_bytes()).hexdigest()
        with open(calls / f"{count[0]:04d}.pkl", "wb") as fh:
            pickle.dump((a, k, digest), fh, protocol=pickle.HIGHEST_PROTOCOL)
        count[0] += 1
        return got

    mcap_log.write_rollouts = keep
    rc = batch_cost.main(["--specs", str(specs), "--of", str(of), "--every", str(every),
                          "--dir", str(out / "work")])  # fmt: skip
    print(f"recorded {count[0]} write_rollouts calls in {calls}")
    return rc


def replay(src: Path, repeat: int) -> int:
    from pinstt_cli.outputs.mcap_log import write_rollouts

    loaded = []
    for f in sorted((src / "calls").glob("*.pkl")):
        with open(f, "rb") as fh:
            loaded.append(pickle.load(fh))
    if not loaded:
        print(f"no recorded calls in {src / 'calls'}")
        return 2
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "rollout.mcap"
        bad = 0
        for a, k, digest in loaded:  # once, warm, and the bytes checked
            write_rollouts(path, *a, **k)
            bad += hashlib.sha256(path.read_bytes()).hexdigest() != digest
        per_log = []
        for _ in range(repeat):
            c = time.process_time()
            for a, k, _d in loaded:
                write_rollouts(path, *a, **k)
            per_log.append((time.process_time() - c) / len(loaded))
    med, low = statistics.median(per_log), min(per_log)
    print(f"{len(loaded)} logs x {repeat}: CPU per log median {1000 * med:.2f} ms, "
          f"min {1000 * low:.2f} ms; logs differing from the recording: {bad}")  # fmt: skip
    return 1 if bad else 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("mode", choices=("record", "replay"))
    ap.add_argument("dir", type=Path)
    ap.add_argument("--specs", type=int, default=25)
    ap.add_argument("--of", type=int, default=1000)
    ap.add_argument("--every", type=int, default=40)
    ap.add_argument("--repeat", type=int, default=20)
    args = ap.parse_args(argv)
    if args.mode == "record":
        return record(args.dir, args.specs, args.of, args.every)
    return replay(args.dir, args.repeat)


if __name__ == "__main__":
    raise SystemExit(main())
