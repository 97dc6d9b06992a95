"""Fleets through the whole pipeline (issue 17): pinstt run trains, verifies, simulates and
reports a 2-agent fleet (with the frames' animated GIF, none with --no-animation); the log reads
back as FleetRollouts; simulate --json and report."""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np
import pytest
from figure_helpers import stand_in_png
from PIL import Image
from test_fleet import _straight_fleet
from typer.testing import CliRunner

from pinstt_cli.cli import app
from pinstt_cli.outputs.figures import agents_animation_gif
from pinstt_cli.outputs.figures.style import agent_colour
from pinstt_cli.outputs.mcap_log import read_rollouts
from pinstt_cli.pipeline.artifacts import read_rollouts as read_report_rollouts
from pinstt_cli.spec import load_spec_text

FLEET = """\
name: fleet-pass
task:
  horizon: 4.0
  workspace: {box: {lower: [-8, -8], upper: [8, 8]}}
  min_radius: 0.1
  separation: 0.2
  agents:
    - {name: east, start: {center: [-5, 2], radius: 0.3}, target: {center: [5, 2], radius: 0.4}}
    - {name: west, start: {center: [5, -2], radius: 0.3}, target: {center: [-5, -2], radius: 0.4}}
system: {plant: single_integrator}
simulation: {rollouts: 2, dt: 0.02}
"""


