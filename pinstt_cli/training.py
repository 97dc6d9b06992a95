"""Train the tube PINN Γ(t) = B(c(t), r(t)) of a spec: full-batch Adam on time collocation points.

The method of the paper (Basu, Das, Jagtap: "Learning Spatiotemporal Tubes for Temporal
Reach-Avoid-Stay Tasks using Physics-Informed Neural Networks"), with three changes:

* the boundary conditions hold exactly by construction (the ansatz of :mod:`pinstt_cli.tube`);
  the paper's soft MSE boundary loss stays available as ``tube.boundary: penalty``;
* the workspace box is constrained per face, not through an inscribed ball;
* verifier in the loop: once the loss is exactly zero, the continuous-time verifier
  (:mod:`pinstt_cli.verification`, when installed) checks the tube; a counterexample time (or
  the midpoints of the pieces it could not prove) joins the collocation set and training goes
  on, until the tube is certified or the budget (``tube.refinement_rounds``, ``tube.epochs``)
  ends.

Training stops as soon as every loss term is exactly 0 (every constraint holds with the margin
at every collocation point) or when the epoch budget is spent.

Collocation points (``tube.collocation_points: auto``, see :func:`auto_collocation_points`):
M evenly spaced times including 0 and t_c, spacing h = t_c / (M - 1); every t in [0, t_c] is
within epsilon = h / 2 of a point (the Lipschitz route of the verifier uses this epsilon).

Parametrization. The exported weights are exactly those of :func:`pinstt_cli.tube.network`.
During training the last layer is written as W_L = diag(sigma) V_L, b_L = diag(sigma) u_L with
a fixed output scale sigma = OUTPUT_SCALE * (the workspace's extent) and Adam acts on V_L, u_L
(Adam is invariant to gradient scale, so this sets the step size of the tube in metres). The
initialization is torch.nn.Linear's (uniform in +-1/sqrt(fan_in)), drawn from a generator
seeded with ``seed``; with one CPU thread every operation is deterministic, so a seed gives
bit-identical weights.
"""

from __future__ import annotations

import contextlib
import importlib.util
import math
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ._version import __version__
from .errors import InputError
from .geometry import Obstacles
from .spec import Spec
from .tube import Boundary, Tube, architecture

OUTPUT_SCALE = 0.1  # sigma / workspace extent (exact ansatz); penalty mode uses 1.0
MIN_POINTS, MAX_POINTS = 65, 4097  # clamp of the automatic number of collocation points
HISTORY_POINTS = 200  # the loss history is downsampled to about this many entries
PROGRESS_EVERY = 25  # epochs between progress callbacks
BOUNDARY_TOL = 1e-3  # penalty mode: converged when max |Γ(0) - S|, |Γ(t_c) - T| <= this
REFINE_MARGIN_FACTOR = 2.0  # margin demanded at midpoints of pieces the verifier left unproved
MAX_REFINE_POINTS = 256  # points added per refinement round at most
LBFGS_FRACTION = 0.1  # with tube.lbfgs: L-BFGS iterations after Adam, as a fraction of epochs
ACTIVE_MIN_PAIRS = 20_000  # points x obstacles from which the obstacle term uses an active set
ACTIVE_BUFFER = 0.05  # active-set buffer, as a fraction of the workspace extent (metres)
STALL_EPOCHS = 250  # escalation: epochs without progress (see _Stall) that make a stall
STALL_REL = 0.01  # progress: the loss below (1 - STALL_REL) x its best, or fewer violated points
ATTEMPT_SHARE = 0.2  # an attempt but the last runs at most this share of the epoch budget
MIN_ATTEMPT_EPOCHS = 500  # and at least this many; budgets under 2x this never escalate


@dataclass(frozen=True)
class TrainProgress:
    """What the progress callback receives."""

    epoch: int  # epochs run so far (all rounds)
    budget: int  # epoch budget
    loss: float  # weighted total loss
    violated: dict[str, int]  # violated collocation points per constraint
    round: int  # refinement round (0 = first training)
    phase: str  # "adam" | "lbfgs" | "verify" | "done"


