#!/usr/bin/env python3
"""Imports an agent released with the ATLA reference (huanzhang12/ATLA_robust_RL,
src/models/atla_release/*/model-*.model) as a checkpoint directory our evaluator and
attack_sweep.py read, so that the reference's own agents can be measured under our attack suite.

  ./sarl run import_atla_model.py model-atla-lstm-sappo-hopper.model --out out/ref/atla_lstm_sappo_hopper \\
      --env Hopper-v3 --algorithm atla_sa_ppo_lstm_sgld

A .model file is what the reference's torch.save wrote: a zip archive of a pickle (data.pkl)
whose tensors live in data/<key> (PyTorch >= 1.6), or the legacy stream of pickles followed by
the storages (most of the released files). It is read here without torch: the pickle is loaded with every
class it names replaced by a plain record, and each tensor is read from its storage by its size,
stride and offset. What is taken (atla_reference.md, section 1):
  - policy_model: CtsPolicy (affine_layers.i + final_mean, tanh by default) or CtsLSTMPolicy
    (embedding_layer, lstm, output_layer: a linear embedding, one LSTM, a linear output), and
    log_stdev;
  - val_model: ValueDenseNet (affine_layers.i + final) or ValueLSTMNet (embedding_layer, lstm,
    final);
  - envs[0].state_filter: the ZFilter's RunningStat (n, mean M, sum of squares S: our
    observation filter's count, mean, m2) and its clip.
PyTorch's LSTM keeps two biases; ours is their sum (nn/lstm.h), and both use the gate order
i, f, g, o with row-major (4*hidden, input) weights. The adversary networks in the same file are
not imported. The checkpoint's state.json says where it came from ("imported_from").
The reference trained on the gym v2 tasks (Hopper-v2, ...); our tasks are v3, whose defaults
give the same observations, rewards and terminations (gym_mujoco_envs.md).
Exit 2 with a message naming what is wrong for a file that is not such a model.
"""
import argparse
import array
import builtins
import codecs
import collections
import hashlib
import json
import math
import os
import pickle
import struct
import sys
import zipfile

sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))
from sarl_common import write_atomically  # noqa: E402

# torch's storage classes by name -> array typecodes.
STORAGE_TYPECODE = {"FloatStorage": "f", "DoubleStorage": "d", "HalfStorage": None,
                    "LongStorage": "q", "IntStorage": "i", "ShortStorage": "h",
                    "CharStorage": "b", "ByteStorage": "B", "BoolStorage": "B"}
# numpy dtype strings -> array typecodes (the ZFilter's statistics are numpy arrays).
ARRAY_ITEMSIZE = {code: array.array(code).itemsize for code in "fdqihbB"}
NUMPY_TYPECODE = {"f8": "d", "f4": "f", "i8": "q", "i4": "i"}
ACTIVATIONS = ("tanh", "relu", "identity")


class ModelError(Exception):
    pass


class Record:
    """Whatever class the pickle names (a module, an env, a numpy array): its arguments and the
    state it was given, kept for the reader to look at."""
    def __init__(self, *args, **kwargs):
        self.args, self.state = args, None

    def __setstate__(self, state):
        self.state = state


class Storage:
    """A tensor's storage: `key`'s elements from `base` on (the legacy format's views)."""
    def __init__(self, key, typecode, base=0):
        self.key, self.typecode, self.base = key, typecode, base


class Tensor:
    def __init__(self, storage, offset, size, stride):
        self.storage, self.offset, self.size, self.stride = storage, offset, tuple(size), tuple(stride)


def record_class(module, name):
    return type(name, (Record,), {"module": module})


class ModelUnpickler(pickle.Unpickler):
    def __init__(self, file):
        super().__init__(file)
        self.storages = []

    def find_class(self, module, name):
        if module.startswith("torch") and name in ("_rebuild_tensor_v2", "_rebuild_tensor"):
            return lambda storage, offset, size, stride, *rest: Tensor(storage, offset, size, stride)
        if module.startswith("torch") and name == "_rebuild_parameter":
            return lambda data, *rest: data
        if module.startswith("torch") and name in STORAGE_TYPECODE:
            return name
        if module == "collections" and name == "OrderedDict":
            return collections.OrderedDict  # torch's state dicts (they carry a _metadata attribute)
        if module == "_codecs" and name == "encode":
            return codecs.encode  # how protocol 2 pickles the bytes of a numpy array
        if module == "builtins" and name in ("set", "frozenset", "slice", "complex"):
            return getattr(builtins, name)
        return record_class(module, name)  # nothing from the file is run

    def persistent_load(self, pid):
        # ('storage', storage type, key, location, element count[, view]): the legacy format's
        # view is (view key, offset, size) into the storage `key`.
        if not (isinstance(pid, tuple) and len(pid) >= 3 and pid[0] == "storage"):
            raise ModelError(f"unexpected persistent id {pid!r}")
        kind = pid[1] if isinstance(pid[1], str) else getattr(pid[1], "__name__", str(pid[1]))
        typecode = STORAGE_TYPECODE.get(kind)
        if typecode is None:
            raise ModelError(f"tensor storage {kind}: not supported")
        view = pid[5] if len(pid) > 5 else None
        storage = Storage(str(pid[2]), typecode, int(view[1]) if view else 0)
        self.storages.append(storage)
        return storage


