"""``python -m seer.export ckpt=... out=model.pt [format=torchscript|onnx]``.

``ckpt`` may name several checkpoints trained alike (a comma list or Hydra's ``[..]``):
they are exported as one ensemble (:class:`seer.model.SeerEnsemble`) under the same
contract.

Writes the exported model of the contract in ``DESIGN.md``: a TorchScript archive whose
``forward(x[B, T, F]) -> logits[B, T, C]`` takes raw features in the dataset's units
(the normalisation, and the choice and order of the features, are inside it), with
``meta.json`` inside the archive. ``format=onnx`` writes ``model.onnx`` beside it too, with
the same ``meta.json`` in its metadata, checked against onnxruntime.

TorchScript stays because C++ users load it through libtorch; PyTorch now marks
``torch.jit`` deprecated, so its warnings are kept to this module and ``seer.infer``, and
ONNX is ready as the path forward.
"""

from __future__ import annotations

import copy
import json
import logging
import sys
import warnings
from collections.abc import Iterable
from pathlib import Path

import numpy as np
import torch

from maya_mj.record.cli import run_tool
from maya_mj.record.files import atomic_path
from seer.contract import (
    META_FILE,
    WEIGHTS_KEY,
    SeerModelError,
    quiet_jit,
    read_checkpoint,
    weights_digest,
)
from seer.model import SeerEnsemble, SeerNet
from seer.paths import TOOLS_DIR

FORMATS = ("torchscript", "onnx")


def load_checkpoint(ckpt: str | Path) -> tuple[SeerNet, dict]:
    """The trained network (eval mode, CPU) and its ``meta.json`` from a Lightning checkpoint."""
    from seer.module import IntentModule

    ckpt = Path(ckpt)
    if not ckpt.is_file():
        raise FileNotFoundError(f"ckpt={ckpt}: no such checkpoint")
    read_checkpoint(ckpt)  # refuses, by name, what a weights-only load would not take
    try:
        module = IntentModule.load_from_checkpoint(ckpt, map_location="cpu", weights_only=True)
    except Exception as error:  # noqa: BLE001 - any unpickling failure means the same
        raise SeerModelError(f"{ckpt}: not a seer training checkpoint ({error})") from error
    h = module.hparams
    meta = {
        "features": list(h.features),
        "classes": list(h.classes),
        "rate_hz": h.get("rate_hz"),
        "seq_len": h.get("seq_len"),
        "config": h.get("config")
        or {k: v for k, v in h.items() if k not in ("features", "classes", "config")},
    }
    if h.get("class_frequencies"):
        meta["class_frequencies"] = dict(h.class_frequencies)
    if h.get("class_weights"):
        meta["class_weights"] = list(h.class_weights)
    return module.net.eval(), meta


PRIORS = ("recorded", "sampled")


def with_prior(
    net: SeerNet, meta: dict, prior: str = "recorded", priors_from: str | Path | None = None
) -> tuple[SeerNet, dict]:
    """The network whose logits are the posterior for ``prior``'s class frequencies, and its
    ``meta`` with a ``prior`` entry (:mod:`seer.priors`).

    ``recorded`` (the default): for traffic as it happens, the training set's sampling taken
    out (the shift is added to the output layer's bias, so the contract's forward is
    unchanged); ``sampled``: as trained. The frequencies are the checkpoint's, or those of
    ``priors_from=DIR``, its training set; a checkpoint without them (trained before they
    were kept) is exported as trained, with a warning."""
    from seer.priors import PriorError, class_frequencies, prior_shift

    if prior not in PRIORS:
        raise ValueError(f"prior={prior!r} must be one of {', '.join(PRIORS)}")
    trained = {k: meta.get(k) for k in ("class_frequencies", "class_weights")}
    meta = {k: v for k, v in meta.items() if k not in trained}
    as_trained = {**meta, "prior": {"for": "sampled", "shift": [0.0] * len(meta["classes"])}}
    if prior == "sampled":
        return net, as_trained
    frequencies, source = trained["class_frequencies"], "checkpoint"
    if priors_from is not None:
        from maya_mj.record.manifest import read_manifest
        from seer.data import ClassMap

        entries = (meta.get("config") or {}).get("data", {}).get("classes") or meta["classes"]
        class_map = ClassMap.from_config(entries)
        if class_map.names != meta["classes"]:
            raise ValueError(f"priors_from: the checkpoint's classes {meta['classes']} are not "
                             f"its config's {class_map.names}")  # fmt: skip
        try:
            manifest = read_manifest(priors_from)
            frequencies = class_frequencies(manifest, class_map.table, class_map.names)
        except PriorError as error:
            raise PriorError(f"priors_from={priors_from}: {error}") from None
        source = str(priors_from)
    if not frequencies:
        print(
            "warning: the checkpoint holds no class frequencies (trained before they were "
            "kept, or on a dataset that does not give them): exported as trained (prior "
            "sampled); priors_from=DIR, its training set, gives them",
            file=sys.stderr,
        )
        return net, as_trained
    shift = prior_shift(frequencies, trained["class_weights"])
    shifted = copy.deepcopy(net)
    with torch.no_grad():
        shifted.head.bias += torch.tensor(shift, dtype=shifted.head.bias.dtype)
    entry = {"for": "recorded", "shift": shift, "frequencies": frequencies, "from": source}
    return shifted.eval(), {**meta, "prior": entry}