@dataclass(frozen=True)
class TrainResult:
    """The outcome of :func:`train`. ``tube.metadata["training"]`` holds ``to_dict()``."""

    tube: Tube
    converged: bool  # every constraint met with the margin at every collocation point
    epochs: int  # optimizer steps run, all rounds together
    wall_time_s: float  # the whole train() call (verifier included)
    optimization_time_s: float  # optimizer steps only
    final_loss: float
    final_terms: dict[str, float]
    violated_points: dict[str, int]
    history: dict[str, list[float]] = field(default_factory=dict)  # epoch, loss (downsampled)
    refinement_rounds: int = 0
    verified: str | None = None  # last verifier status, None when no verifier ran
    collocation_points: int = 0  # base grid M
    extra_points: int = 0  # points added by refinement
    spacing: float = 0.0  # h of the base grid, seconds
    collocation_times: tuple[float, ...] = ()  # every point trained on (base and extra), sorted
    seed: int = 0
    device: str = "cpu"
    dtype: str = "float64"
    learning_rate: float = 0.0
    pinstt_version: str = __version__
    attempts: tuple[dict[str, Any], ...] = ()  # every (re)start: config, epochs, loss, outcome
    hidden: tuple[int, ...] = ()  # the architecture trained (after escalation)
    activation: str = ""

    def to_dict(self) -> dict[str, Any]:
        """Plain data (no tube): what the checkpoint stores as training statistics."""
        return {
            "converged": self.converged,
            "epochs": self.epochs,
            "wall_time_s": self.wall_time_s,
            "optimization_time_s": self.optimization_time_s,
            "final_loss": self.final_loss,
            "final_terms": dict(self.final_terms),
            "violated_points": dict(self.violated_points),
            "history": {k: list(v) for k, v in self.history.items()},
            "refinement_rounds": self.refinement_rounds,
            "verified": self.verified,
            "collocation_points": self.collocation_points,
            "collocation_extra_points": self.extra_points,
            "collocation_spacing": self.spacing,
            "collocation_times": list(self.collocation_times),
            "seed": self.seed,
            "device": self.device,
            "dtype": self.dtype,
            "learning_rate": self.learning_rate,
            "pinstt_version": self.pinstt_version,
            "attempts": [dict(a) for a in self.attempts],
            "hidden": list(self.hidden),
            "activation": self.activation,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any], tube: Tube) -> TrainResult:
        return cls(
            tube=tube,
            converged=bool(data["converged"]),
            epochs=int(data["epochs"]),
            wall_time_s=float(data["wall_time_s"]),
            optimization_time_s=float(data["optimization_time_s"]),
            final_loss=float(data["final_loss"]),
            final_terms={k: float(v) for k, v in data["final_terms"].items()},
            violated_points={k: int(v) for k, v in data["violated_points"].items()},
            history={k: [float(x) for x in v] for k, v in data.get("history", {}).items()},
            refinement_rounds=int(data.get("refinement_rounds", 0)),
            verified=data.get("verified"),
            collocation_points=int(data.get("collocation_points", 0)),
            extra_points=int(data.get("collocation_extra_points", 0)),
            spacing=float(data.get("collocation_spacing", 0.0)),
            collocation_times=tuple(float(x) for x in data.get("collocation_times", ())),
            seed=int(data.get("seed", 0)),
            device=str(data.get("device", "cpu")),
            dtype=str(data.get("dtype", "float64")),
            learning_rate=float(data.get("learning_rate", 0.0)),
            pinstt_version=str(data.get("pinstt_version", "")),
            attempts=tuple(dict(a) for a in data.get("attempts", ())),
            hidden=tuple(int(h) for h in data.get("hidden", ())),
            activation=str(data.get("activation", "")),
        )


# ----------------------------------------------------------------------------------------
# Collocation points
def auto_collocation_points(spec: Spec) -> int:
    """The number M of evenly spaced collocation points for ``collocation_points: auto``.

    Rule: between a time and its nearest collocation point (at most h/2 away) the clearance
    d(c(t), U(t)) - r(t) changes by at most (v_tube + v_U) h / 2, with v_U the fastest
    obstacle's speed bound and v_tube = 2 ||c_T - c_S|| / t_c (twice the straight-line
    speed, for detours). Asking that this is at most the margin delta = max(margin, r_d / 10)
    gives h = 2 delta / (v_tube + v_U) and M = ceil(t_c / h) + 1, clamped to [65, 4097].
    Longer horizons and faster obstacles give more points. A heuristic for the spacing only:
    the verifier, not this rule, proves the tube between the points.
    """
    task = spec.task
    if isinstance(spec.tube.collocation_points, int):
        return int(spec.tube.collocation_points)
    obs = Obstacles.from_task(task)
    v_u = float(obs.speed_bound().max()) if obs.count else 0.0
    dist = float(np.linalg.norm(np.subtract(task.target.center, task.start.center)))
    v_tube = 2.0 * dist / task.horizon
    delta = max(spec.tube.margin, task.min_radius / 10.0)
    speed = v_tube + v_u
    if speed <= 0.0:
        return MIN_POINTS
    m = math.ceil(task.horizon * speed / (2.0 * delta)) + 1
    return int(min(max(m, MIN_POINTS), MAX_POINTS))


