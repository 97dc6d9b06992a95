"""One agent's training state (torch).

:class:`Trainer` holds one agent's parameters, its collocation set with its
:class:`LossProblem` and active set, and evaluates its loss through the exact ansatz. The
agents of a task are trained together by :class:`.team.Team` (one trainer per agent, and their
pairs), whose :func:`.team.iterate` runs the optimizer steps; what to do with a round
(escalation, refinement, the result) is :mod:`.training`'s.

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
import math
from collections.abc import Iterator
from typing import Any

import numpy as np

from ..errors import InputError
from ..proof.collocation import collocation_times
from ..spec import Spec
from ..tube import BaseCurve, Boundary, Tube

OUTPUT_SCALE = 0.1  # sigma / workspace extent (exact ansatz); penalty mode uses 1.0
PROGRESS_EVERY = 25  # epochs between progress callbacks
BOUNDARY_TOL = 1e-3  # penalty mode: converged when max |Γ(0) - S|, |Γ(t_c) - T| <= this
MAX_REFINE_POINTS = 256  # points added per refinement round at most
ACTIVE_MIN_PAIRS = 20_000  # points x obstacles from which the obstacle term uses an active set
ACTIVE_BUFFER = 0.05  # active-set buffer, as a fraction of the workspace extent (metres)
END_CAP_RATE = 0.5  # m/s: the margin asked near an end ball short of it grows at most so fast


def end_caps(t: np.ndarray, ends: Any, margin: float, hold: bool) -> np.ndarray:
    """The margin training may ask at times ``t`` next to pinned ends short of ``margin``:
    ``ends`` is ((m, at), ...), each ``m`` an end's own margin (a float, or an array: one per
    pair of a fleet) at the end time ``at`` (0 or t_c). Where m < margin: m + END_CAP_RATE
    |t - at|, and with ``hold`` 0 at ``at`` itself (only hold: the exact ansatz pins it; one
    robot's pinned times are held by the trainer's own rule); +inf elsewhere. Shape
    t.shape + m.shape. One robot's end balls (:meth:`Trainer._end_caps`) and a fleet's
    pairs (:meth:`.pairs.Pairs._end_caps`) both; training's targets only."""
    shape = np.shape(ends[0][0])
    cap = np.full(np.shape(t) + shape, np.inf)
    for m, at in ends:
        dt = np.abs(t - at).reshape(np.shape(t) + (1,) * len(shape))
        grown = m + END_CAP_RATE * dt
        if hold:
            grown = np.where(dt == 0.0, 0.0, grown)
        cap = np.where(m < margin, np.minimum(cap, grown), cap)
    return cap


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


def resolve_options(
    spec: Spec, seed: int | None, epochs: int | None, device: str | None
) -> tuple[int, int, str, Any, Any]:
    """(seed, epoch budget, device name, torch device, torch dtype) of a training run: the
    overrides, else the spec's ``tube`` settings; InputError for a bad override."""
    import torch

    cfg = spec.tube
    seed = cfg.seed if seed is None else int(seed)
    budget = cfg.epochs if epochs is None else int(epochs)
    if budget < 1:
        raise InputError(f"--epochs must be >= 1 (got {budget})")
    if seed < 0:
        raise InputError(f"--seed must be >= 0 (got {seed})")
    dev_name = cfg.device if device is None else device
    dtype = torch.float64 if cfg.dtype == "float64" else torch.float32
    return seed, budget, dev_name, resolve_device(dev_name), dtype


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


