"""Inference speed of the exported model: latency for ~10 vehicles, throughput at large batch.

    python bench/inference.py [--model model.pt] [--cpp build/cpp/seer_infer] [--json OUT]

Latency is for a batch of 10 windows of T = 12 frames, the paper's online case (its bar:
under 10 ms on a GTX 1080). On the CPU it runs on one thread, from Python (TorchScript)
and from the C++ program in ``cpp/``. On CUDA, host-to-device and back are inside the
timed call, both as plain calls and replaying a captured CUDA graph. Throughput is in
sequences per second at large batch. Without ``--model`` it exports an untrained SeerNet
of the default size: the speed does not depend on the weights.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import torch

from maya_mj.record.files import write_atomic
from seer.export import export_torchscript
from seer.infer import Predictor
from seer.model import SeerNet

FEATURES = ["s", "d", "heading"]


def default_model(folder: Path) -> Path:
    net = SeerNet(FEATURES, 5)
    meta = {
        "features": FEATURES,
        "classes": [str(k) for k in range(5)],
        "rate_hz": 5.0,
        "seq_len": 12,
        "config": {"note": "untrained, for timing"},
    }
    return export_torchscript(net, meta, folder / "model.pt")


def windows(batch: int, time_steps: int) -> torch.Tensor:
    x = torch.randn(batch, time_steps, len(FEATURES)) * 0.1
    x[..., 0] += 5.0 * torch.arange(time_steps)
    return x


def real_windows(path: Path) -> torch.Tensor:
    """The test windows of a packed dataset (s and d relative to each window's start)."""
    import numpy as np

    with np.load(path) as packed:
        return torch.from_numpy(packed["x_test"])


def median_us(call, repeat: int, warmup: int = 20) -> float:
    for _ in range(warmup):
        call()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        call()
        times.append(time.perf_counter() - t0)
    return statistics.median(times) * 1e6


def cpp_latency(
    binary: Path, model: Path, device: str, repeat: int, graph: bool = False
) -> float | None:
    if not binary.exists():
        return None
    command = [
        str(binary),
        str(model),
        "--batch",
        "10",
        "--time",
        "12",
        "--device",
        device,
        "--repeat",
        str(repeat),
        "--threads",
        "1",
    ]
    if graph:
        command.append("--cuda-graph")
    run = subprocess.run(command, capture_output=True, text=True)
    if run.returncode != 0:
        print(f"  C++ ({device}{' graph' if graph else ''}): {run.stderr.strip()}")
        return None
    return float(run.stdout.split()[2])  # "latency_us median M mean ..."


def throughput(predictor: Predictor, batch: int, autocast: bool = False, repeat: int = 20) -> float:
    """Sequences per second for batches already on the device (the model's own speed).
    ``autocast`` runs the matrix work in bfloat16 (CUDA), the rest in float32."""
    model, device = predictor.model, predictor.device
    x = windows(batch, 12).to(device)
    mixed = torch.autocast(device.type, dtype=torch.bfloat16, enabled=autocast)
    with torch.inference_mode(), mixed:
        for _ in range(3):
            model(x)
        if device.type == "cuda":
            torch.cuda.synchronize()
        t0 = time.perf_counter()
        for _ in range(repeat):
            model(x)
        if device.type == "cuda":
            torch.cuda.synchronize()
    return batch * repeat / (time.perf_counter() - t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", type=Path)
    parser.add_argument("--cpp", type=Path, default=Path("build/cpp/seer_infer"))
    parser.add_argument("--repeat", type=int, default=2000)
    parser.add_argument("--json", type=Path, default=Path("outputs/bench/inference.json"))
    parser.add_argument(
        "--windows", type=Path, help="a bench/pack_dataset.py file: its test windows check bf16"
    )
    args = parser.parse_args()
    folder = Path(tempfile.mkdtemp())
    model = args.model or default_model(folder)
    gpu = torch.cuda.get_device_name() if torch.cuda.is_available() else None
    print(
        f"# {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"GPU: {gpu or 'none'}; torch {torch.__version__}; model {model}"
    )
    results: dict = {"cpu": platform.processor() or platform.machine(), "gpu": gpu}

    # CPU, one thread.
    torch.set_num_threads(1)
    cpu = Predictor(model, "cpu")
    x10 = windows(10, 12)
    results["cpu_python_us"] = median_us(lambda: cpu.logits(x10), args.repeat)
    results["cpu_cpp_us"] = cpp_latency(args.cpp, model, "cpu", args.repeat)
    results["cpu_throughput_1_thread"] = throughput(cpu, 4096, repeat=5)
    torch.set_num_threads(os.cpu_count() or 1)
    results["cpu_throughput_all_threads"] = throughput(cpu, 4096, repeat=5)

    if gpu:
        cuda = Predictor(model, "cuda")
        results["cuda_python_us"] = median_us(lambda: cuda.logits(x10).cpu(), args.repeat)
        graphed = Predictor(model, "cuda", cuda_graph=True)
        pinned = x10.pin_memory()
        results["cuda_graph_python_us"] = median_us(
            lambda: graphed.logits(pinned).cpu(), args.repeat
        )
        results["cuda_cpp_us"] = cpp_latency(args.cpp, model, "cuda", args.repeat)
        results["cuda_graph_cpp_us"] = cpp_latency(args.cpp, model, "cuda", args.repeat, graph=True)
        torch.backends.cudnn.benchmark = True
        for label, mixed in (("fp32", False), ("bf16 autocast", True)):
            rates = {}
            for batch in (16_384, 65_536, 262_144, 1_048_576):
                try:
                    rates[batch] = throughput(cuda, batch, autocast=mixed)
                except (torch.OutOfMemoryError, RuntimeError) as error:
                    print(f"  CUDA {label} batch {batch:,}: {str(error).splitlines()[0]}")
                    break
                print(f"  CUDA {label} batch {batch:>9,}: {rates[batch] / 1e6:8.2f} M sequences/s")
            results[f"cuda_throughput_{label.split()[0]}"] = {str(k): v for k, v in rates.items()}
        # Does bf16 change the answers? The same frames through both paths.
        x = windows(65_536, 12) if args.windows is None else real_windows(args.windows)
        x = x.to("cuda")
        with torch.inference_mode():
            exact = cuda.model(x)
            with torch.autocast("cuda", dtype=torch.bfloat16):
                mixed = cuda.model(x).float()
        results["bf16_same_class_share"] = float(
            (exact.argmax(-1) == mixed.argmax(-1)).float().mean()
        )
        results["bf16_max_logit_error"] = float((exact - mixed).abs().max())
        print(
            f"  bf16 vs fp32: same class on {100 * results['bf16_same_class_share']:.3f} % of "
            f"frames, largest logit difference {results['bf16_max_logit_error']:.3f}"
        )

    print("\n| measure | value |\n| --- | ---: |")
    for key, value in results.items():
        if key == "bf16_same_class_share":
            print(f"| {key} | {100 * value:.3f} % of frames |")
        elif key == "bf16_max_logit_error":
            print(f"| {key} | {value:.4f} |")
        elif isinstance(value, float):
            unit = "µs" if key.endswith("_us") else "sequences/s"
            print(f"| {key} | {value:,.1f} {unit} |")
        elif isinstance(value, dict):
            for batch, v in value.items():
                print(f"| {key} (batch {int(batch):,}) | {v:,.0f} sequences/s |")
    write_atomic(args.json, json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
