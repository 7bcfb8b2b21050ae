"""Inference from an exported model: batches, streams of frames, and whole datasets.

- :class:`Predictor` runs a batch of feature windows and returns per-frame probabilities
  and the majority-vote intent of each window (the paper's sequence intent).
- :class:`StreamingPredictor` keeps a ring buffer of the last T frames per vehicle id; each
  new frame of all vehicles gives every vehicle's current intent.
- ``python -m seer.infer model=model.pt input=x.pt [out=logits.pt]``: a saved batch of
  windows, as ``cpp/seer_infer`` runs it.
- Whole datasets: ``python -m seer.evaluate model=model.pt data=DIR`` (this module loads
  torch alone: neither Lightning nor the dataset reader).
"""

from __future__ import annotations

import json
import sys
from collections.abc import Hashable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from seer.contract import (
    META_FILE,
    META_KEYS,
    WEIGHTS_KEY,
    SeerModelError,
    archive_kind,
    majority_vote,
    quiet_jit,
    weights_digest,
)


def load_model(path: str | Path, device: str = "cpu") -> tuple[torch.jit.ScriptModule, dict]:
    """The TorchScript model and its ``meta.json``; refuses anything that is not a seer model."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such model file")
    extra = {META_FILE: ""}
    try:
        with quiet_jit():
            model = torch.jit.load(str(path), map_location=device, _extra_files=extra)
    except RuntimeError as error:
        if archive_kind(path) == "checkpoint":
            raise SeerModelError(
                f"{path}: a training checkpoint, not an exported model (seer.evaluate takes it "
                "as ckpt=PATH; python -m seer.export ckpt=PATH exports it)"
            ) from None
        if path.suffix == ".onnx":
            raise SeerModelError(
                f"{path}: an ONNX file; this takes the TorchScript archive that seer.export "
                "writes beside it (model.pt), or run the .onnx with onnxruntime"
            ) from None
        first = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
        raise SeerModelError(f"{path}: not a TorchScript archive ({first})") from error
    if not extra[META_FILE]:
        raise SeerModelError(f"{path}: a TorchScript archive without {META_FILE}: not a seer model")
    try:
        meta = json.loads(extra[META_FILE])
    except json.JSONDecodeError as error:
        raise SeerModelError(f"{path}: {META_FILE} is not JSON ({error})") from error
    missing = [key for key in META_KEYS if key not in meta]
    if missing:
        raise SeerModelError(f"{path}: {META_FILE} lacks {', '.join(missing)}")
    # Models exported before the checksum have none to check.
    if WEIGHTS_KEY in meta and weights_digest(model.state_dict()) != meta[WEIGHTS_KEY]:
        raise SeerModelError(
            f"{path}: the weights differ from {META_FILE}'s {WEIGHTS_KEY}: the file is damaged"
        )
    return model.eval(), meta


@dataclass
class Prediction:
    """Per-frame class probabilities (B, T, C) and each window's majority-vote class (B,)."""

    probabilities: np.ndarray
    intent: np.ndarray
    classes: list[str]

    @property
    def frame_intent(self) -> np.ndarray:
        """The most likely class at each frame (B, T)."""
        return self.probabilities.argmax(-1)

    @property
    def intent_names(self) -> list[str]:
        return [self.classes[k] for k in self.intent]