# The first pickle of a file written by torch.save before PyTorch 1.6 (the legacy format).
LEGACY_MAGIC = 0x1950a86a20f9469cfc6c


class Model:
    """A torch.save file: a zip archive (PyTorch >= 1.6: archive/data.pkl, each storage in
    archive/data/<key>) or the legacy stream (pickles of the magic number, the protocol version
    and the system's sizes, then the object, then its storage keys, then each storage in that
    order as an int64 element count and its bytes)."""
    def __init__(self, path):
        self.path = path
        self.raw_storages = {}  # key -> bytes
        with open(path, "rb") as f:
            head = f.read(4)
        if head[:2] == b"PK":
            self.data = self.read_zip(path)
        else:
            self.data = self.read_legacy(path)
        if not isinstance(self.data, dict):
            raise ModelError(f"{path}: holds a {type(self.data).__name__}, expected a dict")
        self.storages = {}

    def read_zip(self, path):
        try:
            z = zipfile.ZipFile(path)
        except (OSError, zipfile.BadZipFile) as e:
            raise ModelError(f"{path}: not a torch.save file ({e})")
        pickles = [n for n in z.namelist() if n.endswith("/data.pkl") or n == "data.pkl"]
        if len(pickles) != 1:
            raise ModelError(f"{path}: expected one data.pkl in the archive, found {len(pickles)}")
        root = pickles[0][:-len("data.pkl")]
        unpickler = ModelUnpickler(z.open(pickles[0]))
        data = self.load(unpickler, "data.pkl")
        for s in unpickler.storages:
            try:
                self.raw_storages[s.key] = z.read(f"{root}data/{s.key}")
            except KeyError:
                raise ModelError(f"{path}: the archive has no data/{s.key}")
        return data

    def read_legacy(self, path):
        with open(path, "rb") as f:
            try:
                magic = pickle.load(f)
            except Exception:
                magic = None
            if magic != LEGACY_MAGIC:
                raise ModelError(f"{path}: not a torch.save file (neither a zip archive nor the "
                                 "legacy format's magic number)")
            for _ in range(2):  # the protocol version, the system's sizes
                pickle.load(f)
            unpickler = ModelUnpickler(f)
            data = self.load(unpickler, "the object")
            keys = pickle.load(f)
            sizes = {s.key: ARRAY_ITEMSIZE[s.typecode] for s in unpickler.storages}
            for key in keys:
                count = struct.unpack("<q", f.read(8))[0]
                size = sizes.get(str(key), 4)
                raw = f.read(count * size)
                if len(raw) != count * size:
                    raise ModelError(f"{path}: storage {key} is cut short")
                self.raw_storages[str(key)] = raw
        return data

    def load(self, unpickler, what):
        try:
            return unpickler.load()
        except (pickle.UnpicklingError, EOFError, AttributeError, TypeError, ValueError) as e:
            raise ModelError(f"{self.path}: {what}: {e}")

    def values(self, t):
        """A tensor's elements in row-major order of its size, as floats."""
        if not isinstance(t, Tensor):
            raise ModelError(f"expected a tensor, found {type(t).__name__}")
        key = t.storage.key
        if key not in self.storages:
            if key not in self.raw_storages:
                raise ModelError(f"{self.path}: no storage {key}")
            raw = array.array(t.storage.typecode)
            raw.frombytes(self.raw_storages[key])
            self.storages[key] = raw
        raw = self.storages[key]
        out = []

        def walk(dim, base):
            if dim == len(t.size):
                out.append(float(raw[base]))
                return
            for i in range(t.size[dim]):
                walk(dim + 1, base + i * t.stride[dim])
        try:
            walk(0, t.storage.base + t.offset)
        except IndexError:
            raise ModelError(f"{self.path}: a tensor of size {t.size} runs past its storage {key}")
        return out


