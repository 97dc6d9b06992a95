"""Maps end to end: a route through a generated warehouse, `pinstt run` on a map (the report's
figures and tables, the MCAP's foxglove.Grid), reruns when the image changes, and the rule for
every scene: name a handful of obstacles, never hundreds.
"""

from __future__ import annotations

import base64
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from bench_helpers import load_benchmark
from typer.testing import CliRunner

from pinstt_cli.cli import app
from pinstt_cli.outputs.labels import MOST, is_map_box, labelled, summarize_constraints
from pinstt_cli.pipeline import STAGES, run_pipeline
from pinstt_cli.spec import load_spec, spec_sha256

ROOT = Path(__file__).resolve().parents[1]


MW = load_benchmark("map_worlds")


# ----------------------------------------------------------------------------------------
# The labelling rule
def _con(name: str, margin: float, status: str = "proved", kind: str = "obstacle") -> dict:
    return {"name": name, "kind": kind, "min_margin": margin, "sampled_margin": margin + 0.1,
            "worst_time": 1.0, "status": status}  # fmt: skip


def test_a_map_is_one_row_and_many_obstacles_a_handful() -> None:
    cons = [_con("workspace", 1.0, kind="workspace"), _con("radius", 0.5, kind="radius")]
    cons += [_con(f"obstacle:o{k}", 1.0 + k) for k in range(30)]
    cons += [_con(f"obstacle:map-{k}", 0.5 + k / 100) for k in range(500)]
    cons[40]["min_margin"] = 0.01  # map-8 is the nearest box
    cons[20]["status"] = "violated"  # o18: failing, always shown
    cons += [_con("start", 0.0, kind="start"), _con("target", 0.0, kind="target")]
    rows = summarize_constraints(cons, map_boxes=500)
    names = [r["name"] for r in rows]
    assert names[:2] == ["workspace", "radius"] and names[-2:] == ["start", "target"]
    shown = [n for n in names if n.startswith("obstacle:")]
    assert len(shown) == MOST and "obstacle:o18" in shown and "obstacle:o0" in shown
    rest = next(r for r in rows if r["name"].startswith("22 other obstacles"))
    # shown: o18 (failing) and o0 ... o6; the lowest of the rest is o7
    assert rest["count"] == 22 and rest["min_margin"] == 8.0 and rest["name"].endswith("o7")
    box = next(r for r in rows if r["name"].startswith("map: 500 boxes"))
    assert box["min_margin"] == 0.01 and box["name"].endswith("nearest map-8")
    assert box["status"] == "proved" and box["count"] == 500
    assert len(rows) == 2 + MOST + 2 + 2
    # few obstacles and no map: every row, unchanged
    few = cons[:6] + cons[-2:]
    assert [r["name"] for r in summarize_constraints(few)] == [c["name"] for c in few]
    # without a map, obstacles called map-<k> are the user's
    assert not is_map_box("obstacle:map-3", 0) and is_map_box("obstacle:map-3", 4)
    assert not is_map_box("map-4", 4) and not is_map_box("map-x", 4)


def test_labels_name_a_handful() -> None:
    assert labelled(["a", "b"], [False, True]) == [0, 1]
    names = [f"o{k}" for k in range(40)]
    assert labelled(names, [k % 10 == 0 for k in range(40)]) == [0, 10, 20, 30]
    assert labelled(names, [True] * 40) == []


def test_the_top_view_draws_a_map_as_one_image_and_labels_a_handful(tmp_path: Path) -> None:
    from pinstt_cli.outputs.figures import overview

    world = MW.warehouse(120, 120, 0.05, seed=1, aisle=1.2, shelf=0.6)
    MW.write_map(world, tmp_path)
    obstacles = "".join(
        f"    - ball: {{center: [{1.0 + 0.2 * k:.2f}, 0.35], radius: 0.05}}\n" for k in range(20)
    )
    text = MW.spec_text(world, "warehouse.yaml", radius=0.2, obstacles=obstacles)
    (tmp_path / "s.yaml").write_text(text)
    spec = load_spec(tmp_path / "s.yaml")
    assert spec.task.grid_map.count > 100
    fig = overview(spec, None, None)
    top = fig.axes[1]
    assert len(top.images) == 1  # the map
    image = top.images[0].get_array()
    assert image.shape[:2] == spec.task.grid_map.shape
    np.testing.assert_array_equal(image[..., 3] > 0, spec.task.grid_map.occupied())
    assert len(top.patches) <= 20 + 2 + 5  # the user's obstacles, S, T: no map boxes
    assert len(top.texts) <= MOST + 2  # no labels on 20 static obstacles (S and T only)
    space_time = fig.axes[0]
    assert len(space_time.collections) <= 5  # the floor (map, 20 footprints): two collections


