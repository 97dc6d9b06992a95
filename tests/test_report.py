"""Report builders: figures and tables from hand-built tubes and synthetic rollouts."""

from __future__ import annotations

import base64
import io
import math
import re
import sys

import numpy as np
import pytest
from PIL import Image

from pinstt_cli.outputs import figures as F
from pinstt_cli.outputs.report import RolloutData, build_report, fmt
from pinstt_cli.spec import spec_from_dict
from pinstt_cli.tube import Tube

FIGURES_2D_DYNAMIC = {"overview", "frames", "tube", "clearance", "loss", "e1", "controls"}


def make_spec(dim: int = 2, moving: bool = True, box_ws: bool = True) -> object:
    lo, hi = [0.0] * dim, [4.0] * dim
    ws = (
        {"box": {"lower": lo, "upper": hi}}
        if box_ws
        else {"ball": {"center": [2.0] * dim, "radius": 3.0}}
    )
    obstacle: dict = {"name": "rock", "ball": {"center": [2.0] + [1.0] * (dim - 1), "radius": 0.3}}
    if moving:
        obstacle["motion"] = {"oscillate": {"axis": 0, "amplitude": 0.5, "period": 2.0}}
    box = {
        "name": "crate",
        "box": {"lower": [3.0] + [0.2] * (dim - 1), "upper": [3.4] + [0.6] * (dim - 1)},
    }
    if dim == 1:
        box = {"name": "crate", "box": {"lower": [1.6], "upper": [1.8]}}
    return spec_from_dict(
        {
            "version": 1,
            "name": f"synthetic-{dim}d",
            "task": {
                "horizon": 2.0,
                "workspace": ws,
                "start": {"center": [0.5] * dim, "radius": 0.3},
                "target": {"center": [3.5] * dim, "radius": 0.3},
                "min_radius": 0.1,
                "obstacles": [obstacle, box],
            },
            "system": {"plant": "single_integrator"},
        }
    )


def straight_tube(spec: object, hidden: int = 4, training: dict | None = None) -> Tube:
    """A tube whose network output is 0: c(t) = (1-s) c_S + s c_T, r likewise (s = t/t_c)."""
    n = spec.dim
    rng = np.random.default_rng(0)
    weights = (rng.normal(size=(hidden, 1)), np.zeros((n + 1, hidden)))
    biases = (rng.normal(size=hidden), np.zeros(n + 1))
    meta = {
        "architecture": {"hidden": [hidden], "output": n + 1, "activation": "tanh"},
        "training": training
        or {
            "converged": True,
            "epochs": 12,
            "wall_time_s": 0.5,
            "optimization_time_s": 0.1,
            "final_loss": 0.0,
            "refinement_rounds": 1,
            "verified": "certified",
            "collocation_points": 65,
            "collocation_extra_points": 3,
            "collocation_spacing": 2.0 / 64,
            "history": {"epoch": [0, 5, 10, 12], "loss": [3.0, 1.0, 0.1, 0.0]},
        },
    }
    return Tube(spec, weights, biases, "tanh", meta)


def synthetic_rollouts(spec: object, tube: Tube, k: int = 2, fail: bool = False) -> RolloutData:
    t = np.linspace(0.0, spec.task.horizon, 201)
    c, r = tube.evaluate(t)
    rng = np.random.default_rng(1)
    offs = rng.uniform(-0.3, 0.3, size=(k, 1, spec.dim))
    y = c[None] + offs * r[None, :, None]
    e1 = np.linalg.norm(y - c[None], axis=2) / r[None]
    u = rng.normal(size=(k, t.size, spec.dim))
    last = np.full(k, t.size - 1)
    sat = np.ones(k, dtype=bool)
    if fail:
        last[-1], sat[-1] = 50, False
    metrics = tuple(
        {
            "rollout": i,
            "satisfied": bool(sat[i]),
            "worst_e1": float(e1[i].max()),
            "min_clearance": 0.4,
            "target_distance": 0.05,
            "effort": 1.5,
            "u_max": 2.0,
            "controller_time": 2e-5,
            "reason": "" if sat[i] else "left the tube at t=0.5s",
        }
        for i in range(k)
    )
    summary = {
        "rollouts": k,
        "satisfied": int(sat.sum()),
        "all_satisfied": bool(sat.all()),
        "worst_e1": float(e1.max()),
        "min_clearance": 0.4,
        "max_target_distance": 0.05,
        "mean_effort": 1.5,
        "u_max": 2.0,
        "controller_time_per_step": 2e-5,
    }
    return RolloutData(t, y, u, e1, last, sat, metrics, summary, "single_integrator", 0.01, "none")