def numpy_array(record, what):
    """The values of a pickled numpy array (numpy.core.multiarray._reconstruct + its state)."""
    state = getattr(record, "state", None)
    try:
        _, shape, dtype, fortran, raw = state
        code = NUMPY_TYPECODE[dtype.args[0]]
    except (TypeError, ValueError, AttributeError, KeyError, IndexError):
        raise ModelError(f"{what}: not a numpy array of a known type")
    a = array.array(code)
    a.frombytes(raw)
    if len(a) != math.prod(shape):
        raise ModelError(f"{what}: {len(a)} values for shape {shape}")
    return list(a)


def state_dict(model, key):
    sd = model.data.get(key)
    if not isinstance(sd, dict):
        raise ModelError(f"{model.path}: no '{key}' state dict (keys: {', '.join(sorted(model.data))})")
    return sd


def dense(model, sd, prefix, activation, what):
    w, b = sd.get(prefix + ".weight"), sd.get(prefix + ".bias")
    if not isinstance(w, Tensor) or len(w.size) != 2:
        raise ModelError(f"{what}: no 2-d tensor {prefix}.weight")
    out, inp = w.size
    bias = model.values(b) if isinstance(b, Tensor) else [0.0] * out
    if len(bias) != out:
        raise ModelError(f"{what}: {prefix}.bias has {len(bias)} values, expected {out}")
    return {"type": "dense", "in": inp, "out": out, "activation": activation,
            "weight": {"shape": [out, inp], "data": model.values(w)}, "bias": bias}


def network(layers):
    return {"format": "sa_rl.network", "version": 1, "input": {"size": layers[0]["in"]},
            "layers": layers}


def mlp(model, sd, head, activation, what):
    layers, i = [], 0
    while f"affine_layers.{i}.weight" in sd:
        layers.append(dense(model, sd, f"affine_layers.{i}", activation, what))
        i += 1
    if not layers:
        raise ModelError(f"{what}: no affine_layers.0.weight")
    layers.append(dense(model, sd, head, "identity", what))
    return network(layers)


def recurrent(model, sd, head, what):
    embedding = dense(model, sd, "embedding_layer", "identity", what)
    w_ih, w_hh = sd.get("lstm.weight_ih_l0"), sd.get("lstm.weight_hh_l0")
    b_ih, b_hh = sd.get("lstm.bias_ih_l0"), sd.get("lstm.bias_hh_l0")
    if not all(isinstance(t, Tensor) for t in (w_ih, w_hh, b_ih, b_hh)):
        raise ModelError(f"{what}: expected lstm.weight_ih_l0, weight_hh_l0, bias_ih_l0, bias_hh_l0")
    if "lstm.weight_ih_l1" in sd:
        raise ModelError(f"{what}: a two-layer LSTM; ours has one")
    gates, inp = w_ih.size
    hidden = gates // 4
    if gates != 4 * hidden or inp != embedding["out"] or w_hh.size != (gates, hidden):
        raise ModelError(f"{what}: LSTM weights of shapes {w_ih.size} and {w_hh.size} do not chain "
                         f"with an embedding of {embedding['out']}")
    lstm = {"type": "lstm", "input": inp, "hidden": hidden,
            "parameters": {"weight_ih": model.values(w_ih), "weight_hh": model.values(w_hh),
                           "bias": [a + b for a, b in zip(model.values(b_ih), model.values(b_hh))]}}
    output = dense(model, sd, head, "identity", what)
    if output["in"] != hidden:
        raise ModelError(f"{what}: {head} takes {output['in']} inputs, the LSTM gives {hidden}")
    return {"type": "recurrent", "embedding": network([embedding]), "lstm": lstm,
            "output": network([output])}


