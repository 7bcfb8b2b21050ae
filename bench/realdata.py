"""Importing and scoring all of ``../shared/realdata``: the archives unpacked, every
CommonRoad file imported (``maya_mj.dataset import-commonroad``), and a seer net run online
over every track for the per-frame table and the lane-change event scores.

    python bench/realdata.py [--source ../shared/realdata] [--model MODEL.pt]

Without ``--model`` the net is an untrained one of the paper's size (an LSTM of 128 units
on s, d and heading): its weights do not change the time. The target is under 2 minutes
on 2 cores, all of it.
"""

from __future__ import annotations

import argparse
import os
import platform
import tarfile
import tempfile
import time
from pathlib import Path

from maya_mj.realdata.importer import ImportConfig, import_commonroad

CLASSES = ["lane_keep", "change_lane_right", "change_lane_left", "decelerate", "accelerate"]
FEATURES = ["s", "d", "heading"]


def model_logits(path: Path | None):
    if path is not None:
        from seer.infer import Predictor

        predictor = Predictor(path)
        return predictor.logits, predictor.features, predictor.classes, predictor.seq_len
    from seer.model import SeerNet

    net = SeerNet(FEATURES, len(CLASSES), "lstm", 128, 64, 1, 0.0).eval()
    return net, FEATURES, CLASSES, 12


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--source", type=Path, default=Path(__file__).resolve().parents[2] / "shared" / "realdata"
    )
    parser.add_argument("--model", type=Path, default=None)
    args = parser.parse_args()
    # torch and seer are imported here, not at the top: the importer's worker processes
    # start by importing this module, and should not pay for what only the scoring needs.
    import torch

    from seer.evaluate import evaluate

    torch.set_num_threads(os.cpu_count() or 1)
    logits, features, classes, seq_len = model_logits(args.model)
    print(f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs")
    total = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for archive in sorted(args.source.glob("*.tar.gz")):
            name = archive.name.removesuffix(".tar.gz")
            start = time.perf_counter()
            with tarfile.open(archive) as tar:
                tar.extractall(tmp / "in" / name, filter="data")
            unpacked = time.perf_counter() - start
            start = time.perf_counter()
            manifest = import_commonroad(ImportConfig(tmp / "in" / name, tmp / name))
            imported = time.perf_counter() - start
            start = time.perf_counter()
            result = evaluate(logits, tmp / name, "all", features, classes, seq_len)
            scored = time.perf_counter() - start
            windows = sum(s["sequences"] for s in manifest["splits"].values())
            events = result["events"] or {}
            print(
                f"{name}: {manifest['source']['files']} files, {manifest['tracks']['count']:,} "
                f"tracks, {windows:,} windows, {events.get('lane_changes', 0)} lane changes | "
                f"unpack {unpacked:.1f} s, import {imported:.1f} s, score {scored:.1f} s"
            )
    elapsed = time.perf_counter() - total
    print(f"all of {args.source}: {elapsed:.1f} s ({elapsed / 120:.2f} of the 2-minute target)")


if __name__ == "__main__":
    main()
