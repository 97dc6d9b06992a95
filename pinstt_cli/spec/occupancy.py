"""Occupancy-grid maps as the world of a task (``task.map``, docs/spec.md).

A map is what ROS ``map_server`` / nav2 ``map_saver`` write: a YAML file naming an image, a
resolution, an origin, ``negate``, ``occupied_thresh``, ``free_thresh`` and optionally
``mode``. :func:`load_grid_map` reads both files (the image to map_server's 16-bit quanta:
:mod:`.map_image`), classifies every pixel the way nav2's ``map_server`` does
(:func:`classify`), applies the spec's ``unknown`` policy and ``inflate``,
and merges the occupied cells into disjoint cell-aligned boxes whose union is exactly those
cells (:func:`~pinstt_cli.spec.rectangles.merge_cells`). The result, a :class:`GridMap`, holds
the boxes (not the image), so it travels inside every artifact's spec and no later stage needs
the map files; the sha256 of both files is part of it, hence of the spec's hash.

Cells are named (row, column) with row 0 the image's top row, as in the image. Cell (r, c)
covers x in [x0 + c h, x0 + (c + 1) h] and y in [y0 + (H - 1 - r) h, y0 + (H - r) h] of the map
frame, where (x0, y0) is the origin (the lower-left corner of the lower-left pixel), h the
resolution and H the number of rows.

Every problem with the files is a :class:`~pinstt_cli.errors.SpecError` naming the file, the
line and the field.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import SpecError
from .map_image import Q, decode_image
from .rectangles import cover, merge_cells

FREE, OCCUPIED, UNKNOWN = 0, 1, 2
MAP_MODES = ("trinary", "scale", "raw")
MAX_MAP_YAML_BYTES = 100_000
MAX_IMAGE_BYTES = 256_000_000
_REQUIRED = ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh")
_KNOWN = (*_REQUIRED, "mode")

Problem = tuple[str, int | None, str, str]


# ----------------------------------------------------------------------------------------
# The map's YAML file
@dataclass(frozen=True)
class MapYaml:
    """What a map's YAML file says (map_server's fields)."""

    image: str
    resolution: float
    origin: tuple[float, float, float]
    negate: bool
    occupied_thresh: float
    free_thresh: float
    mode: str = "trinary"
    lines: dict[str, int] = field(default_factory=dict, compare=False)


def _read_bytes(path: Path, limit: int, src: str, what: str, at: Problem) -> bytes:
    """The bytes of a file, or a SpecError at ``at`` (the field that names the file)."""
    f, line, fld, _ = at
    if not path.exists():
        raise SpecError([(f, line, fld, f"no such {what} file: {src}")])
    if path.is_dir():
        raise SpecError([(f, line, fld, f"{src} is a directory, not a {what} file")])
    if not path.is_file():  # a device or a pipe could block or never end
        raise SpecError([(f, line, fld, f"{src} is not a regular file")])
    try:
        with path.open("rb") as fh:
            raw = fh.read(limit + 1)
    except OSError as exc:
        raise SpecError([(f, line, fld, f"cannot read {src}: {exc.strerror or exc}")]) from None
    if len(raw) > limit:
        raise SpecError([(f, line, fld, f"{src} is too large for a {what} (> {limit} bytes)")])
    return raw


def _number(data: dict, key: str, src: str, lines: dict, out: list[Problem]) -> float | None:
    v = data.get(key)
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        out.append((src, lines.get((key,)), key, f"must be a finite number (got {v!r})"))
        return None
    return float(v)


def parse_map_yaml(raw: bytes, src: str) -> MapYaml:
    """Check a map YAML's fields the way map_server reads them; SpecError lists every problem."""
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise SpecError([(src, None, "", "is not UTF-8 text (a map's YAML file)")]) from None
    if not text.strip():
        raise SpecError([(src, None, "", "is empty (a map's YAML file names an image, ...)")])
    from .yaml_reader import parse_yaml  # PyYAML: imported to read a file

    try:
        data, lines = parse_yaml(text, src)
    except SpecError as exc:
        if any(p[3].startswith("a spec must be") for p in exc.problems):
            raise SpecError([(src, 1, "", "a map's YAML file must be a mapping")]) from None
        raise
    out: list[Problem] = []
    missing = [k for k in _REQUIRED if k not in data]
    for k in missing:
        out.append((src, None, k, "required by map_server, missing"))
    image = data.get("image")
    if "image" in data and (not isinstance(image, str) or not image.strip()):
        out.append((src, lines.get(("image",)), "image", f"must be a file name (got {image!r})"))
    res = _number(data, "resolution", src, lines, out) if "resolution" in data else None
    if res is not None and res <= 0:
        out.append((src, lines.get(("resolution",)), "resolution", f"must be > 0 (got {res:g})"))
    origin = data.get("origin")
    if "origin" in data:
        ok = isinstance(origin, list) and len(origin) == 3
        ok = ok and all(
            isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
            for v in origin
        )
        if not ok:
            out.append(
                (src, lines.get(("origin",)), "origin", f"must be [x, y, yaw] (got {origin!r})")
            )
        elif float(origin[2]) != 0.0:
            out.append(
                (
                    src,
                    lines.get(("origin",)),
                    "origin",
                    f"yaw is {float(origin[2]):g} rad: pinstt supports maps with yaw 0 only "
                    "(its boxes are axis-aligned in the map frame); rotate the image and set "
                    "yaw to 0",
                )
            )
    negate = data.get("negate")
    if "negate" in data and negate not in (0, 1):  # 0, 1, true, false (map_server: int or bool)
        out.append((src, lines.get(("negate",)), "negate", f"must be 0 or 1 (got {negate!r})"))
    occ = _number(data, "occupied_thresh", src, lines, out) if "occupied_thresh" in data else None
    free = _number(data, "free_thresh", src, lines, out) if "free_thresh" in data else None
    for key, v in (("occupied_thresh", occ), ("free_thresh", free)):
        if v is not None and not 0.0 <= v <= 1.0:
            out.append((src, lines.get((key,)), key, f"must be in [0, 1] (got {v:g})"))
    if occ is not None and free is not None and not free < occ:
        out.append(
            (
                src,
                lines.get(("free_thresh",)),
                "free_thresh",
                f"must be < occupied_thresh (got free_thresh {free:g}, occupied_thresh {occ:g})",
            )
        )
    mode = data.get("mode", "trinary")
    if mode not in MAP_MODES:
        out.append(
            (src, lines.get(("mode",)), "mode", f"must be one of {', '.join(MAP_MODES)} "
             f"(got {mode!r})")
        )  # fmt: skip
    if out:
        raise SpecError(sorted(out, key=lambda p: p[1] or 0))
    return MapYaml(
        image=str(image),
        resolution=float(res),  # type: ignore[arg-type]
        origin=(float(origin[0]), float(origin[1]), 0.0),
        negate=bool(negate),
        occupied_thresh=float(occ),  # type: ignore[arg-type]
        free_thresh=float(free),  # type: ignore[arg-type]
        mode=str(mode),
        lines={k[0]: v for k, v in lines.items() if len(k) == 1 and k[0] in _KNOWN},
    )