# ----------------------------------------------------------------------------------------
# A route through a generated warehouse
@pytest.mark.slow
def test_a_route_through_a_generated_warehouse_trains_and_certifies(tmp_path: Path) -> None:
    from pinstt_cli.learn.training import train
    from pinstt_cli.proof.verification import verify

    world = MW.warehouse(200, 200, 0.05, seed=2, aisle=1.2, shelf=1.0)  # 3 shelf rows, blocked
    MW.write_map(world, tmp_path / "maps", fmt="png")
    (tmp_path / "s.yaml").write_text(MW.spec_text(world, "maps/warehouse.yaml"))
    spec = load_spec(tmp_path / "s.yaml")
    assert spec.task.grid_map.count > 200
    result = train(spec)
    assert result.converged and result.verified == "certified"
    assert "grid" in result.route["method"] and result.route["candidates"] >= 1, result.route
    assert result.attempts[-1]["route"].startswith("route ")  # trained from a found route
    # a grid map plans first: no straight-line attempt before the route (training.py)
    assert result.attempts[0]["route"].startswith("route "), result.attempts
    cert = verify(result.tube)
    assert cert.status == "certified"
    names = {c.name for c in cert.constraints}
    assert f"obstacle:map-{spec.task.grid_map.count - 1}" in names
    # the tube's centre stays out of every occupied cell, densely
    t = np.linspace(0.0, spec.task.horizon, 4001)
    c, r = result.tube.evaluate(t)
    grid = spec.task.grid_map
    cells = [grid.cell_of(float(x), float(y)) for x, y in c]
    occ = grid.occupied()
    assert not any(occ[row, col] for row, col in cells)


# ----------------------------------------------------------------------------------------
# pinstt run on a map
@pytest.fixture(scope="module")
def map_run(tmp_path_factory: pytest.TempPathFactory):
    base = tmp_path_factory.mktemp("maprun")
    world = MW.office(100, 160, 0.05, seed=5)
    MW.write_map(world, base / "maps")
    walker = ("    - name: walker\n      ball: {center: [7.0, 2.5], radius: 0.2}\n"
              "      motion: {linear: {velocity: [-0.3, 0.0]}}\n")  # fmt: skip
    text = MW.spec_text(world, "maps/office.yaml", obstacles=walker, name="office")
    text = text.replace("system:", "simulation: {dt: 0.01}\nsystem:")
    (base / "office.yaml").write_text(text)
    # the figures (the map drawn as one image), not the animation: no test here reads a GIF
    record = run_pipeline(base / "office.yaml", base / "run", animate=False, log=lambda _: None)
    return base, record


def test_pinstt_run_on_a_map_writes_every_artifact(map_run) -> None:
    base, record = map_run
    assert record.ok, [s.__dict__ for s in record.stages]
    run = base / "run"
    cert = json.loads((run / "certificate.json").read_text())
    assert cert["status"] == "certified"
    md = (run / "report.md").read_text()
    spec = load_spec(base / "office.yaml")
    k = spec.task.grid_map.count
    assert f"map: {k} boxes, nearest map-" in md
    assert "| obstacle:map-" not in md  # no row per box
    assert "| map | maps/office.yaml (office.pgm)" in md
    assert (run / "figures/overview.png").stat().st_size > 10_000