# ----------------------------------------------------------------------------------------
class Trainer:
    """State of one training run (parameters, optimizer, collocation set)."""

    def __init__(
        self,
        spec: Spec,
        seed: int,
        device: Any,
        dtype: Any,
        hidden: tuple[int, ...] | None = None,
        activation: str | None = None,
        active_min_pairs: int = ACTIVE_MIN_PAIRS,
        base: BaseCurve | None = None,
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
        self.sizes_flat = [math.prod(shape) for shape in self.shapes]
        self.theta = torch.cat([q.reshape(-1) for q in params]).requires_grad_(True)
        self.exact = tube.boundary == "exact"
        self.bc = Boundary.from_spec(spec, base)  # base: a route's spline (hard tasks)
        scale = (OUTPUT_SCALE if self.exact else 1.0) * workspace_extent(spec)
        self.out_scale = torch.full((n + 1,), scale, dtype=dtype, device=device)
        self.base_times = collocation_times(spec)
        if self.bc.base is not None:  # also where the route turns: its knots and midpoints
            self.base_times = _with_knots(self.base_times, self.bc.base, self.bc.horizon)
        self.active_min_pairs = int(active_min_pairs)
        self.set_points(self.base_times, np.full(self.base_times.shape, tube.margin))
        if not self.exact:
            self.c_start = torch.as_tensor(self.bc.c_start, dtype=dtype, device=device)
            self.c_target = torch.as_tensor(self.bc.c_target, dtype=dtype, device=device)
        self.adam = Adam(self.theta, tube.learning_rate)

    def set_points(self, times: np.ndarray, margin: np.ndarray) -> None:
        """Use the collocation set ``times`` (any order) demanding ``margin`` at each."""
        order = np.argsort(times, kind="stable")
        self.times, self.margins = times[order], margin[order]
        if self.exact:  # the exact ansatz pins Γ(0) = S and Γ(t_c) = T whatever the weights:
            # a margin demanded there is a constant violation when S or T touches a
            # constraint (a start ball against the workspace's wall, valid), and training then
            # never converged (whole budgets) on tubes verify certifies; there, only hold
            pinned = (self.times == 0.0) | (self.times == self.bc.horizon)
            self.margins = np.where(pinned, np.minimum(self.margins, 0.0), self.margins)
            self.margins = np.minimum(self.margins, self._end_caps(self.times))
        self.problem = self.losses.build_problem(
            self.spec,
            self.times,
            self.margins,
            dtype=self.dtype,
            device=self.device,
            visit_times=None if self.bc.base is None else self.bc.base.visit_times,
            visit_branches=None if self.bc.base is None else self.bc.base.visit_branches,
        )
        buffer = ACTIVE_BUFFER * workspace_extent(self.spec)  # the active set: one per set
        self.pairs = self.losses.ActivePairs(self.problem, self.active_min_pairs, buffer)
        self.ansatz = self.ansatz_at(self.problem.times)

    def _end_caps(self, t: np.ndarray) -> np.ndarray:
        """The margin a collocation point at times ``t`` may be asked near a pinned end ball
        nearer a constraint than ``tube.margin`` (issue 27: a valid start ball 0.004 m below an
        obstacle, held-out NarrowPassage moved seed 10): the end ball's own least margin m_E
        (workspace and obstacles, >= 0) plus END_CAP_RATE times the time from that end, so
        the points just after t = 0 ask only what a radius leaving the ball at that rate
        reaches (training otherwise spent 5000 epochs, not converged, on a tube verify
        certifies). +inf where the end ball has the margin: other tasks are untouched.
        Training's targets only: the proof asks every constraint at every instant."""
        from ..geometry import Obstacles, workspace_margins

        if not hasattr(self, "_end_margin"):
            task, bc = self.spec.task, self.bc
            obs = Obstacles.from_task(task)
            ends = []
            for c, r, at in ((bc.c_start, bc.r_start, 0.0), (bc.c_target, bc.r_target,
                                                             bc.horizon)):  # fmt: skip
                x = np.asarray(c, float)[None]
                m = float(workspace_margins(x, np.array([r]), task.workspace).min())
                if obs.count:
                    m = min(m, float(obs.signed_distance(x, np.array([at])).min()) - r)
                ends.append(max(m, 0.0))
            self._end_margin = tuple(ends)
        m_s, m_t = self._end_margin
        ends = ((np.float64(m_s), 0.0), (np.float64(m_t), float(self.bc.horizon)))
        return end_caps(t, ends, float(self.spec.tube.margin), hold=False)

    def ansatz_at(self, t: Any) -> dict[str, Any]:
        """The time-only parts of the exact ansatz at times ``t`` (a tensor): what
        :meth:`forward` combines with the network (a fleet also evaluates at its pair times)."""
        torch, bc = self.torch, self.bc
        s = t / bc.horizon
        g, dg = s * (1.0 - s), 1.0 - 2.0 * s
        a = {"s": s, "g": g, "dg": dg, "g_col": g[:, None], "dg_col": dg[:, None], "t": t}
        if bc.base is not None:  # the base curve is fixed: its values once per collocation set
            parts = bc.base_parts(s.detach().cpu().numpy())
            ten = [torch.as_tensor(x, dtype=t.dtype, device=t.device) for x in parts]
            a.update(base_c=ten[0], base_r=ten[1], slope_c=ten[2], slope_r=ten[3])
            return _joined(a)
        sc = s[:, None]
        cs = torch.as_tensor(bc.c_start, dtype=t.dtype, device=t.device)
        ct = torch.as_tensor(bc.c_target, dtype=t.dtype, device=t.device)
        a.update(  # the time-only parts of tube.forward, in its order of operations
            base_c=(1.0 - sc) * cs + sc * ct,
            base_r=(1.0 - s) * bc.r_start + s * bc.r_target,
            slope_c=ct - cs,
            slope_r=bc.r_target - bc.r_start,
        )
        return _joined(a)

    def zero_output(self) -> None:
        """Set the last layer to zero: the tube starts exactly on its base (a fleet's warm
        start, planned clear of the other agents, is not disturbed by the initialization)."""
        size = math.prod(self.shapes[-2]) + math.prod(self.shapes[-1])
        with self.torch.no_grad():
            self.theta[-size:] = 0.0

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
        # one split of theta, not a slice per tensor: its backward concatenates the pieces'
        # gradients in one node, where each slice's padded its own to theta's size with
        # zeros to be summed (x + 0 = x: the same gradient in fewer operations an epoch)
        pieces = self.theta.split(self.sizes_flat)
        views = [q.view(shape) for q, shape in zip(pieces, self.shapes, strict=True)]
        ws, bs = views[0::2], views[1::2]
        ws[-1] = ws[-1] * self.out_scale[:, None]
        bs[-1] = bs[-1] * self.out_scale
        return ws, bs

    def forward(self, at: dict[str, Any] | None = None) -> tuple[Any, Any, Any, Any]:
        """c, r, dc/dt, dr/dt at the collocation points (or at the times of ``at``, an
        :meth:`ansatz_at`): :func:`pinstt_cli.tube.forward`.

        With the exact ansatz the parts that depend on time only are precomputed once per
        collocation set (:meth:`set_points`); the operations left are those of tube.forward in
        the same order, so the values are identical (tested).
        """
        from ..tube import forward, network

        ws, bs = self.effective()
        act = self.activation
        a = self.ansatz if at is None else at
        if not self.exact:
            return forward(ws, bs, act, self.bc, a["t"], True)
        out, dout = network(ws, bs, act, a["s"], True)
        # centre and radius columns at once ((T, n+1): each entry the operations of
        # tube.forward on its column, c = B_c + g N_c, r = B_r + g N_r and their derivatives,
        # in its order), then split: the same floats and gradients in fewer operations
        val = a["base"] + a["g_col"] * out
        der = (a["slope"] + a["dg_col"] * out + a["g_col"] * dout) / self.bc.horizon
        return val[:, :-1], val[:, -1], der[:, :-1], der[:, -1]

    def _acceleration_violation(self, p: Any) -> Any:
        """relu(||d²c/dt²|| - A) at the collocation points (tube_acceleration's formulas)."""
        from ..tube_acceleration import second_derivative

        ws, bs = self.effective()
        a_c, _ = second_derivative(ws, bs, self.activation, self.bc, p.times, True)
        return self.losses.acceleration_violation(a_c, p)

    def evaluate(self) -> tuple[Any, dict[str, Any], dict[str, Any], float]:
        """(total loss, terms, per-point violations, boundary error) at the current weights."""
        p = self.problem
        c, r, dc, dr = self.forward()
        viol = self.losses.violations(c, r, dc, dr, p, self.pairs.current(c, r))
        if p.lip_acceleration is not None:  # tube.lipschitz.acceleration
            viol[self.losses.ACCEL_TERM] = self._acceleration_violation(p)
        if p.start_velocity is not None:  # a tracked double integrator starts at v_0
            zero = self.torch.zeros(1, dtype=p.times.dtype, device=p.times.device)
            dc0 = self.forward(self.ansatz_at(zero))[2]
            viol[self.losses.START_TERM] = self.losses.start_velocity_violation(dc0, p)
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
        if zero and not self.pairs.confirm():  # implied by the active set; checked
            zero = False
        return zero and (self.exact or bc_err <= BOUNDARY_TOL)

    def tube(self, metadata: dict[str, Any]) -> Tube:
        ws, bs = self.effective()
        to_np = [w.detach().to("cpu", self.torch.float64).numpy().copy() for w in ws]
        to_npb = [b.detach().to("cpu", self.torch.float64).numpy().copy() for b in bs]
        return Tube(self.spec, tuple(to_np), tuple(to_npb), self.activation, metadata, self.bc.base)


def _joined(a: dict[str, Any]) -> dict[str, Any]:
    """An :meth:`Trainer.ansatz_at` with its base and slope also as (T, n+1) columns
    (centre, then radius; the straight line's slope one (n+1,) row) for :meth:`Trainer.forward`."""
    import torch

    base_r, slope_r = a["base_r"], a["slope_r"]
    a["base"] = torch.cat([a["base_c"], base_r[:, None]], dim=1)
    if not torch.is_tensor(slope_r):  # the straight line's: one row for every time
        tail = torch.tensor([slope_r], dtype=a["slope_c"].dtype, device=a["slope_c"].device)
        a["slope"] = torch.cat([a["slope_c"], tail])
    else:
        a["slope"] = torch.cat([a["slope_c"], slope_r[:, None]], dim=1)
    return a


def _with_knots(times: np.ndarray, base: BaseCurve, horizon: float) -> np.ndarray:
    """The collocation times with the base curve's knots and piece midpoints added (sorted,
    unique): a spline piece shorter than the collocation spacing gets points of its own."""
    k = base.knots
    extra = np.concatenate([k, 0.5 * (k[:-1] + k[1:])]) * horizon
    return np.unique(np.clip(np.concatenate([times, extra]), 0.0, horizon))
