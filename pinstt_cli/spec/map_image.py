"""A map's image read to the 16-bit quanta nav2's ``map_server`` sees (docs/spec.md, Maps).

``map_server`` reads the image with GraphicsMagick built with 16-bit quanta: a b-bit sample v
becomes v * 65535 / (2**b - 1) (exact for b = 1, 2, 4, 8, 16), a palette entry's 8-bit colour
and its tRNS alpha v * 257, a PGM / PPM sample with maxval M round-half-up(65535 v / M). An
image has an alpha channel ("matte") when its file has one, or when a PNG has a tRNS chunk (of
any colour type): then the keyed pixels have alpha 0 and the others 65535. :func:`decode_image`
returns exactly those quanta; :func:`~pinstt_cli.spec.occupancy.classify` does the arithmetic.

Who reads what, and why:

* PNG: the chunks (IHDR, PLTE, tRNS, IDAT, IEND) are parsed here, CRCs and order checked; the
  pixel data are inflated, unfiltered and de-interlaced by Pillow's PNG decoder ("zip",
  through the public ``Image.frombytes``) with a raw mode that keeps every bit: samples below
  8 bits as palette indices, 16-bit colour as its high and its low bytes (two passes), 16-bit
  grey + alpha as the four bytes of an RGBA pixel. Pillow's own PNG plugin is not used for the
  samples: it cuts 16-bit colour to 8 bits and ignores the tRNS key of grey and RGB images.
* PGM / PPM / PBM (binary and ASCII, maxval up to 65535): parsed here with numpy (Pillow
  rescales a PGM's maxval to 8 bits or its own range).
* BMP (1, 4, 8-bit palette, 24-bit, uncompressed), GIF (its first frame, covering the canvas,
  with a colour table), TIFF (8 bits per sample: grey, RGB, with unassociated alpha; lossless):
  Pillow, which reads these 8-bit samples exactly.
* Refused, with the reason: JPEG (lossy: decoders differ in the last bit), 16 and 32-bit or
  run-length BMPs, other TIFFs, anything else Pillow opens, and every file that is not
  well-formed (a damaged chunk, a palette index past the palette, too little or too much data).
"""

from __future__ import annotations

import io
import struct
import zlib

import numpy as np

from ..errors import SpecError

MAX_CELLS = 25_000_000  # 5000 x 5000
Q = 65535  # map_server's MaxRGB (16-bit quanta)

Problem = tuple[str, int | None, str, str]


class _Bad(Exception):
    """What is wrong with the image (decode_image adds the file and the spec field)."""


def decode_image(raw: bytes, src: str, at: Problem) -> tuple[np.ndarray, np.ndarray | None]:
    """The image as map_server's 16-bit quanta: (rgb, alpha), rgb (H, W, 3) uint16 (a grey
    image's three channels are one plane, broadcast), alpha (H, W) uint16 (65535 opaque) where
    the image has an alpha channel or a tRNS chunk, else None. SpecError at ``at`` naming
    ``src`` for what cannot be read exactly."""
    f, line, fld, _ = at
    try:
        if raw.startswith(_PNG_SIG):
            rgb, alpha = _png(raw)
        elif raw[:1] == b"P" and raw[1:2] in (b"1", b"2", b"3", b"4", b"5", b"6", b"7", b"f",
                                              b"F"):  # fmt: skip
            rgb, alpha = _pnm(raw)
        else:
            rgb, alpha = _pillow(raw)
    except _Bad as exc:
        raise SpecError([(f, line, fld, f"{src}: {exc}")]) from None
    return rgb, alpha


def _check_size(w: int, h: int) -> None:
    if w < 1 or h < 1:
        raise _Bad(f"the image has no pixels ({w} x {h})")
    if w * h > MAX_CELLS:
        raise _Bad(f"{w} x {h} pixels is too large a map (at most {MAX_CELLS} cells)")


def _grey(q: np.ndarray) -> np.ndarray:
    return np.broadcast_to(q[:, :, None], (*q.shape, 3))


