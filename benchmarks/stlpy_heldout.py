"""Held-out variants of the stlpy families, by family and seed (issue 27's held-out robustness).

A sibling of ``benchmarks/stlpy_sweep.py``: the same two kinds of variant (*feasible* with a
witness that ``benchmarks/stlpy_witness.py`` builds without pinstt and the dense check accepts,
the horizon stretched when stlpy's is too short for it; *sealed*: infeasible by construction,
for the reason the row states), the same claim checks (a false claim is a certificate the
dense check refutes or on a sealed variant, or an "infeasible" on a variant with a witness;
an unconfirmed one, counted in a column of its own, an "infeasible" that no check confirms or
refutes), other variants:

* ``multitarget``: RandomMultitarget seeds 21-40, 2-6 groups of 2 (2 + seed mod 5), a free end
  at even seeds, a target ball (seeded, clear of the obstacle) at odd ones;
* ``stones``: SteppingStones seeds 11-30 with 15 and 30 stones (start on stone 0, target on
  the last, stlpy's layout: sealed when the box-overlap components part them by >= 0.1 m),
  and 30 stones joined (start and target on the largest component's farthest stones);
* ``doors``: DoorPuzzle with 1, 2, 3 pairs, keys at seeded random places left of the walls;
* ``ordered``: keys behind doors (a key inside a ring of walls whose west wall is the door of
  the key before it): chains of 2 and 3 keys, the target behind the last door, rooms moved by
  seed; sealed: two keys each behind the other's door (whichever τ comes first, its key lies
  behind a door present until the other, later τ);
* ``moved``: EitherOr / ReachAvoid / NarrowPassage with regions moved by up to 2 m (kept in
  the workspace) and obstacles grown by up to 0.4 m a side, seeds 4-13;
* ``union``: corridors of 3-6 boxes with turns and clutter boxes (joined); the same with the
  last box moved away from every other by 0.15-0.5 m (sealed: exact box overlaps);
* ``dwell``: a hold of 0.5, 2, 4 or 8 s in a seeded box, its window ending 1.5 s before the
  hold must end near the horizon, the target in the box or 0.8 m beside it;
* ``unicycle``: the unicycle plant on a few of the above (same tube, ``plant: unicycle``).

Run (one at a time, ``nice -n 10`` on a shared machine):
``.venv/bin/python benchmarks/stlpy_heldout.py --family multitarget --seeds 21-30`` (families
comma-separated, ``all`` for every one; ``--list`` prints the variants and their witnesses).
It ends with one row per family: variants, result counts, median / worst wall and CPU s.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import stlpy_sweep as ss  # noqa: E402  (benchmarks/ is no package)

sb = ss.sb
Box = tuple[float, float, float, float]


def _clear_point(rng: np.random.Generator, boxes: list[Box], lo: float, hi: float,
                 room: float) -> tuple[float, float]:  # fmt: skip
    """A seeded point in [lo, hi]^2 at least ``room`` from every box."""
    for _ in range(1000):
        p = rng.uniform(lo, hi, 2)
        if all(np.linalg.norm(np.maximum(np.maximum([b[0] - p[0], b[2] - p[1]],
                                                    [p[0] - b[1], p[1] - b[3]]), 0)) >= room
               for b in boxes):  # fmt: skip
            return float(p[0]), float(p[1])
    raise RuntimeError("no clear point")


def multitarget(seed: int) -> tuple[Any, float, None]:
    groups = 2 + seed % 5
    free = seed % 2 == 0

    def make(T: float) -> dict:
        s = ss.multitarget(seed, groups)(T)
        if not free:
            obs, _ = sb.multitarget_regions(seed, num_groups=groups)
            p = _clear_point(np.random.default_rng(seed), obs, 0.6, 9.4, 0.7)
            s["task"]["target"] = {"center": list(p), "radius": 0.3}
        s["name"] += "-free" if free else "-target"
        return s

    return make, 25.0, None


def _components_gap(boxes: list[Box], a: int, b: int) -> float | None:
    """The least distance between the box-overlap component of box a and every box not in
    it, when box b is not in it (None when a and b are joined by exact overlaps)."""
    from scipy.sparse.csgraph import connected_components

    st = np.array(boxes, float)
    lo, hi = st[:, [0, 2]], st[:, [1, 3]]
    meet = np.all((lo[:, None] <= hi[None]) & (lo[None] <= hi[:, None]), axis=2)
    lab = connected_components(meet, directed=False)[1]
    if lab[a] == lab[b]:
        return None
    mine, other = np.flatnonzero(lab == lab[a]), np.flatnonzero(lab != lab[a])
    return min(float(np.linalg.norm(np.maximum(np.maximum(lo[i] - hi[j], lo[j] - hi[i]), 0.0)))
               for i in mine for j in other)  # fmt: skip


def stones(seed: int, count: int) -> tuple[Any, float, str | None]:
    gap = _components_gap(sb.stones(seed, count), 0, count - 1)
    sealed = (None if gap is None or gap < 0.1
              else f"the start's stones are {gap:.3f} m from every other stone")  # fmt: skip

    def make(T: float) -> dict:
        s = sb.stepping_stones(seed=seed, count=count, T=T, x0=None)
        s["name"] = f"SteppingStones-{seed}-{count}"
        return s

    return make, 15.0, sealed


def doors(seed: int, pairs: int) -> tuple[Any, float, None]:
    rng = np.random.default_rng(300 + 10 * seed + pairs)
    walls = list(sb.DOOR_OBSTACLES)
    keys: list[Box] = []
    for _ in range(pairs):  # a 1 m key box left of the walls, clear of walls and other keys
        x, y = _clear_point(rng, walls + keys, 0.8, 7.2, 0.9)
        keys.append((x - 0.5, x + 0.5, y - 0.5, y + 0.5))

    def make(T: float) -> dict:
        s = sb.door_puzzle(pairs=pairs, T=T)
        for v, k in zip(s["task"]["visits"], keys, strict=True):
            v.update(sb._box(k))
        s["name"] = f"DoorPuzzle-{pairs}-keys-{seed}"
        return s

    return make, 15.0 + 10.0 * pairs, None


def _room(box: Box, door_until: str | None, name: str) -> list[dict]:
    """A ring of walls around box; its west wall is a door present until ``door_until``."""
    walls = ss._ring(box, name=name)
    if door_until is not None:
        walls[2]["until"] = door_until
    return walls


def ordered(seed: int, chain: int, deadlock: bool = False) -> tuple[Any, float, str | None]:
    d = np.random.default_rng(500 + seed).uniform(-0.8, 0.8, (4, 2))
    rooms: list[Box] = [(1.0, 2.0, 6.0, 7.0), (6.0, 7.0, 6.0, 7.0), (10.0, 11.0, 1.5, 2.5),
                        (12.0, 13.0, 6.0, 7.0)]  # fmt: skip
    rooms = [
        (b[0] + dx, b[1] + dx, b[2] + dy, b[3] + dy) for b, (dx, dy) in zip(rooms, d, strict=False)
    ]

    def make(T: float) -> dict:
        keys = [f"key-{k + 1}" for k in range(chain)]
        visits = [{"name": keys[k], **sb._box(rooms[k]), "within": [0.0, T]}
                  for k in range(chain)]  # fmt: skip
        obstacles: list[dict] = []
        if deadlock:  # key 1 behind key 2's door and key 2 behind key 1's
            obstacles += _room(rooms[0], keys[1], "room-1") + _room(rooms[1], keys[0], "room-2")
        else:  # key k + 1 behind key k's door, the target behind the last key's
            for k in range(1, chain):
                obstacles += _room(rooms[k], keys[k - 1], f"room-{k + 1}")
            obstacles += _room(rooms[3], keys[-1], "room-goal")
        task = {"horizon": T, "workspace": sb._ws(14, 8.5), "start": sb._start((1.0, 1.0)),
                "target": sb._ball_in(rooms[3]), "visits": visits,
                "obstacles": obstacles}  # fmt: skip
        return sb._di(task, f"Doors-ordered-{chain}-{seed}" + ("-deadlock" if deadlock else ""))

    why = "two keys, each behind a door present until the other's τ" if deadlock else None
    return make, 30.0 + 10.0 * chain, why


def moved(kind: str, seed: int) -> tuple[Any, float, None]:
    rng = np.random.default_rng(700 + seed)
    d = rng.uniform(-2.0, 2.0, 2)
    g = float(rng.uniform(0.0, 0.4))

    def mv(b: Box) -> Box:  # moved by d, kept inside [0.1, 9.9]^2
        dx = min(max(d[0], 0.1 - b[0]), 9.9 - b[1])
        dy = min(max(d[1], 0.1 - b[2]), 9.9 - b[3])
        return (b[0] + dx, b[1] + dx, b[2] + dy, b[3] + dy)

    def grow(b: Box) -> Box:
        return (b[0] - g, b[1] + g, b[2] - g, b[3] + g)

    def make(T: float) -> dict:
        if kind == "EitherOr":
            s = sb.either_or(goal=mv((7, 8, 8, 9)), t1=mv((1, 2, 6, 7)), t2=mv((7, 8, 4.5, 5.5)),
                             obstacle=grow(mv((3, 5, 4, 6))), T=T)  # fmt: skip
        elif kind == "ReachAvoid":
            s = sb.reach_avoid(goal=mv((7, 8, 8, 9)), obstacle=grow(mv((3, 5, 4, 6))), T=T)
        else:
            obs = [grow(b) for b in sb.NARROW_OBSTACLES[:1]] + [grow(mv(sb.NARROW_OBSTACLES[1]))]
            obs += [grow(b) for b in sb.NARROW_OBSTACLES[2:]]
            s = sb.narrow_passage(T=T, obstacles=obs,
                                  goals=[mv(sb.NARROW_GOALS[0]), sb.NARROW_GOALS[1]])  # fmt: skip
        s["name"] = f"{kind}-moved2-{seed}"
        return s

    T = {"EitherOr": 20.0, "ReachAvoid": 10.0, "NarrowPassage": 25.0}[kind]
    return make, T, None


def _corridor(rng: np.random.Generator) -> tuple[list[Box], int]:
    """3-6 boxes with turns (each overlaps the one before in a w x w' square), then 0-3
    clutter boxes overlapping random ones; shifted into the positive quadrant."""
    n = int(rng.integers(3, 7))
    out: list[Box] = []
    px, py, horiz = 0.0, 0.0, True
    w_prev = float(rng.uniform(0.6, 1.2))
    for k in range(n):
        L, w = float(rng.uniform(1.6, 3.0)), float(rng.uniform(0.5, 1.2))
        if k == 0:
            w = w_prev
        if horiz:
            sgn = 1.0
            b = (px - w_prev / 2, px + L, py - w / 2, py + w / 2)
            px, py = px + L - 0.4, py
        else:
            sgn = 1.0 if rng.random() < 0.5 else -1.0
            b = (px - w / 2, px + w / 2, min(py, py + sgn * L) - w_prev / 2,
                 max(py, py + sgn * L) + w_prev / 2)  # fmt: skip
            py = py + sgn * (L - 0.4)
        out.append(b)
        w_prev, horiz = w, not horiz
    for _ in range(int(rng.integers(0, 4))):
        k = int(rng.integers(0, n))
        b = out[k]
        cx, cy = rng.uniform(b[0], b[1]), rng.uniform(b[2], b[3])
        sx, sy = rng.uniform(0.3, 1.0, 2)
        out.append((cx - sx, cx + sx, cy - sy, cy + sy))
    arr = np.array(out)
    dx, dy = 0.5 - arr[:, 0].min(), 0.5 - arr[:, 2].min()
    return [(b[0] + dx, b[1] + dx, b[2] + dy, b[3] + dy) for b in out], n


def union(seed: int, disjoint: bool) -> tuple[Any, float, str | None]:
    rng = np.random.default_rng(900 + seed)
    boxes, n = _corridor(rng)
    last = n - 1
    if disjoint:  # move the last corridor box away until it meets no other box
        b = boxes[last]
        step = float(rng.uniform(0.15, 0.5))
        for _ in range(200):
            gap = _components_gap(boxes, 0, last)
            if gap is not None and gap >= step:
                break
            b = (b[0] + 0.05, b[1] + 0.05, b[2] + 0.05, b[3] + 0.05)
            boxes[last] = b
    gap = _components_gap(boxes, 0, last)
    sealed = None if gap is None else f"the target's box is {gap:.3f} m from the start's boxes"
    if disjoint and sealed is None:
        sealed = "not sealed"  # never: the loop above parts them
    b0, bl = boxes[0], boxes[last]

    def make(T: float) -> dict:
        task = {"horizon": T, "workspace": {"union": [sb._box(b) for b in boxes]},
                "start": sb._start(((b0[0] + b0[1]) / 2 - 0.2 * (b0[1] - b0[0]),
                                    (b0[2] + b0[3]) / 2)),
                "target": sb._ball_in(bl, 0.2)}  # fmt: skip
        return sb._di(task, f"Union-{'disjoint' if disjoint else 'joined'}-{seed}")

    return make, 15.0, sealed


DWELLS = (0.5, 2.0, 4.0, 8.0)


def dwell(seed: int) -> tuple[Any, float, None]:
    rng = np.random.default_rng(1100 + seed)
    hold = DWELLS[seed % 4]
    x, y = _clear_point(rng, [], 1.5, 8.5, 0.0)
    box = (x - 0.5, x + 0.5, y - 0.5, y + 0.5)
    beside = seed % 2 == 1

    def make(T: float) -> dict:
        s = sb.reach_avoid(T=T)
        b = T - hold - (4.5 if beside else 1.5)
        if _meets(box, (3, 5, 4, 6)):  # the box clear of ReachAvoid's obstacle by 0.3 m
            s["task"]["obstacles"] = []
        s["task"]["visits"] = [{"name": "dwell", **sb._box(box), "within": [b - 3.0, b],
                                "hold": hold}]  # fmt: skip
        goal = (x + 0.8 if x < 5 else x - 0.8, y) if beside else (x, y)
        s["task"]["target"] = {"center": [float(goal[0]), float(goal[1])], "radius": 0.2}
        s["name"] = f"Dwell-{hold:g}s-{seed}" + ("-beside" if beside else "")
        return s

    return make, 20.0 + hold, None


def _meets(a: Box, b: Box, room: float = 0.3) -> bool:
    return not (a[1] + room < b[0] or b[1] + room < a[0] or a[3] + room < b[2]
                or b[3] + room < a[2])  # fmt: skip


def unicycle(entry: tuple[Any, float, str | None]) -> tuple[Any, float, str | None]:
    make0, T, sealed = entry

    def make(T: float) -> dict:
        s = make0(T)
        c = s["task"]["start"]["center"]
        s["system"] = {"plant": "unicycle", "initial_state": [c[0], c[1], 0.0]}
        s["name"] += "-unicycle"
        return s

    return make, T, sealed


def _range(text: str, default: range) -> range:
    if not text:
        return default
    a, _, b = text.partition("-")
    return range(int(a), int(b or a) + 1)


FAMILIES = ("multitarget", "stones", "doors", "ordered", "moved", "union", "dwell", "unicycle")


def entries(family: str, seeds: str = "") -> list[tuple[Any, float, str | None]]:
    if family == "multitarget":
        return [multitarget(s) for s in _range(seeds, range(21, 41))]
    if family == "stones":
        out = []
        for s in _range(seeds, range(11, 31)):
            out += [stones(s, 15), stones(s, 30)]
        joined = [(ss.stones_connected(s), 15.0, None) for s in _range(seeds, range(11, 21))]
        return out + joined
    if family == "doors":
        return [doors(s, p) for s in _range(seeds, range(1, 4)) for p in (1, 2, 3)]
    if family == "ordered":
        out = []
        for s in _range(seeds, range(1, 4)):
            out += [ordered(s, 2), ordered(s, 3), ordered(s, 2, deadlock=True)]
        return out
    if family == "moved":
        return [moved(k, s) for s in _range(seeds, range(4, 14))
                for k in ("EitherOr", "ReachAvoid", "NarrowPassage")]  # fmt: skip
    if family == "union":
        return [union(s, d) for s in _range(seeds, range(1, 9)) for d in (False, True)]
    if family == "dwell":
        return [dwell(s) for s in _range(seeds, range(1, 9))]
    if family == "unicycle":
        picks = [multitarget(22), multitarget(23), moved("EitherOr", 4), moved("ReachAvoid", 5),
                 dwell(2), union(1, False), doors(1, 1)]  # fmt: skip
        return [unicycle(e) for e in picks]
    raise SystemExit(f"unknown family {family!r}: one of {', '.join(FAMILIES)}, all")


def family_table(rows: list[dict]) -> None:
    print("\n| family | variants | certified | infeasible (proved) | undecided | failed | "
          "false claims | unconfirmed | wall s median (worst) | CPU s median (worst) |\n"
          "|---|---|---|---|---|---|---|---|---|---|")  # fmt: skip
    for fam in dict.fromkeys(r["family"] for r in rows):
        sub = [r for r in rows if r["family"] == fam]
        kinds = {k: sum(r["kind"] == k for r in sub) for k in ("feasible", "sealed", "unwitnessed")}
        n = ", ".join(f"{v} {k}" for k, v in kinds.items() if v)
        c = [sum(r["status"] == k for r in sub)
             for k in ("certified", "infeasible (proved)", "undecided", "failed")]  # fmt: skip
        w, u = [r["seconds"] for r in sub], [r["cpu"] for r in sub]
        false, open_claims = sum(bool(r["check"]) for r in sub), len(sb.unconfirmed(sub))
        print(f"| {fam} | {n} | {' | '.join(map(str, c))} | {false} | {open_claims} "
              f"| {statistics.median(w):.2f} ({max(w):.2f}) | {statistics.median(u):.2f} "
              f"({max(u):.2f}) |")  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--family", default="all", help=f"comma-separated: {', '.join(FAMILIES)}")
    ap.add_argument("--seeds", default="", help="a seed range A-B (each family's own if unset)")
    ap.add_argument("--only", default="", help="the variants whose name holds one of these")
    ap.add_argument("--list", action="store_true", help="print the variants, train none")
    ap.add_argument("--keep", type=Path, default=None, help="write the specs and tubes here")
    ap.add_argument("--unwitnessed", action="store_true",
                    help="also train the variants with no witness that are not sealed")  # fmt: skip
    args = ap.parse_args(argv)
    fams = FAMILIES if args.family == "all" else tuple(args.family.split(","))
    rows, skipped = [], []
    with tempfile.TemporaryDirectory() as tmp:
        folder = args.keep or Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        for fam in fams:
            r, s = ss.run_entries(entries(fam, args.seeds), folder, args.only, args.list, fam,
                                  args.unwitnessed)  # fmt: skip
            rows += r
            skipped += s
    if args.list:
        print(f"not run (no witness, not sealed): {len(skipped)} {', '.join(skipped)}")
        return 0
    false = ss.summary(rows, skipped)
    if rows:
        family_table(rows)
    return 0 if false == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
