#!/usr/bin/env python3
"""Converts MediaPipe's face detector and face-landmark TFLite graphs to ONNX.

The frozen ONNX copies in ``assets/default/`` were made by this script (see
``scripts/models/fetch_and_convert``); it is kept so that anyone can redo and check
them. It handles exactly the operators those graphs use (CONV_2D,
DEPTHWISE_CONV_2D, PRELU, RELU, ADD, MAX_POOL_2D, PAD, RESHAPE, CONCATENATION,
RESIZE_BILINEAR, DEPTH_TO_SPACE, and DEQUANTIZE / DENSIFY of constant weights,
which are folded), and refuses any other one by name.

Layout: TFLite is NHWC; the ONNX graph is NCHW (what ONNX convolutions take), so
the input is ``[1, 3, H, W]``, RGB scaled as the original expects, and 4-D
outputs come back in NHWC order so that their flattening equals the original's.

Usage: tflite_to_onnx.py IN.tflite OUT.onnx [--check]
``--check`` runs both graphs (LiteRT and onnxruntime) on random input and prints
the largest difference.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
import onnx
import tflite
from onnx import TensorProto, helper, numpy_helper

OPNAMES = {v: k for k, v in tflite.BuiltinOperator.__dict__.items() if not k.startswith("_")}
NP_TYPES = {
    tflite.TensorType.FLOAT32: np.float32,
    tflite.TensorType.FLOAT16: np.float16,
    tflite.TensorType.INT32: np.int32,
    tflite.TensorType.INT64: np.int64,
    tflite.TensorType.UINT8: np.uint8,
    tflite.TensorType.INT8: np.int8,
}


def _index_vector(meta, which: str) -> np.ndarray:
    """A SparseIndexVector union (segments or indices) as a numpy array."""
    kind = getattr(meta, f"Array{which}Type")()
    table = getattr(meta, f"Array{which}")()
    cls = {1: tflite.Int32Vector, 2: tflite.Uint16Vector, 3: tflite.Uint8Vector}.get(kind)
    if cls is None:
        raise SystemExit(f"unsupported sparse index vector type {kind}")
    vec = cls()
    vec.Init(table.Bytes, table.Pos)
    return vec.ValuesAsNumpy().astype(np.int64)


def densify(values: np.ndarray, shape: list[int], sparsity) -> np.ndarray:
    """TFLite's sparse tensor format (traversal order, block map, DENSE/CSR dims) → dense."""
    order = list(sparsity.TraversalOrderAsNumpy())
    block_map = list(sparsity.BlockMapAsNumpy()) if sparsity.BlockMapLength() else []
    n = len(shape)
    metas = [sparsity.DimMetadata(i) for i in range(sparsity.DimMetadataLength())]
    # Sizes of the traversed dimensions (original dims, then block dims).
    block_sizes = [
        metas[order.index(n + k)].DenseSize() if metas[order.index(n + k)].Format() == 0 else None
        for k in range(len(block_map))
    ]
    out = np.zeros(shape, dtype=values.dtype)
    coords = [0] * len(order)
    it = iter(values)

    def recurse(level: int, prev: int) -> None:
        meta = metas[level]
        if meta.Format() == 0:  # DENSE
            size = meta.DenseSize()
            for i in range(size):
                coords[order[level]] = i
                step(level, prev * size + i)
        else:  # SPARSE_CSR
            seg = _index_vector(meta, "Segments")
            idx = _index_vector(meta, "Indices")
            for j in range(seg[prev], seg[prev + 1]):
                coords[order[level]] = int(idx[j])
                step(level, j)

    def step(level: int, pos: int) -> None:
        if level + 1 < len(order):
            recurse(level + 1, pos)
            return
        full = list(coords[:n])
        for k, d in enumerate(block_map):
            full[d] = full[d] * block_sizes[k] + coords[n + k]
        out[tuple(full)] = next(it)

    recurse(0, 0)
    return out