def certificate_for(spec: object, tube: Tube, status: str = "certified") -> dict:
    """A certificate dict whose bounds are the dense minima minus 0.01 (as a verifier's)."""
    t = np.linspace(0.0, spec.task.horizon, 4001)
    curves = F.margin_curves(spec, tube, t)
    cons = []
    for name, y in curves.items():
        kind = name.split(":")[0].split(".")[0]
        cons.append(
            {
                "name": name,
                "kind": kind,
                "obstacle": name.split(":")[1] if ":" in name else None,
                "min_margin": float(y.min()) - 0.01,
                "worst_time": float(t[np.argmin(y)]),
                "status": "proved",
                "sampled_margin": float(y.min()),
            }
        )
    return {
        "schema_version": 1,
        "status": status,
        "spec_sha256": "x",
        "tube_sha256": None,
        "constraints": cons,
        "counterexample": None,
        "unproved_pieces": [],
        "pieces_proved": 64,
        "max_depth_reached": 6,
        "elapsed_s": 0.01,
        "lipschitz": {
            "center_bound": 3.0,
            "radius_bound": 0.1,
            "epsilon": 0.01,
            "eta_hat": -0.02,
            "obstacle_speed_bounds": {"rock": 1.57},
            "condition_holds": False,
            "collocation_points": 65,
            "collocation_source": "tube",
            "checks": [{"name": "obstacle:rock", "holds": False}],
        },
    }


# ----------------------------------------------------------------------------------------
def test_margin_curves_match_closed_form_of_a_straight_tube() -> None:
    spec = make_spec(moving=False)
    tube = straight_tube(spec)
    t = np.linspace(0.0, 2.0, 101)
    s = t / 2.0
    cs, ct = np.array([0.5, 0.5]), np.array([3.5, 3.5])
    c = (1 - s)[:, None] * cs + s[:, None] * ct
    r = np.full_like(t, 0.3)
    curves = F.margin_curves(spec, tube, t)
    rock = np.linalg.norm(c - np.array([2.0, 1.0]), axis=1) - 0.3 - r
    # the box [3, 3.4] x [0.2, 0.6]: Euclidean distance to a box, computed independently
    d = np.maximum(np.maximum(np.array([3.0, 0.2]) - c, c - np.array([3.4, 0.6])), 0.0)
    crate = np.linalg.norm(d, axis=1) - r
    np.testing.assert_allclose(curves["obstacle:rock"], rock, atol=1e-12)
    np.testing.assert_allclose(curves["obstacle:crate"], crate, atol=1e-12)
    np.testing.assert_allclose(curves["workspace.lower[0]"], c[:, 0] - r, atol=1e-12)
    np.testing.assert_allclose(curves["workspace.upper[1]"], 4.0 - c[:, 1] - r, atol=1e-12)
    np.testing.assert_allclose(curves["radius"], r - 0.1, atol=1e-12)


