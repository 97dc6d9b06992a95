"""The animation's moving parts are made once and moved to each frame's time (issue 31): its
frames are the same pixels as frames whose artists are made anew each time (the route the
frames figure draws), for a 2-D task with a moving ball and a box, a failed rollout and visit
regions that come and go, and for a 3-D task's three planes."""

from __future__ import annotations

import dataclasses
import importlib

import numpy as np
import pytest
from test_report import make_spec, straight_tube, synthetic_rollouts

from pinstt_cli.geometry import Obstacles
from pinstt_cli.spec import spec_from_dict

tv = importlib.import_module("pinstt_cli.outputs.figures.top_view")  # the module (the package
# exports its function of the same name)


def _frames(monkeypatch: pytest.MonkeyPatch, make: object) -> np.ndarray:
    got = {}
    monkeypatch.setattr(tv, "gif_bytes", lambda frames, **_: got.setdefault("f", frames.copy()))
    make()
    return got["f"]


def _remade(spec: object, tube: object, ro: object, count: int, size: float) -> None:
    """The animation with every frame's artists made anew (:func:`top_view._frame_dynamic`)."""
    obs = Obstacles.from_task(spec.task)
    tv.planes_gif(
        spec,
        lambda ax, plane: tv._frame_static(ax, spec, *plane),
        lambda ax, plane, t: tv._frame_dynamic(ax, spec, tube, ro, t, obs, True, plane),
        count,
        size,
    )


def _with_visits(spec: object) -> object:
    data = spec.model_dump(mode="json", exclude_none=True)
    data["task"]["visits"] = [
        {"name": "pick", "box": {"lower": [1.0, 2.5], "upper": [1.6, 3.1]}, "during": [0.4, 0.9]},
        {"name": "drop", "box": {"lower": [2.5, 1.0], "upper": [3.1, 1.6]}, "during": [1.2, 1.2]},
    ]
    return spec_from_dict(data)


@pytest.mark.parametrize("case", ["2d", "3d", "visits"])
def test_moved_parts_draw_the_same_frames_as_parts_made_anew(
    monkeypatch: pytest.MonkeyPatch, case: str
) -> None:
    spec = make_spec(3 if case == "3d" else 2)
    if case == "visits":
        spec = _with_visits(spec)
    tube = straight_tube(spec)
    ro = synthetic_rollouts(spec, tube, k=3, fail=True)
    # a rollout that has not started by the first frame's time
    ro = dataclasses.replace(ro, last=np.where(np.arange(3) == 1, 0, ro.last))
    # six frames over [0, 2] s meet both visit windows (0.4, 0.8 and 1.2 s); four are enough
    # for the 3-D task's moving ball (each frame three planes)
    count = 4 if case == "3d" else 6
    moved = _frames(monkeypatch, lambda: tv.animation_gif(spec, tube, ro, count=count, size=2.0))
    remade = _frames(monkeypatch, lambda: _remade(spec, tube, ro, count, 2.0))
    assert moved.shape == remade.shape
    assert np.array_equal(moved, remade)


def test_the_frames_strip_is_each_time_drawn_alone() -> None:
    """frames_png's panels: a grid of three a row, each the panel drawn for its time alone
    (nothing of one time left in the next)."""
    import io

    from PIL import Image

    from pinstt_cli.outputs.figures.strip import frame_strip

    spec = make_spec(2)
    tube = straight_tube(spec)
    ro = synthetic_rollouts(spec, tube, k=2, fail=True)
    count = 6
    sheet = np.asarray(Image.open(io.BytesIO(tv.frames_png(spec, tube, ro, count))))
    times = tv.frame_times(spec.task.horizon, count)
    shown = tv.frame_planes(spec)

    def alone(t: float) -> np.ndarray:
        static = lambda ax, plane: tv._frame_static(ax, spec, *plane)  # noqa: E731
        png = frame_strip(shown, static, tv._moved_parts(spec, tube, ro), [t], (3.6, 3.5))
        return np.asarray(Image.open(io.BytesIO(png)))

    h, w = 350, 360
    assert sheet.shape == (2 * h, 3 * w, 3)  # opaque: written as RGB (style.png_bytes)
    for k in (0, count - 1):  # the first and the last panel
        r, c = divmod(k, 3)
        assert np.array_equal(sheet[r * h : (r + 1) * h, c * w : (c + 1) * w], alone(times[k]))


def test_the_agents_moved_parts_draw_the_same_frames_as_parts_made_anew(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from test_fleet import _straight_fleet

    from pinstt_cli.sim.simulation import simulate
    from pinstt_cli.spec import load_spec_text

    ag = importlib.import_module("pinstt_cli.outputs.figures.agents")
    spec = load_spec_text(
        "task:\n  horizon: 4.0\n  workspace: {box: {lower: [-6, -6], upper: [6, 6]}}\n"
        "  min_radius: 0.1\n  obstacles:\n    - {name: rock, ball: {center: [0, 0], "
        "radius: 0.5}, motion: {oscillate: {axis: 1, amplitude: 1.5, period: 4.0}}}\n  agents:\n"
        "    - {name: a0, start: {center: [-4, 2], radius: 0.3}, "
        "target: {center: [4, 2], radius: 0.3}}\n"
        "    - {name: a1, start: {center: [4, -2], radius: 0.3}, "
        "target: {center: [-4, -2], radius: 0.3}}\nsystem: {plant: single_integrator}\n"
    )
    tube = _straight_fleet(spec)
    ro = simulate(tube, rollouts=2, dt=0.05)
    scene = ag._scene(spec, tube, ro)

    def remade() -> None:
        tv.planes_gif(
            spec,
            lambda ax, plane: ag._static(ax, spec, plane),
            lambda ax, plane, t: ag._moving(ax, spec, ro, scene, t, plane, blit=True),
            5,
            2.0,
        )

    moved = _frames(monkeypatch, lambda: ag.agents_animation_gif(spec, tube, ro, 5, 2.0))
    assert np.array_equal(moved, _frames(monkeypatch, remade))
