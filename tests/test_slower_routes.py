"""learn/planning._slower_routes (issue 30): among moving obstacles, a route whose base curve
breaks L_c is searched again at SLOWER_SHARES of L_c, the slower routes tried first.

Closed forms: a straight base curve of length D over the horizon T has the speed D / T at
every point, so which searches run and in which order the candidates come is known exactly."""

from __future__ import annotations

import numpy as np

from pinstt_cli.learn import planning
from pinstt_cli.learn.base_curve import DeferredBase, peak_speed
from pinstt_cli.learn.route import Route, RouteSearch
from pinstt_cli.tube import BaseCurve

T = 10.0


def line(length: float) -> BaseCurve:
    """A straight base curve of ``length`` m along x over T (speed length / T everywhere)."""
    values = np.array([[0.0, 0.0, 0.2], [length, 0.0, 0.2]])
    slopes = np.tile(values[1] - values[0], (2, 1))
    return BaseCurve.from_arrays([0.0, 1.0], values, slopes)


def route(label: str, length: float) -> Route:
    pts = np.array([[0.0, 0.0], [length, 0.0]])
    return Route(np.array([0.0, T]), pts, np.array([1.0, 1.0]), label)


class Searches:
    """A stand-in route search: at share s its one route has length lengths[s]."""

    def __init__(self, lengths: dict[float, float | None]) -> None:
        self.lengths, self.asked = lengths, []

    def __call__(self, share: float) -> RouteSearch:
        self.asked.append(share)
        length = self.lengths.get(share)
        routes = () if length is None else (route(f"at {share}", length),)
        return RouteSearch(routes, "space-time grid", 100, 0.1, 0.01, "")


def make(r: Route) -> DeferredBase:
    return DeferredBase(lambda: line(float(r.points[-1, 0])))


def test_the_closed_form_speed_of_a_straight_base():
    assert abs(peak_speed(line(40.0), T) - 4.0) < 1e-12


def test_a_route_within_the_bound_is_not_searched_again():
    search, rec = Searches({0.9: 30.0}), {"labels": ["first"], "candidates": 1, "cells": 5}
    assert planning._slower_routes((line(50.0),), rec, T, 5.0, search, make) == []
    assert search.asked == [] and rec == {"labels": ["first"], "candidates": 1, "cells": 5}


def test_a_route_over_the_bound_gets_a_slower_candidate_first():
    search, rec = Searches({0.9: 45.0, 0.8: 40.0}), {"labels": ["first"], "candidates": 1}
    got = planning._slower_routes((DeferredBase(lambda: line(52.0)),), rec, T, 5.0, search, make)
    assert search.asked == [0.9]  # 4.5 m/s <= 5: the search stops there
    assert [peak_speed(b.build(), T) for b in got] == [4.5]
    assert rec["candidates"] == 2 and rec["labels"][1] == "first"
    assert rec["labels"][0].startswith("at 0.9 at 0.9 L_c") and rec["cells"] == 100


def test_still_over_the_bound_searches_slower_and_puts_the_slowest_first():
    search, rec = Searches({0.9: 51.0, 0.8: 44.0}), {"labels": ["first"], "candidates": 1}
    got = planning._slower_routes((line(58.0),), rec, T, 5.0, search, make)
    assert search.asked == [0.9, 0.8]
    assert [round(peak_speed(b.build(), T), 12) for b in got] == [4.4, 5.1]
    assert rec["candidates"] == 3 and rec["labels"][2] == "first"


def test_no_slower_route_leaves_the_first_candidates():
    search, rec = Searches({}), {"labels": ["first"], "candidates": 1}
    assert planning._slower_routes((line(58.0),), rec, T, 5.0, search, make) == []
    assert search.asked == [0.9] and rec["candidates"] == 1 and rec["labels"] == ["first"]
    assert planning._slower_routes((None,), rec, T, 5.0, search, make) == []