def collocation_times(spec: Spec, points: int | None = None) -> np.ndarray:
    """M evenly spaced times in [0, t_c], both ends included: (M,)."""
    m = auto_collocation_points(spec) if points is None else int(points)
    if m < 2:
        raise InputError(f"tube.collocation_points must be >= 2 (got {m})")
    return np.linspace(0.0, float(spec.task.horizon), m)


def workspace_extent(spec: Spec) -> float:
    """The workspace's largest width (box) or its diameter (ball), in metres."""
    ws = spec.task.workspace
    if ws.ball is not None:
        return 2.0 * float(ws.ball.radius)
    return float(np.max(np.subtract(ws.box.upper, ws.box.lower)))


# ----------------------------------------------------------------------------------------
# Torch helpers
@contextlib.contextmanager
def _torch_threads(n: int | None) -> Iterator[None]:
    import torch

    if n is None:
        yield
        return
    before = torch.get_num_threads()
    torch.set_num_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(before)


def resolve_device(device: str) -> Any:
    """The torch device for ``cpu`` or ``cuda``; InputError when CUDA is asked for but absent."""
    import torch

    if device == "cpu":
        return torch.device("cpu")
    if device == "cuda":
        if not torch.cuda.is_available():
            raise InputError(
                f"--device cuda: CUDA is not available in this torch build "
                f"({torch.__version__}) or on this machine; use --device cpu"
            )
        return torch.device("cuda")
    raise InputError(f"unknown device '{device}' (valid: cpu, cuda)")


def init_parameters(sizes: list[int], seed: int, dtype: Any, device: Any) -> list[Any]:
    """[W_1, b_1, ..., W_L, b_L], torch.nn.Linear's init: uniform in +-1/sqrt(fan_in).

    Drawn on the CPU from a generator seeded with ``seed`` (same numbers on every device).
    """
    import torch

    gen = torch.Generator(device="cpu").manual_seed(int(seed))
    params = []
    for fan_in, fan_out in zip(sizes[:-1], sizes[1:], strict=True):
        bound = 1.0 / math.sqrt(fan_in)
        w = (torch.rand(fan_out, fan_in, generator=gen, dtype=torch.float64) * 2 - 1) * bound
        b = (torch.rand(fan_out, generator=gen, dtype=torch.float64) * 2 - 1) * bound
        params += [w, b]
    return [p.to(dtype=dtype, device=device) for p in params]


class Adam:
    """Adam (Kingma & Ba) on one flat parameter tensor, as torch.optim.Adam computes it.

    Written out because constructing any torch.optim optimizer imports torch._dynamo, which
    costs about a second of start-up; this is six in-place tensor operations per step.
    """

    def __init__(
        self, theta: Any, lr: float, betas: tuple[float, float] = (0.9, 0.999), eps: float = 1e-8
    ) -> None:
        import torch

        self.theta, self.lr, self.betas, self.eps = theta, float(lr), betas, float(eps)
        self.m = torch.zeros_like(theta)
        self.v = torch.zeros_like(theta)
        self.steps = 0

    def step(self) -> None:
        import torch

        g = self.theta.grad
        b1, b2 = self.betas
        self.steps += 1
        with torch.no_grad():
            self.m.mul_(b1).add_(g, alpha=1.0 - b1)
            self.v.mul_(b2).addcmul_(g, g, value=1.0 - b2)
            denom = (self.v.sqrt() / math.sqrt(1.0 - b2**self.steps)).add_(self.eps)
            self.theta.addcdiv_(self.m, denom, value=-self.lr / (1.0 - b1**self.steps))
        self.theta.grad = None


def _default_verifier() -> Callable[[Tube], Any] | None:
    """pinstt_cli.verification.verify when that module exists, else None (no refinement)."""
    if importlib.util.find_spec(f"{__package__}.verification") is None:
        return None
    from .verification import verify  # type: ignore[import-not-found]

    return verify


_AUTO: Any = object()