# ----------------------------------------------------------------------------------------
# PNG
_PNG_SIG = b"\x89PNG\r\n\x1a\n"
_DEPTHS = {0: (1, 2, 4, 8, 16), 2: (8, 16), 3: (1, 2, 4, 8), 4: (8, 16), 6: (8, 16)}
_CHANNELS = {0: 1, 2: 3, 3: 1, 4: 2, 6: 4}
_TYPE_NAMES = {0: "grey", 2: "RGB", 3: "palette", 4: "grey + alpha", 6: "RGBA"}
# (x0, y0, dx, dy) of Adam7's seven passes
_ADAM7 = ((0, 0, 8, 8), (4, 0, 8, 8), (0, 4, 4, 8), (2, 0, 4, 4), (0, 2, 2, 4), (1, 0, 2, 2),
          (0, 1, 1, 2))  # fmt: skip


def _chunks(raw: bytes):
    """(type, data) of every chunk up to IEND, CRCs checked."""
    pos = len(_PNG_SIG)
    while True:
        if pos + 12 > len(raw):
            raise _Bad("the PNG is truncated (it ends before its IEND chunk)")
        (n,) = struct.unpack_from(">I", raw, pos)
        typ = raw[pos + 4 : pos + 8]
        name = typ.decode("latin-1")
        if not typ.isalpha() or n > 2**31 - 1:
            raise _Bad(f"the PNG has a damaged chunk header at byte {pos}")
        if pos + 12 + n > len(raw):
            raise _Bad(f"the PNG is truncated (in its {name} chunk)")
        data = raw[pos + 8 : pos + 8 + n]
        (crc,) = struct.unpack_from(">I", raw, pos + 8 + n)
        if zlib.crc32(typ + data) != crc:
            raise _Bad(f"the PNG's {name} chunk is damaged (bad CRC)")
        yield typ, data
        if typ == b"IEND":
            return
        pos += 12 + n


def _png(raw: bytes) -> tuple[np.ndarray, np.ndarray | None]:
    ihdr = plte = trns = None
    idat: list[bytes] = []
    idat_done = False
    for k, (typ, data) in enumerate(_chunks(raw)):
        name = typ.decode("latin-1")
        if k == 0 and typ != b"IHDR":
            raise _Bad("the PNG does not begin with its IHDR chunk")
        if idat and typ != b"IDAT":
            idat_done = True
        if typ == b"IHDR":
            if k:
                raise _Bad("the PNG has a second IHDR chunk")
            if len(data) != 13:
                raise _Bad("the PNG's IHDR chunk has the wrong length")
            ihdr = struct.unpack(">IIBBBBB", data)
            w, h, depth, ct, comp, filt, lace = ihdr
            if ct not in _DEPTHS or depth not in _DEPTHS[ct]:
                raise _Bad(f"PNG colour type {ct} with bit depth {depth} is not valid PNG")
            if comp or filt or lace > 1:
                raise _Bad("the PNG's IHDR names an unknown compression, filter or interlace")
            _check_size(w, h)
        elif typ in (b"PLTE", b"tRNS"):
            if (plte if typ == b"PLTE" else trns) is not None:
                raise _Bad(f"the PNG has two {name} chunks")
            if idat:
                raise _Bad(f"the PNG's {name} chunk comes after its image data")
            if typ == b"PLTE":
                if trns is not None:
                    raise _Bad("the PNG's PLTE chunk comes after its tRNS chunk")
                if ct in (0, 4):
                    raise _Bad("a grey PNG with a PLTE chunk is not valid PNG")
                if not data or len(data) % 3 or len(data) > 768:
                    raise _Bad(f"the PNG's PLTE chunk has a bad length ({len(data)} bytes)")
                plte = data
            else:
                trns = _check_trns(data, ct, depth, plte)
        elif typ == b"IDAT":
            if idat_done:
                raise _Bad("the PNG's IDAT chunks are not consecutive")
            idat.append(data)
        elif typ != b"IEND" and name[0].isupper():
            raise _Bad(f"the PNG has an unknown critical chunk {name}")
    assert ihdr is not None
    if not idat:
        raise _Bad("the PNG has no image data (no IDAT chunk)")
    if ct == 3 and plte is None:
        raise _Bad("the palette PNG has no PLTE chunk")
    z = b"".join(idat)
    _check_inflated(z, _data_length(w, h, depth, _CHANNELS[ct], lace))
    return _png_quanta(z, w, h, depth, ct, lace, plte, trns)