class Converter:
    def __init__(self, path: str):
        with open(path, "rb") as fh:
            buf = fh.read()
        self.model = tflite.Model.GetRootAsModel(buf, 0)
        self.graph = self.model.Subgraphs(0)
        self.nodes: list = []
        self.initializers: list = []
        self.consts: dict[int, np.ndarray] = {}
        self.names: dict[int, str] = {}
        self.counter = 0
        for i in range(self.graph.TensorsLength()):
            t = self.graph.Tensors(i)
            data = self.model.Buffers(t.Buffer()).DataAsNumpy()
            if isinstance(data, np.ndarray) and data.size:
                arr = np.frombuffer(data.tobytes(), dtype=NP_TYPES[t.Type()])
                shape = [int(s) for s in t.ShapeAsNumpy()] if t.ShapeLength() else []
                if t.Sparsity() is None:
                    arr = arr.reshape(shape)
                self.consts[i] = arr

    def tensor(self, i: int):
        return self.graph.Tensors(i)

    def shape(self, i: int) -> list[int]:
        t = self.tensor(i)
        return [int(s) for s in t.ShapeAsNumpy()] if t.ShapeLength() else []

    def fresh(self, base: str) -> str:
        self.counter += 1
        return f"{base}__{self.counter}"

    def name(self, i: int) -> str:
        """The ONNX value of tensor i, in NCHW where it is 4-D."""
        if i in self.names:
            return self.names[i]
        if i in self.consts:
            return self.const(self.consts[i], f"c{i}", layout=True)
        raise SystemExit(f"tensor {self.tensor(i).Name()} is used before it is made")

    def const(self, arr: np.ndarray, base: str, layout: bool = False) -> str:
        if layout and arr.ndim == 4:
            arr = arr.transpose(0, 3, 1, 2)
        nm = self.fresh(base)
        self.initializers.append(numpy_helper.from_array(np.ascontiguousarray(arr), nm))
        return nm

    def node(self, op: str, inputs: list[str], out: str | None = None, **attrs) -> str:
        out = out or self.fresh(op)
        self.nodes.append(helper.make_node(op, inputs, [out], **attrs))
        return out

    def activation(self, x: str, code: int) -> str:
        if code == 0:
            return x
        if code == 1:
            return self.node("Relu", [x])
        if code == 3:
            return self.node("Clip", [x, self.const(np.float32(0), "lo"), self.const(np.float32(6), "hi")])
        raise SystemExit(f"unsupported fused activation {code}")

    @staticmethod
    def same_pads(in_hw, k_hw, strides, dilations=(1, 1)):
        pads_b, pads_e = [], []
        for n, k, s, d in zip(in_hw, k_hw, strides, dilations):
            out = -(-n // s)
            total = max((out - 1) * s + (k - 1) * d + 1 - n, 0)
            pads_b.append(total // 2)
            pads_e.append(total - total // 2)
        return pads_b + pads_e

    def convert(self, path: str) -> None:
        g = self.graph
        for k in range(g.OperatorsLength()):
            op = g.Operators(k)
            oc = self.model.OperatorCodes(op.OpcodeIndex())
            code = max(oc.BuiltinCode(), oc.DeprecatedBuiltinCode())
            opname = OPNAMES.get(code, str(code))
            ins = [int(x) for x in op.InputsAsNumpy()]
            outs = [int(x) for x in op.OutputsAsNumpy()]
            handler = getattr(self, "op_" + opname.lower(), None)
            if handler is None:
                raise SystemExit(f"{path}: operator {opname} is not supported by this converter")
            handler(op, ins, outs)

        inputs, outputs = [], []
        for i in [int(x) for x in g.InputsAsNumpy()]:
            s = self.shape(i)
            nm = self.tensor(i).Name().decode()
            if len(s) == 4:
                s = [s[0], s[3], s[1], s[2]]
            inputs.append(helper.make_tensor_value_info(nm, TensorProto.FLOAT, s))
        for i in [int(x) for x in g.OutputsAsNumpy()]:
            s = self.shape(i)
            nm = self.tensor(i).Name().decode()
            src = self.names[i]
            if len(s) == 4:
                self.node("Transpose", [src], nm, perm=[0, 2, 3, 1])
            else:
                self.node("Identity", [src], nm)
            outputs.append(helper.make_tensor_value_info(nm, TensorProto.FLOAT, s))
        graph = helper.make_graph(self.nodes, "mediapipe", inputs, outputs, self.initializers)
        self.onnx = helper.make_model(
            graph, opset_imports=[helper.make_opsetid("", 13)], producer_name="mimic scripts/models/tflite_to_onnx.py"
        )
        self.onnx.ir_version = 8
        onnx.checker.check_model(self.onnx)

    def set_input_names(self) -> None:
        for i in [int(x) for x in self.graph.InputsAsNumpy()]:
            self.names[i] = self.tensor(i).Name().decode()

    # --- operators -----------------------------------------------------------
    def op_dequantize(self, op, ins, outs):
        src = self.consts.get(ins[0])
        if src is None:
            raise SystemExit("DEQUANTIZE of a non-constant tensor is not supported")
        self.consts[outs[0]] = src.astype(np.float32)

    def op_densify(self, op, ins, outs):
        t = self.tensor(ins[0])
        self.consts[outs[0]] = densify(self.consts[ins[0]], self.shape(ins[0]), t.Sparsity())

    def _conv_common(self, op, ins, outs, depthwise: bool):
        opts = (tflite.DepthwiseConv2DOptions if depthwise else tflite.Conv2DOptions)()
        t = op.BuiltinOptions()
        opts.Init(t.Bytes, t.Pos)
        w = self.consts[ins[1]]
        in_shape = self.shape(ins[0])
        if depthwise:  # [1, kh, kw, C·mult] → [C·mult, 1, kh, kw]
            kh, kw = w.shape[1], w.shape[2]
            wo = w.transpose(3, 0, 1, 2)
            group = in_shape[3]
        else:  # [O, kh, kw, I] → [O, I, kh, kw]
            kh, kw = w.shape[1], w.shape[2]
            wo = w.transpose(0, 3, 1, 2)
            group = 1
        strides = [opts.StrideH(), opts.StrideW()]
        dil = [opts.DilationHFactor(), opts.DilationWFactor()]
        if opts.Padding() == tflite.Padding.SAME:
            pads = self.same_pads(in_shape[1:3], [kh, kw], strides, dil)
        else:
            pads = [0, 0, 0, 0]
        inputs = [self.name(ins[0]), self.const(wo.astype(np.float32), "w")]
        if len(ins) > 2 and ins[2] >= 0:
            inputs.append(self.const(self.consts[ins[2]].astype(np.float32), "b"))
        y = self.node("Conv", inputs, kernel_shape=[kh, kw], strides=strides, dilations=dil, pads=pads, group=group)
        self.names[outs[0]] = self.activation(y, opts.FusedActivationFunction())

    def op_conv_2d(self, op, ins, outs):
        self._conv_common(op, ins, outs, depthwise=False)

    def op_depthwise_conv_2d(self, op, ins, outs):
        self._conv_common(op, ins, outs, depthwise=True)

    def op_prelu(self, op, ins, outs):
        alpha = self.consts[ins[1]].astype(np.float32)
        c = alpha.shape[-1]
        slope = alpha.reshape(-1)[:c].reshape(c, 1, 1) if alpha.size == c else alpha.transpose(2, 0, 1)
        self.names[outs[0]] = self.node("PRelu", [self.name(ins[0]), self.const(slope, "slope")])

    def op_relu(self, op, ins, outs):
        self.names[outs[0]] = self.node("Relu", [self.name(ins[0])])

    def op_add(self, op, ins, outs):
        opts = tflite.AddOptions()
        t = op.BuiltinOptions()
        act = 0
        if t is not None:
            opts.Init(t.Bytes, t.Pos)
            act = opts.FusedActivationFunction()
        y = self.node("Add", [self.name(ins[0]), self.name(ins[1])])
        self.names[outs[0]] = self.activation(y, act)

    def op_max_pool_2d(self, op, ins, outs):
        opts = tflite.Pool2DOptions()
        t = op.BuiltinOptions()
        opts.Init(t.Bytes, t.Pos)
        k = [opts.FilterHeight(), opts.FilterWidth()]
        s = [opts.StrideH(), opts.StrideW()]
        pads = self.same_pads(self.shape(ins[0])[1:3], k, s) if opts.Padding() == tflite.Padding.SAME else [0, 0, 0, 0]
        y = self.node("MaxPool", [self.name(ins[0])], kernel_shape=k, strides=s, pads=pads)
        self.names[outs[0]] = self.activation(y, opts.FusedActivationFunction())

    def op_pad(self, op, ins, outs):
        p = self.consts[ins[1]].astype(np.int64)  # [[b, e] per NHWC dim]
        if p.shape[0] == 4:
            p = p[[0, 3, 1, 2]]
        pads = np.concatenate([p[:, 0], p[:, 1]])
        self.names[outs[0]] = self.node("Pad", [self.name(ins[0]), self.const(pads, "pads")], mode="constant")

    def _nhwc(self, i: int) -> str:
        x = self.name(i)
        return self.node("Transpose", [x], perm=[0, 2, 3, 1]) if len(self.shape(i)) == 4 else x

    def op_reshape(self, op, ins, outs):
        shape = np.array(self.shape(outs[0]), dtype=np.int64)
        y = self.node("Reshape", [self._nhwc(ins[0]), self.const(shape, "shape")])
        if len(shape) == 4:
            y = self.node("Transpose", [y], perm=[0, 3, 1, 2])
        self.names[outs[0]] = y

    def op_concatenation(self, op, ins, outs):
        opts = tflite.ConcatenationOptions()
        t = op.BuiltinOptions()
        opts.Init(t.Bytes, t.Pos)
        axis = opts.Axis()
        rank = len(self.shape(outs[0]))
        if axis < 0:
            axis += rank
        if rank == 4:
            axis = [0, 2, 3, 1][axis]
        y = self.node("Concat", [self.name(i) for i in ins], axis=axis)
        self.names[outs[0]] = self.activation(y, opts.FusedActivationFunction())

    def op_resize_bilinear(self, op, ins, outs):
        opts = tflite.ResizeBilinearOptions()
        t = op.BuiltinOptions()
        opts.Init(t.Bytes, t.Pos)
        mode = "align_corners" if opts.AlignCorners() else "half_pixel" if opts.HalfPixelCenters() else "asymmetric"
        o = self.shape(outs[0])
        sizes = np.array([o[0], o[3], o[1], o[2]], dtype=np.int64)
        empty = self.const(np.zeros(0, dtype=np.float32), "roi")
        self.names[outs[0]] = self.node(
            "Resize",
            [self.name(ins[0]), empty, self.const(np.zeros(0, np.float32), "scales"), self.const(sizes, "sizes")],
            mode="linear",
            coordinate_transformation_mode=mode,
        )

    def op_depth_to_space(self, op, ins, outs):
        opts = tflite.DepthToSpaceOptions()
        t = op.BuiltinOptions()
        opts.Init(t.Bytes, t.Pos)
        self.names[outs[0]] = self.node("DepthToSpace", [self.name(ins[0])], blocksize=opts.BlockSize(), mode="DCR")


def check(tfl: str, onx: str) -> float:
    import onnxruntime as ort
    from ai_edge_litert.interpreter import Interpreter

    it = Interpreter(tfl)
    it.allocate_tensors()
    inp = it.get_input_details()[0]
    x = np.random.default_rng(0).uniform(-1, 1, size=inp["shape"]).astype(np.float32)
    it.set_tensor(inp["index"], x)
    it.invoke()
    ref = [it.get_tensor(o["index"]) for o in it.get_output_details()]
    sess = ort.InferenceSession(onx)
    got = sess.run(None, {sess.get_inputs()[0].name: x.transpose(0, 3, 1, 2)})
    by_name = {o.name: g for o, g in zip(sess.get_outputs(), got)}
    worst = 0.0
    for o, r in zip(it.get_output_details(), ref):
        g = by_name[o["name"]]
        worst = max(worst, float(np.abs(g.reshape(r.shape) - r).max()))
    return worst


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("input")
    ap.add_argument("output")
    ap.add_argument("--check", action="store_true")
    a = ap.parse_args(argv)
    c = Converter(a.input)
    c.set_input_names()
    c.convert(a.input)
    onnx.save(c.onnx, a.output)
    print(f"{a.output}: {len(c.nodes)} nodes, {len(c.initializers)} initializers")
    if a.check:
        print(f"largest difference from LiteRT on random input: {check(a.input, a.output):.3g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
