"""The tube Γ(t) = B(c(t), r(t)): an MLP of normalized time with the exact boundary ansatz.

Network. s = t / t_c in [0, 1]; h_0 = s; h_l = act(W_l h_{l-1} + b_l) for the hidden layers;
N(s) = W_L h_{L-1} + b_L in R^{n+1}, split as N_c (first n) and N_r (last).

Ansatz (``boundary: exact``, beyond the paper, which only penalizes the boundary conditions):

    c(t) = (1 - s) c_S + s c_T + s (1 - s) N_c(s)
    r(t) = (1 - s) r_S + s r_T + s (1 - s) N_r(s)

so Γ(0) = S and Γ(t_c) = T exactly. With ``boundary: penalty`` (the paper's form),
c = N_c(s), r = N_r(s) and the boundary conditions are a soft MSE loss.

Derivatives are forward mode: dh_l/ds = act'(z_l) * (W_l dh_{l-1}/ds), and dc/dt = (dc/ds)/t_c.

One implementation (:func:`forward`) serves numpy (evaluation, verification, simulation) and
torch (training): it only uses operators both share.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from .spec import Spec

ACTIVATIONS = ("tanh", "softplus", "sin")


def _act(name: str, z: Any, torch_mode: bool) -> tuple[Any, Any]:
    """(act(z), act'(z)) for numpy arrays or torch tensors."""
    if torch_mode:
        import torch

        if name == "tanh":
            h = torch.tanh(z)
            return h, 1.0 - h * h
        if name == "softplus":
            return torch.nn.functional.softplus(z), torch.sigmoid(z)
        if name == "sin":
            return torch.sin(z), torch.cos(z)
    else:
        if name == "tanh":
            h = np.tanh(z)
            return h, 1.0 - h * h
        if name == "softplus":
            return np.logaddexp(0.0, z), 0.5 * (1.0 + np.tanh(0.5 * z))
        if name == "sin":
            return np.sin(z), np.cos(z)
    raise ValueError(f"unknown activation '{name}' (valid: {', '.join(ACTIVATIONS)})")


@dataclass(frozen=True)
class Boundary:
    """The constants of the ansatz: start and target balls and the horizon."""

    c_start: np.ndarray  # (n,)
    c_target: np.ndarray  # (n,)
    r_start: float
    r_target: float
    horizon: float
    exact: bool = True

    @classmethod
    def from_spec(cls, spec: Spec) -> Boundary:
        t = spec.task
        return cls(
            np.asarray(t.start.center, float),
            np.asarray(t.target.center, float),
            float(t.start.radius),
            float(t.target.radius),
            float(t.horizon),
            spec.tube.boundary == "exact",
        )


def network(
    weights: list[Any], biases: list[Any], activation: str, s: Any, torch_mode: bool = False
) -> tuple[Any, Any]:
    """N(s) and dN/ds for s of shape (T,): returns two (T, n+1) arrays.

    weights[l] has shape (out, in) like torch.nn.Linear; biases[l] shape (out,).
    """
    h = s[:, None]
    dh = h * 0.0 + 1.0
    last = len(weights) - 1
    for i, (w, b) in enumerate(zip(weights, biases, strict=True)):
        z = h @ w.T + b
        dz = dh @ w.T
        if i == last:
            return z, dz
        h, dact = _act(activation, z, torch_mode)
        dh = dact * dz
    raise ValueError("a network needs at least one layer")


def forward(
    weights: list[Any],
    biases: list[Any],
    activation: str,
    bc: Boundary,
    t: Any,
    torch_mode: bool = False,
) -> tuple[Any, Any, Any, Any]:
    """c(t), r(t), dc/dt, dr/dt for times t (T,): shapes (T, n), (T,), (T, n), (T,)."""
    s = t / bc.horizon
    out, dout = network(weights, biases, activation, s, torch_mode)
    nc, nr, dnc, dnr = out[:, :-1], out[:, -1], dout[:, :-1], dout[:, -1]
    if not bc.exact:
        return nc, nr, dnc / bc.horizon, dnr / bc.horizon
    cs, ct = bc.c_start, bc.c_target
    if torch_mode:
        import torch

        cs = torch.as_tensor(cs, dtype=t.dtype, device=t.device)
        ct = torch.as_tensor(ct, dtype=t.dtype, device=t.device)
    sc = s[:, None]
    g, dg = s * (1.0 - s), 1.0 - 2.0 * s  # s(1-s) and its derivative
    c = (1.0 - sc) * cs + sc * ct + g[:, None] * nc
    r = (1.0 - s) * bc.r_start + s * bc.r_target + g * nr
    dc = (ct - cs) + dg[:, None] * nc + g[:, None] * dnc
    dr = (bc.r_target - bc.r_start) + dg * nr + g * dnr
    return c, r, dc / bc.horizon, dr / bc.horizon


def architecture(spec: Spec, hidden: Any = None, activation: str | None = None) -> dict[str, Any]:
    """The network layout ``spec`` asks for: what a checkpoint's weights must match.

    ``hidden`` / ``activation`` override the spec's (the layout training escalated to, see
    docs/train.md, "Escalation"); input, output and boundary always come from the spec.
    """
    return {
        "input": 1,
        "hidden": [int(h) for h in (spec.tube.hidden if hidden is None else hidden)],
        "output": spec.dim + 1,
        "activation": spec.tube.activation if activation is None else str(activation),
        "boundary": spec.tube.boundary,
    }


def layer_shapes(spec: Spec) -> list[tuple[int, int]]:
    """(out, in) of every layer, like torch.nn.Linear: 1 -> hidden... -> n + 1."""
    return architecture_shapes(architecture(spec))


def architecture_shapes(arch: dict[str, Any]) -> list[tuple[int, int]]:
    """(out, in) of every layer of an :func:`architecture` dict: input -> hidden... -> output."""
    sizes = [int(arch["input"]), *(int(h) for h in arch["hidden"]), int(arch["output"])]
    return [(int(o), int(i)) for i, o in zip(sizes[:-1], sizes[1:], strict=True)]


def tube_architecture(tube: Tube) -> dict[str, Any]:
    """The layout a tube's weights actually have (hidden widths from the weight shapes)."""
    return architecture(
        tube.spec, [int(np.shape(w)[0]) for w in tube.weights[:-1]], tube.activation
    )


@dataclass(frozen=True)
class Tube:
    """A trained tube: weights (float64 numpy), its spec, and training metadata.

    The stable API other tools read tubes through:
      * ``evaluate(t)``: times (T,) in seconds -> centers (T, n), radii (T,)
      * ``derivative(t)``: times (T,) -> dc/dt (T, n), dr/dt (T,)
      * ``spec``: the embedded :class:`~pinstt_cli.spec.Spec`
    """

    spec: Spec
    weights: tuple[np.ndarray, ...]
    biases: tuple[np.ndarray, ...]
    activation: str
    metadata: dict[str, Any] = field(default_factory=dict)

    @cached_property
    def boundary(self) -> Boundary:
        return Boundary.from_spec(self.spec)

    @property
    def horizon(self) -> float:
        return float(self.spec.task.horizon)

    @property
    def dim(self) -> int:
        return self.spec.dim

    @property
    def converged(self) -> bool:
        return bool(self.metadata.get("training", {}).get("converged", False))

    def _all(self, t: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=np.float64).reshape(-1)
        return forward(list(self.weights), list(self.biases), self.activation, self.boundary, t)

    def evaluate(self, t: Any) -> tuple[np.ndarray, np.ndarray]:
        c, r, _, _ = self._all(t)
        return c, r

    def derivative(self, t: Any) -> tuple[np.ndarray, np.ndarray]:
        _, _, dc, dr = self._all(t)
        return dc, dr