def test_the_log_holds_the_map_as_a_foxglove_grid(map_run) -> None:
    from mcap.reader import make_reader

    base, _ = map_run
    grid = load_spec(base / "office.yaml").task.grid_map
    topics, msg_grid, scene = {}, None, None
    with open(base / "run/rollout.mcap", "rb") as fh:
        reader = make_reader(fh)
        for schema, channel, message in reader.iter_messages():
            topics[channel.topic] = schema.name
            if channel.topic == "/pinstt/map":
                msg_grid = json.loads(message.data)
            elif channel.topic == "/pinstt/scene" and scene is None:
                scene = json.loads(message.data)
    assert topics["/pinstt/map"] == "foxglove.Grid"
    h, w = grid.shape
    assert msg_grid["column_count"] == w and msg_grid["row_stride"] == w
    assert msg_grid["cell_size"] == {"x": grid.resolution, "y": grid.resolution}
    assert msg_grid["pose"]["position"] == {"x": grid.origin[0], "y": grid.origin[1], "z": 0.0}
    data = np.frombuffer(base64.b64decode(msg_grid["data"]), np.uint8).reshape(h, w)
    np.testing.assert_array_equal(data[::-1] == 100, grid.occupied())  # Grid rows from the bottom
    ids = [e["id"] for e in scene["entities"]]
    assert "obstacle/walker" in ids and not any(i.startswith("obstacle/map-") for i in ids)
    import jsonschema

    from pinstt_cli.outputs.foxglove_scene import grid_schema

    jsonschema.validate(msg_grid, grid_schema())


def test_editing_the_map_image_reruns_every_stage(map_run, tmp_path: Path) -> None:
    base, _ = map_run
    work = tmp_path / "w"
    shutil.copytree(base, work, ignore=shutil.ignore_patterns("figures"))
    same = run_pipeline(work / "office.yaml", work / "run", figures=False, log=lambda _: None)
    # unchanged: train, verify and simulate are reused (the report differs: no figures)
    assert {s.name: s.skipped for s in same.stages if s.name != "report"} == {
        name: True for name in STAGES if name != "report"
    }
    before = spec_sha256(load_spec(work / "office.yaml"))
    img = work / "maps/office.pgm"
    raw = bytearray(img.read_bytes())
    raw[raw.rindex(bytes([MW.FREE_PX]))] = MW.OCC_PX  # one more occupied cell, in a corner
    img.write_bytes(bytes(raw))
    assert spec_sha256(load_spec(work / "office.yaml")) != before
    again = run_pipeline(work / "office.yaml", work / "run", figures=False, log=lambda _: None)
    assert {s.name: s.skipped for s in again.stages} == {name: False for name in STAGES}
    assert again.ok


def test_verify_and_validate_print_the_map_as_one_row(map_run) -> None:
    base, _ = map_run
    res = CliRunner().invoke(app, ["verify", str(base / "run/tube.pt"), "-o",
                                   str(base / "cert-again.json")])  # fmt: skip
    assert res.exit_code == 0, res.output
    assert "map: " in res.output and "obstacle:map-1 " not in res.output
    assert res.output.count("\n") < 40
    res = CliRunner().invoke(app, ["validate", str(base / "office.yaml")])
    assert res.exit_code == 0 and "+ map (" in res.output


def test_the_example_map_spec_is_valid_and_keeps_its_map_in_the_spec_folder() -> None:
    spec = load_spec(ROOT / "specs/slam-office.yaml")
    assert spec.task.grid_map is not None and spec.task.grid_map.count > 100
    assert spec.task.workspace.box is not None  # the map's extent
    assert (ROOT / "specs/maps/office.yaml").is_file() and (
        ROOT / "specs/maps/office.pgm"
    ).is_file()


def test_later_stages_need_no_map_file(map_run, tmp_path: Path) -> None:
    """The checkpoint embeds the merged boxes: verify and simulate run without the map."""
    from pinstt_cli.learn.checkpoint import load_tube

    base, _ = map_run
    shutil.copy(base / "run/tube.pt", tmp_path / "tube.pt")
    tube = load_tube(tmp_path / "tube.pt")
    grid = load_spec(base / "office.yaml").task.grid_map
    assert tube.spec.task.grid_map == grid
    assert spec_sha256(tube.spec) == spec_sha256(load_spec(base / "office.yaml"))
    runner = CliRunner()
    res = runner.invoke(app, ["verify", str(tmp_path / "tube.pt")])
    assert res.exit_code == 0, res.output
    res = runner.invoke(app, ["simulate", str(tmp_path / "tube.pt"), "-o",
                              str(tmp_path / "rollout.mcap")])  # fmt: skip
    assert res.exit_code == 0, res.output
    assert not (tmp_path / "maps").exists()
