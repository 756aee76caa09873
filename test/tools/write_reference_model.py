#!/usr/bin/env python3
"""Writes a small model in the ATLA reference's torch.save layout, without torch, for
tools/test_import_atla_model: a zip archive whose archive/data.pkl (pickle protocol 2, as torch
writes it) names torch's tensor rebuild function and storage classes, numpy's array
reconstruction and the reference's Env / ZFilter / RunningStat classes, each registered here as
a stand-in module so that pickle records the names the reference's files hold.

  write_reference_model.py --kind lstm|mlp [--format zip|legacy] --out DIR

writes DIR/model.model and DIR/expected.json: a few raw observations and what the policy's mean
and value are for them, in sequence, computed here with PyTorch's conventions (two LSTM biases,
gates i, f, g, o, the ZFilter's (x - mean) / (std + 1e-8) clipped). One weight is stored
transposed (a non-contiguous stride) so that the importer's stride handling is exercised.
"""
import argparse
import collections
import io
import json
import math
import os
import pickle
import random
import struct
import sys
import types
import zipfile


def module(name):
    m = types.ModuleType(name)
    sys.modules[name] = m
    return m


torch = module("torch")
torch_utils = module("torch._utils")
numpy = module("numpy")
numpy_core = module("numpy.core")
multiarray = module("numpy.core.multiarray")
torch_utils_ref = module("policy_gradients.torch_utils")
module("policy_gradients")
custom_env = module("policy_gradients.custom_env")


def _rebuild_tensor_v2(*args):
    raise RuntimeError("a stand-in: only its name is pickled")


_rebuild_tensor_v2.__module__ = "torch._utils"
torch_utils._rebuild_tensor_v2 = _rebuild_tensor_v2


def _reconstruct(*args):
    raise RuntimeError("a stand-in")


_reconstruct.__module__ = "numpy.core.multiarray"
multiarray._reconstruct = _reconstruct


def stand_in(mod, name):
    cls = type(name, (), {"__module__": mod.__name__})
    setattr(mod, name, cls)
    return cls


FloatStorage = stand_in(torch, "FloatStorage")
ndarray = stand_in(numpy, "ndarray")
dtype_class = stand_in(numpy, "dtype")
Env = stand_in(custom_env, "Env")
ZFilter = stand_in(torch_utils_ref, "ZFilter")
RunningStat = stand_in(torch_utils_ref, "RunningStat")
Identity = stand_in(torch_utils_ref, "Identity")


class Storage:
    def __init__(self, key, values):
        self.key, self.values = key, values


class Tensor:
    """Pickled as torch pickles a tensor: _rebuild_tensor_v2(storage, offset, size, stride, ...)."""
    def __init__(self, storage, offset, size, stride):
        self.storage, self.offset, self.size, self.stride = storage, offset, size, stride

    def __reduce__(self):
        return (_rebuild_tensor_v2, (self.storage, self.offset, tuple(self.size), tuple(self.stride),
                                     False, collections.OrderedDict()))


class Dtype:
    def __reduce__(self):
        return (dtype_class, ("f8", False, True), (3, "<", None, None, None, -1, -1, 0))


class NumpyArray:
    def __init__(self, values):
        self.values = values

    def __reduce__(self):
        raw = struct.pack(f"<{len(self.values)}d", *self.values)
        return (_reconstruct, (ndarray, (0,), b"b"), (1, (len(self.values),), Dtype(), False, raw))


class Instance:
    """An instance of one of the reference's classes, with its __dict__ as its state."""
    def __init__(self, cls, state):
        self.cls, self.state = cls, state

    def __reduce__(self):
        return (self.cls, (), self.state)


class Writer:
    def __init__(self):
        self.storages = []
        self.rng = random.Random(7)

    def tensor(self, rows, cols=None, transposed=False, scale=0.5):
        n = rows * (cols or 1)
        values = [self.rng.uniform(-scale, scale) for _ in range(n)]
        storage = Storage(str(len(self.storages)), values)
        self.storages.append(storage)
        if cols is None:
            return Tensor(storage, 0, [rows], [1]), values
        if transposed:  # stored column-major: element (r, c) at c * rows + r
            logical = [[values[c * rows + r] for c in range(cols)] for r in range(rows)]
            return Tensor(storage, 0, [rows, cols], [1, rows]), logical
        return Tensor(storage, 0, [rows, cols], [cols, 1]), [values[r * cols:(r + 1) * cols] for r in range(rows)]

    def save(self, path, obj, legacy):
        buf = io.BytesIO()
        p = pickle.Pickler(buf, protocol=2)
        # The legacy format's id has a sixth field, the view (None: the whole storage).
        p.persistent_id = lambda o: ((("storage", FloatStorage, o.key, "cpu", len(o.values))
                                      + ((None,) if legacy else ())) if isinstance(o, Storage) else None)
        p.dump(obj)
        if legacy:  # torch.save before PyTorch 1.6
            with open(path, "wb") as f:
                for header in (0x1950a86a20f9469cfc6c, 1001,
                               {"protocol_version": 1001, "little_endian": True,
                                "type_sizes": {"short": 2, "int": 4, "long": 4}}):
                    pickle.dump(header, f, protocol=2)
                f.write(buf.getvalue())
                pickle.dump([s.key for s in self.storages], f, protocol=2)
                for s in self.storages:
                    f.write(struct.pack("<q", len(s.values)) + struct.pack(f"<{len(s.values)}f", *s.values))
            return
        with zipfile.ZipFile(path, "w") as z:
            z.writestr("archive/data.pkl", buf.getvalue())
            for s in self.storages:
                z.writestr(f"archive/data/{s.key}", struct.pack(f"<{len(s.values)}f", *s.values))
            z.writestr("archive/version", "3\n")


