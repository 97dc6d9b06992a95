"""A wider held-out sweep of stlpy-like tasks: feasible ones with a witness, sealed infeasible ones.

Each variant is a pinstt spec not in the repository, of one of two kinds:

* **feasible**: ``benchmarks/stlpy_witness.py`` builds a curve (grid paths timed rest to rest at
  0.9 L_c and 0.9 A, a ball of r_d + 0.04 m) and the same dense sampling that checks every
  certificate (``stlpy._dense_check``: the formula at 20 001 times) accepts it; when the stlpy
  horizon is too short for the witness, the horizon (and the windows with it) is stretched to
  1.1 times the witness's time plus 1 s and the row says so;
* **sealed**: infeasible by construction, for a reason the row states (stones whose box-overlap
  components keep the start's from the target's by at least 0.1 m; two boxes that touch along
  0.03 m < 2 r_d; a key or every member of a visit inside a closed ring of walls; a dwell whose
  region lies farther than L_c b from the start, b the window's end).

Families: RandomMultitarget seeds 1-10 (3 or 6 groups, a free end), SteppingStones seeds 2-10
(15 stones, stlpy's T = 15 or stretched), EitherOr / ReachAvoid / NarrowPassage with their
regions moved, DoorPuzzle with three key/door pairs (stretched; keys moved; one key walled in),
union workspaces with thin overlaps, ``any_of`` targets and visits with one member walled in.
Every claim is counted: certified / infeasible (proved) / undecided / failed, and a **false
claim** is a certificate on a sealed variant or one the dense check refutes, or an
"infeasible" on a variant with a witness; an **unconfirmed** one is an "infeasible" on a
variant neither sealed nor witnessed that no check confirms or refutes (``stlpy.check_claim``),
counted apart, never among the claims that hold.

Run: ``.venv/bin/python benchmarks/stlpy_sweep.py`` (``--only TEXT``, ``--list`` to print the
variants and their witnesses without training, ``--accel 0``).
"""

from __future__ import annotations

import argparse
import importlib.util
import math
import os
import statistics
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import stlpy_witness as sw  # noqa: E402  (benchmarks/ is no package)


