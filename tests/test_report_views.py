"""The report's frames and animation (issue 18): three labelled projections per frame for a 3-D
task, an animation as wide as a figure's column, and a caption for it in report.md."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from pinstt_cli.outputs.figures import animation_gif, frames
from pinstt_cli.outputs.report.model import FigureItem, Report, Section
from pinstt_cli.outputs.report.writers import html, markdown
from pinstt_cli.spec import load_spec

ROOT = Path(__file__).resolve().parent.parent
QUAD = load_spec(ROOT / "specs" / "quadrotor-static.yaml")  # 3-D
OMNI = load_spec(ROOT / "specs" / "omnibot-dynamic.yaml")  # 2-D


def test_a_3d_frame_shows_three_labelled_projections() -> None:
    fig = frames(QUAD, None, None, 6)
    titles = [ax.get_title() for ax in fig.axes]
    assert len(titles) == 4 * 3  # four times, three planes each
    for plane in ("x-y plane", "x-z plane", "y-z plane"):
        assert sum(plane in t for t in titles) == 4
    labels = {(ax.get_xlabel(), ax.get_ylabel()) for ax in fig.axes}
    assert labels == {("x [m]", "y [m]"), ("x [m]", "z [m]"), ("y [m]", "z [m]")}


def test_a_2d_frame_is_one_plane_without_a_plane_label() -> None:
    fig = frames(OMNI, None, None, 6)
    assert len(fig.axes) == 6 and not any("plane" in ax.get_title() for ax in fig.axes)


def test_the_animation_is_wide_enough_and_3d_shows_three_panels() -> None:
    """The GIFs' sizes; two frames each (the width does not depend on the count, a frame of a
    3-D task is three panels wide), the count asked for is the count drawn."""
    two = Image.open(io.BytesIO(animation_gif(OMNI, None, None, count=2)))
    assert two.size[0] >= 500 and two.n_frames == 2
    three = Image.open(io.BytesIO(animation_gif(QUAD, None, None, count=2)))
    assert three.n_frames == 2
    assert three.size[0] > 2 * three.size[1] and three.size[0] >= 1000


def test_the_animation_has_a_caption_in_markdown_and_html() -> None:
    gif = animation_gif(OMNI, None, None, count=2)
    item = FigureItem("frames", "Frames at evenly spaced times", "caption", b"png", gif)
    rep = Report("r", "h", None, (Section("Overview", figures=(item,)),), (), ())
    md = markdown(rep)
    assert "![Frames at evenly spaced times (animation)](figures/frames.gif)" in md
    assert "*Frames at evenly spaced times, animated.* Animation of the frames above" in md
    page = html(rep)
    assert "max-width:420px" not in page and "Animation of the frames above" in page


def test_the_weakest_piece_is_not_called_the_worst_time() -> None:
    """The certificate's worst_time is the middle of the weakest piece: 0.125 s for a margin
    whose minimum is at t = 0. The tables say what it is."""
    from pinstt_cli.outputs.report.tables import WEAKEST_PIECE

    assert WEAKEST_PIECE == "weakest piece, mid t [s]"
    text = (ROOT / "pinstt_cli" / "outputs" / "report" / "tables.py").read_text()
    assert '"worst t [s]"' not in text and "not necessarily at its middle" in text
    assert "weakest piece, mid t (s)" in (ROOT / "pinstt_cli" / "cli" / "verify.py").read_text()


def test_the_overview_legend_is_outside_the_workspace() -> None:
    from pinstt_cli.outputs.figures import overview

    for spec in (OMNI, QUAD):
        fig = overview(spec, None, None)
        assert len(fig.legends) == 1  # one figure legend, below the panels
        assert all(ax.get_legend() is None for ax in fig.axes[1:])  # none over a workspace


def test_obstacle_labels_sit_above_their_outlines() -> None:
    from pinstt_cli.geometry import Obstacles
    from pinstt_cli.outputs.figures import overview

    fig = overview(OMNI, None, None)
    ax = fig.axes[1]  # the top view
    obs = Obstacles.from_task(OMNI.task)
    pos = obs.position(np.asarray([0.0]))[0]
    labels = {t.get_text(): t for t in ax.texts if t.get_text() in obs.names}
    assert len(labels) == 3
    for k, name in enumerate(obs.names):
        text = labels[name]
        assert text.get_va() == "bottom"
        assert text.xy[1] == pytest.approx(pos[k, 1] + float(obs.radius[k]))  # the top edge