@pytest.fixture(scope="module")
def fleet_run(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("fleet")
    spec = root / "fleet.yaml"
    spec.write_text(FLEET)
    res = CliRunner().invoke(app, ["run", str(spec), "-o", str(root / "run")])
    assert res.exit_code == 0, res.output
    return root / "run"


def test_pinstt_run_on_a_fleet(fleet_run: Path) -> None:
    rec = json.loads((fleet_run / "run.json").read_text())
    assert rec["schema_version"] == 5 and rec["agents"] == ["east", "west"]
    assert [s["status"] for s in rec["stages"]] == ["ok"] * 4
    sim = next(s for s in rec["stages"] if s["name"] == "simulate")["summary"]
    assert sim["agents"] == ["east", "west"] and sim["min_distance"] > 0.2
    md = (fleet_run / "report.md").read_text()
    for part in (
        "## Agents",
        "## Separation",
        "weakest of 1 pairs",
        "east / west",
        "(figures/separation.png)",
        "(figures/overview.png)",
        "2/2 rollouts satisfy",
    ):
        assert part in md, part
    assert (fleet_run / "figures" / "separation.png").is_file()


def test_the_fleet_log_has_every_agent(fleet_run: Path) -> None:
    log = read_rollouts(fleet_run / "rollout.mcap")
    assert log.agents == ["east", "west"] and set(log.agent) == {"east", "west"}
    assert log.metadata["schema_version"] == "6" and log.metadata["separation_m"] == "0.2"
    ids = {e["id"] for _, s in log.scenes for e in s["entities"]}
    assert {"agent/east/tube", "agent/west/tube", "agent/west/robot/1"} <= ids
    fr, meta = read_report_rollouts(fleet_run / "rollout.mcap")
    assert fr.agents == ("east", "west") and fr.count == 2 and fr.all_satisfied
    assert fr.summary()["min_distance"] == log.summary["summary"]["min_distance"]
    east, west = log.agent_rollouts()  # each agent's own, as one robot's log reads
    assert east.summary() == log.summary["agents"][0]["summary"]
    np.testing.assert_array_equal(west.x, fr.agent_rollouts[1].x)
    assert log.run.summary() == fr.summary()
    with pytest.raises(ValueError, match="fleet"):
        _ = log.rollouts  # one robot's reader refuses to mix the agents


def test_simulate_json_and_report_on_a_fleet(fleet_run: Path, tmp_path: Path) -> None:
    out = tmp_path / "r.mcap"
    res = CliRunner().invoke(
        app,
        [
            "simulate",
            str(fleet_run / "tube.pt"),
            "--json",
            "--rollouts",
            "2",
            "--dt",
            "0.02",
            "-o",
            str(out),
        ],
    )
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert doc["agents"] == ["east", "west"] and doc["certificate_status"] == "certified"
    assert len(doc["rollouts"]) == 2 and len(doc["agent_rollouts"]) == 2
    assert doc["rollouts"][0]["closest_agents"] == ["east", "west"]
    assert doc["summary"]["separated_rollouts"] == 2 and doc["summary"]["in_tubes_rollouts"] == 2
    res = CliRunner().invoke(  # the report reads the new log: its text, not its figures
        app,
        ["report", str(fleet_run), "--rollout", str(out), "-o", str(tmp_path / "rep"),
         "--no-figures"],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    assert "2/2 rollouts satisfy the fleet task" in (tmp_path / "rep" / "report.md").read_text()


def _has_colour(frame: Image.Image, hex_colour: str, tol: int = 12) -> bool:
    rgb = np.asarray(frame.convert("RGB"), int)
    want = np.array([int(hex_colour[k : k + 2], 16) for k in (1, 3, 5)])
    return bool((np.abs(rgb - want).max(axis=-1) <= tol).any())


def test_the_fleet_report_has_its_animation(fleet_run: Path) -> None:
    """As one robot's: figures/frames.gif, 40 frames at 10 per second, 550 px wide, every
    agent in its colour, shown and captioned in report.md and report.html."""
    gif = (fleet_run / "figures" / "frames.gif").read_bytes()
    im = Image.open(io.BytesIO(gif))
    assert im.format == "GIF" and im.n_frames == 40 and im.size[0] == 550
    assert im.info["duration"] == 100
    im.seek(20)  # mid-run: both agents' tubes and robots, each in its colour
    assert _has_colour(im, agent_colour(0)) and _has_colour(im, agent_colour(1))
    md = (fleet_run / "report.md").read_text()
    assert "![The fleet at evenly spaced times (animation)](figures/frames.gif)" in md
    assert "*The fleet at evenly spaced times, animated.* Animation of the frames above" in md
    html = (fleet_run / "report.html").read_text()
    assert "data:image/gif;base64," in html and "Animation of the frames above" in html


def test_no_animation_gives_a_fleet_report_without_a_gif(
    fleet_run: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """--no-animation: the frames (a PNG strip, drawn for real) and no GIF anywhere. The other
    figures are built and given their digests (figure_helpers.stand_in_png): the fleet run's
    report renders them for real."""
    stand_in_png(monkeypatch)
    out = tmp_path / "rep"
    res = CliRunner().invoke(app, ["report", str(fleet_run), "--no-animation", "-o", str(out)])
    assert res.exit_code == 0, res.output
    assert (out / "figures" / "frames.png").is_file()
    assert not (out / "figures" / "frames.gif").exists()
    assert ".gif" not in (out / "report.md").read_text()
    assert "data:image/gif" not in (out / "report.html").read_text()


def test_the_agents_figures_take_one_robot_too() -> None:
    """One robot is a fleet of one: the agents' top view and frames draw its Tube and
    Rollouts in agent 0's colour."""
    from sim_helpers import sim_spec, straight_tube

    from pinstt_cli.outputs.figures import agents_frames, agents_top_view, png
    from pinstt_cli.sim.simulation import simulate

    spec = sim_spec()
    tube = straight_tube(spec)
    ro = simulate(tube, rollouts=2, dt=0.05)
    for fig in (agents_top_view(spec, tube, ro), agents_frames(spec, tube, ro, 2)):
        im = Image.open(io.BytesIO(png(fig)))
        assert _has_colour(im, agent_colour(0)) and not _has_colour(im, agent_colour(1))


def test_a_3d_fleet_animation_shows_the_three_projections() -> None:
    """As one robot's 3-D GIF: x-y, x-z and y-z side by side (a moving obstacle among them);
    two frames (the size does not depend on the count), the second at t_c."""
    spec = load_spec_text(
        "task:\n  horizon: 4.0\n  workspace: {box: {lower: [-6, -6, -6], upper: [6, 6, 6]}}\n"
        "  min_radius: 0.1\n  obstacles:\n    - {name: rock, ball: {center: [0, 0, 3], "
        "radius: 0.5}, motion: {oscillate: {axis: 2, amplitude: 1.5, period: 4.0}}}\n  agents:\n"
        "    - {name: a0, start: {center: [-4, 2, 0], radius: 0.3}, "
        "target: {center: [4, 2, 0], radius: 0.3}}\n"
        "    - {name: a1, start: {center: [4, -2, 0], radius: 0.3}, "
        "target: {center: [-4, -2, 0], radius: 0.3}}\nsystem: {plant: single_integrator}\n"
    )
    im = Image.open(io.BytesIO(agents_animation_gif(spec, _straight_fleet(spec), None, count=2)))
    assert im.n_frames == 2 and im.size[0] > 2 * im.size[1] and im.size[0] >= 1000
    im.seek(1)
    assert _has_colour(im, agent_colour(0)) and _has_colour(im, agent_colour(1))


def test_the_fleet_report_has_each_agents_e1_and_controls(fleet_run: Path) -> None:
    """issue 26: a fleet's report shows e_1 and the inputs per agent (small multiples), as one
    robot's shows its own; a panel per agent, titled with its name."""
    md = (fleet_run / "report.md").read_text()
    assert "(figures/e1.png)" in md and "(figures/controls.png)" in md
    assert "One panel for each agent" in md
    for key in ("e1", "controls"):
        im = Image.open(fleet_run / "figures" / f"{key}.png")
        assert im.format == "PNG"
        assert _has_colour(im, agent_colour(0)) and _has_colour(im, agent_colour(1))