# ----------------------------------------------------------------------------------------
class _Trainer:
    """State of one training run (parameters, optimizer, collocation set)."""

    def __init__(
        self,
        spec: Spec,
        seed: int,
        device: Any,
        dtype: Any,
        hidden: tuple[int, ...] | None = None,
        activation: str | None = None,
    ) -> None:
        import torch

        from . import losses

        self.torch, self.losses = torch, losses
        self.spec, self.dtype, self.device = spec, dtype, device
        tube = spec.tube
        n = spec.dim
        self.hidden = tuple(int(h) for h in (tube.hidden if hidden is None else hidden))
        self.activation = tube.activation if activation is None else str(activation)
        self.seed = int(seed)
        self.sizes = [1, *self.hidden, n + 1]
        params = init_parameters(self.sizes, seed, dtype, device)
        self.shapes = [tuple(q.shape) for q in params]
        self.theta = torch.cat([q.reshape(-1) for q in params]).requires_grad_(True)
        self.exact = tube.boundary == "exact"
        self.bc = Boundary.from_spec(spec)
        scale = (OUTPUT_SCALE if self.exact else 1.0) * workspace_extent(spec)
        self.out_scale = torch.full((n + 1,), scale, dtype=dtype, device=device)
        self.base_times = collocation_times(spec)
        self.active_builds = 0
        self.set_points(self.base_times, np.full(self.base_times.shape, tube.margin))
        if not self.exact:
            self.c_start = torch.as_tensor(self.bc.c_start, dtype=dtype, device=device)
            self.c_target = torch.as_tensor(self.bc.c_target, dtype=dtype, device=device)
        self.adam = Adam(self.theta, tube.learning_rate)

    def set_points(self, times: np.ndarray, margin: np.ndarray) -> None:
        """Use the collocation set ``times`` (any order) demanding ``margin`` at each."""
        self.active = None  # the active set belongs to one collocation set
        order = np.argsort(times, kind="stable")
        self.times, self.margins = times[order], margin[order]
        self.problem = self.losses.build_problem(
            self.spec, self.times, self.margins, dtype=self.dtype, device=self.device
        )
        torch, bc = self.torch, self.bc
        t = self.problem.times
        s = t / bc.horizon
        sc = s[:, None]
        cs = torch.as_tensor(bc.c_start, dtype=t.dtype, device=t.device)
        ct = torch.as_tensor(bc.c_target, dtype=t.dtype, device=t.device)
        g, dg = s * (1.0 - s), 1.0 - 2.0 * s
        self.ansatz = {  # the time-only parts of tube.forward, in its order of operations
            "s": s,
            "g": g,
            "dg": dg,
            "g_col": g[:, None],
            "dg_col": dg[:, None],
            "base_c": (1.0 - sc) * cs + sc * ct,
            "base_r": (1.0 - s) * bc.r_start + s * bc.r_target,
            "slope_c": ct - cs,
            "slope_r": bc.r_target - bc.r_start,
        }

    @property
    def extra_points(self) -> int:
        return int(self.times.size - self.base_times.size)

    def add_points(self, times: np.ndarray, margin: float) -> int:
        """Demand ``margin`` at ``times``: new times join the set, existing ones keep the
        larger of their margins. Returns how many points were added or tightened."""
        horizon = float(self.spec.task.horizon)
        times = np.unique(np.clip(np.asarray(times, dtype=np.float64), 0.0, horizon))
        times = times[:MAX_REFINE_POINTS]
        have = np.isin(self.times, times)
        tighten = have & (self.margins < margin)
        new = times[~np.isin(times, self.times)]
        if new.size == 0 and not tighten.any():
            return 0
        margins = np.where(tighten, margin, self.margins)
        self.set_points(
            np.concatenate([self.times, new]), np.concatenate([margins, np.full(new.shape, margin)])
        )
        return int(new.size + tighten.sum())

    def effective(self) -> tuple[list[Any], list[Any]]:
        views, at = [], 0
        for shape in self.shapes:
            size = math.prod(shape)
            views.append(self.theta[at : at + size].view(shape))
            at += size
        ws, bs = views[0::2], views[1::2]
        ws[-1] = ws[-1] * self.out_scale[:, None]
        bs[-1] = bs[-1] * self.out_scale
        return ws, bs

    def forward(self) -> tuple[Any, Any, Any, Any]:
        """c, r, dc/dt, dr/dt at the collocation points: :func:`pinstt_cli.tube.forward`.

        With the exact ansatz the parts that depend on time only are precomputed once per
        collocation set (:meth:`set_points`); the operations left are those of tube.forward in
        the same order, so the values are identical (tested).
        """
        from .tube import forward, network

        ws, bs = self.effective()
        act = self.activation
        if not self.exact:
            return forward(ws, bs, act, self.bc, self.problem.times, True)
        a = self.ansatz
        out, dout = network(ws, bs, act, a["s"], True)
        nc, nr, dnc, dnr = out[:, :-1], out[:, -1], dout[:, :-1], dout[:, -1]
        c = a["base_c"] + a["g_col"] * nc
        r = a["base_r"] + a["g"] * nr
        dc = a["slope_c"] + a["dg_col"] * nc + a["g_col"] * dnc
        dr = a["slope_r"] + a["dg"] * nr + a["g"] * dnr
        return c, r, dc / self.bc.horizon, dr / self.bc.horizon

    def evaluate(self) -> tuple[Any, dict[str, Any], dict[str, Any], float]:
        """(total loss, terms, per-point violations, boundary error) at the current weights."""
        p = self.problem
        c, r, dc, dr = self.forward()
        viol = self.losses.violations(c, r, dc, dr, p, self._active_pairs(c, r))
        terms = {k: v.sum() for k, v in viol.items()}
        bc_err = 0.0
        if not self.exact:
            terms[self.losses.BOUNDARY_TERM] = self.losses.boundary_loss(
                c[0],
                r[0],
                c[-1],
                r[-1],
                self.c_start,
                self.bc.r_start,
                self.c_target,
                self.bc.r_target,
            )
            with self.torch.no_grad():
                bc_err = float(
                    self.torch.cat(
                        [
                            (c[0] - self.c_start).abs(),
                            (c[-1] - self.c_target).abs(),
                            (r[0] - self.bc.r_start).abs()[None],
                            (r[-1] - self.bc.r_target).abs()[None],
                        ]
                    ).max()
                )
        total = self.losses.weighted_total(terms, p.weights)
        return total, terms, viol, bc_err

    def met(self, total: float, terms: dict[str, Any], bc_err: float) -> bool:
        """Every physics term exactly 0 (and, in penalty mode, the boundary within tolerance)."""
        if self.exact and total != 0.0:
            return False  # the common case, without a sync per term
        physics = [v for k, v in terms.items() if k != self.losses.BOUNDARY_TERM]
        zero = all(v.detach().item() == 0.0 for v in physics)
        if zero and self.active is not None:  # implied by the active set's invariant; checked
            c, r = self.active_at
            with self.torch.no_grad():
                zero = not bool((self.losses.obstacle_violations(c, r, self.problem) > 0).any())
            if not zero:
                self.active = None  # rebuild at the next evaluation
        return zero and (self.exact or bc_err <= BOUNDARY_TOL)

    def _active_pairs(self, c: Any, r: Any) -> Any:
        """On large tasks (M K >= ACTIVE_MIN_PAIRS) the active set of (point, obstacle) pairs
        near a violation (:class:`pinstt_cli.losses.ActiveSet`), rebuilt whenever the tube
        has drifted far enough that a pair left out could be violated; else None (dense)."""
        p = self.problem
        if p.obs_pos.shape[0] * p.obs_pos.shape[1] < ACTIVE_MIN_PAIRS:
            return None
        if self.active is None or not self.active.valid(c, r):
            buffer = ACTIVE_BUFFER * workspace_extent(self.spec)
            self.active = self.losses.active_set(c, r, p, buffer, self.active)
            self.active_builds += 1
        self.active_at = (c.detach(), r.detach())
        return self.active

    def tube(self, metadata: dict[str, Any]) -> Tube:
        ws, bs = self.effective()
        to_np = [w.detach().to("cpu", self.torch.float64).numpy().copy() for w in ws]
        to_npb = [b.detach().to("cpu", self.torch.float64).numpy().copy() for b in bs]
        return Tube(self.spec, tuple(to_np), tuple(to_npb), self.activation, metadata)


