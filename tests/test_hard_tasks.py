"""benchmarks/hard_tasks.py: hard T-RAS task families, feasible by a witness or sealed.

* every family over a few seeds gives specs the real loader accepts, and a witness that passes
  the dense check (clearance, speed, radius rate, boundary conditions);
* the generator's distances agree with pinstt's own geometry;
* sealed tasks are infeasible for the stated reason, checked independently from the spec:
  geometric ones by flood fill on a grid (the start cannot reach the target with clearance r_d,
  but can with clearance about half the opening), door ones from the door's waypoints, deadline
  ones against a grid shortest path;
* the same seed gives the same spec.
"""

from __future__ import annotations

import math
from functools import reduce
from pathlib import Path

import numpy as np
import pytest
from bench_helpers import generated_task, load_benchmark
from scipy import ndimage, sparse
from scipy.sparse import csgraph

from pinstt_cli import load_spec

ROOT = Path(__file__).resolve().parents[1]
SEEDS = (0, 1, 2)


def _load():
    return load_benchmark("hard_tasks")


ht = _load()
FEASIBLE = [(f, s) for f in ht.FAMILIES for s in SEEDS]
SEALED = [(f, s) for f in ht.SEALED_VARIANTS for s in SEEDS]


_LOADED: dict[str, object] = {}  # spec text -> what load_spec made of it, in this process


def _validated(task, tmp_path: Path):
    """The task's spec written as YAML and read back by the real loader (file, parser and
    validation). The same text is loaded once per process: load_spec is a pure function of
    the file's text, and the generator's seed-0 tasks are written by two tests (a warehouse
    spec's 700-800 obstacles take the YAML parser 0.5-0.8 s)."""
    path = ht.write_spec(task, tmp_path / f"{task.name}.yaml")
    text = path.read_text(encoding="utf-8")
    if text not in _LOADED:
        _LOADED[text] = load_spec(path)
    spec = _LOADED[text]
    assert spec.name == task.name
    return spec


# ----------------------------------------------------------------------------------------
# Independent geometry for the tests (static obstacles only) and grid searches
def _grid(ts: dict, h: float):
    """Clearance (distance to the workspace complement and every static obstacle) at the cell
    centers of a grid of step h over the workspace, and the start and target cells."""
    ws = ts["workspace"]
    if "ball" in ws:
        c, r = np.asarray(ws["ball"]["center"], float), ws["ball"]["radius"]
        lo, hi = c - r, c + r
    else:
        lo, hi = np.asarray(ws["box"]["lower"], float), np.asarray(ws["box"]["upper"], float)
    axes = [np.arange(a + h / 2, b, h) for a, b in zip(lo, hi, strict=True)]
    n = len(axes)
    grid = [ax.reshape([-1 if i == k else 1 for k in range(n)]) for i, ax in enumerate(axes)]

    def norm(vals):  # Euclidean norm of per-axis arrays, broadcast over the grid
        return np.sqrt(sum(v**2 for v in vals))

    if "ball" in ws:
        clear = r - norm([g - ci for g, ci in zip(grid, c, strict=True)])
    else:
        clear = reduce(
            np.minimum, [np.minimum(g - a, b - g) for g, a, b in zip(grid, lo, hi, strict=True)]
        )
    for ob in ts["obstacles"]:
        assert "motion" not in ob
        if "ball" in ob:
            cs = ob["ball"]["center"]
            d = norm([g - ci for g, ci in zip(grid, cs, strict=True)]) - ob["ball"]["radius"]
        else:
            blo, bhi = np.asarray(ob["box"]["lower"]), np.asarray(ob["box"]["upper"])
            q = [
                np.abs(g - (a + b) / 2) - (b - a) / 2
                for g, a, b in zip(grid, blo, bhi, strict=True)
            ]
            d = norm([np.maximum(v, 0.0) for v in q]) + np.minimum(reduce(np.maximum, q), 0.0)
        clear = np.minimum(clear, d)
    clear = np.broadcast_to(clear, [len(ax) for ax in axes])

    def index(p) -> tuple[int, ...]:
        return tuple(int(np.argmin(np.abs(ax - v))) for ax, v in zip(axes, p, strict=True))

    return clear, index(ts["start"]["center"]), index(ts["target"]["center"])


def _connected(free: np.ndarray, a: tuple, b: tuple) -> bool:
    """Whether cells a and b are joined by free cells (face neighbours): scipy's connected
    component labelling (its default structure joins the 2 n face neighbours), a flood fill
    in C that is independent of pinstt (a numpy flood fill repeated to its fixed point took
    0.2-0.3 s per 3-D window grid)."""
    if not (free[a] and free[b]):
        return False
    labels, _ = ndimage.label(free)
    return bool(labels[a] == labels[b])


