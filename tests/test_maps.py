"""task.map: occupancy-grid maps (ROS map_server YAML + PGM/PNG) as the world (docs/spec.md).

* the image rules: every mode (trinary, scale, raw), negate, the thresholds, alpha, PGM 8 and 16
  bits, PNG grey, RGB and palette, against an independent per-pixel reading of nav2's rules
  (every colour type, bit depth, tRNS and the exact arithmetic: test_map_decoding.py);
* the exact cover: merged boxes cover exactly the occupied cells (random grids and generated
  maps), disjoint; inflation against a brute force over cell pairs;
* the hash: specs without a map keep their hashes; a map's bytes, policy and inflation are part
  of it; embedded specs need no map file;
* bad map files: exit 2 naming the file, the line and the field;
* start / target in free space, messages naming the map cell; the default workspace;
* geometry: map boxes follow the user's obstacles as map-<k>.
"""

from __future__ import annotations

import itertools
import math
import zlib
from pathlib import Path

import numpy as np
import pytest
from bench_helpers import load_benchmark
from PIL import Image

from pinstt_cli.errors import SpecError
from pinstt_cli.geometry import Obstacles
from pinstt_cli.spec import load_spec, load_spec_text, spec_from_dict, spec_sha256, spec_to_dict
from pinstt_cli.spec.occupancy import FREE, OCCUPIED, UNKNOWN, inflate_cells
from pinstt_cli.spec.rectangles import cover, merge_cells

ROOT = Path(__file__).resolve().parents[1]


MW = load_benchmark("map_worlds")

# the example specs' hashes before maps existed: a spec without a map keeps its hash
HASHES = {
    "omnibot-dynamic.yaml": "9bb0ae402ac5c339dbb1c97b7bf4fb39935f8acd8a25848fda88dfa8272d2c3a",
    "patrol-waypoints.yaml": "e8e173c27355b5851ca51f660e7ae95ef3dc4a7153f7d8fbcbd3331c7b006c35",
    "quadrotor-static.yaml": "68b88d072ccde252944732c0f1ad9533785e4b724ccfe7fbb3048150eac74792",
    "warehouse-boxes.yaml": "13141a61985f556b0fbb5d228fa6a43bcdd35042bd176f36483bce9e9924dd8c",
}

MAP_YAML = """image: {image}
mode: {mode}
resolution: {res}
origin: [{ox}, {oy}, {yaw}]
negate: {negate}
occupied_thresh: {occ}
free_thresh: {free}
"""


def write_map_yaml(folder: Path, image: str, **kw) -> Path:
    fields = {"mode": "trinary", "res": 0.1, "ox": 0.0, "oy": 0.0, "yaw": 0.0, "negate": 0,
              "occ": 0.65, "free": 0.25, **kw}  # fmt: skip
    p = folder / "map.yaml"
    p.write_text(MAP_YAML.format(image=image, **fields))
    return p


def spec_on(map_file: str, start=(0.5, 0.5), target=(1.5, 0.5), radius=0.2, extra="") -> str:
    return (
        "task:\n  horizon: 5.0\n"
        f"  map: {{file: {map_file}{extra}}}\n"
        f"  start: {{center: [{start[0]}, {start[1]}], radius: {radius}}}\n"
        f"  target: {{center: [{target[0]}, {target[1]}], radius: {radius}}}\n"
        "  min_radius: 0.05\n"
        "system:\n  plant: single_integrator\n"
    )