def train(
    spec: Spec,
    *,
    seed: int | None = None,
    epochs: int | None = None,
    device: str | None = None,
    verifier: Any = _AUTO,
    progress: Callable[[TrainProgress], None] | None = None,
) -> TrainResult:
    """Train the tube of ``spec``; returns a :class:`TrainResult` whose ``.tube`` is the tube.

    seed, epochs, device override ``spec.tube.seed``, ``.epochs``, ``.device`` (the embedded
    spec stays as given). ``verifier``: a callable ``tube -> certificate`` (with ``.status``
    "certified" | "violated" | "inconclusive", ``.counterexample.time``,
    ``.unproved_pieces``) used for refinement; by default :func:`pinstt_cli.verification.verify`
    when that module exists; None disables refinement. ``progress`` is called every
    PROGRESS_EVERY epochs and at phase changes with a :class:`TrainProgress`.

    The epoch budget counts optimizer steps over all refinement rounds. When it runs out in a
    refinement round, the result is the last tube that met every constraint at its own
    collocation set (``converged`` stays true; ``verified`` says what the verifier found).
    """
    import torch

    t_start = time.perf_counter()
    cfg = spec.tube
    seed = cfg.seed if seed is None else int(seed)
    budget = cfg.epochs if epochs is None else int(epochs)
    if budget < 1:
        raise InputError(f"--epochs must be >= 1 (got {budget})")
    if seed < 0:
        raise InputError(f"--seed must be >= 0 (got {seed})")
    dev_name = cfg.device if device is None else device
    dev = resolve_device(dev_name)
    dtype = torch.float64 if cfg.dtype == "float64" else torch.float32
    if verifier is _AUTO:
        verifier = _default_verifier()

    threads = 1 if dev.type == "cpu" else None  # small tensors: one thread is fastest
    with _torch_threads(threads):
        from . import losses

        hist: tuple[list[float], list[float]] = ([], [])
        state = {"epoch": 0, "round": 0}
        opt_time, verified = 0.0, None
        best = None  # (parameters, extra-point count, terms, violations) of the last met tube

        def report(loss: float, viol: dict[str, Any], phase: str) -> None:
            if progress is not None:
                counts = losses.violated_points(viol)
                progress(TrainProgress(state["epoch"], budget, loss, counts, state["round"], phase))

        t0 = time.perf_counter()
        escalate = cfg.escalate and budget >= 2 * MIN_ATTEMPT_EPOCHS
        tr, met, total, terms, viol, attempts = _attempts(
            spec, seed, dev, dtype, state, budget, hist, report, escalate
        )
        opt_time += time.perf_counter() - t0
        while True:
            t0 = time.perf_counter()
            if state["round"] > 0:  # the first round ran in _attempts
                met, total, terms, viol = _optimize(tr, state, budget, hist, report)
            if not met and cfg.lbfgs:
                extra = max(1, int(budget * LBFGS_FRACTION))
                met, total, terms, viol = _lbfgs(tr, state, budget + extra, hist, report)
            opt_time += time.perf_counter() - t0
            if not met:
                break
            best = (tr.theta.detach().clone(), (tr.times, tr.margins), terms, viol)
            if verifier is None:
                break
            report(total.item(), viol, "verify")
            cert = verifier(tr.tube(_metadata(tr, {"converged": True})))
            verified = str(cert.status)
            if verified == "certified" or state["round"] >= cfg.refinement_rounds:
                break
            if not _refine(tr, cert):
                break
            state["round"] += 1

        if not met and best is not None:  # the budget ran out in a refinement round
            with torch.no_grad():
                tr.theta.copy_(best[0])
            tr.set_points(*best[1])
            met, terms, viol = True, best[2], best[3]
        final_terms = {k: v.item() for k, v in terms.items()}
        final_loss = float(sum(tr.problem.weights[k] * v for k, v in final_terms.items()))
        report(final_loss, viol, "done")
        stats = {
            "converged": bool(met),
            "epochs": state["epoch"],
            "wall_time_s": time.perf_counter() - t_start,
            "optimization_time_s": opt_time,
            "final_loss": final_loss,
            "final_terms": final_terms,
            "violated_points": losses.violated_points(viol),
            "history": _downsample(*hist),
            "refinement_rounds": state["round"],
            "verified": verified,
            "seed": seed,
            "device": dev_name,
            "dtype": cfg.dtype,
            "learning_rate": cfg.learning_rate,
            "pinstt_version": __version__,
            "attempts": attempts,
            "hidden": list(tr.hidden),
            "activation": tr.activation,
        }
        meta = _metadata(tr, stats)
        tube = tr.tube(meta)
    return TrainResult.from_dict(meta["training"], tube)


