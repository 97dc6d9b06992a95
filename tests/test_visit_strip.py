"""An ``any_of`` member left as a thin strip by a lasting obstacle is chosen after a roomier
twin (review F4, held-out RandomMultitarget seed 65): learn/visits.blocked_members with the
members' regions. Before, the tour took the 0.19 m strip (shorter way) where the smallest ball
training asks holds the margin on neither side: 5000 epochs, not converged."""

from __future__ import annotations

import numpy as np

from pinstt_cli.learn.training import train
from pinstt_cli.learn.visits import blocked_members, choose_taus
from pinstt_cli.spec import load_spec_text
from pinstt_cli.spec.visits import Region

# seed 65's task, rounded: the obstacle's top at y = 2.2826 leaves member 0 a strip 0.2712 m
# high (up to 2.5538), member 1 one 0.1839 m high (up to 2.4665)
SPEC = """
task:
  min_radius: 0.05
  horizon: 25.0
  workspace: {box: {lower: [0, 0], upper: [10, 10]}}
  start: {center: [5, 2], radius: 0.1}
  visits:
    - name: group-0
      any_of:
        - box: {lower: [2.5841, 1.5538], upper: [3.5841, 2.5538]}
        - box: {lower: [2.7304, 1.4665], upper: [3.7304, 2.4665]}
      within: [0, 25]
    - name: group-1
      any_of:
        - box: {lower: [6.2938, 6.9436], upper: [7.2938, 7.9436]}
        - box: {lower: [4.6310, 2.1223], upper: [5.6310, 3.1223]}
      within: [0, 25]
  obstacles:
    - name: obstacle-0
      box: {lower: [1.9678, 0.2826], upper: [3.9678, 2.2826]}
  target: {center: [1.0170, 5.1604], radius: 0.3}
tube: {lipschitz: {center: 1.0, acceleration: 0.5}}
system: {plant: double_integrator}
"""


def test_the_thin_strip_is_blocked_and_its_twin_is_not() -> None:
    spec = load_spec_text(SPEC)
    need = 0.05 + float(spec.tube.margin)  # min_radius + margin
    v = spec.task.visit_list[0]
    regs = [Region.of(v, k) for k in range(2)]
    # points on each strip's middle line at the same x: 0.135 m and 0.092 m from both edges
    pts = [np.array([3.2, (2.2826 + 2.5538) / 2]), np.array([3.2, (2.2826 + 2.4665) / 2])]
    # the 0.27 m strip is 0.136 deep; the 0.18 m one 0.092: more than need + margin (0.09)
    # at its middle, so only a point where the planner puts it, near an edge, is blocked
    near = [np.array([3.2, 2.40]), np.array([3.2, 2.40])]  # 0.117 clear; 0.154 / 0.067 deep
    assert blocked_members(spec, [pts], need, [regs]) == [[False, False]]
    assert blocked_members(spec, [near], need, [regs]) == [[False, True]]
    assert blocked_members(spec, [near], need) == [[False, False]]  # without regions: as before


def test_the_roomier_member_is_chosen_and_trains_in_budget() -> None:
    spec = load_spec_text(SPEC)
    _, _, branches = choose_taus(spec, [])
    assert branches[0] == 0
    # the work allowed: 300 epochs (before: 5000 epochs spent, not converged)
    tube = train(spec, epochs=300).tube
    tr = tube.metadata["training"]
    assert tr["converged"] and tr["verified"] == "certified" and tr["epochs"] <= 300