def test_clearance_figure_draws_each_certified_bound() -> None:
    spec = make_spec()
    tube = straight_tube(spec)
    cert = certificate_for(spec, tube)
    fig = F.clearance(spec, tube, cert)
    drawn = {
        round(float(line.get_ydata()[0]), 9)
        for ax in fig.axes
        for line in ax.lines
        if len(set(np.asarray(line.get_ydata(), float))) == 1 and line.get_linestyle() == "--"
    }
    for con in cert["constraints"]:
        if con["kind"] == "obstacle" or con["name"] == "radius":
            assert round(con["min_margin"], 9) in drawn, con["name"]
    ws = min(c["min_margin"] for c in cert["constraints"] if c["kind"] == "workspace")
    assert round(ws, 9) in drawn  # the nearest face's bound


def full_inputs() -> dict:
    """The full report's inputs: a 2-D task with a moving ball, a certificate, three rollouts
    (one failed)."""
    spec = make_spec()
    tube = straight_tube(spec)
    ro = synthetic_rollouts(spec, tube, k=3, fail=True)
    return {"spec": spec, "tube": tube, "certificate": certificate_for(spec, tube), "rollouts": ro}


_REAL_PNG = F.png  # at collection, before any test puts figure_helpers' stand-in in place


def full_report(made_once) -> object:  # noqa: ANN001 - conftest's made_once fixture
    """build_report of :func:`full_inputs` in one process, once per session (every figure and
    the GIF: 2 s of CPU); tests/test_figure_reuse.py compares the fork pool's to it. It is the
    report rendered for real: never made while a test's stand-in renders figures."""

    def make() -> object:
        assert F.png is _REAL_PNG, "the shared full report must be rendered by Agg"
        inputs = full_inputs()
        return build_report(inputs.pop("spec"), workers=1, **inputs)

    return made_once("test_report.full_report", make)


def test_full_report_has_every_figure_and_is_self_contained(made_once) -> None:
    rep = full_report(made_once)
    assert {f.key for f in rep.figures} == FIGURES_2D_DYNAMIC
    html = rep.html()
    for key in FIGURES_2D_DYNAMIC:
        assert f"id='fig-{key}'" in html
    assert "<script" not in html and not re.search(r"(src|href)=['\"]?https?:", html)
    pngs = re.findall(r"data:image/png;base64,([A-Za-z0-9+/=]+)", html)
    assert len(pngs) == len(FIGURES_2D_DYNAMIC)
    assert all(base64.b64decode(p)[:8] == b"\x89PNG\r\n\x1a\n" for p in pngs)
    for p in pngs:  # whole images that decode (a stand-in digest has the signature only)
        with Image.open(io.BytesIO(base64.b64decode(p))) as im:
            im.load()
            assert im.width > 100 and im.height > 100
    assert "data:image/gif;base64," in html
    md = rep.markdown("figures")
    for key in FIGURES_2D_DYNAMIC:
        assert f"(figures/{key}.png)" in md
    assert "(figures/frames.gif)" in md
    # tables: certificate constraints, rollouts (with the failed one), spec
    assert "obstacle:rock" in html and "left the tube at t=0.5s" in html
    assert rep.ok is False  # one rollout failed
    assert "2/3 rollouts satisfy the task" in rep.headline
    assert not rep.missing


def test_report_of_a_spec_alone_says_what_is_missing() -> None:
    spec = make_spec(moving=False)
    rep = build_report(spec, missing=["tube: runs/x/tube.pt not found"])
    assert [f.key for f in rep.figures] == ["overview"]  # the scene still draws
    kinds = sorted(m.split(":")[0] for m in rep.missing)
    assert kinds == ["certificate", "rollouts", "tube"]
    html = rep.html()
    assert "runs/x/tube.pt not found" in html and html.count("Not available") == 3
    assert rep.ok is None
    assert "Missing" in rep.markdown()


