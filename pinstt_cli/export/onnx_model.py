"""``pinstt export --to onnx``: the tube t -> (c, r, dc/dt, dr/dt) as an ONNX model.

Built with the ``onnx`` package (the format's reference library: its helpers write the
protobuf and its checker validates the graph), opset 17 and IR version 8 pinned, float64
throughout. The graph is :func:`pinstt_cli.tube.forward` node by node: s = t / t_c, the
layers as MatMul + Add with the forward-mode derivative (MatMul of dh), the activation and its
derivative (tanh: 1 - h h; softplus: Relu(z) + Log(1 + Exp(-|z|)) and 0.5 (1 + tanh(z / 2));
sin: Sin, Cos), then the ansatz: the straight line, the base curve (its piece as the number
of interior knots <= s, then Gather; the cubic Hermite terms in numpy's order) or the
penalty form. ONNX Runtime agrees with pinstt to ~1e-16 (tests/test_export.py; float64
kernels of ONNX Runtime's CPU provider).

Inputs: ``t`` (T,) float64 seconds. Outputs: ``c`` (T, n), ``r`` (T,), ``dc`` (T, n),
``dr`` (T,); a fleet in one model: ``c`` (T, A, n), ``r`` (T, A), ... in the agents' order
(metadata ``agents``). The provenance (hashes, the certificate's status) is in the model's
metadata_props.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from ..errors import InputError

OPSET = 17
IR_VERSION = 8


def _onnx() -> Any:
    try:
        import onnx
    except ImportError:
        raise InputError(
            "--to onnx needs the optional dependency onnx: pip install 'pinstt[export]'"
        ) from None
    return onnx


class _Graph:
    """A tiny builder: initializers and nodes with unique names."""

    def __init__(self, onnx: Any) -> None:
        self.onnx = onnx
        self.nodes: list[Any] = []
        self.inits: list[Any] = []
        self.count = 0
        self.scalars: dict[float, str] = {}

    def _name(self, base: str) -> str:
        self.count += 1
        return f"{base}_{self.count}"

    def const(self, value: Any, base: str = "k", dtype: Any = np.float64) -> str:
        arr = np.asarray(value, dtype=dtype)
        name = self._name(base)
        self.inits.append(self.onnx.numpy_helper.from_array(arr, name))
        return name

    def num(self, value: float) -> str:
        """A float64 scalar, one initializer per value."""
        key = float(value)
        if key not in self.scalars:
            self.scalars[key] = self.const(key, "c")
        return self.scalars[key]

    def op(self, op_type: str, *inputs: str, **attrs: Any) -> str:
        out = self._name(op_type.lower())
        self.nodes.append(self.onnx.helper.make_node(op_type, list(inputs), [out], **attrs))
        return out

    def axes(self, *axes: int) -> str:
        return self.const(np.array(axes, dtype=np.int64), "axes", np.int64)


def _activation(g: _Graph, name: str, z: str) -> tuple[str, str]:
    """(act(z), act'(z)) as tube._act writes them."""
    if name == "tanh":
        h = g.op("Tanh", z)
        return h, g.op("Sub", g.num(1.0), g.op("Mul", h, h))
    if name == "softplus":
        one, half = g.num(1.0), g.num(0.5)
        soft = g.op(
            "Add",
            g.op("Relu", z),
            g.op("Log", g.op("Add", one, g.op("Exp", g.op("Neg", g.op("Abs", z))))),
        )
        return soft, g.op("Mul", half, g.op("Add", one, g.op("Tanh", g.op("Mul", half, z))))
    if name == "sin":
        return g.op("Sin", z), g.op("Cos", z)
    raise InputError(f"unknown activation '{name}'")


def _agent(g: _Graph, tube: Any, t: str) -> tuple[str, str, str, str]:
    """c (T, n), r (T, 1), dc (T, n), dr (T, 1) of one agent's tube."""
    bc = tube.boundary
    n = tube.dim
    horizon = g.num(bc.horizon)
    s = g.op("Div", t, horizon)
    s2 = g.op("Unsqueeze", s, g.axes(1))  # (T, 1)
    h, dh = s2, None
    weights, biases = list(tube.weights), list(tube.biases)
    for i, (w, b) in enumerate(zip(weights, biases, strict=True)):
        wt = g.const(np.asarray(w, float).T, f"w{i}")
        z = g.op("Add", g.op("MatMul", h, wt), g.const(np.asarray(b, float), f"b{i}"))
        dz = wt if dh is None else g.op("MatMul", dh, wt)  # the first layer's dh is 1
        if i == len(weights) - 1:
            out, dout = z, dz
            break
        h, dact = _activation(g, tube.activation, z)
        dh = g.op("Mul", dact, dz)
    cols = lambda x, a, b: g.op("Slice", x, g.axes(a), g.axes(b), g.axes(1))  # noqa: E731
    nc, nr, dnc, dnr = cols(out, 0, n), cols(out, n, n + 1), cols(dout, 0, n), cols(dout, n, n + 1)
    if not bc.exact:
        return nc, nr, g.op("Div", dnc, horizon), g.op("Div", dnr, horizon)
    one, two = g.num(1.0), g.num(2.0)
    gg = g.op("Mul", s2, g.op("Sub", one, s2))
    dg = g.op("Sub", one, g.op("Mul", two, s2))
    if bc.base is None:
        a = g.op("Sub", one, s2)
        c = g.op(
            "Add",
            g.op(
                "Add",
                g.op("Mul", a, g.const(bc.c_start, "cs")),
                g.op("Mul", s2, g.const(bc.c_target, "ct")),
            ),
            g.op("Mul", gg, nc),
        )
        r = g.op(
            "Add",
            g.op(
                "Add",
                g.op("Mul", a, g.const(bc.r_start, "rs")),
                g.op("Mul", s2, g.const(bc.r_target, "rt")),
            ),
            g.op("Mul", gg, nr),
        )
        base_dc = g.const(bc.c_target - bc.c_start, "dcs")
        base_dr = g.const(bc.r_target - bc.r_start, "drs")
    else:
        bv, bd = _base(g, bc.base, s)
        c, r = (
            g.op("Add", cols(bv, 0, n), g.op("Mul", gg, nc)),
            g.op("Add", cols(bv, n, n + 1), g.op("Mul", gg, nr)),
        )
        base_dc, base_dr = cols(bd, 0, n), cols(bd, n, n + 1)
    dc = g.op("Add", g.op("Add", base_dc, g.op("Mul", dg, nc)), g.op("Mul", gg, dnc))
    dr = g.op("Add", g.op("Add", base_dr, g.op("Mul", dg, nr)), g.op("Mul", gg, dnr))
    return c, r, g.op("Div", dc, horizon), g.op("Div", dr, horizon)


def _base(g: _Graph, base: Any, s: str) -> tuple[str, str]:
    """B(s) and dB/ds (T, n + 1): BaseCurve.evaluate."""
    k = base.knots
    m = base.pieces
    thresholds = np.concatenate([k[1:m], [np.inf]])  # piece = #(interior knots <= s)
    ge = g.op("GreaterOrEqual", g.op("Unsqueeze", s, g.axes(1)), g.const(thresholds[None], "knots"))
    idx = g.op("ReduceSum", g.op("Cast", ge, to=7), g.axes(1), keepdims=0)  # 7: INT64
    take = lambda arr, nm: g.op("Gather", g.const(arr, nm), idx, axis=0)  # noqa: E731
    s0, d = take(k[:-1], "s0"), take(k[1:] - k[:-1], "dk")
    tau = g.op("Unsqueeze", g.op("Div", g.op("Sub", s, s0), d), g.axes(1))
    dcol = g.op("Unsqueeze", d, g.axes(1))
    y0, y1 = take(base.values[:-1], "y0"), take(base.values[1:], "y1")
    m0 = g.op("Mul", dcol, take(base.slopes[:-1], "m0"))
    m1 = g.op("Mul", dcol, take(base.slopes[1:], "m1"))
    t2 = g.op("Mul", tau, tau)
    t3 = g.op("Mul", g.op("Mul", tau, tau), tau)
    c = g.num
    mul, add, sub = (
        (lambda a, b: g.op("Mul", a, b)),
        (lambda a, b: g.op("Add", a, b)),
        (lambda a, b: g.op("Sub", a, b)),
    )
    a0 = add(sub(mul(c(2), t3), mul(c(3), t2)), c(1))
    a1 = add(sub(t3, mul(c(2), t2)), tau)
    a2 = sub(mul(c(3), t2), mul(c(2), t3))
    a3 = sub(t3, t2)
    val = add(add(add(mul(a0, y0), mul(a1, m0)), mul(a2, y1)), mul(a3, m1))
    b0 = sub(mul(c(6), t2), mul(c(6), tau))
    b1 = add(sub(mul(c(3), t2), mul(c(4), tau)), c(1))
    b2 = sub(mul(c(6), tau), mul(c(6), t2))
    b3 = sub(mul(c(3), t2), mul(c(2), tau))
    der = g.op("Div", add(add(add(mul(b0, y0), mul(b1, m0)), mul(b2, y1)), mul(b3, m1)), dcol)
    return val, der


def onnx_model_bytes(tubes: list[Any], names: list[str | None], prov: Any) -> bytes:
    """The serialized, checked model of the agents' ``tubes`` (one robot: names [None])."""
    onnx = _onnx()
    helper, tp = onnx.helper, onnx.TensorProto
    g = _Graph(onnx)
    fleet = names[0] is not None
    outs = [_agent(g, tube, "t") for tube in tubes]
    final = {}
    for key, i, squeeze in (("c", 0, False), ("r", 1, True), ("dc", 2, False), ("dr", 3, True)):
        parts = [o[i] for o in outs]
        if squeeze:
            parts = [g.op("Squeeze", p, g.axes(1)) for p in parts]  # (T,)
        if fleet:
            parts = [g.op("Unsqueeze", p, g.axes(1)) for p in parts]
            final[key] = g.op("Concat", *parts, axis=1)
        else:
            final[key] = parts[0]
    for key, name in final.items():
        g.nodes.append(helper.make_node("Identity", [name], [key]))
    n, a = tubes[0].dim, len(tubes)
    shape = (lambda *d: ["T", a, *d]) if fleet else (lambda *d: ["T", *d])
    graph = helper.make_graph(
        g.nodes,
        "pinstt_tube",
        [helper.make_tensor_value_info("t", tp.DOUBLE, ["T"])],
        [
            helper.make_tensor_value_info("c", tp.DOUBLE, shape(n)),
            helper.make_tensor_value_info("r", tp.DOUBLE, shape()),
            helper.make_tensor_value_info("dc", tp.DOUBLE, shape(n)),
            helper.make_tensor_value_info("dr", tp.DOUBLE, shape()),
        ],
        initializer=g.inits,
    )
    model = helper.make_model(
        graph,
        opset_imports=[helper.make_opsetid("", OPSET)],
        producer_name="pinstt",
        producer_version=prov.pinstt_version,
    )
    model.ir_version = IR_VERSION
    model.doc_string = "\n".join(prov.lines())
    meta = {
        k: "" if v is None else (v if isinstance(v, str) else json.dumps(v))
        for k, v in prov.to_dict().items()
    }
    meta["horizon_s"] = repr(float(tubes[0].horizon))
    meta["dim"] = str(n)
    meta["inputs"] = "t: (T,) float64 [s]"
    meta["outputs"] = "c: center [m], r: radius [m], dc: dc/dt [m/s], dr: dr/dt [m/s]; " + (
        "(T, A, ...) in the order of 'agents'" if fleet else "(T, ...)"
    )
    if fleet:
        meta["agents"] = json.dumps([str(x) for x in names])
    helper.set_model_props(model, meta)
    onnx.checker.check_model(model, full_check=True)
    return model.SerializeToString()