def export_torchscript(net: SeerNet | SeerEnsemble, meta: dict, out: str | Path) -> Path:
    """Script ``net`` and save it with ``meta.json`` inside; returns the path."""
    out = Path(out)
    with quiet_jit():
        scripted = torch.jit.script(net.cpu().eval())
        meta = {WEIGHTS_KEY: weights_digest(scripted.state_dict()), **meta}
        with atomic_path(out) as tmp:
            torch.jit.save(scripted, str(tmp), _extra_files={META_FILE: json.dumps(meta)})
    return out


def export_onnx(net: SeerNet | SeerEnsemble, meta: dict, out: str | Path) -> Path:
    """ONNX with dynamic batch and time axes, ``meta.json`` in the metadata, and a check
    against onnxruntime on a random batch; returns the path."""
    import onnx

    out = Path(out)
    example = example_input(net.features, batch=3, time=5)
    batch, time = torch.export.Dim("batch", min=1), torch.export.Dim("time", min=1)
    onnx_log = logging.getLogger("torch.onnx")
    level = onnx_log.level
    onnx_log.setLevel(logging.ERROR)  # "torchvision is not installed" and the like
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        program = torch.onnx.export(
            net.cpu().eval(),
            (example,),
            dynamo=True,
            input_names=["x"],
            output_names=["logits"],
            dynamic_shapes={"x": {0: batch, 1: time}},
            verbose=False,
        )
    onnx_log.setLevel(level)
    model = program.model_proto
    pinned = [
        d.dim_value for d in model.graph.input[0].type.tensor_type.shape.dim[:2] if d.dim_value
    ]
    if pinned:
        # Seen with torch 2.13: every ONNX export after the first in one process comes out
        # with the time axis fixed at the example's length (caches that dynamo.reset and
        # compiler.reset do not clear). Refuse it rather than write a model that breaks.
        raise SeerModelError(
            f"{out}: torch.onnx fixed the input's axes at {pinned} (an export after the first "
            "in this process); export to ONNX from a fresh process"
        )
    model = dynamic_shapes(model)
    entry = model.metadata_props.add()
    entry.key, entry.value = META_FILE, json.dumps(meta)
    with atomic_path(out) as tmp:
        onnx.save(model, str(tmp))
        check_onnx(net, tmp)
    return out


def dynamic_shapes(model):
    """The shapes the graph declares, inferred anew from its symbolic input.

    The exporter annotates intermediate values and the output with shapes from the
    example it traced (the recurrent layer's output at the example's length, the logits
    at ``time=5``), though the graph computes any length. Runtimes then warn at every other
    length, and engine builders that trust the annotations would fix it. ONNX's own shape
    inference, from ``x``'s ``batch`` and ``time``, keeps both symbolic all the way through.
    """
    import onnx

    del model.graph.value_info[:]
    for output in model.graph.output:
        dims = output.type.tensor_type.shape.dim
        for dim, name in zip(dims[:2], ("batch", "time"), strict=True):
            dim.Clear()
            dim.dim_param = name
    return onnx.shape_inference.infer_shapes(model, strict_mode=True, data_prop=True)


CHECK_SHAPES = ((1, 1), (4, 12), (7, 6), (2, 31))  # (batch, time); none is the example's


def check_onnx(net: SeerNet | SeerEnsemble, path: str | Path, atol: float = 1e-5) -> None:
    """onnxruntime and eager PyTorch agree on random batches of a few shapes; the
    runtime's warnings stay on (a shape the graph declares and breaks shows there)."""
    import onnxruntime as ort

    options = ort.SessionOptions()
    options.log_severity_level = 2  # warnings and worse
    session = ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])
    for batch, time in CHECK_SHAPES:
        x = example_input(net.features, batch, time, seed=batch * 100 + time)
        with torch.no_grad():
            expected = net(x).numpy()
        got = session.run(None, {"x": x.numpy()})[0]
        if got.shape != expected.shape or not np.allclose(got, expected, atol=atol, rtol=0):
            raise RuntimeError(
                f"{path}: onnxruntime disagrees with PyTorch for B={batch}, T={time} "
                f"(max |diff| {np.abs(got - expected).max():.2e})"
            )