def observation_filter(model, size):
    envs = model.data.get("envs")
    env = envs[0] if isinstance(envs, list) and envs else None
    env_state = getattr(env, "state", None)
    zfilter = env_state.get("state_filter") if isinstance(env_state, dict) else None
    zstate = getattr(zfilter, "state", None)
    if not isinstance(zstate, dict):
        raise ModelError(f"{model.path}: no envs[0].state_filter (the ZFilter of the observations)")
    stat = getattr(zstate.get("rs"), "state", None)
    if not isinstance(stat, dict) or not {"_n", "_M", "_S"} <= set(stat):
        raise ModelError(f"{model.path}: the ZFilter has no running statistics (rs._n, _M, _S)")
    if not (zstate.get("center", True) and zstate.get("scale", True)):
        raise ModelError(f"{model.path}: the ZFilter does not centre and scale; ours does both")
    mean = numpy_array(stat["_M"], "state_filter.rs._M")
    m2 = numpy_array(stat["_S"], "state_filter.rs._S")
    if len(mean) != size or len(m2) != size:
        raise ModelError(f"{model.path}: the ZFilter has {len(mean)} dimensions, the policy {size}")
    count = int(stat["_n"])
    std = [math.sqrt(s / (count - 1)) if count > 1 else abs(m) for m, s in zip(mean, m2)]
    clip = float(zstate.get("clip") or 0.0)
    if not clip > 0:
        raise ModelError(f"{model.path}: the ZFilter does not clip; ours needs a clip")
    return {"clip": clip, "count": count, "frozen": True, "mean": mean, "m2": m2, "std": std}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("model", help="the reference's .model file")
    ap.add_argument("--out", required=True, help="the checkpoint directory to write (created)")
    ap.add_argument("--env", required=True, help="our task it acts in, e.g. Hopper-v3")
    ap.add_argument("--algorithm", required=True,
                    help="the registry's name of what trained it (state.json's algorithm), "
                         "e.g. atla_sa_ppo_lstm_sgld, sa_ppo_convex, ppo")
    ap.add_argument("--activation", default="tanh", choices=ACTIVATIONS,
                    help="an MLP policy's hidden activation (the config's policy_activation)")
    args = ap.parse_args()
    try:
        model = Model(args.model)
        sd = state_dict(model, "policy_model")
        lstm_policy = "lstm.weight_ih_l0" in sd
        what = f"{args.model}: policy_model"
        log_std = model.values(sd.get("log_stdev"))
        if lstm_policy:
            policy = {"format": "sa_rl.network", "version": 1,
                      "recurrent": recurrent(model, sd, "output_layer", what)}
            size = policy["recurrent"]["embedding"]["input"]["size"]
            actions = policy["recurrent"]["output"]["layers"][0]["out"]
        else:
            policy = mlp(model, sd, "final_mean", args.activation, what)
            size, actions = policy["input"]["size"], policy["layers"][-1]["out"]
        if len(log_std) != actions:
            raise ModelError(f"{what}: log_stdev has {len(log_std)} values for {actions} actions")
        policy["log_std"] = log_std
        policy["observation_filter"] = observation_filter(model, size)
        value = None
        if "val_model" in model.data:
            vsd = state_dict(model, "val_model")
            vwhat = f"{args.model}: val_model"
            if ("lstm.weight_ih_l0" in vsd) != lstm_policy:
                raise ModelError(f"{vwhat}: a {'recurrent' if not lstm_policy else 'feed-forward'} value "
                                 f"for a {'recurrent' if lstm_policy else 'feed-forward'} policy")
            if lstm_policy:
                value = {"format": "sa_rl.network", "version": 1, "recurrent": recurrent(model, vsd, "final", vwhat)}
            else:
                value = mlp(model, vsd, "final", args.activation, vwhat)
    except ModelError as e:
        sys.exit(f"import_atla_model: {e}")
    except OSError as e:
        sys.exit(f"import_atla_model: {args.model}: {e}")
    with open(args.model, "rb") as f:
        digest = hashlib.sha256(f.read()).hexdigest()
    state = {"version": 1, "iteration": 0, "env_steps": 0, "env": args.env, "algorithm": args.algorithm,
             "policy_kind": "recurrent_gaussian" if lstm_policy else "gaussian", "training_attack": None,
             "imported_from": {"file": os.path.basename(args.model), "sha256": digest,
                               "source": "huanzhang12/ATLA_robust_RL src/models/atla_release",
                               "filter_count": policy["observation_filter"]["count"]}}
    os.makedirs(args.out, exist_ok=True)
    write_atomically(os.path.join(args.out, "policy.json"), json.dumps(policy) + "\n")
    if value is not None:
        write_atomically(os.path.join(args.out, "value.json"), json.dumps(value) + "\n")
    write_atomically(os.path.join(args.out, "state.json"), json.dumps(state, indent=1) + "\n")
    print(f"import_atla_model: {args.model} -> {args.out}: "
          f"{'LSTM' if lstm_policy else 'MLP'} policy of {size} inputs and {actions} actions, "
          f"std {', '.join(f'{math.exp(x):.3g}' for x in log_std)}, "
          f"observation filter over {policy['observation_filter']['count']} states"
          f"{'' if value else ', no value network'}")


if __name__ == "__main__":
    main()
