"""Fleets, reviewed for soundness: what must never come out "certified"."""

from __future__ import annotations

import functools
import json
import math
from pathlib import Path

import pytest
from test_fleet import _fleet_yaml, _straight_fleet

from pinstt_cli.errors import ArtifactError
from pinstt_cli.proof.certificate import load_certificate
from pinstt_cli.proof.certificate_fields import payload_sha256
from pinstt_cli.proof.verification import verify as verify_fleet  # the one path, A >= 1
from pinstt_cli.spec import load_spec_text
from pinstt_cli.tube import FleetTube

_AGENTS = [([-5, 1], [5, 1], 0.3), ([5, -4], [-5, -4], 0.3)]
_WALL = "  obstacles:\n    - {name: wall, box: {lower: [-0.5, 0.0], upper: [0.5, 2.0]}}\n"
_FLEETS = {"two": _AGENTS, "three": [*_AGENTS, ([5, 4], [-5, 4], 0.3)]}


@functools.cache
def _proved(fleet: str = "two") -> str:
    """The certificate (JSON) of the straight fleet of _FLEETS[fleet], proved once per
    process for the tests that each edit their own copy of it (json.loads gives a fresh one)."""
    return verify_fleet(_straight_fleet(load_spec_text(_fleet_yaml(_FLEETS[fleet])))).to_json()


def test_a_fleet_of_tubes_for_other_agent_specs_is_refused() -> None:
    # fleet Y puts a wall across a0's straight line; X has none. X's tubes are certified for
    # X's agents, so a FleetTube of Y's spec holding them must not be certified for Y (each
    # agent's tube was proved against its own embedded spec, not against Y's agents)
    x = load_spec_text(_fleet_yaml(_AGENTS))
    y = load_spec_text(_fleet_yaml(_AGENTS).replace("  agents:", _WALL + "  agents:"))
    fx, fy = _straight_fleet(x), _straight_fleet(y)
    assert verify_fleet(fx).status == "certified"
    assert verify_fleet(fy).status == "violated"  # a0 crosses the wall
    with pytest.raises(ArtifactError, match="agent a0"):
        verify_fleet(FleetTube(y, fx.tubes, {}))
    # the agents' tubes swapped: a0 holds a1's tube (its start and target), and back
    with pytest.raises(ArtifactError, match="agent a0"):
        verify_fleet(FleetTube(x, (fx.tubes[1], fx.tubes[0]), {}))
    with pytest.raises(ArtifactError, match="2 agents"):
        verify_fleet(FleetTube(x, fx.tubes[:1], {}))


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("unproved_pieces", [[1.0]]),
        ("unproved_pieces", [["a", "b"]]),
        ("settings", [1, 2]),
        ("settings", "ab"),
        ("horizon", math.inf),  # written as 1e999: parses as inf, is not canonical JSON
    ],
)
def test_a_malformed_fleet_certificate_is_an_artifact_error(
    tmp_path: Path, field: str, value: object
) -> None:
    # a damaged file is refused as a bad artifact (exit 2), never a crash with a traceback
    data = json.loads(_proved())  # the straight fleet's certificate, damaged below
    data[field] = value
    if not (isinstance(value, float) and math.isinf(value)):
        data["payload_sha256"] = payload_sha256(data)
    path = tmp_path / "certificate.json"
    path.write_text(json.dumps(data).replace("Infinity", "1e999"), encoding="utf-8")
    with pytest.raises(ArtifactError, match="invalid certificate"):
        load_certificate(path)