def grid_of(tmp_path: Path, pixels: np.ndarray, image: str = "map.pgm", **kw):
    """The GridMap of an image (written with Pillow, mode from the array) under map YAML kw."""
    arr = np.asarray(pixels)
    if image.endswith(".pgm") and arr.dtype == np.uint16:
        MW.write_pgm(tmp_path / image, (arr // 257).astype(np.uint8), bits=16)
    else:
        Image.fromarray(arr).save(tmp_path / image)
    write_map_yaml(tmp_path, image, **kw)
    h, w = arr.shape[:2]
    res = kw.get("res", 0.1)
    text = (
        "task:\n  horizon: 5.0\n  map: {file: map.yaml, unknown: free}\n"
        f"  workspace: {{box: {{lower: [-10, -10], upper: [{w * res + 10}, {h * res + 10}]}}}}\n"
        f"  start: {{center: [-5, -5], radius: 0.2}}\n  target: {{center: [-5, -4], radius: 0.2}}\n"
        "  min_radius: 0.05\nsystem:\n  plant: single_integrator\n"
    )
    (tmp_path / "s.yaml").write_text(text)
    return load_spec(tmp_path / "s.yaml").task.grid_map


# ----------------------------------------------------------------------------------------
# Image rules: an independent reading of nav2 map_server's loadMapFromFile, pixel by pixel
def reference_state(channels: list[int], has_alpha: bool, mode: str, negate: bool,
                    occ_th: float, free_th: float) -> int:  # fmt: skip
    """channels: the pixel's 8-bit values (grey: one; RGB(A): three (four)), which map_server
    reads as 16-bit quanta v * 257; shade = (sum / count) / 65535 in double, in that order."""
    q = [int(v) * 257 for v in channels]
    rgb = q[:3] if len(q) >= 3 else [q[0]] * 3
    alpha = q[-1] if has_alpha else 65535
    vals = [*rgb, alpha] if (mode == "trinary" and has_alpha) else rgb
    shade = (float(sum(vals)) / len(vals)) / 65535.0
    if mode == "raw":
        x = shade * 255
        v = math.trunc(x) + (1 if x - math.trunc(x) >= 0.5 else 0)  # std::round
        if 0 <= v <= 100:
            p = v / 100
            return OCCUPIED if p > occ_th else FREE if p < free_th else UNKNOWN
        return UNKNOWN
    occ = shade if negate else 1.0 - shade
    if mode == "scale" and alpha != 65535:
        return UNKNOWN
    if occ > occ_th:
        return OCCUPIED
    if occ < free_th:
        return FREE
    if mode == "scale":  # map_server's rint((occ - free) / (occupied - free) * 100): 0 is free,
        v = round((occ - free_th) / (occ_th - free_th) * 100.0)  # 100 occupied
        return OCCUPIED if v == 100 else FREE if v == 0 else UNKNOWN
    return UNKNOWN


def state_of(grid) -> np.ndarray:
    """Occupied cells of a map loaded with unknown: free, as OCCUPIED / FREE."""
    return np.where(grid.occupied(), OCCUPIED, FREE)


@pytest.mark.parametrize("mode", ["trinary", "scale", "raw"])
@pytest.mark.parametrize("negate", [0, 1])
@pytest.mark.parametrize("kind", ["L", "RGB", "LA", "RGBA"])
def test_image_rules_match_map_server(tmp_path: Path, mode: str, negate: int, kind: str) -> None:
    rng = np.random.default_rng(zlib.crc32(f"{mode} {negate} {kind}".encode()))  # not hash()
    depth = {"L": 1, "RGB": 3, "LA": 2, "RGBA": 4}[kind]
    shape = (9, 13) if depth == 1 else (9, 13, depth)
    px = rng.integers(0, 256, size=shape).astype(np.uint8)
    px.reshape(-1, depth)[:12, -1] = [0, 1, 100, 101, 154, 155, 205, 254, 255, 64, 165, 166]
    if kind in ("LA", "RGBA"):
        px[..., -1] = np.where(rng.random(shape[:2]) < 0.6, 255, px[..., -1])
    grid = grid_of(tmp_path, px, "map.png", mode=mode, negate=negate)
    want = np.zeros(shape[:2], int)
    flat = px.reshape(shape[0], shape[1], -1)
    for r, c in itertools.product(range(shape[0]), range(shape[1])):
        st = reference_state(list(flat[r, c]), kind in ("LA", "RGBA"), mode, bool(negate),
                             0.65, 0.25)  # fmt: skip
        want[r, c] = OCCUPIED if st == OCCUPIED else FREE
    np.testing.assert_array_equal(state_of(grid), want)
    counts = grid.cells
    assert sum(counts) == shape[0] * shape[1]
    assert counts[0] == int((want == OCCUPIED).sum())


def test_thresholds_are_strict_and_negate_flips(tmp_path: Path) -> None:
    # occ = 1 - v/255; with occupied_thresh 0.5 and free_thresh 0.2: v = 127 -> occ 0.502
    # occupied, v = 128 -> 0.498 unknown, v = 203 -> 0.204 unknown, v = 205 -> 0.196 free
    px = np.array([[127, 128, 203, 205, 0, 255]], np.uint8)
    g = grid_of(tmp_path, px, occ=0.5, free=0.2)
    assert g.occupied().tolist() == [[True, False, False, False, True, False]]
    assert g.cells == (2, 2, 2)  # (occupied, free, unknown)
    g = grid_of(tmp_path, px, occ=0.5, free=0.2, negate=1)  # occ = v / 255
    assert g.occupied().tolist() == [[False, True, True, True, False, True]]


def test_pgm_8_and_16_bit_and_png_grey_rgb_palette_agree(tmp_path: Path) -> None:
    world = MW.office(rows=100, cols=140, seed=3)
    px = world.pixels
    grids = {}
    for name, fmt, kw in (
        ("p8", "pgm", {}), ("p16", "pgm", {"bits": 16}), ("grey", "png", {}),
        ("rgb", "png", {"rgb": True}),
    ):  # fmt: skip
        sub = tmp_path / name
        MW.write_map(world, sub, fmt=fmt, **kw)
        (sub / "s.yaml").write_text(spec_on("office.yaml", world.start, world.target, 0.3))
        grids[name] = load_spec(sub / "s.yaml").task.grid_map
    sub = tmp_path / "pal"
    sub.mkdir()
    Image.fromarray(px).convert("P").save(sub / "office.png")
    write_map_yaml(sub, "office.png", res=world.resolution)
    (sub / "s.yaml").write_text(spec_on("map.yaml", world.start, world.target, 0.3))
    grids["pal"] = load_spec(sub / "s.yaml").task.grid_map
    want = px == MW.OCC_PX
    for name, g in grids.items():
        np.testing.assert_array_equal(g.occupied(), want, err_msg=name)
        assert g.shape == px.shape
    assert Image.open(tmp_path / "p16/office.pgm").mode in ("I", "I;16", "I;16B")


def test_unknown_policy(tmp_path: Path) -> None:
    px = np.array([[0, 205, 254]], np.uint8)
    Image.fromarray(px).save(tmp_path / "m.pgm")
    write_map_yaml(tmp_path, "m.pgm", res=1.0, free=0.196)  # 205: occ 0.196, not < 0.196
    base = ("task:\n  horizon: 5.0\n  map: {{file: map.yaml{u}}}\n"
            "  workspace: {{box: {{lower: [-5, -5], upper: [8, 6]}}}}\n"
            "  start: {{center: [-3, -3], radius: 0.2}}\n"
            "  target: {{center: [-3, 3], radius: 0.2}}\n"
            "  min_radius: 0.05\nsystem:\n  plant: single_integrator\n")  # fmt: skip
    occ = load_spec_text(base.format(u=""), base=tmp_path).task.grid_map
    free = load_spec_text(base.format(u=", unknown: free"), base=tmp_path).task.grid_map
    assert occ.occupied().tolist() == [[True, True, False]]
    assert free.occupied().tolist() == [[True, False, False]]
    assert occ.cells == free.cells == (1, 1, 1)
    # nav2's map_saver writes free_thresh 0.25: there its unknown grey 205 reads as free
    write_map_yaml(tmp_path, "m.pgm", res=1.0, free=0.25)
    occ = load_spec_text(base.format(u=""), base=tmp_path).task.grid_map
    assert occ.occupied().tolist() == [[True, False, False]] and occ.cells == (1, 2, 0)


# ----------------------------------------------------------------------------------------
# The exact cover
@pytest.mark.parametrize("seed", range(12))
def test_merged_boxes_cover_exactly_the_occupied_cells(seed: int) -> None:
    rng = np.random.default_rng(seed)
    h, w = rng.integers(1, 40, size=2)
    occ = rng.random((h, w)) < rng.uniform(0.05, 0.95)
    if seed % 3 == 0:  # blocks, as in real maps
        occ = np.kron(occ[: h // 4 + 1, : w // 4 + 1], np.ones((4, 4), bool))[:h, :w]
    boxes = merge_cells(occ)
    cnt = cover(boxes, occ.shape)
    assert cnt.max(initial=0) <= 1, "boxes overlap"
    np.testing.assert_array_equal(cnt == 1, occ)
    assert (boxes[:, 0] < boxes[:, 2]).all() and (boxes[:, 1] < boxes[:, 3]).all()
    # independent check cell by cell: every occupied cell in exactly one box, no free cell in any
    for r, c in itertools.product(range(h), range(w)):
        inside = (boxes[:, 0] <= r) & (r < boxes[:, 2]) & (boxes[:, 1] <= c) & (c < boxes[:, 3])
        assert inside.sum() == int(occ[r, c])


def test_edge_cases_of_the_merge() -> None:
    assert merge_cells(np.zeros((3, 4), bool)).shape == (0, 4)
    assert merge_cells(np.ones((3, 4), bool)).tolist() == [[0, 0, 3, 4]]
    assert merge_cells(np.eye(3, dtype=bool)).tolist() == [[0, 0, 1, 1], [1, 1, 2, 2], [2, 2, 3, 3]]
    with pytest.raises(ValueError):
        merge_cells(np.zeros(3, bool))


@pytest.mark.parametrize("family", ["warehouse", "office"])
def test_generated_maps_merge_exactly_and_the_loader_keeps_the_cells(family, tmp_path) -> None:
    world = getattr(MW, family)(seed=1)
    MW.write_map(world, tmp_path)
    (tmp_path / "s.yaml").write_text(spec_on(f"{family}.yaml", world.start, world.target, 0.3))
    grid = load_spec(tmp_path / "s.yaml").task.grid_map
    unknown = world.pixels == MW.UNKNOWN_PX
    np.testing.assert_array_equal(grid.occupied(), world.occupied | unknown)
    assert cover(grid.boxes, grid.shape).max() == 1
    if family == "warehouse":
        assert 1000 <= grid.count <= 3000
    # in the map frame: every box's corners on the cell lattice, inside the map's extent
    lower, upper = grid.box_bounds
    x0, y0 = grid.lower_corner
    x1, y1 = grid.upper_corner
    assert (lower >= [x0, y0]).all() and (upper <= [x1 + 1e-9, y1 + 1e-9]).all()
    k = np.abs((lower - [x0, y0]) / grid.resolution - np.rint((lower - [x0, y0]) / grid.resolution))
    assert k.max() < 1e-6


def test_inflation_against_brute_force() -> None:
    rng = np.random.default_rng(5)
    occ = rng.random((17, 23)) < 0.04
    res = 0.1
    occ_cells = np.argwhere(occ)
    for inflate in (0.0, 0.03, 0.1, 0.15, 0.25, 0.3):
        got = inflate_cells(occ, inflate, res)
        want = occ.copy()
        if inflate > 0:
            for r, c in itertools.product(range(17), range(23)):
                dr = np.maximum(np.abs(occ_cells[:, 0] - r) - 1, 0)
                dc = np.maximum(np.abs(occ_cells[:, 1] - c) - 1, 0)
                want[r, c] |= bool((res * np.hypot(dr, dc) < inflate).any())
        np.testing.assert_array_equal(got, want, err_msg=f"inflate {inflate}")
    # the grown cells contain every point within `inflate` of an occupied cell (sampled)
    got = inflate_cells(occ, 0.25, res)
    pts = rng.uniform([0, 0], [2.3, 1.7], size=(4000, 2))  # (x, y) with row = y / res here
    cells = np.floor(pts / res).astype(int)
    near = np.zeros(len(pts), bool)
    for r, c in occ_cells:
        q = np.abs(pts - [(c + 0.5) * res, (r + 0.5) * res]) - res / 2
        near |= np.linalg.norm(np.maximum(q, 0), axis=1) <= 0.25
    assert got[cells[near, 1], cells[near, 0]].all()


# ----------------------------------------------------------------------------------------
# The hash and the embedded form
def test_specs_without_a_map_keep_their_hash_and_canonical_form() -> None:
    for name, sha in HASHES.items():
        spec = load_spec(ROOT / "specs" / name)
        assert spec_sha256(spec) == sha, name
        assert "map" not in spec_to_dict(spec)["task"]


@pytest.fixture()
def office_dir(tmp_path: Path) -> Path:
    world = MW.office(rows=100, cols=160, seed=2)
    MW.write_map(world, tmp_path / "maps")
    (tmp_path / "s.yaml").write_text(spec_on("maps/office.yaml", world.start, world.target, 0.3))
    return tmp_path


def test_the_map_bytes_policy_and_inflation_are_part_of_the_hash(office_dir: Path) -> None:
    spec = load_spec(office_dir / "s.yaml")
    sha = spec_sha256(spec)
    assert spec_sha256(load_spec(office_dir / "s.yaml")) == sha  # deterministic
    # a comment in the map YAML: other bytes, the same cells, another hash
    yml = office_dir / "maps/office.yaml"
    yml.write_text(yml.read_text() + "# edited\n")
    sha2 = spec_sha256(load_spec(office_dir / "s.yaml"))
    assert sha2 != sha
    # one free pixel a shade darker (still free): the image's bytes, and so the hash, change
    img = office_dir / "maps/office.pgm"
    raw = bytearray(img.read_bytes())
    k = raw.rindex(bytes([MW.FREE_PX]))
    raw[k] = MW.FREE_PX - 1
    img.write_bytes(bytes(raw))
    spec3 = load_spec(office_dir / "s.yaml")
    assert spec_sha256(spec3) != sha2
    np.testing.assert_array_equal(spec3.task.grid_map.boxes, spec.task.grid_map.boxes)
    text = "name: s\n" + (office_dir / "s.yaml").read_text()  # t.yaml under s.yaml's name
    for change in (", unknown: free", ", inflate: 0.05"):
        (office_dir / "t.yaml").write_text(text.replace("maps/office.yaml", "maps/office.yaml"
                                                        + change))  # fmt: skip
        assert spec_sha256(load_spec(office_dir / "t.yaml")) != spec_sha256(spec3)
    # the map's extent written out as the workspace: the default, so the same hash
    ws = spec3.task.workspace.box
    (office_dir / "t.yaml").write_text(text.replace(
        "  start:", f"  workspace: {{box: {{lower: {list(ws.lower)}, upper: {list(ws.upper)}}}}}\n"
        "  start:"))  # fmt: skip
    assert spec_sha256(load_spec(office_dir / "t.yaml")) == spec_sha256(spec3)


def test_the_embedded_spec_needs_no_map_file(office_dir: Path) -> None:
    spec = load_spec(office_dir / "s.yaml")
    data = spec_to_dict(spec)
    resolved = data["task"]["map"]["resolved"]
    assert len(resolved["yaml_sha256"]) == 64 and len(resolved["image_sha256"]) == 64
    assert len(resolved["boxes"]) == spec.task.grid_map.count
    for p in (office_dir / "maps").iterdir():
        p.unlink()
    again = spec_from_dict(data)
    assert again == spec and spec_sha256(again) == spec_sha256(spec)
    assert again.task.workspace == spec.task.workspace
    # a resolved map the user writes is not a spec field; one missing from embedded data is
    with pytest.raises(SpecError, match="resolved"):
        load_spec_text(spec_to_yaml_text(data), base=office_dir)
    del data["task"]["map"]["resolved"]
    with pytest.raises(SpecError, match="no resolved map"):
        spec_from_dict(data)
    bad = spec_to_dict(spec)
    bad["task"]["map"]["resolved"]["boxes"][0] = [0, 0, 0, 5]
    with pytest.raises(SpecError, match="task.map.resolved"):
        spec_from_dict(bad)


def spec_to_yaml_text(data: dict) -> str:
    import yaml

    return yaml.safe_dump(data)


# ----------------------------------------------------------------------------------------
# Geometry and checks
def test_map_boxes_follow_the_users_obstacles(office_dir: Path) -> None:
    text = (office_dir / "s.yaml").read_text().replace(
        "system:", "  obstacles:\n    - name: walker\n"
        "      ball: {center: [2.5, 1.5], radius: 0.2}\n"
        "      motion: {linear: {velocity: [0.1, 0.0]}}\n    - ball: {center: [4.0, 1.5], "
        "radius: 0.1}\nsystem:")  # fmt: skip
    (office_dir / "s.yaml").write_text(text)
    spec = load_spec(office_dir / "s.yaml")
    obs = Obstacles.from_task(spec.task)
    k = spec.task.grid_map.count
    assert obs.count == 2 + k
    assert obs.names[:3] == ("walker", "obstacle-1", "map-0") and obs.names[-1] == f"map-{k - 1}"
    assert spec.task.obstacle_name(2) == "map-0"
    lower, upper = spec.task.grid_map.box_bounds
    np.testing.assert_allclose(obs.center[2:], (lower + upper) / 2)
    assert obs.is_box[2:].all() and not obs.velocity[2:].any()
    # a point inside an occupied cell has negative distance to its box; a free cell's centre not
    grid = spec.task.grid_map
    occ = grid.occupied()
    r, c = np.argwhere(occ)[len(np.argwhere(occ)) // 2]
    x, y = grid.cell_center(int(r), int(c))
    assert obs.signed_distance(np.array([[x, y]]), np.array([0.0]))[0, 2:].min() < 0
    r, c = np.argwhere(~occ)[0]
    x, y = grid.cell_center(int(r), int(c))
    assert obs.signed_distance(np.array([[x, y]]), np.array([0.0]))[0, 2:].min() > 0
    # the workspace defaults to the map's extent
    ws = spec.task.workspace.box
    assert tuple(ws.lower) == grid.lower_corner and tuple(ws.upper) == grid.upper_corner


def test_start_in_an_occupied_cell_names_the_cell(tmp_path: Path) -> None:
    px = np.full((10, 20), MW.FREE_PX, np.uint8)
    px[4, 7] = MW.OCC_PX  # row 4 from the top, column 7: x in [0.7, 0.8], y in [0.5, 0.6]
    Image.fromarray(px).save(tmp_path / "m.pgm")
    write_map_yaml(tmp_path, "m.pgm")
    (tmp_path / "s.yaml").write_text(spec_on("map.yaml", start=(0.75, 0.3), target=(1.5, 0.5),
                                             radius=0.25))  # fmt: skip
    with pytest.raises(SpecError) as info:
        load_spec(tmp_path / "s.yaml")
    msg = str(info.value)
    assert "task.start" in msg and "free space" in msg
    assert "row 4, column 7" in msg and "(0.75, 0.55) m in the map frame" in msg
    # the target ball at the horizon, too
    (tmp_path / "s.yaml").write_text(spec_on("map.yaml", start=(0.3, 0.3), target=(0.75, 0.55),
                                             radius=0.1))  # fmt: skip
    with pytest.raises(SpecError, match=r"task.target: ball is not in the map's free space"):
        load_spec(tmp_path / "s.yaml")


def test_workspace_is_required_without_a_map_and_maps_are_2d(tmp_path: Path) -> None:
    text = ("task:\n  horizon: 5.0\n  start: {center: [0.5, 0.5], radius: 0.2}\n"
            "  target: {center: [1.5, 0.5], radius: 0.2}\n  min_radius: 0.05\n"
            "system:\n  plant: single_integrator\n")  # fmt: skip
    with pytest.raises(SpecError, match="task.workspace: required field is missing"):
        load_spec_text(text)
    Image.fromarray(np.full((5, 5), 254, np.uint8)).save(tmp_path / "m.pgm")
    write_map_yaml(tmp_path, "m.pgm")
    text3 = spec_on("map.yaml").replace("[0.5, 0.5]", "[0.2, 0.2, 0.2]").replace(
        "[1.5, 0.5]", "[0.3, 0.3, 0.2]")  # fmt: skip
    with pytest.raises(SpecError, match="an occupancy-grid map is 2-D"):
        load_spec_text(text3, base=tmp_path)


def test_a_user_obstacle_may_not_take_a_map_box_name(office_dir: Path) -> None:
    text = (office_dir / "s.yaml").read_text().replace(
        "system:", "  obstacles:\n    - name: map-0\n      ball: {center: [2.5, 1.5], "
        "radius: 0.1}\nsystem:")  # fmt: skip
    (office_dir / "s.yaml").write_text(text)
    with pytest.raises(SpecError, match=r"task.obstacles\[0\].name: 'map-0' is the name of a box"):
        load_spec(office_dir / "s.yaml")


# ----------------------------------------------------------------------------------------
# Bad map files: exit 2, with the file, the line and the field
BAD_YAML = {
    "missing-resolution": ("image: m.pgm\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\n"
                           "free_thresh: 0.25\n", "map.yaml: resolution: required"),
    "zero-resolution": ("image: m.pgm\nresolution: 0\norigin: [0, 0, 0]\nnegate: 0\n"
                        "occupied_thresh: 0.65\nfree_thresh: 0.25\n",
                        "map.yaml:2: resolution: must be > 0"),
    "bad-origin": ("image: m.pgm\nresolution: 0.1\norigin: [0, 0]\nnegate: 0\n"
                   "occupied_thresh: 0.65\nfree_thresh: 0.25\n", "map.yaml:3: origin: must be"),
    "yaw": ("image: m.pgm\nresolution: 0.1\norigin: [0, 0, 0.5]\nnegate: 0\n"
            "occupied_thresh: 0.65\nfree_thresh: 0.25\n", "map.yaml:3: origin: yaw is 0.5 rad"),
    "thresholds": ("image: m.pgm\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: 0\n"
                   "occupied_thresh: 0.2\nfree_thresh: 0.6\n",
                   "map.yaml:6: free_thresh: must be < occupied_thresh"),
    "threshold-range": ("image: m.pgm\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: 0\n"
                        "occupied_thresh: 1.5\nfree_thresh: 0.25\n",
                        "map.yaml:5: occupied_thresh: must be in [0, 1]"),
    "mode": ("image: m.pgm\nmode: fancy\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: 0\n"
             "occupied_thresh: 0.65\nfree_thresh: 0.25\n", "map.yaml:2: mode: must be one of"),
    "negate": ("image: m.pgm\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: maybe\n"
               "occupied_thresh: 0.65\nfree_thresh: 0.25\n", "map.yaml:4: negate: must be 0 or 1"),
    "no-image-file": ("image: none.pgm\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: 0\n"
                      "occupied_thresh: 0.65\nfree_thresh: 0.25\n",
                      "map.yaml:1: image: no such map image file"),
    "not-a-mapping": ("- 1\n- 2\n", "map.yaml:1: a map's YAML file must be a mapping"),
    "invalid-yaml": ("image: [m.pgm\n", "map.yaml:2: invalid YAML"),
    "empty": ("", "map.yaml: is empty"),
}  # fmt: skip


@pytest.mark.parametrize("case", sorted(BAD_YAML))
def test_bad_map_yaml_is_a_spec_error_with_file_line_and_field(tmp_path: Path, case: str) -> None:
    Image.fromarray(np.full((5, 5), 254, np.uint8)).save(tmp_path / "m.pgm")
    text, want = BAD_YAML[case]
    (tmp_path / "map.yaml").write_text(text)
    (tmp_path / "s.yaml").write_text(spec_on("map.yaml"))
    with pytest.raises(SpecError) as info:
        load_spec(tmp_path / "s.yaml")
    assert want in str(info.value), str(info.value)
    assert str(tmp_path / "map.yaml") in str(info.value)


@pytest.mark.parametrize("case", ["truncated", "garbage", "empty", "directory"])
def test_corrupt_images_are_spec_errors(tmp_path: Path, case: str) -> None:
    write_map_yaml(tmp_path, "m.pgm")
    img = tmp_path / "m.pgm"
    if case == "truncated":
        img.write_bytes(b"P5\n20 20\n255\n" + bytes(50))
    elif case == "garbage":
        img.write_bytes(b"this is not an image at all")
    elif case == "empty":
        img.write_bytes(b"")
    else:
        img.mkdir()
    (tmp_path / "s.yaml").write_text(spec_on("map.yaml"))
    with pytest.raises(SpecError) as info:
        load_spec(tmp_path / "s.yaml")
    msg = str(info.value)
    assert f"{tmp_path / 'map.yaml'}:1: image:" in msg and "m.pgm" in msg, msg


def test_missing_map_file_names_the_spec_field(tmp_path: Path) -> None:
    (tmp_path / "s.yaml").write_text(spec_on("maps/none.yaml"))
    with pytest.raises(SpecError) as info:
        load_spec(tmp_path / "s.yaml")
    assert f"{tmp_path / 's.yaml'}:3: task.map.file: no such map YAML file" in str(info.value)


def test_cli_validate_exits_2_on_a_bad_map(tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from pinstt_cli.cli import app

    (tmp_path / "map.yaml").write_text(BAD_YAML["yaw"][0])
    Image.fromarray(np.full((5, 5), 254, np.uint8)).save(tmp_path / "m.pgm")
    (tmp_path / "s.yaml").write_text(spec_on("map.yaml"))
    res = CliRunner().invoke(app, ["validate", str(tmp_path / "s.yaml")])
    assert res.exit_code == 2
    assert "origin: yaw is 0.5 rad" in res.output.replace("\n", "")


def test_map_frame_cells(tmp_path: Path) -> None:
    px = np.full((4, 6), MW.FREE_PX, np.uint8)
    px[0, 0] = px[3, 5] = MW.OCC_PX
    Image.fromarray(px).save(tmp_path / "m.pgm")
    write_map_yaml(tmp_path, "m.pgm", res=0.5, ox=-1.0, oy=2.0)
    (tmp_path / "s.yaml").write_text(spec_on("map.yaml", (0.0, 3.0), (0.5, 3.0), 0.2))
    grid = load_spec(tmp_path / "s.yaml").task.grid_map
    lower, upper = grid.box_bounds
    # row 0 is the top: the top-left cell spans x [-1, -0.5], y [3.5, 4]
    assert sorted(map(tuple, np.hstack([lower, upper]).tolist())) == [
        (-1.0, 3.5, -0.5, 4.0), (1.5, 2.0, 2.0, 2.5)]  # fmt: skip
    assert grid.cell_of(-0.9, 3.9) == (0, 0) and grid.cell_of(1.9, 2.1) == (3, 5)
    assert grid.cell_center(3, 5) == (1.75, 2.25)
    assert math.isclose(grid.upper_corner[0], 2.0) and math.isclose(grid.upper_corner[1], 4.0)