def test_headline_and_ok() -> None:
    spec = make_spec()
    tube = straight_tube(spec)
    cert = certificate_for(spec, tube)
    ro = synthetic_rollouts(spec, tube)
    good = build_report(spec, tube=tube, certificate=cert, rollouts=ro, figures=False)
    assert good.ok is True
    assert "certified" in good.headline and "2/2 rollouts" in good.headline
    weakest = min(c["min_margin"] for c in cert["constraints"])
    assert fmt(weakest) in good.headline  # start/target (0 by construction) are not "weakest"
    bad = build_report(spec, tube=tube, certificate={**cert, "status": "violated"}, figures=False)
    assert bad.ok is False and "violated" in bad.headline
    warned = build_report(
        spec, tube=tube, certificate=cert, warnings=["made for another tube"], figures=False
    )
    assert warned.ok is False and "made for another tube" in warned.html()
    untrained = straight_tube(spec, training={"converged": False, "epochs": 5, "history": {}})
    rep = build_report(spec, tube=untrained, figures=False)
    assert rep.ok is False and "NOT converged" in rep.headline
    assert "Training" in rep.html() and not rep.figures


@pytest.mark.parametrize("dim", [1, 3])
def test_other_dimensions_draw(dim: int) -> None:
    spec = make_spec(dim=dim, moving=dim == 1, box_ws=dim == 3)
    tube = straight_tube(spec)
    ro = synthetic_rollouts(spec, tube, k=1)
    fig = F.overview(spec, tube, ro)
    assert F.png(fig)[:4] == b"\x89PNG"
    if "matplotlib.pyplot" in sys.modules:  # figures never register with pyplot
        assert sys.modules["matplotlib.pyplot"].get_fignums() == []
    titles = [ax.get_title() for ax in fig.axes]
    if dim == 3:
        assert {"projection xy", "projection xz", "projection yz"} <= set(titles)
        assert any(getattr(ax, "name", "") == "3d" for ax in fig.axes)
    else:  # position against time: the tube band and both obstacles' bands
        assert titles == ["space-time: tube, obstacles and trajectories"]
        assert len(fig.axes[0].collections) == 3


def test_loss_curve_marks_the_exact_zero() -> None:
    fig = F.loss_curve({"epoch": [0, 1, 2, 3], "loss": [2.0, 1.0, 0.5, 0.0]}, True)
    ax = fig.axes[0]
    (curve,) = [ln for ln in ax.lines if len(ln.get_xdata()) > 2]
    assert list(curve.get_xdata()) == [0, 1, 2]  # log scale: the zero is not a point
    assert any("loss = 0 at epoch 3" in t.get_text() for t in ax.texts)


def test_animation_is_a_gif_with_the_requested_frames() -> None:
    from PIL import Image

    spec = make_spec()
    tube = straight_tube(spec)
    gif = F.animation_gif(spec, tube, synthetic_rollouts(spec, tube), count=7)
    im = Image.open(io.BytesIO(gif))
    assert im.format == "GIF" and im.n_frames == 7


@pytest.mark.parametrize(
    ("value", "text"),
    [
        (None, "—"),
        (math.inf, "∞"),
        (-math.inf, "-∞"),
        (0.0, "0"),
        (0.014716, "0.01472"),
        (1.5e-7, "1.500e-07"),
        (True, "yes"),
        (12, "12"),
        (123456.0, "1.235e+05"),
    ],
)
def test_fmt(value: object, text: str) -> None:
    assert fmt(value) == text


def test_a_spec_hash_given_is_the_one_shown() -> None:
    """build_report(spec_hash=...): the caller's hash of the spec (pinstt report's drawer gets
    its parent's) is the one the Spec table shows; the same report as without it when it is
    the spec's; computed there otherwise."""
    from pinstt_cli.spec import spec_sha256

    spec = make_spec(2)
    plain = build_report(spec, figures=False)
    given = build_report(spec, figures=False, spec_hash=spec_sha256(spec))
    assert given.markdown("figures") == plain.markdown("figures")
    other = build_report(spec, figures=False, spec_hash="f" * 64)
    rows = dict(
        next(t for s in other.sections for t in s.tables if t.title == "Task and settings").rows
    )
    assert rows["spec sha256"] == "f" * 16
