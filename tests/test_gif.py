"""outputs/figures/gif.py: the shared palette's lookup table against brute force, RGBA and RGB
frames giving the same file, flat colours kept exactly."""

from __future__ import annotations

import io

import numpy as np
from PIL import Image

from pinstt_cli.outputs.figures import gif as G


def _brute_table(palette: np.ndarray) -> np.ndarray:
    """Nearest palette entry (first of ties) of each 5-bit bin centre, key r | g << 5 | b << 10:
    every key against every entry, the integer differences squared and summed (the table
    expands the square into one product of floats and builds its keys by a meshgrid). All
    32 768 keys at once rather than one at a time (0.3 s of CPU): the same sums."""
    levels = np.arange(32) * 8 + 4
    key = np.arange(32**3)
    rgb = np.stack([levels[key & 31], levels[(key >> 5) & 31], levels[key >> 10]], axis=1)
    dist = ((palette[None, :, :].astype(np.int64) - rgb[:, None, :]) ** 2).sum(2)
    return dist.argmin(1).astype(np.uint8)  # argmin: the first of equal distances


def test_lookup_table_is_the_nearest_entry_with_ties_to_the_first() -> None:
    rng = np.random.default_rng(3)
    palette = rng.integers(0, 256, (16, 3)).astype(np.int32)
    palette[7] = palette[2]  # a tie: entry 2 wins
    assert (G.lookup_table(palette, []) == _brute_table(palette)).all()


def test_keys_of_rgba_and_rgb_agree() -> None:
    rng = np.random.default_rng(4)
    rgba = rng.integers(0, 256, (2, 5, 7, 4), dtype=np.uint8)
    keys = G._keys(rgba)
    rgb = rgba[..., :3].astype(int) >> 3
    assert (keys == (rgb[..., 0] | rgb[..., 1] << 5 | rgb[..., 2] << 10)).all()
    assert (G._keys(np.ascontiguousarray(rgba[..., :3])) == keys).all()


def test_gif_keeps_flat_colours_exactly_and_ignores_alpha() -> None:
    frames = np.full((3, 20, 30, 4), 255, np.uint8)  # white, opaque
    frames[:, 5:10, 5:25, :3] = (31, 119, 180)  # a flat fill
    for k in range(3):
        frames[k, 12:15, 10 * k : 10 * k + 8, :3] = (0, 0, 0)  # a moving black bar
    a = G.gif_bytes(frames)
    rgb = np.ascontiguousarray(frames[..., :3])
    assert G.gif_bytes(rgb) == a
    im = Image.open(io.BytesIO(a))
    for k in range(3):
        im.seek(k)
        got = np.asarray(im.convert("RGB"))
        assert (got == rgb[k]).all()


def test_thin_lines_of_kept_colours_stay_exact_and_apart() -> None:
    """Ten thin lines in the agents' colours over a background of many colours (which median
    cut spends its entries on): each kept colour is drawn exactly, so no two agents share one
    (the fleet's olive and orange agents once came out one colour)."""
    import io

    from PIL import Image

    from pinstt_cli.outputs.figures import AGENT_COLOURS

    rng = np.random.default_rng(5)
    h = w = 120
    y, x = np.mgrid[0:h, 0:w]
    base = np.stack([x * 2, y * 2, (x + y) % 256], -1).astype(np.uint8)  # a smooth field
    frames = np.repeat(base[None], 4, 0).copy()
    rgb = [tuple(int(c[i : i + 2], 16) for i in (1, 3, 5)) for c in AGENT_COLOURS]
    for f in range(4):
        for k, col in enumerate(rgb):
            row = 5 + 11 * k + f
            frames[f, row, 10 + int(rng.integers(0, 20)) :: 3] = col  # a dotted 1-px line
    gif = Image.open(io.BytesIO(G.gif_bytes(frames, keep=AGENT_COLOURS)))
    for f in range(4):
        gif.seek(f)
        out = np.asarray(gif.convert("RGB"))
        drawn = np.all(frames[f][..., None, :] == np.asarray(rgb)[None, None], -1)
        for k, col in enumerate(rgb):
            assert (out[drawn[..., k]] == col).all(), (f, AGENT_COLOURS[k])