# ----------------------------------------------------------------------------------------
# Escalation: restart a stalled first round with another initialization / architecture
def derive_seed(seed: int, attempt: int) -> int:
    """The initialization seed of escalation attempt ``attempt`` (0: ``seed`` itself).

    numpy's SeedSequence of (seed, attempt): deterministic, and unrelated to seed + 1, ...
    (which a user may try by hand).
    """
    if attempt == 0:
        return int(seed)
    return int(np.random.SeedSequence([int(seed), int(attempt)]).generate_state(1)[0])


def escalation_config(
    hidden: tuple[int, ...], activation: str, seed: int, attempt: int
) -> tuple[tuple[int, ...], str, int]:
    """(hidden, activation, seed) of attempt ``attempt``: the ladder of docs/train.md.

    0: the spec's network and seed; 1: the same network, a derived seed; 2: the other
    activation (sin, or tanh when the spec asks for sin); 3: twice the widths; 4: twice the
    widths and the other activation; then rungs 1-4 again, each with a new derived seed.
    """
    hidden = tuple(int(h) for h in hidden)
    alt = "tanh" if activation == "sin" else "sin"
    wide = tuple(2 * h for h in hidden)
    rungs = [(hidden, activation), (hidden, activation), (hidden, alt), (wide, activation)]
    rungs.append((wide, alt))
    h, act = rungs[attempt] if attempt < len(rungs) else rungs[1 + (attempt - 1) % 4]
    return h, act, derive_seed(seed, attempt)


