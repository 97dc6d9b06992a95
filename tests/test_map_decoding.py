"""Map images read as nav2's map_server reads them, against an independent reader, cell by cell.

map_server (nav2_map_server, loadMapFromFile; GraphicsMagick with 16-bit quanta) sees every
sample as a 16-bit quantum, averages R, G, B (and, in trinary mode, the alpha of an image with
an alpha channel or a tRNS chunk) in double arithmetic and compares with the thresholds; scale
mode rounds the graded values with rint. This file has its own PNG writer and reader (zlib +
struct: IHDR, PLTE, tRNS, IDAT, IEND; the five filter types; Adam7), its own PGM / PPM / PBM
parser and its own per-pixel model of map_server, written from those rules and not from
pinstt's code, and compares pinstt's reading with it:

* every PNG colour type x bit depth, with and without tRNS, palette with partial alpha,
  interlaced or not, random filters per row; PNGs written by Pillow; PGM / PPM / PBM binary and
  ASCII with many maxvals; BMP, GIF, TIFF where they are kept;
* the classification: all three modes, negate 0 / 1, thresholds hit exactly (a pixel whose occ
  is the threshold in double), scale-mode values at k + 0.5, random quanta (hypothesis);
* the three defects of the old reader (tRNS keys ignored, 16-bit colour cut to 8 bits, scale
  values 0 and 100 called unknown), each end to end: a passage only through such pixels is
  closed in the loaded map;
* refusals: what cannot be read exactly is a spec error naming the file.
"""

from __future__ import annotations

import io
import itertools
import math
import struct
import zlib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from PIL import Image

from pinstt_cli.errors import SpecError
from pinstt_cli.spec import load_spec
from pinstt_cli.spec.occupancy import (
    FREE,
    OCCUPIED,
    UNKNOWN,
    MapYaml,
    classify,
    decode_image,
    load_grid_map,
)

AT = ("map.yaml", 1, "image", "")
DEPTHS = {0: (1, 2, 4, 8, 16), 2: (8, 16), 3: (1, 2, 4, 8), 4: (8, 16), 6: (8, 16)}
CHANNELS = {0: 1, 2: 3, 3: 1, 4: 2, 6: 4}
ADAM7 = [(0, 0, 8, 8), (4, 0, 8, 8), (0, 4, 4, 8), (2, 0, 4, 4), (0, 2, 2, 4), (1, 0, 2, 2),
         (0, 1, 1, 2)]  # fmt: skip