class Predictor:
    """An exported seer model on one device.

    ``cuda_graph=True`` (CUDA only) captures one CUDA graph per input shape on its first
    call and replays it after: for the small, fixed batches of an online loop, the launch
    overhead of the LSTM's kernels is most of the time.
    """

    def __init__(self, path: str | Path, device: str = "cpu", cuda_graph: bool = False) -> None:
        if device.startswith("cuda") and not torch.cuda.is_available():
            raise RuntimeError(f"device={device!r}, but PyTorch sees no CUDA device")
        if cuda_graph and not device.startswith("cuda"):
            raise ValueError("cuda_graph=True needs device='cuda'")
        self.device = torch.device(device)
        self.model, self.meta = load_model(path, device)
        self.features: list[str] = list(self.meta["features"])
        self.classes: list[str] = list(self.meta["classes"])
        self.seq_len = self.meta["seq_len"]
        self.cuda_graph = cuda_graph
        self._graphs: dict[tuple[int, ...], tuple] = {}

    def _check(self, x: torch.Tensor) -> None:
        if x.dim() != 3 or x.shape[-1] != len(self.features) or x.shape[0] < 1 or x.shape[1] < 1:
            raise ValueError(
                f"expected windows of shape (batch >= 1, time >= 1, {len(self.features)} "
                f"features: {', '.join(self.features)}), got {list(x.shape)}"
            )

    def _graph(self, shape: tuple[int, ...]) -> tuple:
        if shape not in self._graphs:
            static_in = torch.zeros(shape, device=self.device)
            stream = torch.cuda.Stream()
            stream.wait_stream(torch.cuda.current_stream())
            with torch.cuda.stream(stream), torch.inference_mode():
                for _ in range(3):  # warm up cuDNN's choice of kernels off the graph
                    self.model(static_in)
            torch.cuda.current_stream().wait_stream(stream)
            graph = torch.cuda.CUDAGraph()
            with torch.cuda.graph(graph), torch.inference_mode():
                static_out = self.model(static_in)
            self._graphs[shape] = (graph, static_in, static_out)
        return self._graphs[shape]

    def logits(self, x: np.ndarray | torch.Tensor) -> torch.Tensor:
        """Logits (B, T, C) on this predictor's device, for raw features (B, T, F)."""
        x = torch.as_tensor(x, dtype=torch.float32)
        self._check(x)
        if self.cuda_graph:
            graph, static_in, static_out = self._graph(tuple(x.shape))
            static_in.copy_(x, non_blocking=True)
            graph.replay()
            return static_out
        with torch.inference_mode():
            return self.model(x.to(self.device, non_blocking=True))

    def __call__(self, x: np.ndarray | torch.Tensor) -> Prediction:
        logits = self.logits(x)
        with torch.inference_mode():
            probabilities = torch.softmax(logits, -1)
            vote = majority_vote(probabilities.argmax(-1), len(self.classes))
        return Prediction(probabilities.cpu().numpy(), vote.cpu().numpy(), self.classes)


@dataclass
class StreamState:
    """Each vehicle's current intent after a frame, in the order of the ids given."""

    ids: list[Hashable]
    intent: np.ndarray  # (N,) majority vote over the vehicle's last T frames
    frame_intent: np.ndarray  # (N,) the newest frame's most likely class
    probabilities: np.ndarray  # (N, C) at the newest frame
    frames: np.ndarray  # (N,) frames in the vehicle's window so far (<= T)
    classes: list[str]

    def intent_of(self, vehicle: Hashable) -> str:
        return self.classes[self.intent[self.ids.index(vehicle)]]


class StreamingPredictor:
    """Per-vehicle ring buffers of the last ``window`` frames, run as one batch per frame.

    Call :meth:`update` once per readout with the ids and features (N, F) of every vehicle
    seen. A vehicle not seen before starts with an empty window; one missing from a
    readout is forgotten, since a gap would break the window's fixed frame rate. Windows
    still filling up (the first T - 1 frames of a vehicle) are run at their own length.
    """

    def __init__(
        self,
        predictor: Predictor | str | Path,
        window: int | None = None,
        device: str = "cpu",
        threads: int | None = None,
        specialise: bool = True,
    ) -> None:
        if threads is not None and threads < 1:
            raise ValueError(f"threads={threads} must be at least 1")
        self.threads = threads  # torch's intra-op threads, for this predictor's calls only
        self.specialise = specialise
        self.predictor = (
            predictor if isinstance(predictor, Predictor) else Predictor(predictor, device)
        )
        self.window = int(window or self.predictor.seq_len or 12)
        if self.window < 1:
            raise ValueError(f"window={self.window} must be at least 1")
        self.num_features = len(self.predictor.features)
        self._slot: dict[Hashable, int] = {}
        self._free: list[int] = []
        self._buffer = np.zeros((0, self.window, self.num_features), np.float32)
        self._head = np.zeros(0, np.int64)  # where the next frame goes
        self._count = np.zeros(0, np.int64)

    def __len__(self) -> int:
        return len(self._slot)

    @property
    def vehicles(self) -> list[Hashable]:
        return list(self._slot)

    def forget(self, vehicle: Hashable) -> None:
        slot = self._slot.pop(vehicle, None)
        if slot is not None:
            self._count[slot] = self._head[slot] = 0
            self._free.append(slot)

    def reset(self) -> None:
        for vehicle in list(self._slot):
            self.forget(vehicle)

    def _grow(self, needed: int) -> None:
        old = len(self._count)
        size = max(needed, 2 * old, 16)
        buffer = np.zeros((size, self.window, self.num_features), np.float32)
        buffer[:old] = self._buffer
        self._buffer = buffer
        self._head = np.concatenate([self._head, np.zeros(size - old, np.int64)])
        self._count = np.concatenate([self._count, np.zeros(size - old, np.int64)])
        self._free.extend(range(size - 1, old - 1, -1))

    def _slots_for(self, ids: Sequence[Hashable]) -> np.ndarray:
        seen = set(ids)
        if len(seen) != len(ids):
            raise ValueError("update: the same vehicle id appears twice in one frame")
        for vehicle in [v for v in self._slot if v not in seen]:
            self.forget(vehicle)
        new = [v for v in ids if v not in self._slot]
        if len(new) > len(self._free):
            self._grow(len(self._slot) + len(new))
        for vehicle in new:
            self._slot[vehicle] = self._free.pop()
        return np.fromiter((self._slot[v] for v in ids), np.int64, len(ids))

    def update(self, ids: Sequence[Hashable], frames: np.ndarray) -> StreamState:
        """Add one frame (N, F) for the vehicles ``ids`` and return their current intents."""
        frames = np.asarray(frames, dtype=np.float32)
        ids = list(ids)
        if frames.shape != (len(ids), self.num_features):
            raise ValueError(
                f"update: expected frames of shape ({len(ids)} vehicles, {self.num_features} "
                f"features: {', '.join(self.predictor.features)}), got {list(frames.shape)}"
            )
        slots = self._slots_for(ids)
        n_classes = len(self.predictor.classes)
        state = StreamState(
            ids,
            np.zeros(len(ids), np.int64),
            np.zeros(len(ids), np.int64),
            np.zeros((len(ids), n_classes), np.float32),
            np.zeros(len(ids), np.int64),
            self.predictor.classes,
        )
        if not ids:
            return state
        self._buffer[slots, self._head[slots]] = frames
        self._head[slots] = (self._head[slots] + 1) % self.window
        self._count[slots] = np.minimum(self._count[slots] + 1, self.window)
        counts = self._count[slots]
        order = (self._head[slots, None] + np.arange(self.window)) % self.window
        windows = self._buffer[slots[:, None], order]  # oldest first; the last `count` are real
        state.frames[:] = counts
        with _intra_op_threads(self.threads), torch.jit.optimized_execution(self.specialise):
            for length in np.unique(counts):
                rows = np.flatnonzero(counts == length)
                result = self.predictor(windows[rows, self.window - length :])
                state.intent[rows] = result.intent
                state.frame_intent[rows] = result.probabilities[:, -1].argmax(-1)
                state.probabilities[rows] = result.probabilities[:, -1]
        return state


