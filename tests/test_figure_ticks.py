"""A figure's ticks fixed to those in view (issue 31, ``style.ticks_in_view``) draw the same
pixels as matplotlib's automatic ticks, which it makes beyond the view and leaves undrawn."""

from __future__ import annotations

import numpy as np
import pytest

from pinstt_cli.outputs.figures import style


def _figure() -> object:
    fig = style.new_figure(4.0, 3.0)
    ax = fig.add_subplot(1, 2, 1)
    t = np.linspace(0.3, 9.7, 50)
    ax.plot(t, np.sin(t) * 1e3 + 2.5e4)  # an offset on the y axis
    ax.set_xlabel("t [s]")
    ax2 = fig.add_subplot(1, 2, 2)
    ax2.semilogy(t, np.exp(t))  # a log axis keeps its locator
    return fig


def test_ticks_in_view_draw_the_same_pixels(monkeypatch: pytest.MonkeyPatch) -> None:
    fig = _figure()
    ax = fig.axes[0]
    lo, hi = ax.get_xlim()
    locs = ax.xaxis.get_major_locator()()
    assert min(locs) < lo or max(locs) > hi  # the automatic locator goes beyond the view
    fixed = style.png(fig)
    assert all(lo <= v <= hi for v in ax.xaxis.get_major_locator()())
    assert type(fig.axes[1].yaxis.get_major_locator()).__name__ == "LogLocator"
    monkeypatch.setattr(style, "ticks_in_view", lambda fig: None)
    assert style.png(_figure()) == fixed


def _shrunk() -> object:
    """An equal aspect in a wide box: drawing shrinks the box, and fewer x ticks fit."""
    fig = style.new_figure(6.0, 2.0)
    ax = fig.add_subplot(1, 1, 1)
    t = np.linspace(0.0, 10.0, 50)
    ax.plot(t, t * 0.5)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    return fig


def test_ticks_in_view_of_a_box_shrunk_by_its_aspect(monkeypatch: pytest.MonkeyPatch) -> None:
    """The locator asked after the box is shrunk, as drawing asks it: the same ticks (asked
    before, the unshrunk box took a tick more, and the top views' frames drew it)."""
    fixed = style.png(_shrunk())
    monkeypatch.setattr(style, "ticks_in_view", lambda fig: None)
    assert style.png(_shrunk()) == fixed


def _panels() -> object:
    """Axes of each kind a report draws: plain curves, numbers left off (small multiples),
    an offset, a log axis, an equal aspect (the top view), a legend below."""
    fig = style.new_figure(9.0, 5.0)
    t = np.linspace(0.0, 10.0, 200)
    ax = fig.add_subplot(2, 3, 1)
    ax.plot(t, np.sin(t), label="sin")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("y [m]")
    ax.set_title("plain")
    ax.legend(loc="best")
    ax = fig.add_subplot(2, 3, 2)
    ax.plot(t, -3.0 * t)
    ax.tick_params(labelbottom=False)
    ax.set_xlabel("placed off the tick marks")  # no numbers: off the spine and its marks
    ax.set_ylabel("numbers on the left only")
    ax = fig.add_subplot(2, 3, 3)
    ax.plot(t, np.sin(t) * 1e-4 + 1.0)
    ax.set_ylabel("an offset")
    ax = fig.add_subplot(2, 3, 4)
    ax.semilogy(t, np.exp(t))
    ax.set_xlabel("epoch")
    ax = fig.add_subplot(2, 3, 5)
    ax.plot(t / 3, np.cos(t))
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax = fig.add_subplot(2, 3, 6)
    ax.step(t, np.round(t) * 0.1, where="post")
    ax.set_xlim(0.0, 10.0)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("u [m/s]")
    return fig


def test_rows_of_ticks_draw_the_same_pixels_as_matplotlibs_ticks(monkeypatch) -> None:
    """tick_rows: each plain axis' ticks drawn by one of its ticks moved along the axis (and
    its label placed off their extents) give the same PNG bytes as matplotlib's own ticks; the
    axes that keep matplotlib's ticks (an offset, a log scale) are left so; an equal aspect's
    box is placed first, as drawing places it."""
    from pinstt_cli.outputs.figures import tick_rows

    fig = _panels()
    rows = style.png(fig)
    moved = [
        (k, name)
        for k, ax in enumerate(fig.axes)
        for name, axis in (("x", ax.xaxis), ("y", ax.yaxis))
        if getattr(axis, tick_rows._MOVED, False)
    ]
    assert moved == [(0, "x"), (0, "y"), (1, "x"), (1, "y"), (2, "x"), (3, "x"), (4, "x"),
                     (4, "y"), (5, "x"), (5, "y")]  # fmt: skip
    monkeypatch.setattr(tick_rows, "rows_of_ticks", lambda fig: None)
    assert style.png(_panels()) == rows


def test_a_matplotlib_without_the_internals_keeps_its_own_ticks(monkeypatch) -> None:
    """A matplotlib whose Axis lacks an internal a TickRow reads (``_tick_group_visible``) is
    not supported, and its figures draw matplotlib's own ticks: no axis given a row, the same
    PNG bytes, no AttributeError. (The check is made against a stand-in Axis class; removing
    the name from matplotlib's own would break matplotlib itself.)"""
    import matplotlib.axis

    from pinstt_cli.outputs.figures import tick_rows

    rows = style.png(_panels())
    assert tick_rows.supported()  # this matplotlib: the rows draw its ticks
    try:
        with monkeypatch.context() as m:
            m.setattr(matplotlib.axis, "Axis", type("Axis", (), {"get_figure": lambda s, root: s}))
            tick_rows.supported.cache_clear()
            assert not tick_rows.supported()  # remembered below, with matplotlib's Axis back
        fig = _panels()
        assert style.png(fig) == rows
        assert not any(getattr(a, tick_rows._MOVED, False)
                       for ax in fig.axes for a in (ax.xaxis, ax.yaxis))  # fmt: skip
    finally:
        tick_rows.supported.cache_clear()