# ----------------------------------------------------------------------------------------
# The test's own PNG writer
def chunk(typ: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + typ + data + struct.pack(">I", zlib.crc32(typ + data))


def pack_row(values: np.ndarray, depth: int) -> bytes:
    """One row of samples (already flattened across channels) as PNG bytes."""
    if depth == 16:
        return values.astype(">u2").tobytes()
    if depth == 8:
        return values.astype(np.uint8).tobytes()
    per = 8 // depth
    out = bytearray()
    for k in range(0, len(values), per):
        byte = 0
        for j, v in enumerate(values[k : k + per]):
            byte |= int(v) << (8 - depth * (j + 1))
        out.append(byte)
    return bytes(out)


def paeth(a: int, b: int, c: int) -> int:
    p = a + b - c
    pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
    return a if pa <= pb and pa <= pc else b if pb <= pc else c


def predict(ft: int, a: int, b: int, c: int) -> int:
    return [0, a, b, (a + b) // 2, paeth(a, b, c)][ft]


def filter_rows(rows: list[bytes], bpp: int, filters) -> bytes:
    out = bytearray()
    prev = bytes(len(rows[0])) if rows else b""
    for row, ft in zip(rows, filters, strict=False):
        out.append(ft)
        for i, x in enumerate(row):
            a = row[i - bpp] if i >= bpp else 0
            c = prev[i - bpp] if i >= bpp else 0
            out.append((x - predict(ft, a, prev[i], c)) & 0xFF)
        prev = row
    return bytes(out)


def image_data(samples: np.ndarray, depth: int, interlace: bool, rng) -> bytes:
    """The uncompressed IDAT stream: filter byte + filtered row, per row of each pass."""
    h, w, ch = samples.shape
    bpp = max(1, ch * depth // 8)
    passes = ADAM7 if interlace else [(0, 0, 1, 1)]
    out = b""
    for x0, y0, dx, dy in passes:
        sub = samples[y0::dy, x0::dx]
        if sub.size == 0:
            continue
        rows = [pack_row(r.reshape(-1), depth) for r in sub]
        out += filter_rows(rows, bpp, rng.integers(0, 5, size=len(rows)))
    return out


def png_file(samples, depth: int, ct: int, *, plte=None, trns=None, interlace=False, seed=0,
             before_idat=(), after_idat=(), idat=None, split=1, crc_ok=True) -> bytes:  # fmt: skip
    """A PNG of ``samples`` (H, W, channels) ints. ``trns``: bytes of the tRNS chunk."""
    samples = np.asarray(samples)
    if samples.ndim == 2:
        samples = samples[:, :, None]
    h, w, _ = samples.shape
    rng = np.random.default_rng(seed)
    data = image_data(samples, depth, interlace, rng) if idat is None else idat
    z = zlib.compress(data)
    parts = [chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, depth, ct, 0, 0, int(interlace)))]
    if plte is not None:
        parts.append(chunk(b"PLTE", bytes(np.asarray(plte, np.uint8).reshape(-1))))
    if trns is not None:
        parts.append(chunk(b"tRNS", trns))
    parts += [chunk(t, d) for t, d in before_idat]
    step = -(-len(z) // split)
    parts += [chunk(b"IDAT", z[k : k + step]) for k in range(0, len(z), step)]
    parts += [chunk(t, d) for t, d in after_idat]
    parts.append(chunk(b"IEND", b""))
    raw = b"\x89PNG\r\n\x1a\n" + b"".join(parts)
    if not crc_ok:  # flip a bit of the first IDAT's CRC
        k = raw.index(b"IDAT") + 4 + struct.unpack_from(">I", raw, raw.index(b"IDAT") - 4)[0]
        raw = raw[:k] + bytes([raw[k] ^ 1]) + raw[k + 1 :]
    return raw


def key_chunk(*values: int) -> bytes:
    return struct.pack(f">{len(values)}H", *values)


# ----------------------------------------------------------------------------------------
# The test's own PNG reader
def read_png(raw: bytes) -> dict:
    assert raw[:8] == b"\x89PNG\r\n\x1a\n"
    pos, info, z = 8, {}, b""
    while pos < len(raw):
        (n,) = struct.unpack_from(">I", raw, pos)
        typ, data = raw[pos + 4 : pos + 8], raw[pos + 8 : pos + 8 + n]
        pos += 12 + n
        if typ == b"IHDR":
            w, h, depth, ct, _, _, lace = struct.unpack(">IIBBBBB", data)
            info.update(w=w, h=h, depth=depth, ct=ct, lace=lace)
        elif typ == b"PLTE":
            info["plte"] = [tuple(data[k : k + 3]) for k in range(0, len(data), 3)]
        elif typ == b"tRNS":
            info["trns"] = data
        elif typ == b"IDAT":
            z += data
        elif typ == b"IEND":
            break
    stream = zlib.decompress(z)
    w, h, depth, ct = info["w"], info["h"], info["depth"], info["ct"]
    ch = CHANNELS[ct]
    bpp = max(1, ch * depth // 8)
    out = np.zeros((h, w, ch), np.int64)
    at = 0
    for x0, y0, dx, dy in ADAM7 if info["lace"] else [(0, 0, 1, 1)]:
        pw, ph = len(range(x0, w, dx)), len(range(y0, h, dy))
        if not pw or not ph:
            continue
        nbytes = (pw * ch * depth + 7) // 8
        prev = bytearray(nbytes)
        for r in range(ph):
            ft, line = stream[at], bytearray(stream[at + 1 : at + 1 + nbytes])
            at += 1 + nbytes
            for i in range(nbytes):
                a = line[i - bpp] if i >= bpp else 0
                c = prev[i - bpp] if i >= bpp else 0
                line[i] = (line[i] + predict(ft, a, prev[i], c)) & 0xFF
            prev = line
            if depth == 16:
                vals = [line[k] << 8 | line[k + 1] for k in range(0, 2 * pw * ch, 2)]
            elif depth == 8:
                vals = list(line[: pw * ch])
            else:
                bits = "".join(f"{b:08b}" for b in line)
                vals = [int(bits[k * depth : (k + 1) * depth], 2) for k in range(pw * ch)]
            out[y0 + r * dy, x0::dx][:pw] = np.array(vals).reshape(pw, ch)
    assert at == len(stream)
    info["samples"] = out
    return info


def png_reference(info: dict) -> tuple[np.ndarray, np.ndarray | None]:
    """map_server's quanta of a PNG: (H, W, 3) and alpha (65535 opaque) or None."""
    s, depth, ct, trns = info["samples"], info["depth"], info["ct"], info.get("trns")
    h, w, _ = s.shape
    rgb = np.zeros((h, w, 3), np.int64)
    alpha = np.full((h, w), 65535, np.int64)
    scale = 65535 // (2**depth - 1)
    for r, c in itertools.product(range(h), range(w)):
        px = [int(v) for v in s[r, c]]
        if ct == 3:
            rgb[r, c] = [v * 257 for v in info["plte"][px[0]]]
            if trns is not None and px[0] < len(trns):
                alpha[r, c] = trns[px[0]] * 257
            continue
        colour = px[:1] * 3 if ct in (0, 4) else px[:3]
        rgb[r, c] = [v * scale for v in colour]
        if ct in (4, 6):
            alpha[r, c] = px[-1] * scale
        elif trns is not None:
            key = list(struct.unpack(f">{len(trns) // 2}H", trns))
            alpha[r, c] = 0 if px[: len(key)] == key else 65535
    matte = ct in (4, 6) or trns is not None
    return rgb, (alpha if matte else None)


# ----------------------------------------------------------------------------------------
# The test's own PGM / PPM / PBM reader
def read_pnm(raw: bytes) -> tuple[np.ndarray, np.ndarray | None]:
    kind = int(raw[1:2])
    pos, fields = 2, []
    while len(fields) < (2 if kind in (1, 4) else 3):
        if raw[pos : pos + 1] == b"#":
            pos = raw.index(b"\n", pos)
        elif raw[pos : pos + 1].isspace():
            pos += 1
        else:
            end = pos
            while raw[end : end + 1].isdigit():
                end += 1
            fields.append(int(raw[pos:end]))
            pos = end
    w, h = fields[:2]
    maxval = fields[2] if kind not in (1, 4) else 1
    body = raw[pos + 1 :]
    ch = 3 if kind in (3, 6) else 1
    if kind == 1:
        vals = [int(c) for c in body.decode() if c in "01"]
    elif kind in (2, 3):
        vals = [int(t) for t in body.split()]
    elif kind == 4:
        row = (w + 7) // 8
        vals = [(body[r * row + c // 8] >> (7 - c % 8)) & 1 for r in range(h) for c in range(w)]
    else:
        size = 1 if maxval < 256 else 2
        vals = [int.from_bytes(body[k * size : (k + 1) * size], "big") for k in range(w * h * ch)]
    vals = vals[: w * h * ch]
    if kind in (1, 4):
        q = [0 if v else 65535 for v in vals]
    else:  # round half up of 65535 v / maxval, in exact rational arithmetic
        q = [(2 * 65535 * v + maxval) // (2 * maxval) for v in vals]
    arr = np.array(q, np.int64).reshape(h, w, ch)
    return (np.repeat(arr, 3, axis=2) if ch == 1 else arr), None


# ----------------------------------------------------------------------------------------
# The test's own map_server, per pixel
def c_round(x: float) -> float:
    """std::round: half away from zero (x >= 0 here)."""
    t = float(math.trunc(x))
    return t + (1.0 if x - t >= 0.5 else 0.0)


def occ_of(px, a, matte: bool, mode: str, negate: bool) -> float:
    channels = [float(v) for v in px] + ([float(a)] if mode == "trinary" and matte else [])
    total = 0.0
    for v in channels:
        total += v
    shade = (total / len(channels)) / 65535.0
    return shade if negate else 1.0 - shade


def nav2_of(occ: float, shade: float | None, a, mode: str, occ_t: float, free_t: float) -> int:
    """map_server's cell value, -1 or 0 ... 100, from the pixel's occ (occ_of) and, raw, its
    shade (occ_of with negate), which map_server computes before it reads the thresholds."""
    if mode == "trinary":
        return 100 if occ_t < occ else 0 if occ < free_t else -1
    if mode == "scale":
        if a != 65535:
            return -1
        if occ_t < occ:
            return 100
        if occ < free_t:
            return 0
        return int(round((occ - free_t) / (occ_t - free_t) * 100.0))  # rint: half to even
    v = c_round(shade * 255)  # the shade: occ_of with negate, occ is the shade itself
    return int(v) if 0 <= v <= 100 else -1


def pinstt_rule(value: int, mode: str, occ_t: float, free_t: float) -> int:
    """pinstt's reading of map_server's value (docs/spec.md)."""
    if mode == "raw":
        if value < 0:
            return UNKNOWN
        p = value / 100
        return OCCUPIED if p > occ_t else FREE if p < free_t else UNKNOWN
    return {100: OCCUPIED, 0: FREE}.get(value, UNKNOWN)


def pixel_occs(rgb, alpha, mode, negate) -> list[tuple[int, float, float | None]]:
    """(alpha, occ, raw's shade) of every pixel, row by row: occ_of per pixel, which depends on
    the mode and negate but not on the thresholds (computed once for all of them)."""
    h, w, _ = rgb.shape
    out = []
    for r, c in itertools.product(range(h), range(w)):
        a = 65535 if alpha is None else int(alpha[r, c])
        occ = occ_of(rgb[r, c], a, alpha is not None, mode, negate)
        shade = occ_of(rgb[r, c], a, alpha is not None, mode, True) if mode == "raw" else None
        out.append((a, occ, shade))
    return out


def reference_states(rgb, alpha, mode, negate, occ_t, free_t, occs=None) -> np.ndarray:
    """The test's map_server and pinstt's reading of it, pixel by pixel; ``occs``: the
    pixels' :func:`pixel_occs` for this mode and negate, if already made."""
    h, w, _ = rgb.shape
    occs = pixel_occs(rgb, alpha, mode, negate) if occs is None else occs
    vals = [pinstt_rule(nav2_of(occ, shade, a, mode, occ_t, free_t), mode, occ_t, free_t)
            for a, occ, shade in occs]  # fmt: skip
    return np.array(vals, np.uint8).reshape(h, w)


def map_yaml(mode="trinary", negate=False, occ_t=0.65, free_t=0.196) -> MapYaml:
    return MapYaml(image="m.png", resolution=0.1, origin=(0.0, 0.0, 0.0), negate=bool(negate),
                   occupied_thresh=occ_t, free_thresh=free_t, mode=mode)  # fmt: skip


BASE_THRESHOLDS = [(0.65, 0.196), (0.65, 0.25), (0.5, 0.2), (0.9, 0.1), (1.0, 0.0)]


def exact_thresholds(rgb, alpha, mode, negate, occs=None) -> list[tuple[float, float]]:
    """Thresholds equal (in double) to some pixels' occ, so those pixels sit on them."""
    table = pixel_occs(rgb, alpha, mode, negate) if occs is None else occs
    occs = sorted({occ for _, occ, _ in table})
    occs = [o for o in occs if 0.0 <= o <= 1.0]
    if len(occs) < 2:
        return []
    return [(occs[-1], occs[0]), (occs[len(occs) * 2 // 3], occs[len(occs) // 3])]


def assert_classified_like_map_server(rgb, alpha, label="") -> None:
    rgb = np.asarray(rgb, np.int64)
    for mode, negate in itertools.product(("trinary", "scale", "raw"), (False, True)):
        occs = pixel_occs(rgb, alpha, mode, negate)
        for occ_t, free_t in BASE_THRESHOLDS + exact_thresholds(rgb, alpha, mode, negate, occs):
            if not free_t < occ_t:
                continue
            got = classify(rgb.astype(np.uint16),
                           None if alpha is None else np.asarray(alpha).astype(np.uint16),
                           map_yaml(mode, negate, occ_t, free_t))  # fmt: skip
            want = reference_states(rgb, alpha, mode, negate, occ_t, free_t, occs)
            np.testing.assert_array_equal(got, want, err_msg=f"{label} {mode} negate={negate} "
                                          f"occ={occ_t!r} free={free_t!r}")  # fmt: skip


def assert_decoded_like_map_server(raw: bytes, want_rgb, want_alpha, label="") -> None:
    rgb, alpha = decode_image(raw, "m.png", AT)
    assert rgb.dtype == np.uint16 and rgb.shape == want_rgb.shape, label
    np.testing.assert_array_equal(rgb, want_rgb, err_msg=label)
    assert (alpha is None) == (want_alpha is None), label
    if alpha is not None:
        np.testing.assert_array_equal(alpha, want_alpha, err_msg=label)


# ----------------------------------------------------------------------------------------
# Crafted PNGs: every colour type x bit depth, tRNS, interlace
NEAR = [22937, 22938, 52428, 52429, 52736, 52480, 13107, 26214, 0, 65535]  # near thresholds


def random_png(ct: int, depth: int, trns: bool, interlace: bool, seed: int) -> bytes:
    rng = np.random.default_rng(seed)
    h, w = 9, 13
    top = 2**depth - 1
    if ct == 3:
        n = int(rng.integers(2, top + 2)) if depth < 8 else 200
        plte = rng.integers(0, 256, size=(n, 3))
        special = np.array([[89, 89, 89], [205, 205, 205], [254, 254, 254], [0, 0, 0]])
        plte[: min(4, n)] = special[: min(4, n)]
        s = rng.integers(0, n, size=(h, w, 1))
        t = None
        if trns:  # partial alpha, shorter than the palette: the rest opaque
            alphas = rng.choice([0, 255, 128, 1, 254], size=max(1, n - 1))
            t = bytes(alphas.astype(np.uint8))
        return png_file(s, depth, ct, plte=plte, trns=t, interlace=interlace, seed=seed)
    ch = CHANNELS[ct]
    s = rng.integers(0, top + 1, size=(h, w, ch))
    if depth == 16:
        s.reshape(-1, ch)[: len(NEAR)] = np.array(NEAR)[:, None]
        if ct in (2, 6):
            s[0, 0, :3] = [52736, 52480, 52480]  # the wall the old reader freed
    if ct in (4, 6):
        s[..., -1] = np.where(rng.random((h, w)) < 0.5, top, s[..., -1])
    t = None
    if trns:
        key = [int(v) for v in s[4, 6, : (1 if ct == 0 else 3)]]
        for r, c in ((1, 1), (2, 5), (8, 12)):
            s[r, c, : len(key)] = key
        t = key_chunk(*key)
    return png_file(s, depth, ct, trns=t, interlace=interlace, seed=seed)


PNG_CASES = [(ct, d, t) for ct, ds in DEPTHS.items() for d in ds
             for t in ((False, True) if ct in (0, 2, 3) else (False,))]  # fmt: skip


PNG_IDS = [f"ct{c}-{d}bit{'-trns' if t else ''}" for c, d, t in PNG_CASES]


@pytest.mark.parametrize("interlace", [False, True], ids=["plain", "adam7"])
@pytest.mark.parametrize(("ct", "depth", "trns"), PNG_CASES, ids=PNG_IDS)
def test_every_png_colour_type_and_depth(ct: int, depth: int, trns: bool, interlace: bool) -> None:
    raw = random_png(ct, depth, trns, interlace, seed=ct * 100 + depth * 3 + trns + 7 * interlace)
    want_rgb, want_alpha = png_reference(read_png(raw))
    assert_decoded_like_map_server(raw, want_rgb, want_alpha, f"ct{ct} {depth}")
    assert_classified_like_map_server(want_rgb, want_alpha, f"ct{ct} {depth}")


@pytest.mark.parametrize("how", ["L", "LA", "RGB", "RGBA", "P", "P-alpha", "1", "I;16",
                                 "L-key", "RGB-key", "1-key"])  # fmt: skip
def test_pngs_written_by_pillow(how: str) -> None:
    rng = np.random.default_rng(len(how))
    grey = rng.integers(0, 256, size=(11, 17)).astype(np.uint8)
    grey[0, :4] = [89, 205, 254, 0]
    kw = {}
    if how in ("L", "L-key"):
        im = Image.fromarray(grey)
        kw = {"transparency": 205} if how == "L-key" else {}
    elif how in ("1", "1-key"):
        im = Image.fromarray(grey > 128).convert("1")
        kw = {"transparency": 1} if how == "1-key" else {}
    elif how == "I;16":
        im = Image.fromarray((grey.astype(np.uint16) * 251 + 3).astype(np.uint16))
    elif how in ("P", "P-alpha"):
        im = Image.fromarray(grey).convert("P", palette=Image.Palette.ADAPTIVE, colors=37)
        if how == "P-alpha":
            kw = {"transparency": bytes(rng.choice([0, 255, 77], size=20).astype(np.uint8))}
    else:
        depth = len(how)
        px = rng.integers(0, 256, size=(11, 17, depth)).astype(np.uint8)
        if how.endswith("-key"):
            px = px[..., :3]
            px[3:5, 4:6] = [10, 20, 30]
            im = Image.fromarray(px)
            kw = {"transparency": (10, 20, 30)}
        else:
            im = Image.fromarray(px)
    buf = io.BytesIO()
    im.save(buf, format="PNG", **kw)
    raw = buf.getvalue()
    info = read_png(raw)
    assert ("trns" in info) == bool(kw), how  # Pillow wrote the tRNS chunk we asked for
    want_rgb, want_alpha = png_reference(info)
    assert_decoded_like_map_server(raw, want_rgb, want_alpha, how)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_random_pngs(data) -> None:
    ct = data.draw(st.sampled_from(sorted(DEPTHS)))
    depth = data.draw(st.sampled_from(DEPTHS[ct]))
    h, w = data.draw(st.integers(1, 10)), data.draw(st.integers(1, 10))
    interlace = data.draw(st.booleans())
    seed = data.draw(st.integers(0, 2**16))
    rng = np.random.default_rng(seed)
    top = 2**depth - 1
    plte = trns = None
    if ct == 3:
        n = int(rng.integers(1, top + 2))
        plte = rng.integers(0, 256, size=(n, 3))
        s = rng.integers(0, n, size=(h, w, 1))
        if data.draw(st.booleans()):
            trns = bytes(rng.integers(0, 256, size=int(rng.integers(1, n + 1))).astype(np.uint8))
    else:
        s = rng.integers(0, top + 1, size=(h, w, CHANNELS[ct]))
        if ct in (0, 2) and data.draw(st.booleans()):
            trns = key_chunk(*[int(v) for v in s[0, 0]])
    raw = png_file(s, depth, ct, plte=plte, trns=trns, interlace=interlace, seed=seed,
                   split=data.draw(st.integers(1, 3)))  # fmt: skip
    want_rgb, want_alpha = png_reference(read_png(raw))
    assert_decoded_like_map_server(raw, want_rgb, want_alpha, f"ct{ct} {depth}")


# ----------------------------------------------------------------------------------------
# PGM / PPM / PBM
def pnm_file(kind: int, samples: np.ndarray, maxval: int, comment: bool = True) -> bytes:
    h, w = samples.shape[:2]
    head = f"P{kind}\n" + ("# a comment\n" if comment else "") + f"{w} {h}\n"
    if kind not in (1, 4):
        head += f"# another\n{maxval}\n"
    flat = samples.reshape(-1)
    if kind == 1:
        body = "\n".join(" ".join(str(int(v)) for v in row) for row in samples).encode() + b"\n"
    elif kind in (2, 3):
        body = " ".join(str(int(v)) for v in flat).encode() + b"\n"
    elif kind == 4:
        body = np.packbits(samples.astype(np.uint8), axis=1).tobytes()
    else:
        body = flat.astype(">u2" if maxval > 255 else np.uint8).tobytes()
    return head.encode() + body


MAXVALS = (1, 2, 3, 7, 100, 255, 256, 1000, 4095, 65535)
PNM_CASES = [(k, m) for k in (1, 2, 3, 4, 5, 6) for m in ((1,) if k in (1, 4) else MAXVALS)]


@pytest.mark.parametrize(("kind", "maxval"), PNM_CASES)
def test_pgm_ppm_pbm(kind: int, maxval: int) -> None:
    rng = np.random.default_rng(kind * 1000 + maxval)
    ch = 3 if kind in (3, 6) else 1
    s = rng.integers(0, maxval + 1, size=(7, 11, ch) if ch == 3 else (7, 11))
    raw = pnm_file(kind, s, maxval, comment=maxval % 2 == 1)
    want_rgb, _ = read_pnm(raw)
    assert_decoded_like_map_server(raw, want_rgb, None, f"P{kind} maxval {maxval}")
    if maxval in (3, 255, 1000):
        assert_classified_like_map_server(want_rgb, None, f"P{kind} {maxval}")


def test_pgm_quanta_round_half_up() -> None:
    # maxval 2: 65535 / 2 = 32767.5 becomes 32768; maxval 10: 6553.5 -> 6554, 3 * ... exact
    raw = pnm_file(5, np.array([[0, 1, 2]]), 2)
    rgb, _ = decode_image(raw, "m.pgm", AT)
    assert rgb[0, :, 0].tolist() == [0, 32768, 65535]
    raw = pnm_file(2, np.array([[1, 5, 10]]), 10)
    assert decode_image(raw, "m.pgm", AT)[0][0, :, 0].tolist() == [6554, 32768, 65535]


# ----------------------------------------------------------------------------------------
# BMP, GIF, TIFF (kept where their 8-bit samples are read exactly)
@pytest.mark.parametrize("how", ["BMP-L", "BMP-RGB", "BMP-P", "BMP-1", "GIF-P", "GIF-key",
                                 "TIFF-L", "TIFF-RGB", "TIFF-RGBA", "TIFF-LZW"])  # fmt: skip
def test_bmp_gif_tiff(how: str) -> None:
    rng = np.random.default_rng(len(how) * 7)
    fmt, kind = how.split("-")
    grey = rng.integers(0, 256, size=(9, 14)).astype(np.uint8)
    kw: dict = {"compression": "tiff_lzw"} if kind == "LZW" else {}
    if kind in ("L", "LZW"):
        im = Image.fromarray(grey)
    elif kind == "1":
        im = Image.fromarray(grey > 100).convert("1")
    elif kind in ("RGB", "RGBA"):
        im = Image.fromarray(rng.integers(0, 256, size=(9, 14, len(kind))).astype(np.uint8))
    else:
        im = Image.fromarray(grey).convert("RGB").convert("P", palette=Image.Palette.ADAPTIVE,
                                                         colors=16)  # fmt: skip
        im.putpalette(rng.integers(0, 256, size=48).astype(np.uint8).tolist())
        if kind == "key":
            kw = {"transparency": 3}
    buf = io.BytesIO()
    im.save(buf, format=fmt, **kw)
    raw = buf.getvalue()
    rgba = np.asarray(im.convert("RGBA")).astype(np.int64) * 257
    want_alpha = rgba[..., 3] if kind in ("RGBA", "key") else None
    if kind == "key":
        want_alpha = np.where(np.asarray(im) == 3, 0, 65535)
    assert_decoded_like_map_server(raw, rgba[..., :3], want_alpha, how)


# ----------------------------------------------------------------------------------------
# The classification: exact thresholds, scale rounding, random quanta
def test_thresholds_hit_exactly_in_double() -> None:
    # RGB pixels whose occ = 1 - ((R + G + B) / 3) / 65535 is the threshold itself: neither
    # occupied (occ > occupied_thresh) nor free (occ < free_thresh) there
    rgb = np.array(
        [[[51400, 51401, 51403], [100, 13107, 26214], [52736, 52480, 52480], [33333, 33333, 33334]]]
    )
    occs = [occ_of(p, 65535, False, "trinary", False) for p in rgb[0]]
    for k, occ in enumerate(occs):
        ot, ft = (occ, occ / 2) if occ > 0.5 else (min(1.0, occ * 2), occ)
        got = classify(rgb.astype(np.uint16), None, map_yaml("trinary", False, ot, ft))
        assert got[0, k] == UNKNOWN, (k, occ, ot, ft)
    assert_classified_like_map_server(rgb, None, "exact")
    # a shade computed another way ((R + G + B) / (3 * 65535)) differs in the last bit for the
    # last pixel: the order of map_server's operations matters
    assert any(1.0 - float(sum(map(float, p))) / (3 * 65535.0) != o
               for p, o in zip(rgb[0], occs, strict=True))  # fmt: skip


def scale_half_cases() -> list[tuple[int, float, float, float]]:
    """(16-bit grey g, occupied_thresh, free_thresh, x) where map_server's scale value
    x = (occ - free) / (occupied - free) * 100 is exactly k + 0.5 in double."""
    out = []
    for f, o in ((0.1, 0.9), (0.25, 0.65), (0.2, 0.6), (0.05, 0.85)):
        for g in range(0, 65536, 1):
            occ = 1.0 - (g / 1.0) / 65535.0
            if f <= occ <= o:
                x = (occ - f) / (o - f) * 100.0
                if x - math.floor(x) == 0.5:
                    out.append((g, o, f, x))
    # constructed: occ - f = 2**-10 exactly, (o - f) = 200 * 2**-10, so x = 0.5
    for g in range(20000, 30000):
        occ = 1.0 - g / 65535.0
        f = occ - 2.0**-10
        o = f + 200 * 2.0**-10
        if occ - f == 2.0**-10 and (occ - f) / (o - f) * 100.0 == 0.5 and o <= 1.0:
            out.append((g, o, f, 0.5))
            break
    return out


def test_scale_values_at_half_round_to_even() -> None:
    cases = scale_half_cases()
    assert any(x == 0.5 for *_, x in cases) and len(cases) >= 3
    for g, o, f, x in cases:
        rgb = np.full((1, 1, 3), g, np.uint16)
        got = classify(rgb, None, map_yaml("scale", False, o, f))[0, 0]
        v = round(x)  # rint: half to even (0.5 -> 0: free)
        assert got == {0: FREE, 100: OCCUPIED}.get(v, UNKNOWN), (g, o, f, x)


def test_scale_rounds_near_the_thresholds_to_0_and_100() -> None:
    # occ within 0.5 % of occupied_thresh: map_server writes 100; near free_thresh: 0
    g = np.array([[89, 90, 203, 204, 160]], np.uint16) * 257
    rgb = np.repeat(g[:, :, None], 3, axis=2)
    got = classify(rgb, None, map_yaml("scale", False, 0.651, 0.199))
    # occ: 0.65098 -> 100, 0.64706 -> rint(99.13) = 99, 0.20392 -> rint(1.07) = 1,
    # 0.2 -> rint(0.22) = 0, 0.37 -> graded
    assert got.tolist() == [[OCCUPIED, UNKNOWN, UNKNOWN, FREE, UNKNOWN]]
    assert_classified_like_map_server(rgb, None, "scale")


def test_raw_mode_rounds_half_away_from_zero() -> None:
    assert c_round(0.5) == 1.0 and c_round(2.5) == 3.0 and c_round(0.49999999999999994) == 0.0
    g = np.arange(0, 65536, 97, dtype=np.uint16)[None, :]
    rgb = np.repeat(g[:, :, None], 3, axis=2)
    for ot, ft in ((0.65, 0.196), (0.5, 0.2)):
        got = classify(rgb, None, map_yaml("raw", False, ot, ft))
        np.testing.assert_array_equal(got, reference_states(rgb, None, "raw", False, ot, ft))


quanta = st.integers(0, 65535) | st.sampled_from([0, 1, 257, 13107, 22937, 51400, 52429, 65535])


@settings(max_examples=40, deadline=None)
@given(
    pixels=st.lists(st.tuples(quanta, quanta, quanta, quanta), min_size=1, max_size=12),
    has_alpha=st.booleans(),
    mode=st.sampled_from(["trinary", "scale", "raw"]),
    negate=st.booleans(),
    thresholds=st.tuples(st.floats(0, 1), st.floats(0, 1)),
    exact=st.booleans(),
)
def test_random_quanta(pixels, has_alpha, mode, negate, thresholds, exact) -> None:
    arr = np.array(pixels, np.int64).reshape(1, -1, 4)
    rgb, alpha = arr[..., :3], (arr[0, :, 3][None, :] if has_alpha else None)
    if exact:  # thresholds on the pixels themselves
        alphas = arr[0, :, 3] if has_alpha else [65535] * len(pixels)
        occs = [occ_of(p, a, has_alpha, mode, negate)
                for p, a in zip(rgb[0], alphas, strict=True)]  # fmt: skip
        thresholds = (max(occs), min(occs))
    ot, ft = max(thresholds), min(thresholds)
    if not ft < ot:
        return
    got = classify(rgb.astype(np.uint16), None if alpha is None else alpha.astype(np.uint16),
                   map_yaml(mode, negate, ot, ft))  # fmt: skip
    np.testing.assert_array_equal(got, reference_states(rgb, alpha, mode, negate, ot, ft))


# ----------------------------------------------------------------------------------------
# The three defects, end to end: the only passage is through such pixels
MAP_YAML = ("image: {image}\nmode: {mode}\nresolution: 0.1\norigin: [0.0, 0.0, 0.0]\n"
            "negate: 0\noccupied_thresh: {occ!r}\nfree_thresh: {free!r}\n")  # fmt: skip


def wall_with_gap(free, wall, gap) -> np.ndarray:
    """A 20 x 30 map: free space, a wall down column 14-15 with a gap at rows 8-11."""
    px = np.empty((20, 30, len(free)), np.int64)
    px[:] = free
    px[:, 14:16] = wall
    px[8:12, 14:16] = gap
    return px


def load_passage(tmp_path: Path, image: str, raw: bytes, mode="trinary", occ=0.65,
                 free=0.196, unknown="occupied"):  # fmt: skip
    (tmp_path / image).write_bytes(raw)
    (tmp_path / "map.yaml").write_text(MAP_YAML.format(image=image, mode=mode, occ=occ,
                                                       free=free))  # fmt: skip
    text = ("task:\n  horizon: 5.0\n"
            f"  map: {{file: map.yaml, unknown: {unknown}}}\n"
            "  start: {center: [0.5, 1.0], radius: 0.2}\n"
            "  target: {center: [2.5, 1.0], radius: 0.2}\n"
            "  min_radius: 0.05\nsystem:\n  plant: single_integrator\n")  # fmt: skip
    (tmp_path / "s.yaml").write_text(text)
    grid = load_spec(tmp_path / "s.yaml").task.grid_map
    direct = load_grid_map(tmp_path / "map.yaml", file="map.yaml", unknown=unknown,
                           inflate=0.0, at=("s.yaml", 3, "task.map.file", ""))  # fmt: skip
    assert direct == grid
    return grid


def assert_passage_closed(grid) -> None:
    from scipy import ndimage

    occ = grid.occupied()
    assert occ[8:12, 14:16].all(), "the gap's cells are not occupied"
    labels, _ = ndimage.label(~occ)
    start, target = grid.cell_of(0.5, 1.0), grid.cell_of(2.5, 1.0)
    assert labels[start] and labels[target] and labels[start] != labels[target]


def _pillow_grey_key() -> bytes:
    buf = io.BytesIO()
    Image.fromarray(wall_with_gap([254], [0], [253])[..., 0].astype(np.uint8)).save(
        buf, format="PNG", transparency=253)  # fmt: skip
    return buf.getvalue()


# keyed pixels: map_server averages their alpha 0 in (trinary), e.g. grey 253 keyed has shade
# 0.744, occ 0.256: unknown, so occupied under the default policy; the old reader saw them opaque
# (253: occ 0.008, free). The other pixels of these maps have alpha 65535, averaged in too.
KEYED = {
    "grey8-pillow": _pillow_grey_key,
    "grey4": lambda: png_file(wall_with_gap([15], [0], [14]), 4, 0, trns=key_chunk(14)),
    "grey16": lambda: png_file(
        wall_with_gap([65535], [0], [65000]), 16, 0, trns=key_chunk(65000)
    ),  # fmt: skip
    "rgb8": lambda: png_file(
        wall_with_gap([254, 254, 254], [0, 0, 0], [250, 251, 252]),
        8,
        2,
        trns=key_chunk(250, 251, 252),
    ),  # fmt: skip
}


@pytest.mark.parametrize("case", sorted(KEYED))
def test_defect_trns_key_closes_the_passage(tmp_path: Path, case: str) -> None:
    assert_passage_closed(load_passage(tmp_path, "m.png", KEYED[case]()))


# 16-bit colour: (52736, 52480, 52480) has map_server's shade 0.80208, occ 0.19792 >= 0.196:
# unknown; its high bytes (206, 205, 205) gave the old reader shade 0.8052, occ 0.1948: free.
# With alpha (averaged in, trinary): grey 48400, alpha 65535 has occ 0.196097 (unknown); the old
# reader's high bytes (189, 255) gave 0.194118 (free).
WIDE = {
    "rgb16": lambda: png_file(wall_with_gap([65535] * 3, [0, 0, 0], [52736, 52480, 52480]), 16, 2),
    "ga16": lambda: png_file(wall_with_gap([65535] * 2, [0, 65535], [48400, 65535]), 16, 4),
    "rgba16": lambda: png_file(
        wall_with_gap([65535] * 4, [0, 0, 0, 65535], [48400, 48400, 48400, 65535]), 16, 6
    ),  # fmt: skip
}


@pytest.mark.parametrize("case", sorted(WIDE))
def test_defect_16_bit_colour_near_a_threshold_is_unknown(tmp_path: Path, case: str) -> None:
    assert_passage_closed(load_passage(tmp_path, "m.png", WIDE[case]()))


def _ppm(px) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(px.astype(np.uint8)).save(buf, format="PPM")
    return buf.getvalue()


# scale mode, unknown: free. Grey 89 (8 bits): occ 0.65098, (occ - 0.25) / (0.651 - 0.25) * 100
# = 99.996, rint 100; grey 23000 (16 bits): occ 0.64904, (occ - 0.25) / 0.4 * 100 = 99.76, rint
# 100: occupied in map_server; the old reader called both unknown, so free
SCALED = {
    "pgm8": ("m.pgm", lambda: _ppm(wall_with_gap([254], [0], [89])[..., 0]), 0.651),
    "png16": ("m.png", lambda: png_file(wall_with_gap([65535], [0], [23000]), 16, 0), 0.65),
}


@pytest.mark.parametrize("case", sorted(SCALED))
def test_defect_scale_rounding_to_100_is_occupied(tmp_path: Path, case: str) -> None:
    image, make, occ = SCALED[case]
    grid = load_passage(tmp_path, image, make(), mode="scale", occ=occ, free=0.25,
                        unknown="free")  # fmt: skip
    assert_passage_closed(grid)


def test_scale_rounding_to_0_is_free(tmp_path: Path) -> None:
    # near free_thresh map_server writes 0 (free): those cells are free, not unknown
    raw = _ppm(wall_with_gap([254], [0], [190])[..., 0])  # occ 0.2549 -> rint(0.23) = 0
    grid = load_passage(tmp_path, "f.pgm", raw, mode="scale", occ=0.65, free=0.254,
                        unknown="occupied")  # fmt: skip
    assert not grid.occupied()[8:12, 14:16].any()


# ----------------------------------------------------------------------------------------
# Refusals: a spec error naming the file
def _grey_png(**kw) -> bytes:
    return png_file(np.full((4, 5), 200), 8, 0, **kw)


def _bmp(bits: int, comp: int = 0) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(np.full((4, 5, 3), 200, np.uint8)).save(buf, format="BMP")
    raw = bytearray(buf.getvalue())
    struct.pack_into("<HI", raw, 28, bits, comp)
    return bytes(raw)


def _saved(im, fmt: str, **kw) -> bytes:
    buf = io.BytesIO()
    im.save(buf, format=fmt, **kw)
    return buf.getvalue()


REFUSED = {
    "png-bad-crc": (lambda: _grey_png(crc_ok=False), "IDAT chunk is damaged (bad CRC)"),
    "png-trns-after-idat": (
        lambda: _grey_png(after_idat=[(b"tRNS", key_chunk(200))]),
        "tRNS chunk comes after its image data",
    ),
    "png-trns-rgba": (
        lambda: png_file(np.zeros((2, 2, 4)), 8, 6, trns=key_chunk(0, 0, 0)),
        "RGBA PNG with a tRNS chunk",
    ),
    "png-two-trns": (
        lambda: _grey_png(trns=key_chunk(1), before_idat=[(b"tRNS", key_chunk(2))]),
        "two tRNS chunks",
    ),
    "png-key-range": (lambda: _grey_png(trns=key_chunk(300)), "out of range for 8-bit"),
    "png-palette-index": (
        lambda: png_file(np.array([[0, 1, 2]]), 8, 3, plte=[[1, 2, 3]] * 2),
        "palette index 2, beyond its 2 palette colours",
    ),
    "png-no-plte": (lambda: png_file(np.array([[0]]), 8, 3), "has no PLTE chunk"),
    "png-short-data": (lambda: _grey_png(idat=b"\x00" + bytes(5)), "image data are truncated"),
    "png-long-data": (lambda: _grey_png(idat=(b"\x00" + bytes(5)) * 5), "more image data"),
    "png-no-iend": (lambda: _grey_png()[:-12], "truncated"),
    "png-critical": (lambda: _grey_png(before_idat=[(b"ZZZZ", b"")]), "unknown critical chunk"),
    "png-idat-split": (
        lambda: _grey_png(after_idat=[(b"tEXt", b"a\x00b"), (b"IDAT", b"")]),
        "IDAT chunks are not consecutive",
    ),
    "png-plte-grey": (lambda: _grey_png(plte=[[1, 2, 3]]), "grey PNG with a PLTE chunk"),
    "png-depth": (lambda: png_file(np.zeros((2, 2, 3)), 4, 2), "bit depth 4 is not valid"),
    "pam": (lambda: b"P7\nWIDTH 2\nHEIGHT 2\nDEPTH 1\nMAXVAL 255\nENDHDR\n" + bytes(4), "PAM"),
    "pgm-maxval-0": (lambda: b"P5\n2 2\n0\n" + bytes(4), "maxval is 0"),
    "pgm-maxval-big": (lambda: b"P2\n2 1\n70000\n1 2\n", "maxval is 70000"),
    "pgm-above-maxval": (lambda: b"P5\n2 1\n100\n\x05\x65", "sample 101 above its maxval 100"),
    "pgm-ascii-above": (lambda: b"P2\n2 1\n100\n5 101\n", "sample 101 above its maxval 100"),
    "pgm-truncated-16": (lambda: b"P5\n2 2\n1000\n" + bytes(7), "truncated (7 of 8 bytes"),
    "pgm-ascii-count": (lambda: b"P2\n2 2\n255\n1 2 3\n", "has 3 samples, its header says 4"),
    "pgm-ascii-comment": (lambda: b"P2\n2 1\n255\n1 # x\n2\n", "comment among its pixels"),
    "pgm-header": (lambda: b"P5\n2 x\n255\n" + bytes(4), "header is incomplete"),
    "jpeg": (lambda: _saved(Image.new("L", (4, 4), 200), "JPEG"), "JPEG is lossy"),
    "bmp-16": (lambda: _bmp(16), "16-bit BMPs are not supported"),
    "bmp-32": (lambda: _bmp(32), "32-bit BMPs are not supported"),
    "bmp-rle": (lambda: _bmp(8, 1), "compressed BMPs (compression 1)"),
    "tiff-16": (
        lambda: _saved(Image.fromarray(np.full((3, 3), 999, np.uint16)), "TIFF"),
        "this TIFF is not supported",
    ),
    "tiff-float": (
        lambda: _saved(Image.fromarray(np.full((3, 3), 0.5, np.float32)), "TIFF"),
        "this TIFF is not supported",
    ),
    "gif-partial-frame": (lambda: _gif_partial(), "does not cover its canvas"),
    "garbage": (lambda: b"this is not an image", "cannot decode the image"),
}


def _gif_partial() -> bytes:
    """A 6 x 4 GIF canvas whose only frame is 4 x 2 at (1, 1)."""
    raw = bytearray(_saved(Image.new("P", (4, 2), 1), "GIF"))
    struct.pack_into("<HH", raw, 6, 6, 4)  # the logical screen
    flags = raw[10]
    k = 13 + (3 << ((flags & 7) + 1) if flags & 0x80 else 0)
    while raw[k] == 0x21:  # extensions: introducer, label, sub-blocks up to a 0 length
        k += 2
        while raw[k]:
            k += raw[k] + 1
        k += 1
    assert raw[k] == 0x2C  # the image descriptor: left, top, width, height
    struct.pack_into("<HH", raw, k + 1, 1, 1)
    return bytes(raw)


@pytest.mark.parametrize("case", sorted(REFUSED))
def test_what_cannot_be_read_exactly_is_refused(tmp_path: Path, case: str) -> None:
    make, want = REFUSED[case]
    raw = make()
    with pytest.raises(SpecError) as info:
        decode_image(raw, str(tmp_path / "m.img"), AT)
    msg = str(info.value)
    assert want in msg and str(tmp_path / "m.img") in msg and "map.yaml:1: image:" in msg, msg


def test_a_refused_map_exits_2(tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from pinstt_cli.cli import app

    (tmp_path / "m.jpg").write_bytes(REFUSED["jpeg"][0]())
    (tmp_path / "map.yaml").write_text(MAP_YAML.format(image="m.jpg", mode="trinary", occ=0.65,
                                                       free=0.196))  # fmt: skip
    (tmp_path / "s.yaml").write_text(
        "task:\n  horizon: 5.0\n  map: {file: map.yaml}\n"
        "  start: {center: [0.1, 0.1], radius: 0.05}\n"
        "  target: {center: [0.3, 0.3], radius: 0.05}\n"
        "  min_radius: 0.01\nsystem:\n  plant: single_integrator\n"
    )
    res = CliRunner().invoke(app, ["validate", str(tmp_path / "s.yaml")])
    assert res.exit_code == 2
    out = res.output.replace("\n", "")
    assert "m.jpg" in out and "JPEG" in out


def bmp_file(idx: np.ndarray, palette: list[tuple[int, int, int]], bits: int = 8,
             top_down: bool = False) -> bytes:  # fmt: skip
    """An uncompressed palette BMP written from the format (BITMAPINFOHEADER, BGRx entries,
    rows bottom-up unless ``top_down``, each padded to 4 bytes)."""
    h, w = idx.shape
    stride = ((bits * w + 31) // 32) * 4
    rows = []
    for r in range(h):
        row = idx[r]
        if bits == 8:
            data = bytes(int(v) for v in row)
        elif bits == 4:
            vals = list(row) + [0] * (len(row) % 2)
            data = bytes((vals[i] << 4) | vals[i + 1] for i in range(0, len(vals), 2))
        else:
            data = np.packbits(np.asarray(row, np.uint8), bitorder="big").tobytes()
        rows.append(data.ljust(stride, b"\0"))
    pixels = b"".join(rows if top_down else rows[::-1])
    pal = b"".join(bytes((b, g, r, 0)) for r, g, b in palette)
    offset = 14 + 40 + len(pal)
    info = struct.pack("<IiiHHIIiiII", 40, w, -h if top_down else h, 1, bits, 0, len(pixels),
                       2835, 2835, len(palette), 0)  # fmt: skip
    head = b"BM" + struct.pack("<IHHI", offset + len(pixels), 0, 0, offset)
    return head + info + pal + pixels


@pytest.mark.parametrize("case", ["bw-8bit", "grey16-8bit", "4bit", "1bit", "top-down"])
def test_palette_bmps_are_read_as_their_palette_says(case: str) -> None:
    """A BMP's pixels are its palette's colours at its indices. Before, Pillow read a 2-entry
    black/white 8-bit BMP as mode "1" (its 8-bit indices unpacked as bits: a wall read as free
    corridors, and a tube certified through it) and a grey palette as mode "L" without
    checking the indices (review of issue 22)."""
    rng = np.random.default_rng(len(case))
    bits = {"4bit": 4, "1bit": 1}.get(case, 8)
    colours = {"bw-8bit": 2, "grey16-8bit": 16, "4bit": 16, "1bit": 2, "top-down": 5}[case]
    if case in ("bw-8bit", "1bit"):
        palette = [(0, 0, 0), (255, 255, 255)]
    elif case == "grey16-8bit":
        palette = [(17 * i, 17 * i, 17 * i) for i in range(16)]
    else:
        palette = [tuple(int(v) for v in rng.integers(0, 256, 3)) for _ in range(colours)]
    idx = rng.integers(0, colours, size=(7, 13))
    raw = bmp_file(idx, palette, bits, top_down=case == "top-down")
    rgb, alpha = decode_image(raw, "m.bmp", AT)
    want = np.array(palette, np.int64)[idx] * 257
    assert alpha is None and np.array_equal(rgb.astype(np.int64), want)


def test_a_bmp_index_past_its_palette_is_refused() -> None:
    idx = np.zeros((3, 4), np.int64)
    idx[1, 2] = 250
    raw = bmp_file(idx, [(17 * i,) * 3 for i in range(16)])
    with pytest.raises(SpecError, match="palette index 250 is beyond"):
        decode_image(raw, "m.bmp", AT)


def test_damaged_or_huge_images_are_bad_input_not_a_crash() -> None:
    """A BMP header claiming 20000 x 20000 pixels, a TIFF whose strip offsets are of the wrong
    type: a SpecError (exit 2), never an internal error (exit 70)."""
    big = bytearray(bmp_file(np.zeros((2, 2), np.int64), [(0, 0, 0), (255, 255, 255)]))
    struct.pack_into("<ii", big, 18, 20000, 20000)
    with pytest.raises(SpecError):
        decode_image(bytes(big), "m.bmp", AT)
    tif = bytearray(_saved(Image.fromarray(np.zeros((4, 4), np.uint8)), "TIFF"))
    off = struct.unpack_from("<I", tif, 4)[0]
    count = struct.unpack_from("<H", tif, off)[0]
    for k in range(count):  # StripOffsets (273) given the type RATIONAL (5)
        e = off + 2 + 12 * k
        if struct.unpack_from("<H", tif, e)[0] == 273:
            struct.pack_into("<H", tif, e + 2, 5)
    with pytest.raises(SpecError):
        decode_image(bytes(tif), "m.tif", AT)