@contextmanager
def _intra_op_threads(threads: int | None) -> Iterator[None]:
    """torch's thread count set for a block and put back after it: it is the process's,
    and a predictor inside a simulator or a server must not change it for the host."""
    if threads is None:
        yield
        return
    before = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        yield
    finally:
        torch.set_num_threads(before)


def main(argv: list[str] | None = None) -> int:
    """``python -m seer.infer``; its options are ``seer/conf/tools/infer.yaml``'s."""
    from maya_mj.record.cli import run_tool
    from seer.paths import TOOLS_DIR

    return run_tool(TOOLS_DIR, "infer", _infer, argv)


def _infer(cfg) -> int:
    from maya_mj.record.files import atomic_path

    try:
        predictor = Predictor(str(cfg.model), str(cfg.device))
        source = Path(str(cfg.input))
        if not source.is_file():
            raise FileNotFoundError(f"input={source}: no such file")
        if archive_kind(source) == "model":
            raise ValueError(f"input={source}: an exported model, not a tensor")
        try:
            x = torch.load(source, map_location="cpu", weights_only=True)
        except Exception as error:  # noqa: BLE001 - the unpickler's refusals come as several types
            first = (str(error).strip().splitlines() or [type(error).__name__])[0]
            raise ValueError(
                f"input={source}: not a tensor saved by torch.save ({first})"
            ) from None
        if not isinstance(x, torch.Tensor):
            raise ValueError(f"input={source}: holds a {type(x).__name__}, not a tensor")
        if x.is_floating_point() and not bool(torch.isfinite(x).all()):
            # The net gives nan logits, whose argmax would read as a confident lane keep.
            raise ValueError(f"input={source}: holds nan or infinite values")
        try:
            logits = predictor.logits(x.float()).cpu()
        except ValueError as error:
            raise ValueError(f"input={source}: {error}") from None
    except (FileNotFoundError, ValueError, RuntimeError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    if cfg.out is not None:
        with atomic_path(Path(str(cfg.out))) as tmp:
            torch.save(logits, tmp)
    frames = logits.argmax(-1)
    votes = majority_vote(frames, len(predictor.classes))
    names = predictor.classes
    for b in range(frames.shape[0]):
        print(f"{b} {names[int(votes[b])]} : " + " ".join(names[int(k)] for k in frames[b]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