# ----------------------------------------------------------------------------------------
# The image: pixels -> free / occupied / unknown (nav2 map_server's rules)
def _round_half_away(x: np.ndarray) -> np.ndarray:
    """C's std::round: halves away from zero (np.rint rounds them to even)."""
    t = np.trunc(x)
    return t + np.where(np.abs(x - t) >= 0.5, np.sign(x), 0.0)


def shade_of(rgb: np.ndarray, alpha: np.ndarray | None, mode: str) -> np.ndarray:
    """map_server's shade per pixel: (sum of the channels / their count) / 65535, in double and
    in that order; the channels are R, G, B and, in trinary mode with an alpha channel, A."""
    s = rgb[:, :, 0].astype(np.float64)
    s += rgb[:, :, 1]
    s += rgb[:, :, 2]
    if mode == "trinary" and alpha is not None:
        s += alpha
        s /= 4.0
    else:
        s /= 3.0
    s /= float(Q)
    return s


def classify(rgb: np.ndarray, alpha: np.ndarray | None, my: MapYaml) -> np.ndarray:
    """FREE / OCCUPIED / UNKNOWN per pixel (H, W) uint8, following nav2's map_server.

    ``rgb``, ``alpha``: the 16-bit quanta of :func:`decode_image` (alpha None: no alpha
    channel). shade as :func:`shade_of`, occ = shade if negate else 1 - shade.
    trinary: occupied if occ > occupied_thresh, free if occ < free_thresh, else unknown.
    scale: unknown where alpha != 65535; otherwise as trinary, and between the thresholds
    map_server writes rint((occ - free) / (occupied - free) * 100): 0 is free, 100 occupied,
    1 ... 99 count as unknown.
    raw: v = std::round(255 shade) is the value itself (negate is ignored, as in map_server):
    0..100 is an occupancy in percent, classified by v / 100 as above; other values unknown.
    """
    shade = shade_of(rgb, alpha, my.mode)
    out = np.full(shade.shape, UNKNOWN, np.uint8)
    ot, ft = my.occupied_thresh, my.free_thresh
    if my.mode == "raw":
        v = _round_half_away(shade * 255.0)
        known = (v >= 0.0) & (v <= 100.0)
        occ = v / 100.0
        out[known & (occ > ot)] = OCCUPIED
        out[known & (occ < ft)] = FREE
        return out
    occ = shade if my.negate else 1.0 - shade
    del shade
    occupied, free = occ > ot, occ < ft
    if my.mode == "scale":
        if alpha is not None:
            opaque = alpha == Q
            occupied &= opaque
            free &= opaque
        else:
            opaque = True
        mid = opaque & ~occupied & ~free
        v = np.rint((occ[mid] - ft) / (ot - ft) * 100.0)
        occupied[mid] = v == 100.0
        free[mid] = v == 0.0
    out[occupied] = OCCUPIED
    out[free] = FREE
    return out