def _grid_shortest(free: np.ndarray, a: tuple, b: tuple, h: float) -> float:
    """Shortest 8-connected path length between two cells of a 2-D grid: scipy's Dijkstra on
    the graph of free cells, each joined to its free neighbours at h and h sqrt(2)."""
    index = np.full(free.shape, -1, np.int64)
    index[free] = np.arange(int(free.sum()))
    rows, cols, weights = [], [], []
    ni, nj = free.shape
    for di, dj in ((0, 1), (1, 0), (1, 1), (1, -1)):  # each undirected edge once
        src = index[max(0, -di) : ni - max(0, di), max(0, -dj) : nj - max(0, dj)]
        dst = index[max(0, di) : ni + min(0, di) or None, max(0, dj) : nj + min(0, dj) or None]
        both = (src >= 0) & (dst >= 0)
        rows.append(src[both])
        cols.append(dst[both])
        weights.append(np.full(int(both.sum()), h * math.hypot(di, dj)))
    if not (free[a] and free[b]):
        return math.inf
    graph = sparse.coo_matrix(
        (np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))),
        shape=(index.max() + 1,) * 2,
    ).tocsr()
    dist = csgraph.dijkstra(graph, directed=False, indices=int(index[a]))
    return float(dist[index[b]])


# ----------------------------------------------------------------------------------------
@pytest.mark.parametrize(("family", "seed"), FEASIBLE)
def test_feasible_tasks_are_valid_and_their_witness_passes(family, seed, tmp_path):
    task = generated_task(family, seed)
    assert task.feasible and task.reason is None and task.family == family
    _validated(task, tmp_path)
    ts = task.spec["task"]
    assert len(ts["start"]["center"]) == (3 if family == "window3d" else 2)
    assert task.spec["version"] == 1 and "tube" not in task.spec
    check = ht.check_witness(task, samples=20000)
    assert check["ok"], check
    assert check["min_clearance"] >= ht.CLEARANCE
    assert check["max_speed"] <= ht.MAX_SPEED and check["max_radius_rate"] <= ht.MAX_RADIUS_RATE
    assert check["min_radius"] >= ts["min_radius"] and check["boundary_error"] < 1e-9
    c, r = task.witness(np.array([0.0, ts["horizon"]]))
    np.testing.assert_allclose(c, [ts["start"]["center"], ts["target"]["center"]], atol=1e-12)
    np.testing.assert_allclose(r, [ts["start"]["radius"], ts["target"]["radius"]], atol=1e-12)
    if task.opening is not None:  # the witness squeezes through a real, narrow opening
        assert 2 * (ts["min_radius"] + ht.DESIGN) <= task.opening + 1e-9
    if family == "detour":
        assert 120 <= ts["horizon"] <= 200
    if family == "traffic":
        assert 6 <= len(ts["obstacles"]) <= 10
    if family == "warehouse":
        assert 200 <= len(ts["obstacles"]) <= 1300


@pytest.mark.parametrize("family", ["maze", "tunnel", "window3d", "ring", "detour"])
def test_static_feasible_tasks_connect_on_a_grid(family):
    """Independent of the witness: the start reaches the target with clearance >= r_d."""
    task = generated_task(family, 1)
    ts = task.spec["task"]
    clear, a, b = _grid(ts, 0.04 if family == "window3d" else 0.025)
    assert _connected(clear >= ts["min_radius"], a, b)


def test_distances_agree_with_pinstt_geometry(tmp_path):
    geometry = pytest.importorskip("pinstt_cli.geometry")  # skipped while modules move
    rng = np.random.default_rng(0)
    for family in ht.FAMILIES:
        task = generated_task(family, 0)
        spec = _validated(task, tmp_path)
        obs = geometry.Obstacles.from_task(spec.task)
        n = len(task.spec["task"]["start"]["center"])
        x = rng.uniform(-1.0, 12.0, (200, n))
        t = rng.uniform(0.0, 1.2 * task.spec["task"]["horizon"], 200)
        ours = np.stack([ht.obstacle_distance(ob, x, t) for ob in task.spec["task"]["obstacles"]])
        np.testing.assert_allclose(ours.T, obs.signed_distance(x, t), atol=1e-9)
        ws = geometry.workspace_margins(x, np.zeros(200), spec.task.workspace).min(axis=1)
        np.testing.assert_allclose(ht.workspace_margin(task.spec["task"]["workspace"], x), ws)


@pytest.mark.parametrize(("family", "seed"), SEALED)
def test_sealed_tasks_are_valid_and_infeasible(family, seed, tmp_path):
    task = generated_task(family, seed, feasible=False)
    assert not task.feasible and task.witness is None and task.reason
    assert task.name.endswith(f"-sealed-s{seed}")
    _validated(task, tmp_path)
    ts = task.spec["task"]
    r_d = ts["min_radius"]
    if family in ("maze", "tunnel", "window3d", "ring"):
        assert task.opening <= ht.NARROW * r_d
        h = 0.04 if family == "window3d" else 0.02
        clear, a, b = _grid(ts, h)
        assert not _connected(clear >= r_d, a, b), "a ball of radius r_d gets through"
        # ... but a ball of about half the opening does: the narrow opening is the bottleneck
        assert _connected(clear >= max(0.0, task.opening / 2 - 1.5 * h), a, b)
    elif family == "door":
        _check_sealed_door(task)
    else:  # detour: deadline
        l_c = task.spec["tube"]["lipschitz"]["center"]
        lb = task.info["path_lower_bound"]
        assert l_c * ts["horizon"] < lb
        h = 0.05
        clear, a, b = _grid(ts, h)
        grid = _grid_shortest(clear >= r_d, a, b, h)
        assert lb <= grid + 2 * h * math.sqrt(2)  # the bound is below a real path's length
        assert l_c * ts["horizon"] < grid / 1.0824 - 0.5  # and a real path is too long for L_c


