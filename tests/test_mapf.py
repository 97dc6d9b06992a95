"""The fleet's MAPF warm start on a map's grid (learn/mapf.py): PIBT's plans checked by brute
force (conflicts, the continuous-time distance), and a 4-agent fleet on a 6 x 6 map whose
separation the verifier proves."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

from pinstt_cli.learn.mapf import MOVES, Graph, pibt

STEPS = np.vstack([MOVES, [[0, 0]]])  # the four moves and staying
S = np.linspace(0.0, 1.0, 201)


def _allowed(u, du, w, dw) -> bool:
    """The plan's rules for two agents at u, w moving by du, dw: no vertex conflict, no swap,
    entering a vertex being left only straight behind its occupant."""
    v, x = u + du, w + dw
    if (v == x).all() or ((v == w).all() and (x == u).all()):
        return False
    if (v == w).all() and not (du == dw).all():
        return False
    return not ((x == u).all() and not (du == dw).all())


def test_allowed_synchronous_moves_keep_two_agents_a_cell_apart() -> None:
    """Every pair of moves from cells up to 3 apart: when the rules allow it, the centres
    moving at the same constant speed are at least one cell apart at every instant (and the
    rules are needed: following round a corner comes to 0.71 cell)."""
    closest_refused = np.inf
    for off in itertools.product(range(-3, 4), repeat=2):
        u, w = np.zeros(2), np.array(off, float)
        if not off or (w == 0).all():
            continue
        for du, dw in itertools.product(STEPS, STEPS):
            d = (1 - S)[:, None] * (u - w) + S[:, None] * (u + du - w - dw)
            least = float(np.linalg.norm(d, axis=1).min())
            if _allowed(u, du, w, dw):
                assert least >= 1.0 - 1e-12, (off, du, dw, least)
            else:
                closest_refused = min(closest_refused, least)
    assert closest_refused < 0.75  # what the rules exclude does come closer


def _grid(free: np.ndarray) -> Graph:
    cells = np.argwhere(free)
    index = np.full(free.shape, -1, np.int64)
    index[cells[:, 0], cells[:, 1]] = np.arange(len(cells))
    nbrs = np.full((len(cells), 4), -1, np.int64)
    h, w = free.shape
    for m, (dr, dc) in enumerate(MOVES):
        r, c = cells[:, 0] + dr, cells[:, 1] + dc
        ok = (r >= 0) & (r < h) & (c >= 0) & (c < w)
        nb = np.full(len(cells), -1, np.int64)
        nb[ok] = index[r[ok], c[ok]]
        nbrs[:, m] = nb
    return Graph(cells, cells[:, ::-1].astype(float), nbrs, index)


@pytest.mark.parametrize("seed", range(6))
def test_pibt_plans_are_conflict_free_by_brute_force(seed: int) -> None:
    rng = np.random.default_rng(seed)
    free = rng.random((6, 6)) > 0.15
    g = _grid(free)
    from scipy.sparse.csgraph import connected_components

    d = g.distances(np.arange(g.size))
    _, lab = connected_components(np.isfinite(d))
    big = np.flatnonzero(lab == np.bincount(lab).argmax())
    pick = rng.permutation(big)
    a_n = min(6, len(big) // 2)
    starts, goals = pick[:a_n], pick[a_n : 2 * a_n]
    plan = pibt(g, starts, goals, seed=seed)
    assert plan is not None
    assert (plan[0] == starts).all() and (plan[-1] == goals).all()
    pos = g.cells[plan]  # (T + 1, A, 2) cells
    for t in range(len(plan) - 1):
        step = pos[t + 1] - pos[t]
        assert (np.abs(step).sum(axis=1) <= 1).all()  # along an edge or staying
        assert all(plan[t + 1, k] in (plan[t, k], *g.nbrs[plan[t, k]]) for k in range(a_n))
        assert len(set(plan[t + 1])) == a_n  # no vertex conflict
        for i, j in itertools.combinations(range(a_n), 2):
            assert _allowed(pos[t, i], step[i], pos[t, j], step[j])
            # and by brute force in continuous time: a cell apart throughout the step
            a = (1 - S)[:, None] * pos[t, i] + S[:, None] * pos[t + 1, i]
            b = (1 - S)[:, None] * pos[t, j] + S[:, None] * pos[t + 1, j]
            assert np.linalg.norm(a - b, axis=1).min() >= 1.0 - 1e-12


def test_unreachable_goal_gives_no_plan() -> None:
    free = np.ones((3, 3), bool)
    free[:, 1] = False  # two separate columns
    g = _grid(free)
    assert pibt(g, np.array([g.index[0, 0]]), np.array([g.index[0, 2]])) is None


MAP = "type octile\nheight 6\nwidth 6\nmap\n......\n.@@...\n......\n...@..\n.@....\n......\n"


def test_a_four_agent_fleet_on_a_small_map_is_planned_by_pibt_and_proved(
    tmp_path: Path,
) -> None:
    from train_helpers import train_and_prove

    from pinstt_cli.spec import load_spec_text

    (tmp_path / "six.map").write_text(MAP)
    h = 6

    def ball(col: int, row: int) -> str:
        return f"{{center: [{(col + 0.5) * 0.5}, {(h - row - 0.5) * 0.5}], radius: 0.2}}"

    pairs = [((0, 0), (5, 5)), ((5, 5), (0, 0)), ((0, 5), (5, 0)), ((5, 0), (0, 5))]
    agents = "\n".join(
        f"    - {{name: a{k}, start: {ball(*s)}, target: {ball(*g)}}}"
        for k, (s, g) in enumerate(pairs)
    )
    text = (
        "task:\n  horizon: 14.0\n  min_radius: 0.05\n  separation: 0.0\n"
        "  map: {file: six.map, resolution: 0.5}\n"
        f"  agents:\n{agents}\n"
        "system: {plant: omnidirectional_robot}\n"
    )
    spec = load_spec_text(text, base=tmp_path)
    result, cert = train_and_prove(spec)  # cert: verify's, of the tube returned
    plan = result.tube.metadata["training"]["route"]
    assert plan["method"].startswith("MAPF plan (PIBT)") and plan["mapf_steps"] > 10
    assert result.converged and result.verified == "certified"
    assert cert.status == "certified"  # the pairs' separation proved


def _conflict_free(g: Graph, plan: np.ndarray) -> None:
    pos = g.cells[plan]
    a_n = plan.shape[1]
    for t in range(len(plan) - 1):
        step = pos[t + 1] - pos[t]
        assert all(plan[t + 1, k] in (plan[t, k], *g.nbrs[plan[t, k]]) for k in range(a_n))
        assert len(set(plan[t + 1])) == a_n
        for i, j in itertools.combinations(range(a_n), 2):
            assert _allowed(pos[t, i], step[i], pos[t, j], step[j])
            a = (1 - S)[:, None] * pos[t, i] + S[:, None] * pos[t + 1, i]
            b = (1 - S)[:, None] * pos[t, j] + S[:, None] * pos[t + 1, j]
            assert np.linalg.norm(a - b, axis=1).min() >= 1.0 - 1e-12  # a cell apart


def _plan_ok(g: Graph, plan: np.ndarray | None, starts: np.ndarray, goals: np.ndarray) -> None:
    assert plan is not None
    assert (plan[0] == starts).all() and (plan[-1] == goals).all()
    _conflict_free(g, plan)


# a warehouse in small: three one-cell aisles (rows 0, 2, 4) between two shelves, joined at
# both ends by one-cell columns
AISLES = [".........", ".#######.", ".........", ".#######.", "........."]


def test_the_swap_passes_two_agents_facing_each_other_in_an_aisle() -> None:
    """Two agents on each other's goal in the middle of a one-cell aisle (what left 5 of 100
    agents circling on warehouse-10-20-10-2-1): without the swap PIBT pushes one back and
    forth for ever; with it the two back out to the aisle's end, pass there and come back.
    Conflict-free and a cell apart throughout, by brute force."""
    g = _grid(np.array([[c == "." for c in r] for r in AISLES]))
    starts = np.array([g.index[2, 4], g.index[2, 5]])
    goals = starts[::-1].copy()
    assert pibt(g, starts, goals, swap=False) is None
    _plan_ok(g, pibt(g, starts, goals), starts, goals)
    # and when one of them waits on its goal farther along: pulled out and back in
    starts2 = np.array([g.index[2, 3], g.index[2, 6]])
    goals2 = np.array([g.index[2, 7], g.index[2, 6]])
    _plan_ok(g, pibt(g, starts2, goals2), starts2, goals2)


@pytest.mark.parametrize("seed", range(2))
def test_lacam_plans_through_a_full_aisle(seed: int) -> None:
    """A full aisle: six agents on their goals in the middle aisle and one bound through all of
    them to its far end; or all seven bound for the bottom aisle while an eighth comes in.
    PIBT circles (the line cannot part in a one-cell aisle); LaCAM's search plans both,
    conflict-free and a cell apart throughout by brute force."""
    from pinstt_cli.learn.lacam import lacam

    g = _grid(np.array([[c == "." for c in r] for r in AISLES]))
    row = [int(g.index[2, c]) for c in range(1, 8)]
    cases = [
        (row[1:] + [int(g.index[2, 0])], row[1:] + [int(g.index[2, 8])]),
        (row + [int(g.index[0, 0])], [int(g.index[4, c]) for c in range(1, 8)] + [row[3]]),
    ]
    for s, t in cases:
        starts, goals = np.array(s), np.array(t)
        assert pibt(g, starts, goals, seed=seed) is None
        _plan_ok(g, lacam(g, starts, goals, seed=seed), starts, goals)


def test_lacam_finds_the_plan_pibt_cannot_in_a_corridor_with_a_pocket() -> None:
    """Two agents swap ends of a one-cell corridor with one pocket: PIBT without the swap
    (incomplete) circles without a plan; LaCAM's search over configurations finds one,
    conflict-free (and so does PIBT with the swap)."""
    from pinstt_cli.learn.lacam import lacam

    rows = ["#.###", ".....", "#####"]
    g = _grid(np.array([[c == "." for c in r] for r in rows]))
    starts = np.array([g.index[1, 0], g.index[1, 4]])
    goals = starts[::-1].copy()
    assert pibt(g, starts, goals, swap=False) is None
    swapped = pibt(g, starts, goals)
    assert swapped is not None and (swapped[-1] == goals).all()
    _conflict_free(g, swapped)
    plan = lacam(g, starts, goals)
    assert plan is not None and (plan[0] == starts).all() and (plan[-1] == goals).all()
    _conflict_free(g, plan)
    # without the pocket no plan exists at all: the search ends without one
    g2 = _grid(np.array([[c == "." for c in "....."]]))
    assert lacam(g2, np.array([0, 4]), np.array([4, 0])) is None


@pytest.mark.parametrize("seed", range(4))
def test_lacam_plans_are_conflict_free_where_pibt_plans_exist(seed: int) -> None:
    from pinstt_cli.learn.lacam import lacam

    rng = np.random.default_rng(100 + seed)
    g = _grid(rng.random((5, 5)) > 0.2)
    from scipy.sparse.csgraph import connected_components

    d = g.distances(np.arange(g.size))
    _, lab = connected_components(np.isfinite(d))
    big = rng.permutation(np.flatnonzero(lab == np.bincount(lab).argmax()))
    a_n = min(5, len(big) // 2)
    plan = lacam(g, big[:a_n], big[a_n : 2 * a_n], seed=seed)
    assert plan is not None
    assert (plan[0] == big[:a_n]).all() and (plan[-1] == big[a_n : 2 * a_n]).all()
    _conflict_free(g, plan)


def test_valid_step_is_the_pairwise_rule() -> None:
    """The step check LaCAM and PIBT rely on (mapf_step.valid_step, vectorized) against the
    rule written for two agents (_allowed, both ways round) on 800 random steps of up to 6
    agents on a 4 x 4 grid: the same verdict every time, and both verdicts occur."""
    from pinstt_cli.learn.mapf_step import valid_step

    rng = np.random.default_rng(0)
    g = _grid(np.ones((4, 4), bool))
    seen = set()
    for _ in range(800):
        a_n = int(rng.integers(1, 7))
        cur = rng.choice(g.size, a_n, replace=False)
        nxt = np.array([rng.choice([*g.nbrs[v][g.nbrs[v] >= 0], v]) for v in cur])
        pos, step = g.cells[cur], g.cells[nxt] - g.cells[cur]
        ref = all(
            _allowed(pos[i], step[i], pos[j], step[j])
            and _allowed(pos[j], step[j], pos[i], step[i])
            for i, j in itertools.combinations(range(a_n), 2)
        )
        assert valid_step(g.cells, cur, nxt) == ref, (cur, nxt)
        seen.add(ref)
    assert seen == {True, False}
