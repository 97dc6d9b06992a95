"""A frame's title stamped by Pillow (figures/blit.stamped, issue 31) lands where matplotlib
draws the same Text artist, in its colour and at its size: the ink's bounding box within 2
pixels, about as much ink, nothing else of the frame touched."""

from __future__ import annotations

import numpy as np
import pytest

from pinstt_cli.outputs.figures.blit import blit_frames, stamped


def _frames(stamp: bool, ha: str, va: str, colour: str) -> np.ndarray:
    def static(ax, plane) -> None:  # noqa: ANN001
        ax.set_xlim(0, 1)
        ax.set_ylim(0, 1)

    def moving(ax, plane, t: float) -> list:  # noqa: ANN001
        text = ax.text(0.5, 1.01, f"t = {t:.2f} s", transform=ax.transAxes, ha=ha, va=va,
                       fontsize=10, color=colour)  # fmt: skip
        return [stamped(text) if stamp else text]

    return blit_frames([(0, 1)], static, moving, [0.0, 12.34], (3.0, 2.5))


def _ink(frame: np.ndarray) -> tuple[np.ndarray, tuple[int, int, int, int]]:
    dark = (255 - frame[..., :3].astype(int)).sum(-1) > 60
    rows, cols = np.flatnonzero(dark.any(1)), np.flatnonzero(dark.any(0))
    return dark, (rows[0], rows[-1], cols[0], cols[-1])


@pytest.mark.parametrize(("ha", "va", "colour"), [("center", "bottom", "black"),
                                                  ("left", "baseline", "#c0392b")])  # fmt: skip
def test_a_stamped_title_is_where_matplotlib_draws_it(ha: str, va: str, colour: str) -> None:
    drawn, stamp = _frames(False, ha, va, colour), _frames(True, ha, va, colour)
    for k in range(2):
        changed = np.any(drawn[k] != stamp[k], axis=-1)
        rows = np.flatnonzero(changed.any(1))
        assert rows.size and rows[-1] < 40  # only the title's strip above the axes differs
        (dark_a, box_a), (dark_b, box_b) = _ink(drawn[k][:40]), _ink(stamp[k][:40])
        assert np.abs(np.subtract(box_a, box_b)).max() <= 2
        assert 0.75 < dark_b.sum() / dark_a.sum() < 1.33
        # the text's own colour: the darkest stamped pixel is the colour as matplotlib draws it
        a, b = drawn[k][:40].reshape(-1, 4), stamp[k][:40].reshape(-1, 4)
        pa, pb = a[a[:, :3].astype(int).sum(1).argmin()], b[b[:, :3].astype(int).sum(1).argmin()]
        assert np.abs(pa.astype(int) - pb.astype(int)).max() <= 3


@pytest.mark.parametrize("kind", ["rotated", "mathtext", "two lines"])
def test_a_text_pillow_cannot_draw_as_matplotlib_is_drawn_by_matplotlib(kind: str) -> None:
    text = {"mathtext": "$t_1$ = 1 s", "two lines": "t = 1 s\nx-y plane"}.get(kind, "t = 1 s")

    def frames(stamp: bool) -> np.ndarray:
        def moving(ax, plane, t: float) -> list:  # noqa: ANN001
            a = ax.text(0.5, 1.01, text, transform=ax.transAxes, ha="center", va="bottom",
                        rotation=90 if kind == "rotated" else 0)  # fmt: skip
            return [stamped(a) if stamp else a]

        return blit_frames([(0, 1)], lambda ax, plane: None, moving, [0.0], (3.0, 2.5))

    assert np.array_equal(frames(True), frames(False))