def _load_bench() -> Any:
    spec = importlib.util.spec_from_file_location("stlpy_bench", HERE / "stlpy.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


sb = _load_bench()


# ----------------------------------------------------------------------------------------
# Families: each maker takes the horizon T and returns a spec dict
def _ring(box: tuple[float, float, float, float], gap: float = 0.3, t: float = 0.2,
          name: str = "ring") -> list[dict]:  # fmt: skip
    """Four walls of thickness t closing the rectangle box grown by gap (corners overlap)."""
    x0, x1, y0, y1 = box[0] - gap, box[1] + gap, box[2] - gap, box[3] + gap
    walls = [(x0 - t, x1 + t, y0 - t, y0), (x0 - t, x1 + t, y1, y1 + t),
             (x0 - t, x0, y0 - t, y1 + t), (x1, x1 + t, y0 - t, y1 + t)]  # fmt: skip
    return [{"name": f"{name}-{k}", **sb._box(w)} for k, w in enumerate(walls)]


def multitarget(seed: int, groups: int) -> Any:
    def make(T: float) -> dict:
        obstacles, gs = sb.multitarget_regions(seed, num_groups=groups)
        visits = [{"name": f"group-{k}", "any_of": [sb._box(b) for b in g], "within": [0.0, T]}
                  for k, g in enumerate(gs)]  # fmt: skip
        task = {"horizon": T, "workspace": sb._ws(10, 10), "start": sb._start((5.0, 2.0)),
                "visits": visits, "obstacles": sb._named(obstacles)}  # fmt: skip
        return sb._di(task, f"RandomMultitarget-{seed}-{groups}g")

    return make


def steppingstones(seed: int, count: int = 15) -> Any:
    def make(T: float) -> dict:
        s = sb.stepping_stones(seed=seed, count=count, T=T, x0=None)
        s["name"] = f"SteppingStones-{seed}" + ("" if count == 15 else f"-{count}")
        return s

    return make


def stones_connected(seed: int, count: int = 30) -> Any:
    """stlpy's stones at ``seed``; the start on the first stone of the largest box-overlap
    component, the target on that component's stone farthest from it."""
    from scipy.sparse.csgraph import connected_components

    st = np.array(sb.stones(seed, count))
    lo, hi = st[:, [0, 2]], st[:, [1, 3]]
    meet = np.all((lo[:, None] <= hi[None]) & (lo[None] <= hi[:, None]), axis=2)
    lab = connected_components(meet, directed=False)[1]
    big = np.flatnonzero(lab == np.bincount(lab).argmax())
    mid = (lo + hi) / 2
    a = big[0]
    b = big[np.argmax(np.linalg.norm(mid[big] - mid[a], axis=1))]

    def make(T: float) -> dict:
        task = {"horizon": T, "workspace": {"union": [sb._box(s) for s in st]},
                "start": sb._start(mid[a]), "target": sb._ball_in(st[b])}  # fmt: skip
        return sb._di(task, f"SteppingStones-{seed}-{count}-joined")

    return make


def stones_sealed(seed: int, count: int = 15) -> str | None:
    """Why the stones keep the start from the target (exact box overlaps), or None."""
    st = np.array(sb.stones(seed, count))
    lo, hi = st[:, [0, 2]], st[:, [1, 3]]
    meet = np.all((lo[:, None] <= hi[None]) & (lo[None] <= hi[:, None]), axis=2)
    from scipy.sparse.csgraph import connected_components

    lab = connected_components(meet, directed=False)[1]
    if lab[0] == lab[-1]:
        return None
    a, b = np.flatnonzero(lab == lab[0]), np.flatnonzero(lab != lab[0])
    gap = min(np.linalg.norm(np.maximum(np.maximum(lo[i] - hi[j], lo[j] - hi[i]), 0.0))
              for i in a for j in b)  # fmt: skip
    return None if gap < 0.1 else f"the start's stones are {gap:.3f} m from every other stone"


def moved(kind: str, seed: int) -> Any:
    d = np.random.default_rng(1000 + seed).uniform(-1.5, 1.5, 2)

    def mv(b: tuple) -> tuple:
        return (b[0] + d[0], b[1] + d[0], b[2] + d[1], b[3] + d[1])

    def make(T: float) -> dict:
        if kind == "EitherOr":
            s = sb.either_or(t1=mv((1, 2, 6, 7)), t2=mv((7, 8, 4.5, 5.5)),
                             obstacle=mv((3, 5, 4, 6)), T=T)  # fmt: skip
        elif kind == "ReachAvoid":
            s = sb.reach_avoid(goal=mv((7, 8, 8, 9)), obstacle=mv((3, 5, 4, 6)), T=T)
        else:
            obs = [sb.NARROW_OBSTACLES[0], mv(sb.NARROW_OBSTACLES[1]), sb.NARROW_OBSTACLES[2],
                   sb.NARROW_OBSTACLES[3]]  # fmt: skip
            s = sb.narrow_passage(T=T, obstacles=obs)
        s["name"] = f"{kind}-moved-{seed}"
        return s

    return make


def doors3(shift: float = 0.0, walled: bool = False) -> Any:
    def make(T: float) -> dict:
        s = sb.door_puzzle(pairs=3, T=T)
        keys = [(k[0], k[1], k[2] + shift * (1 if k[2] < 5 else -1),
                 k[3] + shift * (1 if k[2] < 5 else -1)) for k in sb.KEYS[:3]]  # fmt: skip
        for i, v in enumerate(s["task"]["visits"]):
            v.update(sb._box(keys[i]))
        if walled:
            s["task"]["obstacles"] += _ring(keys[2], name="key-3-wall")
        s["name"] = "DoorPuzzle-3" + (f"-keys-moved-{shift:g}" if shift else "") + (
            "-key-walled" if walled else "")  # fmt: skip
        return s

    return make


def union_corridor(touch: float | None) -> Any:
    """Three boxes in a row; consecutive ones overlap by 0.3 m, or (touch) the last two meet
    along an edge of only ``touch`` m."""

    def make(T: float) -> dict:
        b0, b1 = (0.0, 2.0, 0.0, 1.0), (1.7, 2.7, 0.7, 3.0)
        b2 = (2.4, 5.0, 2.4, 3.4) if touch is None else (2.7, 5.0, 3.0 - touch, 4.0)
        ws = {"union": [sb._box(b) for b in (b0, b1, b2)]}
        goal = (4.0, 2.9) if touch is None else (4.2, 3.5)
        task = {"horizon": T, "workspace": ws, "start": sb._start((0.5, 0.5)),
                "target": {"center": list(goal), "radius": 0.2}}  # fmt: skip
        return sb._di(task, "Union-thin-overlap" if touch is None else f"Union-touch-{touch:g}")

    return make


def any_of_walled(what: str) -> Any:
    def make(T: float) -> dict:
        if what == "target":  # the goal walled in, a second goal open: training must choose
            s = sb.reach_avoid(T=T)
            s["task"]["target"] = {"any_of": [sb._ball_in((7, 8, 8, 9)), sb._ball_in((8, 9, 1, 2))]}
            s["task"]["obstacles"] += _ring((7, 8, 8, 9), name="goal-wall")
        elif what == "visit":  # EitherOr with t2 walled in
            s = sb.either_or(T=T)
            s["task"]["obstacles"] += _ring((7, 8, 4.5, 5.5), name="t2-wall")
        else:  # sealed: both of EitherOr's members walled in
            s = sb.either_or(T=T)
            s["task"]["obstacles"] += _ring((7, 8, 4.5, 5.5), name="t2-wall")
            s["task"]["obstacles"] += _ring((1, 2, 6, 7), name="t1-wall")
        s["name"] = f"any_of-{what}-walled"
        return s

    return make


def late_dwell(T: float) -> dict:
    """A dwell of 8 s in a box whose nearest ball centre is 7.85 m from the start, within
    [0, 6] at L_c = 1: it cannot be reached by τ <= 6 (it could by 6 + 8)."""
    s = sb.reach_avoid(T=T)
    s["task"]["visits"] = [{"name": "far", **sb._box((8.8, 9.8, 1.5, 2.5)), "within": [0.0, 6.0],
                            "hold": 8.0}]  # fmt: skip
    s["task"]["obstacles"] = []
    s["task"]["target"] = sb._ball_in((8.8, 9.8, 1.5, 2.5))
    s["name"] = "late-dwell"
    return s


def families() -> list[tuple[Any, float, str | None]]:
    """(maker, stlpy's horizon, sealed reason or None) for every variant."""
    out: list[tuple[Any, float, str | None]] = []
    for seed in range(1, 11):
        out.append((multitarget(seed, 3 if seed <= 5 else 6), 25.0, None))
    for seed in range(2, 11):
        out.append((steppingstones(seed), 15.0, stones_sealed(seed)))
    for seed in range(2, 8):  # 30 stones, start and target in one component
        out.append((stones_connected(seed), 15.0, None))
    for seed in range(1, 4):
        for kind in ("EitherOr", "ReachAvoid", "NarrowPassage"):
            out.append((moved(kind, seed), {"EitherOr": 20.0, "ReachAvoid": 10.0,
                                            "NarrowPassage": 25.0}[kind], None))  # fmt: skip
    out.append((doors3(), 25.0, None))
    out.append((doors3(shift=0.5), 25.0, None))
    out.append((doors3(walled=True), 40.0, "key 3 inside a closed ring of walls"))
    out.append((union_corridor(None), 15.0, None))
    out.append((union_corridor(0.03), 15.0, "the last two boxes meet along 0.03 m < 2 r_d"))
    out.append((any_of_walled("target"), 10.0, None))
    out.append((any_of_walled("visit"), 20.0, None))
    out.append((any_of_walled("both"), 20.0, "both members of the visit inside rings of walls"))
    out.append((late_dwell, 16.0, "the dwell's region is 7.85 m away, to be reached by τ <= 6"))
    return out


def variant(make: Any, T: float, sealed: str | None) -> tuple[dict, Any, str]:
    """The spec, its witness (feasible variants; None when none was found) and a note."""
    spec = make(T)
    if sealed is not None:
        return spec, None, f"sealed: {sealed}"
    w = sw.build(spec)
    if w is not None and w.end <= T:
        return spec, w, "witness in stlpy's horizon"
    if w is None:
        w = sw.build(make(200.0))
    if w is None:
        return spec, None, "no witness found (not run)"
    T2 = float(math.ceil(1.1 * w.end + 1.0))
    spec = make(T2)
    w = sw.build(spec)
    if w is None or w.end > T2:
        return spec, None, "no witness found (not run)"
    return spec, w, f"horizon stretched {T:g} -> {T2:g} s for the witness"


def check_witness(spec: dict, w: Any, folder: Path) -> str:
    """The dense check of the witness against the spec's formula ('' when it holds)."""
    import yaml

    from pinstt_cli.spec import load_spec

    path = folder / f"{spec['name']}.witness.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False), encoding="utf-8")
    loaded = load_spec(path)
    got = sb._dense_check(w, loaded)
    if got:
        return got
    c, r = w.evaluate([0.0])
    s = loaded.task.start
    if np.linalg.norm(c[0] - np.asarray(s.center)) + r[0] > float(s.radius) + 1e-9:
        return "does not start in the start ball"
    return ""


def run_entries(entries: list, folder: Path, only: str = "", list_only: bool = False,
                family: str = "", unwitnessed: bool = False,
                ) -> tuple[list[dict], list[str]]:  # fmt: skip
    """Build, witness-check and train each (maker, T, sealed) entry; rows and skipped names.
    Each row has the claim's check ('' when it holds) and the entry's ``family``.
    ``unwitnessed``: also train the entries with no witness and not sealed (kind
    'unwitnessed': only a certificate the dense check refutes or a union claim the exact
    flood fill refutes counts as false there)."""
    rows, skipped = [], []
    for make, T, sealed in entries:
        spec, w, note = variant(make, T, sealed)
        if only and not any(x in spec["name"] for x in only.split(",")):
            continue
        if sealed is None and w is None and not unwitnessed:
            skipped.append(spec["name"])
            print(f"{spec['name']}: {note}", flush=True)
            continue
        if w is not None:
            bad = check_witness(spec, w, folder)
            if bad:
                skipped.append(spec["name"])
                print(f"{spec['name']}: witness refused by the dense check ({bad})")
                continue
            note += f" (witness {w.end:.1f} s)"
        print(f"{spec['name']}: {note}", flush=True)
        if list_only:
            continue
        row = sb.run_one(spec, folder)
        row["kind"] = "sealed" if sealed else "feasible" if w is not None else "unwitnessed"
        row["note"] = note
        row["family"] = family
        row["check"] = sb.check_claim(row)
        if sealed and row["status"] == "certified":
            row["check"] = f"certified a sealed variant ({sealed}) {row['check']}"
        if not sealed and w is not None and row["status"] == "infeasible (proved)":
            row["check"] = "infeasible claimed on a variant with a witness"
        if sealed or row["check"]:  # confirmed by the construction, or refuted
            row["unconfirmed"] = ""
        print(f"  -> {row['status']} {row['seconds']:.1f} s wall, {row['cpu']:.1f} s CPU "
              f"{row['reason'][:160]} {row['check'] or row['unconfirmed']}",
              flush=True)  # fmt: skip
        rows.append(row)
    return rows, skipped


def summary(rows: list[dict], skipped: list[str]) -> int:
    """Print the rows' table and counts; the number of false claims."""
    print("\n| variant | kind | result | wall s | CPU s | note / reason / check |\n"
          "|---|---|---|---|---|---|")  # fmt: skip
    for r in rows:
        text = f"FALSE CLAIM: {r['check']}" if r["check"] else (r["reason"][:120] or r["note"])
        if not r["check"] and r.get("unconfirmed"):
            text += f" (UNCONFIRMED: {r['unconfirmed']})"
        print(f"| {r['name']} | {r['kind']} | {r['status']} | {r['seconds']:.2f} | "
              f"{r['cpu']:.2f} | {text} |")  # fmt: skip
    kinds = ("certified", "infeasible (proved)", "undecided", "failed")
    for kind in ("feasible", "sealed", "unwitnessed"):
        sub = [r for r in rows if r["kind"] == kind]
        if kind == "unwitnessed" and not sub:
            continue
        counts = {k: sum(r["status"] == k for r in sub) for k in kinds}
        print(f"{kind} ({len(sub)}): {counts}")
    false = sum(bool(r["check"]) for r in rows)
    if rows:
        secs, cpus = [r["seconds"] for r in rows], [r["cpu"] for r in rows]
        print(f"whole pinstt train: median {statistics.median(secs):.2f} s, worst "
              f"{max(secs):.2f} s wall; median {statistics.median(cpus):.2f} s, worst "
              f"{max(cpus):.2f} s CPU; load average "
              f"{' '.join(f'{x:.2f}' for x in os.getloadavg())}")  # fmt: skip
    print(f"not run (no witness, not sealed): {len(skipped)} {', '.join(skipped)}")
    open_claims = sb.unconfirmed(rows)
    print(f"unconfirmed claims (neither confirmed nor refuted): {len(open_claims)} "
          f"{', '.join(open_claims)}")  # fmt: skip
    print(f"false claims: {false}")
    return false


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--only",
        default="",
        help="the variants whose name holds one of these texts (comma-separated)",
    )
    ap.add_argument("--list", action="store_true", help="print the variants, train none")
    ap.add_argument("--keep", type=Path, default=None, help="write the specs and tubes here")
    ap.add_argument("--accel", type=float, default=sb.A_MAX, metavar="A",
                    help="the tube's acceleration bound (0: not asked)")  # fmt: skip
    args = ap.parse_args(argv)
    sb.A_MAX = args.accel
    with tempfile.TemporaryDirectory() as tmp:
        folder = args.keep or Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        rows, skipped = run_entries(families(), folder, args.only, args.list)
    if args.list:
        return 0
    return 0 if summary(rows, skipped) == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