class _Stall:
    """Stall detector, called once per epoch with the loss and the per-point violations.

    Progress at an epoch: the loss is below (1 - STALL_REL) x the best loss recorded so far
    (which then becomes the best; the first epoch always is), or, at the first epoch and at
    epochs without such a loss drop, the number of violated collocation points (summed over
    the constraints) is below the smallest number counted so far. (Counting only where the
    loss did not drop keeps the detector almost free while training converges.) A stall:
    ``epochs`` consecutive epochs without progress.
    """

    def __init__(self, epochs: int = STALL_EPOCHS, rel: float = STALL_REL) -> None:
        self.epochs, self.rel = int(epochs), float(rel)
        self.best_loss, self.best_count = math.inf, math.inf
        self.last: int | None = None
        self.stalled = False

    def __call__(self, epoch: int, loss: float, viol: dict[str, Any]) -> bool:
        import torch

        first = self.last is None
        dropped = loss < self.best_loss * (1.0 - self.rel)
        if dropped:
            self.best_loss, self.last = loss, epoch
        if first or not dropped:
            with torch.no_grad():
                count = int(torch.stack([(v > 0).any(dim=1).sum() for v in viol.values()]).sum())
            if count < self.best_count:
                self.best_count, self.last = count, epoch
        self.stalled = epoch - int(self.last if self.last is not None else epoch) >= self.epochs
        return self.stalled


def _attempts(
    spec: Spec,
    seed: int,
    device: Any,
    dtype: Any,
    state: dict[str, int],
    budget: int,
    hist: tuple[list[float], list[float]],
    report: Callable[[float, dict[str, Any], str], None],
    escalate: bool,
) -> tuple[_Trainer, bool, Any, dict[str, Any], dict[str, Any], list[dict[str, Any]]]:
    """The first round of Adam, restarted with :func:`escalation_config` on a stall.

    Without ``escalate``: one attempt with the spec's network over the whole budget (the
    behaviour of pinstt before escalation). With it, an attempt ends when it meets every
    constraint (then training goes on with it), when it stalls (:class:`_Stall`), or when it
    has run its share, max(ATTEMPT_SHARE x budget, MIN_ATTEMPT_EPOCHS) epochs; the attempt
    that would leave fewer than MIN_ATTEMPT_EPOCHS epochs after its share is the last and
    runs to the end of the budget without stall detection. Epochs count over all attempts.
    When none meets, the attempt with the lowest final loss is returned.
    Returns (trainer, met, total, terms, violations, attempt records).
    """
    cfg = spec.tube
    share = max(int(ATTEMPT_SHARE * budget), MIN_ATTEMPT_EPOCHS)
    log: list[dict[str, Any]] = []
    best: tuple[float, _Trainer, tuple[Any, ...]] | None = None
    attempt = 0
    while True:
        hidden, act, s = escalation_config(cfg.hidden, cfg.activation, seed, attempt)
        tr = _Trainer(spec, s, device, dtype, hidden, act)
        start = state["epoch"]
        last = not escalate or budget - (start + share) < MIN_ATTEMPT_EPOCHS
        cap = budget if last else start + share
        stall = None if last else _Stall()
        met, total, terms, viol = _iterate(tr, state, cap, hist, report, _adam_step(tr), "adam",
                                           stall)  # fmt: skip
        loss = float(total.item())
        outcome = "met" if met else "stalled" if stall is not None and stall.stalled else (
            "budget" if last else "share")  # fmt: skip
        log.append({
            "attempt": attempt, "hidden": list(hidden), "activation": act, "seed": s,
            "start_epoch": start, "epochs": state["epoch"] - start, "final_loss": loss,
            "violated_points": int(sum(losses_count(viol).values())), "outcome": outcome,
        })  # fmt: skip
        if met:
            return tr, met, total, terms, viol, log
        if best is None or loss < best[0]:
            best = (loss, tr, (total, terms, viol))
        if last or state["epoch"] >= budget:
            tr, (total, terms, viol) = best[1], best[2]
            return tr, False, total, terms, viol, log
        attempt += 1


def losses_count(viol: dict[str, Any]) -> dict[str, int]:
    """Violated collocation points per constraint (:func:`pinstt_cli.losses.violated_points`)."""
    from .losses import violated_points

    return violated_points(viol)