def _check_sealed_door(task) -> None:
    ts = task.spec["task"]
    obs = {ob["name"]: ob for ob in ts["obstacles"]}
    low, high, door = obs["wall-1-low"]["box"], obs["wall-1-high"]["box"], obs["door-1"]
    x0, x1 = low["lower"][0], low["upper"][0]
    assert door["box"]["lower"][0] == x0 and door["box"]["upper"][0] == x1
    assert (
        door["box"]["lower"][1] <= low["upper"][1] and door["box"]["upper"][1] >= high["lower"][1]
    )
    wp = door["motion"]["waypoints"]
    times, offs = np.asarray(wp["times"]), np.asarray(wp["offsets"])
    assert np.all(offs[0] == 0) and np.all(offs[-1] == 0)  # closed before and after
    gap_x = x0 - ts["start"]["center"][0]
    l_c = task.spec.get("tube", {}).get("lipschitz", {}).get("center", 5.0)
    if task.variant == "late":
        assert times[0] > ts["horizon"]
    elif task.variant == "early":
        assert gap_x / l_c > times[-1]
    else:  # brief: free width in the wall >= 2 r_d for less time than crossing the wall takes
        t = np.linspace(times[0], times[-1], 200001)
        lift = np.interp(t, times, offs[:, 1])
        free = np.minimum(door["box"]["lower"][1] + lift, high["lower"][1]) - low["upper"][1]
        open_time = (free >= 2 * ts["min_radius"]).sum() * (t[1] - t[0])
        assert open_time < (x1 - x0) / l_c
        assert gap_x / l_c < times[0] and ts["horizon"] * l_c > 1.2 * np.linalg.norm(
            np.subtract(ts["target"]["center"], ts["start"]["center"])
        )  # neither reaching the door nor the deadline is what makes it infeasible


def test_same_seed_same_spec_and_seeds_differ():
    for family in ht.FAMILIES:
        a, b, c = ht.generate(family, 5), ht.generate(family, 5), ht.generate(family, 6)
        assert a.spec == b.spec and a.spec != c.spec
        t = np.linspace(0.0, a.spec["task"]["horizon"], 101)
        np.testing.assert_array_equal(a.witness(t)[0], b.witness(t)[0])
    for family in ht.SEALED_VARIANTS:
        a, b = ht.generate(family, 4, feasible=False), ht.generate(family, 4, feasible=False)
        assert a.spec == b.spec and a.reason == b.reason


def test_suite_covers_every_family_and_variant(monkeypatch):
    # suite() through the tasks the tests above made (generate is a pure function of its
    # arguments: test_same_seed_same_spec_and_seeds_differ); what is checked is which tasks
    # suite() asks for and their names
    generated_task("maze", 0)  # the generator itself kept before the patch
    monkeypatch.setattr(ht, "generate", generated_task)
    tasks = ht.suite(seeds=range(3))
    feasible = {(t.family, t.variant) for t in tasks if t.feasible}
    sealed = {(t.family, t.variant) for t in tasks if not t.feasible}
    assert feasible == {(f, v) for f, vs in ht.FEASIBLE_VARIANTS.items() for v in vs}
    assert sealed == {(f, v) for f, vs in ht.SEALED_VARIANTS.items() for v in vs}
    assert len({t.name for t in tasks}) == len(tasks)
    with pytest.raises(ValueError):
        ht.generate("traffic", 0, feasible=False)
    with pytest.raises(ValueError):
        ht.generate("nope", 0)


def test_check_witness_catches_a_collision_and_a_bad_boundary():
    task = generated_task("maze", 0)
    ts = task.spec["task"]
    c, _ = task.witness(np.array([ts["horizon"] / 2]))
    pillar = {"name": "pillar", "ball": {"center": c[0].tolist(), "radius": 0.05}}
    spec = {**task.spec, "task": {**ts, "obstacles": [*ts["obstacles"], pillar]}}
    blocked = ht.Task(task.name, task.family, task.seed, spec, True, task.witness)
    res = ht.check_witness(blocked)
    assert not res["ok"] and res["min_clearance"] < 0
    moved = {**ts, "target": {**ts["target"], "center": [v + 0.01 for v in ts["target"]["center"]]}}
    res = ht.check_witness(
        ht.Task("x", "maze", 0, {**task.spec, "task": moved}, True, task.witness)
    )
    assert not res["ok"] and res["boundary_error"] > 1e-3
