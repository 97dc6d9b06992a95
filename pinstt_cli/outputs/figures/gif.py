"""An animated GIF from frames as arrays: one palette for every frame, each pixel mapped to it
through a lookup table (Pillow writes the file). Used by :func:`.top_view.planes_gif`, whose
frames are the Agg canvas's RGBA buffers, kept as they are (no RGB copy of each frame)."""

from __future__ import annotations

import io
import math
from collections.abc import Sequence

import numpy as np


def _keys(frames: np.ndarray) -> np.ndarray:
    """Each pixel's 5-bit-per-channel colour, ``r5 | g5 << 5 | b5 << 10`` (uint16), of RGB or
    RGBA uint8 ``frames`` (..., 3 or 4). RGBA frames are read as one little-endian uint32 a
    pixel (R in its low byte): three shifts and masks of 32-bit words instead of three
    channels widened one by one."""
    if frames.shape[-1] == 4 and frames.flags.c_contiguous:
        return _keys_rgba(frames).astype(np.uint16)
    q = (frames[..., :3] >> 3).astype(np.uint16)
    return q[..., 0] | (q[..., 1] << 5) | (q[..., 2] << 10)


def _keys_rgba(frame: np.ndarray, out: np.ndarray | None = None,
               tmp: np.ndarray | None = None) -> np.ndarray:  # fmt: skip
    """:func:`_keys` of a C-contiguous RGBA ``frame`` as uint32, into ``out`` and with ``tmp``
    (uint32 arrays of the frame's shape less its channels) when given: each operation in
    place, no temporary array made per operation (half the time of the expression)."""
    v = frame.view("<u4")[..., 0]
    if out is None or tmp is None:
        out, tmp = np.empty(v.shape, np.uint32), np.empty(v.shape, np.uint32)
    np.right_shift(v, 3, out=out)
    out &= 0x1F
    for shift, mask in ((6, 0x3E0), (9, 0x7C00)):
        np.right_shift(v, shift, out=tmp)
        tmp &= mask
        out |= tmp
    return out


def palette_for(
    sample: np.ndarray, colours: int, keep: Sequence[str] = ()
) -> tuple[np.ndarray, list[int]]:
    """``colours`` RGB colours (int32, (colours, 3)) for the RGB pixels ``sample`` (P, 3) and
    the entries that are exact: Pillow's median cut, then the 8 most frequent colours (the
    white background, black text, the flat fills) and every colour of ``keep`` (``#rrggbb``)
    found in the sample put exactly in place of their nearest free entries (median cut gives
    averages, which tinted the white background, and may merge two thin lines' colours: a
    fleet's olive and orange agents came out one colour)."""
    from PIL import Image

    img = Image.fromarray(np.ascontiguousarray(sample.reshape(-1, 1, 3)))
    pal_img = img.quantize(colors=colours, dither=Image.Dither.NONE)
    palette = np.asarray(pal_img.getpalette()[: 3 * colours], np.int32).reshape(-1, 3)
    px = sample.reshape(-1, 3).astype(np.int32)
    codes, counts = np.unique((px[:, 0] << 16) | (px[:, 1] << 8) | px[:, 2], return_counts=True)
    wanted = [int(c) for c in codes[np.argsort(-counts)[:8]]]
    present = {int(c) for c in codes}
    for hexa in keep:
        code = int(hexa.lstrip("#"), 16)
        if code in present and code not in wanted:
            wanted.append(code)
    free, exact = np.ones(len(palette), bool), []
    for code in wanted[: len(palette)]:
        rgb = np.array([code >> 16, (code >> 8) & 255, code & 255])
        d = ((palette - rgb) ** 2).sum(1) + np.where(free, 0, 1 << 30)
        j = int(d.argmin())
        palette[j], free[j] = rgb, False
        exact.append(j)
    return palette, exact


def lookup_table(palette: np.ndarray, exact: list[int]) -> np.ndarray:
    """The palette index of every 5-bit colour key (:func:`_keys`; 32 768 entries, uint8):
    the entry nearest the centre of its bin, except that the bin of each of the ``exact``
    palette entries maps to it (a flat colour stays exactly as drawn)."""
    levels = (np.arange(32) * 8 + 4).astype(np.int32)  # the centre of each 5-bit bin
    # key order: b5 (high), g5, r5 (low)
    b, g, r = np.meshgrid(levels, levels, levels, indexing="ij")
    grid = np.stack([r, g, b], -1).reshape(-1, 3).astype(np.float32)
    pal = palette.astype(np.float32)
    # |g - p|^2 = |g|^2 - 2 g.p + |p|^2 as one product; every term and sum an integer below
    # 2^24, so exact in float32 (the same nearest entry, ties to the first, as the
    # differences squared and summed; half the memory of float64)
    dist = (pal * pal).sum(1)[None] - 2.0 * (grid @ pal.T)
    table = dist.argmin(1).astype(np.uint8)
    for j in exact:
        q = palette[j] >> 3
        table[q[0] | (q[1] << 5) | (q[2] << 10)] = j
    return table


SAMPLE = 200_000  # about how many pixels of all frames the palette is chosen from


def gif_bytes(
    frames: np.ndarray, colours: int = 64, duration: int = 100, keep: Sequence[str] = ()
) -> bytes:
    """An animated GIF of RGB or RGBA ``frames`` (F, H, W, 3 or 4) uint8 (alpha ignored),
    ``duration`` ms each, looping; ``keep``: colours (``#rrggbb``) that stay exact where they
    are drawn (:func:`palette_for`).

    One palette for every frame: ``colours`` colours chosen by Pillow's median cut from a
    sample of about :data:`SAMPLE` pixels of all frames (:func:`palette_for`; 400 000 cost
    twice the time for a mean error of 0.07 instead of 0.08 of 255 on the demo's frames, and
    50 000 missed colours: 0.56), each pixel mapped to
    a palette colour through a table over RGB at 5 bits per channel (:func:`lookup_table`;
    quantizing each frame on its own took most of the animation's time). Without dithering:
    flat colours stay flat."""
    from PIL import Image

    f, h, w, _ = frames.shape
    step = max(1, int(math.sqrt(f * h * w / SAMPLE)))
    sample = frames[:, ::step, ::step, :3].reshape(-1, 3)
    palette, exact = palette_for(sample, colours, keep)
    table = lookup_table(palette, exact)
    flat = palette.astype(np.uint8).reshape(-1).tolist()
    images = []
    rgba = frames.shape[-1] == 4 and frames.flags.c_contiguous
    if rgba:
        out, tmp = np.empty((h, w), np.uint32), np.empty((h, w), np.uint32)
    for k in range(f):  # a frame at a time: its temporaries stay in the cache
        keys = _keys_rgba(frames[k], out, tmp) if rgba else _keys(frames[k])
        im = Image.fromarray(np.take(table, keys), mode="P")
        im.putpalette(flat)
        images.append(im)
    buf = io.BytesIO()
    images[0].save(buf, format="GIF", save_all=True, append_images=images[1:],
                   duration=duration, loop=0, optimize=False)  # fmt: skip
    return buf.getvalue()