def _downsample(epochs: list[float], losses: list[float]) -> dict[str, list[float]]:
    """About HISTORY_POINTS evenly strided entries of the loss history, the last one kept."""
    if not losses:
        return {"epoch": [], "loss": []}
    stride = max(1, math.ceil(len(losses) / HISTORY_POINTS))
    keep = list(range(0, len(losses), stride))
    if keep[-1] != len(losses) - 1:
        keep.append(len(losses) - 1)
    return {"epoch": [epochs[i] for i in keep], "loss": [losses[i] for i in keep]}


def _metadata(tr: _Trainer, stats: dict[str, Any]) -> dict[str, Any]:
    """Tube metadata: architecture and training statistics (collocation set included)."""
    col = {
        "collocation_points": int(tr.base_times.size),
        "collocation_extra_points": tr.extra_points,
        "collocation_spacing": float(tr.base_times[1] - tr.base_times[0]),
        "collocation_times": tr.times.tolist(),
    }
    arch = architecture(tr.spec, tr.hidden, tr.activation)
    return {"architecture": arch, "training": {**col, **stats}}


def _optimize(
    tr: _Trainer,
    state: dict[str, int],
    budget: int,
    hist: tuple[list[float], list[float]],
    report: Callable[[float, dict[str, Any], str], None],
) -> tuple[bool, Any, dict[str, Any], dict[str, Any]]:
    """Adam steps until every constraint is met at every point or ``budget`` epochs ran."""

    return _iterate(tr, state, budget, hist, report, _adam_step(tr), "adam")


def _adam_step(tr: _Trainer) -> Callable[[Any], None]:
    def step(total: Any) -> None:
        total.backward()
        tr.adam.step()

    return step


def _lbfgs(
    tr: _Trainer,
    state: dict[str, int],
    budget: int,
    hist: tuple[list[float], list[float]],
    report: Callable[[float, dict[str, Any], str], None],
) -> tuple[bool, Any, dict[str, Any], dict[str, Any]]:
    """L-BFGS iterations (strong Wolfe line search) after Adam, until met or ``budget``."""
    opt = tr.torch.optim.LBFGS(
        [tr.theta], lr=1.0, max_iter=1, history_size=20, line_search_fn="strong_wolfe"
    )

    def closure() -> Any:
        opt.zero_grad(set_to_none=True)
        total, _, _, _ = tr.evaluate()
        total.backward()
        return total

    return _iterate(tr, state, budget, hist, report, lambda _total: opt.step(closure), "lbfgs")


def _iterate(
    tr: _Trainer,
    state: dict[str, int],
    budget: int,
    hist: tuple[list[float], list[float]],
    report: Callable[[float, dict[str, Any], str], None],
    step: Callable[[Any], Any],
    phase: str,
    stall: Callable[[int, float, dict[str, Any]], bool] | None = None,
) -> tuple[bool, Any, dict[str, Any], dict[str, Any]]:
    """Evaluate, record, stop when met, at ``budget`` or when ``stall`` says so, else take one
    ``step`` of the loss."""
    while True:
        total, terms, viol, bc_err = tr.evaluate()
        loss = total.detach().item()
        hist[0].append(float(state["epoch"]))
        hist[1].append(loss)
        met = tr.met(loss, terms, bc_err)
        if (
            met
            or state["epoch"] >= budget
            or (stall is not None and stall(state["epoch"], loss, viol))
        ):
            return met, total.detach(), _detach(terms), _detach(viol)
        if state["epoch"] % PROGRESS_EVERY == 0:
            report(loss, viol, phase)
        step(total)
        state["epoch"] += 1


def _detach(d: dict[str, Any]) -> dict[str, Any]:
    return {k: v.detach() for k, v in d.items()}


def _refine(tr: _Trainer, cert: Any) -> bool:
    """Add collocation points from a certificate; False when nothing new can be added."""
    h = float(tr.base_times[1] - tr.base_times[0])
    margin = float(tr.spec.tube.margin)
    if cert.status == "violated" and getattr(cert, "counterexample", None) is not None:
        t = float(cert.counterexample.time)
        times = np.array([t, t - h / 4, t + h / 4, t - h / 2, t + h / 2])
        return tr.add_points(times, margin) > 0
    pieces = list(getattr(cert, "unproved_pieces", None) or [])
    if not pieces:
        return False
    mids = np.array([(float(a) + float(b)) / 2.0 for a, b in pieces])
    return tr.add_points(mids, REFINE_MARGIN_FACTOR * margin) > 0