def _check_trns(data: bytes, ct: int, depth: int, plte: bytes | None):
    """The tRNS chunk's content: the key (grey: one value, RGB: three) or the palette alphas."""
    if ct in (4, 6):
        raise _Bad(f"a {_TYPE_NAMES[ct]} PNG with a tRNS chunk is not valid PNG")
    if ct == 3:
        if plte is None:
            raise _Bad("the PNG's tRNS chunk comes before its PLTE chunk")
        if not data or len(data) > len(plte) // 3:
            raise _Bad(f"the PNG's tRNS chunk has {len(data)} alphas for a palette of "
                       f"{len(plte) // 3} colours")  # fmt: skip
        return np.frombuffer(data, np.uint8)
    want = 2 if ct == 0 else 6
    if len(data) != want:
        raise _Bad(f"the PNG's tRNS chunk has a bad length ({len(data)} bytes, not {want})")
    key = struct.unpack(f">{want // 2}H", data)
    if max(key) >= 1 << depth:
        raise _Bad(f"the PNG's tRNS colour key {key} is out of range for {depth}-bit samples "
                   "(readers disagree on what it keys)")  # fmt: skip
    return key


def _data_length(w: int, h: int, depth: int, channels: int, lace: int) -> int:
    """The inflated length of the image data: each (pass') row, its filter byte first."""
    passes = _ADAM7 if lace else ((0, 0, 1, 1),)
    total = 0
    for x0, y0, dx, dy in passes:
        pw, ph = -(-(w - x0) // dx), -(-(h - y0) // dy)
        if pw > 0 and ph > 0:
            total += ph * (1 + (pw * channels * depth + 7) // 8)
    return total


def _check_inflated(z: bytes, want: int) -> None:
    """The compressed data inflate to exactly ``want`` bytes (Pillow's decoder would silently
    leave the rest of a short image black)."""
    d = zlib.decompressobj()
    try:
        got = len(d.decompress(z, want + 1))
        more = got > want or bool(d.unconsumed_tail and d.decompress(d.unconsumed_tail, 1))
    except zlib.error as exc:
        raise _Bad(f"the PNG's image data are damaged ({exc})") from None
    if more:
        raise _Bad("the PNG has more image data than its size needs")
    if got < want:
        raise _Bad(f"the PNG's image data are truncated ({got} of {want} bytes)")
    if not d.eof:
        raise _Bad("the PNG's compressed image data are truncated (no end of stream)")
    if d.unused_data:
        raise _Bad("the PNG has stray bytes after its compressed image data")


def _png_quanta(z, w, h, depth, ct, lace, plte, trns):
    from PIL import Image

    def samples(mode: str, rawmode: str) -> np.ndarray:
        try:
            return np.asarray(Image.frombytes(mode, (w, h), z, "zip", rawmode, lace))
        except (ValueError, OSError) as exc:
            raise _Bad(f"cannot decode the PNG's image data ({exc})") from None

    def wide(mode: str) -> np.ndarray:  # 16-bit colour: the high bytes, then the low
        hi = samples(mode, f"{mode};16B").astype(np.uint16)
        return (hi << 8) | samples(mode, f"{mode};16L")

    alpha = None
    if ct in (0, 3):
        if depth < 8:
            s = samples("P", f"P;{depth}")
        elif depth == 8:
            s = samples("P" if ct == 3 else "L", "P" if ct == 3 else "L")
        else:
            s = samples("I;16", "I;16B")
        if ct == 3:
            pal = np.frombuffer(plte, np.uint8).reshape(-1, 3).astype(np.uint16) * 257
            if int(s.max()) >= len(pal):
                raise _Bad(f"the PNG has palette index {int(s.max())}, beyond its "
                           f"{len(pal)} palette colours")  # fmt: skip
            rgb = pal[s]
            if trns is not None:
                a = np.full(len(pal), Q, np.uint16)
                a[: len(trns)] = trns.astype(np.uint16) * 257
                alpha = a[s]
            return rgb, alpha
        q = s.astype(np.uint16) * np.uint16(Q // ((1 << depth) - 1))
        if trns is not None:
            alpha = np.where(s == trns[0], 0, Q).astype(np.uint16)
        return _grey(q), alpha
    if ct == 2:
        rgb = samples("RGB", "RGB").astype(np.uint16) * 257 if depth == 8 else wide("RGB")
        if trns is not None:
            s = rgb // 257 if depth == 8 else rgb
            alpha = np.where((s == np.array(trns, np.uint16)).all(axis=2), 0, Q).astype(np.uint16)
        return rgb, alpha
    if ct == 4:
        if depth == 8:
            la = samples("LA", "LA").astype(np.uint16) * 257
            return _grey(np.ascontiguousarray(la[:, :, 0])), la[:, :, 1]
        b = samples("RGBA", "RGBA").astype(np.uint16)  # the bytes L-high, L-low, A-high, A-low
        return _grey((b[:, :, 0] << 8) | b[:, :, 1]), (b[:, :, 2] << 8) | b[:, :, 3]
    rgba = samples("RGBA", "RGBA").astype(np.uint16) * 257 if depth == 8 else wide("RGBA")
    return rgba[:, :, :3], rgba[:, :, 3]


# ----------------------------------------------------------------------------------------
# PGM / PPM / PBM
_WS = b" \t\n\r\x0b\x0c"


def _pnm(raw: bytes) -> tuple[np.ndarray, np.ndarray | None]:
    kind = raw[1:2].decode()
    if kind not in "123456":
        raise _Bad(f"P{kind} (PAM / PFM) images are not supported (PGM, PPM, PBM, PNG)")
    kind_n = int(kind)
    what = {1: "PBM", 2: "PGM", 3: "PPM", 4: "PBM", 5: "PGM", 6: "PPM"}[kind_n]
    pos, fields = 2, []
    while len(fields) < (2 if kind_n in (1, 4) else 3):
        while pos < len(raw) and (raw[pos] in _WS or raw[pos] == 0x23):  # whitespace, '#...'
            if raw[pos] == 0x23:
                nl = raw.find(b"\n", pos)
                nl = len(raw) if nl < 0 else nl
                cr = raw.find(b"\r", pos, nl)  # searched up to the newline only
                pos = nl if cr < 0 else cr
            else:
                pos += 1
        start = pos
        while pos < len(raw) and 0x30 <= raw[pos] <= 0x39 and pos - start < 10:
            pos += 1
        if pos == start or (pos < len(raw) and raw[pos] not in _WS):
            raise _Bad(f"the {what} header is incomplete or malformed (width, height"
                       f"{'' if kind_n in (1, 4) else ', maxval'} as decimal numbers)")  # fmt: skip
        fields.append(int(raw[start:pos]))
    w, h = fields[0], fields[1]
    maxval = fields[2] if len(fields) == 3 else 1
    _check_size(w, h)
    if not 1 <= maxval <= 65535:
        raise _Bad(f"the {what} maxval is {maxval} (it must be 1 ... 65535)")
    pos += 1  # the one whitespace byte after the header
    body = raw[pos:]
    channels = 3 if kind_n in (3, 6) else 1
    need = w * h * channels
    if kind_n == 4:
        row = (w + 7) // 8
        if len(body) < h * row:
            raise _Bad(f"the PBM is truncated ({len(body)} of {h * row} bytes of pixels)")
        bits = np.unpackbits(np.frombuffer(body, np.uint8, h * row).reshape(h, row), axis=1)
        return _grey(np.where(bits[:, :w] == 1, 0, Q).astype(np.uint16)), None
    if kind_n in (5, 6):
        size = 1 if maxval < 256 else 2
        if len(body) < need * size:
            raise _Bad(f"the {what} is truncated ({len(body)} of {need * size} bytes of pixels)")
        v = np.frombuffer(body, ">u2" if size == 2 else np.uint8, need).astype(np.int64)
    else:
        if b"#" in body:
            raise _Bad(f"the ASCII {what} has a comment among its pixels (readers disagree)")
        if kind_n == 1:
            b = np.frombuffer(body, np.uint8)
            digit = (b == 0x30) | (b == 0x31)
            if not (digit | np.isin(b, np.frombuffer(_WS, np.uint8))).all():
                raise _Bad("the ASCII PBM has characters other than 0, 1 and whitespace")
            v = (b[digit] - 0x30).astype(np.int64)
        else:
            tokens = body.split()
            if not b"".join(tokens).isdigit() or max(map(len, tokens), default=0) > 5:
                raise _Bad(f"the ASCII {what} has a sample that is not a number 0 ... 65535")
            v = np.array(tokens, dtype=np.bytes_).astype(np.int64)
        if len(v) != need:
            raise _Bad(f"the ASCII {what} has {len(v)} samples, its header says {need}")
        if kind_n == 1:
            return _grey(np.where(v.reshape(h, w) == 1, 0, Q).astype(np.uint16)), None
    if need and int(v.max()) > maxval:
        raise _Bad(f"the {what} has a sample {int(v.max())} above its maxval {maxval}")
    q = ((2 * Q * v + maxval) // (2 * maxval)).astype(np.uint16)  # round-half-up(Q v / maxval)
    return (_grey(q.reshape(h, w)) if channels == 1 else q.reshape(h, w, 3)), None


# ----------------------------------------------------------------------------------------
# BMP, GIF, TIFF (8-bit samples, Pillow)
_LOSSLESS_TIFF = (1, 5, 8, 32773, 32946)  # none, LZW, deflate, PackBits, old deflate


def _pillow(raw: bytes) -> tuple[np.ndarray, np.ndarray | None]:
    from PIL import Image, UnidentifiedImageError

    if raw[:2] == b"BM":  # read here: Pillow turns grey or black/white palettes into modes
        return _bmp(raw)  # "L" and "1" (unpacking 8-bit indices as bits) and skips the check
    try:  # that every index is in the palette
        im = Image.open(io.BytesIO(raw))
    except (UnidentifiedImageError, OSError, ValueError, SyntaxError, TypeError,
            Image.DecompressionBombError) as exc:  # fmt: skip
        raise _Bad(f"cannot decode the image ({exc})") from None
    try:
        with im:
            fmt = im.format
            if fmt in ("JPEG", "MPO"):
                raise _Bad("JPEG maps are not supported: JPEG is lossy and decoders differ in "
                           "the last bit, so map_server and pinstt could read different "
                           "pixels; save the map as PNG or PGM")  # fmt: skip
            if fmt not in ("BMP", "GIF", "TIFF"):
                raise _Bad(f"{fmt} images are not supported (PNG, PGM / PPM / PBM, BMP, GIF, "
                           "TIFF)")  # fmt: skip
            _check_size(im.width, im.height)
            if fmt == "GIF":
                _check_gif(im)
            elif fmt == "TIFF":
                _check_tiff(im)
            im.load()
            mode = im.mode
            a = np.asarray(im)
            palette = im.getpalette("RGB") if mode == "P" else None
            key = im.info.get("transparency") if fmt == "GIF" else None
    except _Bad:
        raise
    except Exception as exc:  # noqa: BLE001 - a damaged file can fail anywhere in a decoder
        raise _Bad(f"cannot decode the image ({type(exc).__name__}: {exc})") from None
    if mode == "1":
        return _grey(np.where(a, Q, 0).astype(np.uint16)), None
    if mode == "L":
        return _grey(a.astype(np.uint16) * 257), None
    if mode == "LA":
        q = a.astype(np.uint16) * 257
        return _grey(np.ascontiguousarray(q[:, :, 0])), q[:, :, 1]
    if mode in ("RGB", "RGBA"):
        q = a.astype(np.uint16) * 257
        return q[:, :, :3], (q[:, :, 3] if mode == "RGBA" else None)
    if mode == "P" and palette:
        pal = np.array(palette, np.uint16).reshape(-1, 3) * 257
        if int(a.max()) >= len(pal):
            raise _Bad(f"palette index {int(a.max())} is beyond the {len(pal)} colours")
        alpha = None if key is None else np.where(a == key, 0, Q).astype(np.uint16)
        return pal[a], alpha
    raise _Bad(f"{fmt} image mode {mode} is not supported")


def _bmp(raw: bytes) -> tuple[np.ndarray, None]:
    """An uncompressed 1, 4, 8-bit palette or 24-bit BMP as quanta (no alpha): rows bottom-up
    (top-down for a negative height), each padded to 4 bytes; palette entries BGR(x) x 257. An
    index past the palette is refused (GraphicsMagick refuses it: InvalidColormapIndex)."""
    bits, comp, hs = _check_bmp(raw)
    if hs == 12:
        w, h = struct.unpack_from("<HH", raw, 18)
        entry, colours = 3, 0
    else:
        w, h = struct.unpack_from("<ii", raw, 18)
        colours = struct.unpack_from("<I", raw, 46)[0] if len(raw) >= 50 else 0
        entry = 4
    top_down = h < 0
    h = abs(h)
    if w <= 0 or h == 0:
        raise _Bad("the BMP has no pixels")
    _check_size(w, h)
    offset = struct.unpack_from("<I", raw, 10)[0]
    stride = ((bits * w + 31) // 32) * 4
    if offset + stride * h > len(raw):
        raise _Bad("the BMP's pixel data are truncated")
    rows = np.frombuffer(raw, np.uint8, stride * h, offset).reshape(h, stride)
    if not top_down:
        rows = rows[::-1]
    if bits == 24:
        bgr = rows[:, : 3 * w].reshape(h, w, 3).astype(np.uint16) * 257
        return np.ascontiguousarray(bgr[:, :, ::-1]), None
    count = colours or (1 << bits)
    if count > (1 << bits):
        raise _Bad(f"the BMP's palette has {count} colours, more than {bits} bits can index")
    start = 14 + hs
    if start + entry * count > offset:
        raise _Bad("the BMP's palette is truncated (it overlaps the pixel data)")
    pal = np.frombuffer(raw, np.uint8, entry * count, start).reshape(count, entry)
    pal = pal[:, 2::-1].astype(np.uint16) * 257  # BGR -> RGB
    idx = np.unpackbits(rows, axis=1, bitorder="big") if bits < 8 else rows
    if bits == 4:
        idx = (rows[:, :, None] >> np.array([4, 0], np.uint8)) & 15
        idx = idx.reshape(h, -1)
    idx = idx[:, :w]
    if int(idx.max()) >= count:
        raise _Bad(f"palette index {int(idx.max())} is beyond the BMP's {count} colours")
    return pal[idx], None


def _check_bmp(raw: bytes) -> tuple[int, int, int]:
    """(bits, compression, header size) of a BMP pinstt reads, or _Bad saying why not."""
    hs = struct.unpack_from("<I", raw, 14)[0] if len(raw) >= 18 else 0
    if hs == 12 and len(raw) >= 26:
        bits, comp = struct.unpack_from("<H", raw, 24)[0], 0
    elif hs in (40, 52, 56, 108, 124) and len(raw) >= 34:
        bits, comp = struct.unpack_from("<HI", raw, 28)
    else:
        raise _Bad("the BMP header is truncated or of an unknown kind")
    if bits not in (1, 4, 8, 24):
        raise _Bad(f"{bits}-bit BMPs are not supported (readers scale 5 and 6-bit channels "
                   "differently and disagree on whether a 32-bit BMP's fourth byte is alpha); "
                   "use 1, 4, 8 or 24 bits, or PNG")  # fmt: skip
    if comp != 0:
        raise _Bad(
            f"compressed BMPs (compression {comp}) are not supported (readers fill "
            "the pixels a run-length BMP skips differently); save it uncompressed"
        )
    return int(bits), int(comp), int(hs)


def _check_gif(im) -> None:
    if im.mode != "P":
        raise _Bad("a GIF without a colour table is not supported")
    if im.tile and tuple(im.tile[0][1]) != (0, 0, im.width, im.height):
        raise _Bad("the GIF's first frame does not cover its canvas (readers fill the rest "
                   "differently)")  # fmt: skip


def _check_tiff(im) -> None:
    tags = im.tag_v2
    bits = tags.get(258, (1,))
    bits = bits if isinstance(bits, tuple) else (bits,)
    spp = int(tags.get(277, 1))
    extra = tags.get(338, ())
    extra = extra if isinstance(extra, tuple) else (extra,)
    fmt = tags.get(339, (1,))
    fmt = fmt if isinstance(fmt, tuple) else (fmt,)
    ok = (
        set(bits) == {8}
        and set(fmt) <= {1}
        and int(tags.get(262, -1)) in (1, 2)  # BlackIsZero grey, RGB
        and spp - len(extra) in (1, 3)
        and set(extra) <= {2}  # unassociated alpha
        and len(extra) <= 1
        and int(tags.get(259, 1)) in _LOSSLESS_TIFF
        and im.mode in ("L", "LA", "RGB", "RGBA")
    )
    if not ok:
        raise _Bad(f"this TIFF is not supported (mode {im.mode}, {bits} bits per sample): "
                   "only lossless 8-bit grey or RGB, optionally with unassociated alpha, is "
                   "read exactly; save the map as PNG or PGM")  # fmt: skip