def example_input(features: list[str], batch: int, time: int, seed: int = 0) -> torch.Tensor:
    """Plausible raw features: ``s`` advancing at ~25 m/s, ``d`` and ``heading`` near 0."""
    g = torch.Generator().manual_seed(seed)
    x = torch.randn(batch, time, len(features), generator=g) * 0.1
    for k, name in enumerate(features):
        if name == "s":
            x[:, :, k] += 300.0 + 5.0 * torch.arange(time)
        elif name in ("speed", "x"):
            x[:, :, k] += 25.0
    return x


# What every member of an ensemble must share: the inputs, the outputs and their meaning.
SHARED_META = ("features", "classes", "rate_hz", "seq_len")
# Settings of the training data that do not change what a member learns to predict.
LOADER_SETTINGS = ("batch_size", "num_workers")


def _trained_on(meta: dict) -> dict:
    """The training data a member was trained on, from its config, less the loader's
    settings: members of other data would average predictions of other traffic."""
    data = dict((meta.get("config") or {}).get("data") or {})
    return {k: v for k, v in data.items() if k not in LOADER_SETTINGS}


def ensemble(members: list[tuple[SeerNet, dict]], names: list[str]) -> tuple[SeerEnsemble, dict]:
    """One model of several exported networks (:func:`with_prior` applied to each) and its
    ``meta``: the first member's, with ``ensemble`` naming every member's checkpoint and
    seed. The members must take the same inputs to the same classes and have been trained
    on the same data (so their priors are one), with other seeds or settings."""
    if len(set(names)) != len(names):
        twice = sorted({name for name in names if names.count(name) > 1})
        raise ValueError(f"ckpt: {', '.join(twice)} given more than once")
    first = members[0][1]
    for name, (_, meta) in zip(names[1:], members[1:], strict=True):
        for key, mine, theirs in [(k, meta.get(k), first.get(k)) for k in SHARED_META] + [
            ("training data", _trained_on(meta), _trained_on(first))
        ]:
            if mine != theirs:
                raise ValueError(
                    f"ckpt={name}: its {key} {mine!r} is not the first checkpoint's "
                    f"({names[0]}: {theirs!r}); an ensemble's members must be trained alike"
                )
        if meta["prior"] != first["prior"]:
            raise ValueError(
                f"ckpt={name}: its prior {meta['prior']} is not the first checkpoint's "
                f"({names[0]}: {first['prior']})"
            )
    seeds = [(meta.get("config") or {}).get("seed") for _, meta in members]
    meta = {**first, "ensemble": {"checkpoints": names, "seeds": seeds}}
    return SeerEnsemble([net for net, _ in members]).eval(), meta


def checkpoint_list(value: str | Iterable[object]) -> list[str]:
    """The checkpoints of ``ckpt=``: a list (Hydra's ``[a,b]``), or a comma list, or one
    path that holds a comma (a file of that name)."""
    if not isinstance(value, str):
        items = [str(item) for item in value]
    elif Path(value).is_file():
        items = [value]
    else:
        items = value.split(",")
    items = [item.strip() for item in items]
    for k, item in enumerate(items, 1):
        if not item:
            raise ValueError(f"ckpt: item {k} of {value!r} is empty")
    return items


def export(
    ckpt: str | Path | list[str | Path],
    out: str | Path,
    fmt: str = "torchscript",
    prior: str = "recorded",
    priors_from: str | Path | None = None,
) -> list[Path]:
    """Export the checkpoint, or the ensemble of a list of them, for ``prior``'s class
    frequencies (:func:`with_prior`); ``fmt="onnx"`` writes ``<out>.onnx`` beside the
    archive."""
    if fmt not in FORMATS:
        raise ValueError(f"format={fmt!r} must be one of {', '.join(FORMATS)}")
    if Path(out).is_dir():
        raise ValueError(
            f"out={out}: is a folder; give the model's file (say {Path(out)}/model.pt)"
        )
    ckpts = [ckpt] if isinstance(ckpt, str | Path) else list(ckpt)
    if not ckpts:
        raise ValueError("ckpt: no checkpoint given")
    members = [with_prior(*load_checkpoint(path), prior, priors_from) for path in ckpts]
    if len(members) == 1:
        net, meta = members[0]
    else:
        net, meta = ensemble(members, [str(path) for path in ckpts])
    meta[WEIGHTS_KEY] = weights_digest(net.state_dict())  # the same in both files
    written = [export_torchscript(net, meta, out)]
    if fmt == "onnx":
        written.append(export_onnx(net, meta, Path(out).with_suffix(".onnx")))
    return written


def main(argv: list[str] | None = None) -> int:
    """``python -m seer.export``; its options are ``seer/conf/tools/export.yaml``'s."""
    return run_tool(TOOLS_DIR, "export", _export, argv)


def _export(cfg) -> int:
    try:
        priors_from = None if cfg.priors_from is None else str(cfg.priors_from)
        ckpts = checkpoint_list(cfg.ckpt)
        written = export(ckpts, str(cfg.out), str(cfg.format), str(cfg.prior), priors_from)
    except (FileNotFoundError, ValueError, RuntimeError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    for path in written:
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