def inflate_cells(occupied: np.ndarray, inflate: float, resolution: float) -> np.ndarray:
    """The occupied cells grown by ``inflate`` (m): every cell within a distance < inflate of an
    occupied cell (the distance between the two squares) becomes occupied.

    So the union of the cells contains every point within ``inflate`` of an occupied cell (the
    growth is rounded up to whole cells). ``inflate = 0`` changes nothing.
    """
    occ = np.asarray(occupied, bool)
    if inflate <= 0 or not occ.any():
        return occ.copy()
    from scipy import ndimage

    # cells at square-to-square distance < k cells: the 3 x 3 neighbours of the cells whose
    # centres are < k apart (exact on the integer lattice: squared distances are integers)
    grown = ndimage.binary_dilation(occ, structure=np.ones((3, 3), bool))
    k2 = (inflate / resolution) ** 2
    sq = np.rint(ndimage.distance_transform_edt(~grown) ** 2)
    return sq < k2


# ----------------------------------------------------------------------------------------
# The resolved map
@dataclass(frozen=True, eq=False)
class GridMap:
    """A task's map, resolved: its merged boxes and what identifies the files they came from.

    ``boxes`` (K, 4) int64 are (row0, col0, row1, col1), rows from the top, half-open; their
    union is exactly the occupied cells after the ``unknown`` policy and ``inflate``.
    """

    file: str  # task.map.file as written
    image: str  # the image's name as the map's YAML writes it
    yaml_sha256: str
    image_sha256: str
    resolution: float
    origin: tuple[float, float]  # lower-left corner of the lower-left pixel (map frame, m)
    shape: tuple[int, int]  # (rows, columns)
    mode: str
    negate: bool
    occupied_thresh: float
    free_thresh: float
    cells: tuple[int, int, int]  # (occupied, free, unknown) pixels as classified
    boxes: np.ndarray
    # the bounding box (x0, y0, x1, y1, m) of the known cells (free or occupied, not unknown),
    # cell-aligned: task.map.bounds: known makes it the workspace. Read from the image only
    # (not part of the resolved map's data: a spec that uses it holds it as its workspace)
    known: tuple[float, float, float, float] | None = None

    # -- geometry -------------------------------------------------------------------------
    @property
    def count(self) -> int:
        return len(self.boxes)

    @property
    def lower_corner(self) -> tuple[float, float]:
        return self.origin

    @property
    def upper_corner(self) -> tuple[float, float]:
        h, w = self.shape
        return (self.origin[0] + w * self.resolution, self.origin[1] + h * self.resolution)

    def x_at(self, col: np.ndarray) -> np.ndarray:
        return self.origin[0] + np.asarray(col, np.float64) * self.resolution

    def y_at(self, row: np.ndarray) -> np.ndarray:
        """y of the top edge of row ``row`` (= the bottom edge of row - 1)."""
        return self.origin[1] + (self.shape[0] - np.asarray(row, np.float64)) * self.resolution

    @cached_property
    def box_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The boxes in the map frame: lower (K, 2), upper (K, 2), in m."""
        b = self.boxes
        lower = np.stack([self.x_at(b[:, 1]), self.y_at(b[:, 2])], axis=1)
        upper = np.stack([self.x_at(b[:, 3]), self.y_at(b[:, 0])], axis=1)
        return lower, upper

    def occupied(self) -> np.ndarray:
        """The occupied cells (rows, columns) bool, rebuilt exactly from the boxes."""
        return cover(self.boxes, self.shape) > 0

    def cell_of(self, x: float, y: float) -> tuple[int, int]:
        """The (row, column) of the cell holding the point (clamped to the grid)."""
        h, w = self.shape
        col = int(np.clip(math.floor((x - self.origin[0]) / self.resolution), 0, w - 1))
        row = int(np.clip(h - 1 - math.floor((y - self.origin[1]) / self.resolution), 0, h - 1))
        return row, col

    def cell_center(self, row: int, col: int) -> tuple[float, float]:
        return (
            self.origin[0] + (col + 0.5) * self.resolution,
            self.origin[1] + (self.shape[0] - row - 0.5) * self.resolution,
        )

    def describe_cell(self, row: int, col: int) -> str:
        x, y = self.cell_center(row, col)
        return f"map cell (row {row}, column {col}) at ({x:.4g}, {y:.4g}) m in the map frame"

    # -- plain data -------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        return {
            "yaml_sha256": self.yaml_sha256,
            "image": self.image,
            "image_sha256": self.image_sha256,
            "resolution": self.resolution,
            "origin": [self.origin[0], self.origin[1]],
            "shape": [self.shape[0], self.shape[1]],
            "mode": self.mode,
            "negate": self.negate,
            "occupied_thresh": self.occupied_thresh,
            "free_thresh": self.free_thresh,
            "cells": {"occupied": self.cells[0], "free": self.cells[1], "unknown": self.cells[2]},
            "boxes": self.boxes.tolist(),
        }

    @classmethod
    def from_dict(cls, file: str, d: Any) -> GridMap:
        """A resolved map from :meth:`to_dict`'s data (embedded in an artifact); ValueError
        names what is wrong."""
        if not isinstance(d, dict):
            raise ValueError("must be a mapping")
        try:
            shape = tuple(int(v) for v in d["shape"])
            boxes = np.asarray(d["boxes"], dtype=np.int64).reshape(-1, 4)
            cells = d["cells"]
            out = cls(
                file=file,
                image=str(d["image"]),
                yaml_sha256=str(d["yaml_sha256"]),
                image_sha256=str(d["image_sha256"]),
                resolution=float(d["resolution"]),
                origin=(float(d["origin"][0]), float(d["origin"][1])),
                shape=(shape[0], shape[1]),
                mode=str(d["mode"]),
                negate=bool(d["negate"]),
                occupied_thresh=float(d["occupied_thresh"]),
                free_thresh=float(d["free_thresh"]),
                cells=(int(cells["occupied"]), int(cells["free"]), int(cells["unknown"])),
                boxes=boxes,
            )
        except (KeyError, IndexError, TypeError, ValueError) as exc:
            raise ValueError(f"is not a resolved map ({type(exc).__name__}: {exc})") from None
        h, w = out.shape
        b = out.boxes
        if not (h > 0 and w > 0 and out.resolution > 0 and math.isfinite(out.resolution)):
            raise ValueError("has an empty grid or a bad resolution")
        if len(b) and not (
            (b[:, 0] >= 0).all() and (b[:, 1] >= 0).all() and (b[:, 2] <= h).all()
            and (b[:, 3] <= w).all() and (b[:, 0] < b[:, 2]).all() and (b[:, 1] < b[:, 3]).all()
        ):  # fmt: skip
            raise ValueError("has a box outside its grid or an empty box")
        return out

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, GridMap):
            return NotImplemented
        return self.file == other.file and self.to_dict() == other.to_dict()

    def __hash__(self) -> int:
        return hash((self.file, self.yaml_sha256, self.image_sha256, self.count))


def load_grid_map(
    map_yaml: Path,
    *,
    file: str,
    unknown: str,
    inflate: float,
    at: Problem,
    resolution: float | None = None,
    origin: tuple[float, float] | None = None,
) -> GridMap:
    """Read a map (its YAML and image), classify, apply ``unknown`` and ``inflate``, merge.

    ``file`` is ``task.map.file`` as written; ``at`` the spec's (file, line, field, '') that
    names the map, where problems finding the YAML file are reported. A file ending in
    ``.map`` is a MovingAI grid (:mod:`.movingai`), placed by ``resolution`` and ``origin``
    (the spec's ``task.map.resolution`` and ``task.map.origin``).
    """
    if is_movingai(file):
        return _load_movingai(map_yaml, file, inflate, at, resolution, origin)
    src = str(map_yaml)
    raw_yaml = _read_bytes(map_yaml, MAX_MAP_YAML_BYTES, src, "map YAML", at)
    my = parse_map_yaml(raw_yaml, src)
    img_path = Path(my.image) if Path(my.image).is_absolute() else map_yaml.parent / my.image
    img_at = (src, my.lines.get("image"), "image", "")
    raw_img = _read_bytes(img_path, MAX_IMAGE_BYTES, str(img_path), "map image", img_at)
    rgb, alpha = decode_image(raw_img, str(img_path), img_at)
    state = classify(rgb, alpha, my)
    counts = tuple(int((state == k).sum()) for k in (OCCUPIED, FREE, UNKNOWN))
    occupied = (state == OCCUPIED) | ((state == UNKNOWN) if unknown == "occupied" else False)
    occupied = inflate_cells(occupied, inflate, my.resolution)
    return GridMap(
        file=file,
        image=my.image,
        yaml_sha256=hashlib.sha256(raw_yaml).hexdigest(),
        image_sha256=hashlib.sha256(raw_img).hexdigest(),
        resolution=my.resolution,
        origin=(my.origin[0], my.origin[1]),
        shape=(int(state.shape[0]), int(state.shape[1])),
        mode=my.mode,
        negate=my.negate,
        occupied_thresh=my.occupied_thresh,
        free_thresh=my.free_thresh,
        cells=counts,  # type: ignore[arg-type]
        boxes=merge_cells(occupied),
        known=known_bounds(state != UNKNOWN, my.resolution, (my.origin[0], my.origin[1])),
    )


def known_bounds(
    known: np.ndarray, resolution: float, origin: tuple[float, float]
) -> tuple[float, float, float, float] | None:
    """The cell-aligned bounding box (x0, y0, x1, y1) of the True cells of ``known`` (rows from
    the top), in the map frame; None when no cell is known."""
    rows, cols = np.flatnonzero(known.any(axis=1)), np.flatnonzero(known.any(axis=0))
    if rows.size == 0:
        return None
    h = known.shape[0]
    x0, y0 = origin
    return (
        x0 + int(cols[0]) * resolution,
        y0 + (h - 1 - int(rows[-1])) * resolution,
        x0 + (int(cols[-1]) + 1) * resolution,
        y0 + (h - int(rows[0])) * resolution,
    )


MOVINGAI_MODE = "movingai"  # GridMap.mode of a MovingAI .map (no thresholds: 0.5 both)


def is_movingai(file: str) -> bool:
    """Whether ``task.map.file`` names a MovingAI ``.map`` grid (else a map_server YAML)."""
    return file.lower().endswith(".map")


def _load_movingai(
    path: Path,
    file: str,
    inflate: float,
    at: Problem,
    resolution: float | None,
    origin: tuple[float, float] | None,
) -> GridMap:
    from .movingai import parse_movingai_map

    if resolution is None:  # the model's validator requires it; a direct call may not
        raise SpecError([(at[0], at[1], "task.map.resolution", "required for a .map file")])
    raw = _read_bytes(path, MAX_IMAGE_BYTES, str(path), "MovingAI map", at)
    occupied = parse_movingai_map(raw, str(path))
    n_occ = int(occupied.sum())
    sha = hashlib.sha256(raw).hexdigest()
    x0, y0 = origin if origin is not None else (0.0, 0.0)
    return GridMap(
        file=file,
        image=Path(file).name,
        yaml_sha256=sha,
        image_sha256=sha,
        resolution=float(resolution),
        origin=(float(x0), float(y0)),
        shape=(int(occupied.shape[0]), int(occupied.shape[1])),
        mode=MOVINGAI_MODE,
        negate=False,
        occupied_thresh=0.5,
        free_thresh=0.5,
        cells=(n_occ, int(occupied.size) - n_occ, 0),
        boxes=merge_cells(inflate_cells(occupied, inflate, float(resolution))),
    )