def test_the_report_shows_no_proved_pairs_from_another_fleets_certificate() -> None:
    # fleet X's certificate next to fleet Z (X with a separation of 0.5): the report says
    # "not certified for this tube"; its Separation section must not list X's pairs as
    # "proved" with their proved margins as if they were Z's
    from pinstt_cli.outputs.report import build_report
    from pinstt_cli.proof.certificate import certificate_mismatch

    fx = _straight_fleet(load_spec_text(_fleet_yaml(_AGENTS)))
    fz = _straight_fleet(load_spec_text(_fleet_yaml(_AGENTS, sep=0.5)))
    cert = verify_fleet(fx)
    why = certificate_mismatch(cert, fz)
    assert why is not None
    rep = build_report(fz.spec, tube=fz, certificate=cert.to_dict(), certificate_problem=why,
                       figures=False)  # fmt: skip
    (sep,) = [s for s in rep.sections if s.title == "Separation"]
    cells = [cell for t in sep.tables for row in t.rows for cell in row]
    assert "proved" not in cells
    assert not any("proved" in h for t in sep.tables for h in t.headers)
    assert not rep.ok


def _rewritten(tmp_path: Path, data: dict) -> Path:
    data["payload_sha256"] = payload_sha256(data)  # a consistent checksum: edited, not damaged
    path = tmp_path / "certificate.json"
    path.write_text(json.dumps(data), encoding="utf-8")
    return path


@pytest.mark.parametrize("edit", ["pair unproved", "agent inconclusive", "no pairs", "pairs"])
def test_a_certified_fleet_certificate_must_agree_with_its_parts(tmp_path: Path, edit: str) -> None:
    data = json.loads(_proved("three"))  # three straight agents' certificate, edited below
    assert data["status"] == "certified"
    if edit == "pair unproved":
        data["constraints"][1]["status"] = "unproved"
    elif edit == "agent inconclusive":
        data["agent_certificates"][2]["status"] = "inconclusive"
    elif edit == "no pairs":
        data["constraints"] = []
    else:  # a pair named twice, another missing
        data["constraints"][2] = data["constraints"][0]
    with pytest.raises(ArtifactError, match="invalid certificate"):
        load_certificate(_rewritten(tmp_path, data))


def test_an_agent_certificate_of_another_tube_does_not_vouch_for_the_fleet(
    tmp_path: Path,
) -> None:
    # the fleet certificate of X with agent a0's certificate taken from another fleet X'
    # (a0's tube slightly different, certified too): it is not X's certificate
    from pinstt_cli.proof.certificate import certificate_mismatch

    fx = _straight_fleet(load_spec_text(_fleet_yaml(_AGENTS)))
    t0 = fx.tubes[0]
    ws = list(t0.weights)
    ws[-1] = ws[-1].copy()
    ws[-1][0, 0] = 1e-3
    other = FleetTube(fx.spec, (type(t0)(t0.spec, tuple(ws), t0.biases, t0.activation, {}),
                                fx.tubes[1]), {})  # fmt: skip
    cx, co = verify_fleet(fx), verify_fleet(other)
    assert cx.certified and co.certified
    assert certificate_mismatch(cx, fx) is None
    data = json.loads(cx.to_json())
    data["agent_certificates"][0] = json.loads(co.to_json())["agent_certificates"][0]
    cert = load_certificate(_rewritten(tmp_path, data))
    assert "agent a0" in (certificate_mismatch(cert, fx) or "")


def test_a_fleet_certificate_file_holds_no_clock_reading(trained) -> None:
    """The same fleet proved twice gives the same bytes: its time stays in memory (printed,
    run.json); a file written with ``elapsed_s`` (older) loads and keeps it."""
    import dataclasses
    import json

    from pinstt_cli.proof.certificate import FleetCertificate

    cert = trained("fleet-swap-8").certificate
    assert isinstance(cert, FleetCertificate) and cert.elapsed_s is not None
    later = dataclasses.replace(cert, elapsed_s=cert.elapsed_s + 1.0)
    assert later.to_json() == cert.to_json() and "elapsed_s" not in json.loads(cert.to_json())
    old = json.loads(cert.to_json())
    old.pop("payload_sha256")
    old["elapsed_s"] = 0.25
    back = FleetCertificate._from_dict(old)
    assert back.elapsed_s == 0.25 and json.loads(back.to_json())["elapsed_s"] == 0.25