@pytest.mark.parametrize(
    ("label", "plain"),
    [
        ("$\\mathdefault{10^{2}}$", "10\u00b2"),
        ("$\\mathdefault{10^{0}}$", "10\u2070"),
        ("$\\mathdefault{10^{-13}}$", "10\u207b\u00b9\u00b3"),
        ("$\\mathdefault{2\\times10^{1}}$", "2\u00d710\u00b9"),
        ("$\\mathdefault{2.5\\times10^{-1}}$", "2.5\u00d710\u207b\u00b9"),
        ("", ""),
        ("$\\mathdefault{e^{2}}$", "$\\mathdefault{e^{2}}$"),  # another form: as it is
        ("100", "100"),
    ],
)
def test_plain_power_labels(label: str, plain: str) -> None:
    assert style.plain_power(label) == plain


def test_a_log_axis_labels_without_mathtext() -> None:
    """The loss figure's log axis: matplotlib's labels (the same ticks, major and minor, the
    same labelled ones), written in plain text: no TeX left to parse."""
    from pinstt_cli.outputs.figures import series

    for loss in ([66, 82, 35, 48, 45, 33, 18, 12, 7, 17, 1.3, 0.0], [3.0, 2.5, 2.2, 2.0]):
        fig = series.loss_curve({"epoch": list(range(len(loss))), "loss": loss}, True)
        style.png(fig)
        axis = fig.axes[0].yaxis
        ref = style.new_figure(6.0, 3.2).add_subplot(1, 1, 1)
        pos = [v for v in loss if v > 0]
        ref.semilogy(range(len(pos)), pos)
        ref.set_ylim(fig.axes[0].get_ylim())
        ref.figure.canvas.draw()
        for which in ("major", "minor"):
            mine = [t.get_text() for t in axis.get_ticklabels(which=which)]
            theirs = [t.get_text() for t in ref.yaxis.get_ticklabels(which=which)]
            assert mine == [style.plain_power(s) for s in theirs]
            assert not any("$" in s for s in mine)
        assert any(s for s in (t.get_text() for t in axis.get_ticklabels()))


def test_png_bytes_are_rgb_when_opaque_and_keep_any_transparency() -> None:
    """style.png_bytes: the same pixels; RGB when every pixel is opaque (a figure), RGBA when
    one is not; the resolution as savefig writes it, no other metadata."""
    import io

    from PIL import Image

    rng = np.random.default_rng(3)
    rgba = rng.integers(0, 256, (7, 5, 4), dtype=np.uint8)
    rgba[..., 3] = 255
    img = Image.open(io.BytesIO(style.png_bytes(rgba)))
    assert img.mode == "RGB" and np.array_equal(np.asarray(img), rgba[..., :3])
    assert [round(v) for v in img.info["dpi"]] == [style.DPI, style.DPI]
    assert not {k for k in img.info if k not in ("dpi",)}
    rgba[2, 3, 3] = 17
    img = Image.open(io.BytesIO(style.png_bytes(rgba)))
    assert img.mode == "RGBA" and np.array_equal(np.asarray(img), rgba)
    fig = _figure()
    mine = Image.open(io.BytesIO(style.png(fig)))  # placed, its ticks in rows, drawn, written
    ref = io.BytesIO()
    fig.savefig(ref, format="png", dpi=style.DPI)  # the same figure, by matplotlib's savefig
    theirs = np.asarray(Image.open(ref).convert("RGB"))
    assert mine.mode == "RGB" and np.array_equal(np.asarray(mine), theirs)
    half = Image.open(io.BytesIO(style.png(_figure(), dpi=50)))  # another dpi: for it only
    assert half.size == (200, 150) and [round(v) for v in half.info["dpi"]] == [50, 50]
    again = _figure()
    style.png(again, dpi=50)
    assert again.dpi == style.DPI


def test_a_log_axis_keeps_matplotlibs_labels_for_tex() -> None:
    """With text.usetex (a user's matplotlibrc) the labels stay matplotlib's: TeX's preamble
    sets up no superscript characters. Only the labels are asked for: no TeX is run."""
    import matplotlib

    from pinstt_cli.outputs.figures import series

    fig = series.loss_curve({"epoch": [0, 1, 2], "loss": [80.0, 9.0, 0.7]}, True)
    formatter = fig.axes[0].yaxis.get_major_formatter()
    formatter.set_locs([0.1, 1.0, 10.0, 100.0])
    plain = [formatter(v) for v in (0.1, 1.0, 100.0)]
    with matplotlib.rc_context({"text.usetex": True}):
        tex = [formatter(v) for v in (0.1, 1.0, 100.0)]
    assert plain == ["10\u207b\u00b9", "10\u2070", "10\u00b2"]
    assert tex == [formatter.inner(v) for v in (0.1, 1.0, 100.0)] and all("$" in t for t in tex)