def f32(x):
    return struct.unpack("<f", struct.pack("<f", x))[0]


def matvec(w, x, b=None):
    return [sum(f32(wij) * xj for wij, xj in zip(row, x)) + (f32(b[i]) if b else 0.0) for i, row in enumerate(w)]


def sigmoid(x):
    return 1.0 / (1.0 + math.exp(-x))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--kind", choices=("lstm", "mlp"), required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--format", choices=("zip", "legacy"), default="zip",
                    help="torch.save's zip archive (PyTorch >= 1.6) or its legacy stream")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    obs, actions, embed, hidden = 4, 2, 5, 3
    w = Writer()
    policy, value = collections.OrderedDict(), collections.OrderedDict()
    nets = {}
    for name, sd, head, out in (("policy", policy, "output_layer" if args.kind == "lstm" else "final_mean", actions),
                                ("value", value, "output_layer" if args.kind == "lstm" else "final", 1)):
        if name == "value" and args.kind == "lstm":
            head = "final"
        if args.kind == "lstm":
            e_w, e_wl = w.tensor(embed, obs, transposed=(name == "policy"))
            e_b, e_bl = w.tensor(embed)
            ih, ihl = w.tensor(4 * hidden, embed)
            hh, hhl = w.tensor(4 * hidden, hidden)
            bih, bihl = w.tensor(4 * hidden)
            bhh, bhhl = w.tensor(4 * hidden)
            o_w, o_wl = w.tensor(out, hidden)
            o_b, o_bl = w.tensor(out)
            sd.update({"embedding_layer.weight": e_w, "embedding_layer.bias": e_b,
                       "lstm.weight_ih_l0": ih, "lstm.weight_hh_l0": hh,
                       "lstm.bias_ih_l0": bih, "lstm.bias_hh_l0": bhh,
                       f"{head}.weight": o_w, f"{head}.bias": o_b})
            nets[name] = ("lstm", e_wl, e_bl, ihl, hhl, bihl, bhhl, o_wl, o_bl)
        else:
            l0, l0w = w.tensor(embed, obs, transposed=(name == "policy"))
            b0, b0w = w.tensor(embed)
            l1, l1w = w.tensor(embed, embed)
            b1, b1w = w.tensor(embed)
            o_w, o_wl = w.tensor(out, embed)
            o_b, o_bl = w.tensor(out)
            sd.update({"affine_layers.0.weight": l0, "affine_layers.0.bias": b0,
                       "affine_layers.1.weight": l1, "affine_layers.1.bias": b1,
                       f"{head}.weight": o_w, f"{head}.bias": o_b})
            nets[name] = ("mlp", [(l0w, b0w), (l1w, b1w)], o_wl, o_bl)
    log_std, log_std_values = w.tensor(actions)
    policy["log_stdev"] = log_std
    policy.move_to_end("log_stdev", last=False)
    policy._metadata = collections.OrderedDict()  # as torch's state dicts carry
    mean = [0.3, -0.2, 1.5, 0.0]
    m2 = [40.0, 2.5, 90.0, 0.001]
    count = 1000
    rs = Instance(RunningStat, {"_n": count, "_M": NumpyArray(mean), "_S": NumpyArray(m2)})
    zfilter = Instance(ZFilter, {"center": True, "scale": True, "clip": 10.0, "rs": rs,
                                 "prev_filter": Instance(Identity, {}), "read_only": False})
    env = Instance(Env, {"state_filter": zfilter, "num_features": obs, "num_actions": actions})
    w.save(os.path.join(args.out, "model.model"),
           {"policy_model": policy, "val_model": value, "envs": [env], "iteration": 5},
           args.format == "legacy")

    observations = [[0.5, -0.1, 2.0, 0.0], [0.1, 0.0, 1.0, 0.01], [-0.4, 0.3, 1.7, -0.02]]
    std = [math.sqrt(s / (count - 1)) for s in m2]

    def normalized(x):
        return [max(-10.0, min(10.0, (xi - m) / (s + 1e-8))) for xi, m, s in zip(x, mean, std)]

    expected = {"observations": observations, "log_std": [f32(v) for v in log_std_values]}
    for name, net in nets.items():
        outs = []
        if net[0] == "lstm":
            _, e_w, e_b, ih, hh, bih, bhh, o_w, o_b = net
            h, c = [0.0] * hidden, [0.0] * hidden
            for x in observations:
                e = matvec(e_w, normalized(x), e_b)
                g = [a + b + f32(p) + f32(q) for a, b, p, q in zip(matvec(ih, e), matvec(hh, h), bih, bhh)]
                i = [sigmoid(v) for v in g[:hidden]]
                f = [sigmoid(v) for v in g[hidden:2 * hidden]]
                cell = [math.tanh(v) for v in g[2 * hidden:3 * hidden]]
                o = [sigmoid(v) for v in g[3 * hidden:]]
                c = [fj * cj + ij * gj for fj, cj, ij, gj in zip(f, c, i, cell)]
                h = [oj * math.tanh(cj) for oj, cj in zip(o, c)]
                outs.append(matvec(o_w, h, o_b))
        else:
            _, layers, o_w, o_b = net
            for x in observations:
                y = normalized(x)
                for lw, lb in layers:
                    y = [math.tanh(v) for v in matvec(lw, y, lb)]
                outs.append(matvec(o_w, y, o_b))
        expected[name] = outs
    with open(os.path.join(args.out, "expected.json"), "w") as f:
        json.dump(expected, f)


if __name__ == "__main__":
    main()
