"""Does a model trained on CPU-backend data score the same on MJX-backend test data?

    python bench/mjx_transfer.py \\
        --ckpt outputs/train/A_lstm_xy_heading/latest/checkpoints/best.ckpt \\
        --cpu data/A --mjx data/A_mjx

Scores the checkpoint on the test split of each dataset (nothing is written next to the
checkpoint) and prints frame and sequence accuracy and the per-class precision and
recall side by side, with the difference in points.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from maya_mj.record.files import write_atomic
from seer.data import ClassMap, load_split
from seer.evaluate import predict, scores
from seer.module import IntentModule


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ckpt", type=Path, required=True)
    parser.add_argument("--cpu", type=Path, required=True)
    parser.add_argument("--mjx", type=Path, required=True)
    parser.add_argument("--json", type=Path, default=Path("outputs/bench/mjx_transfer.json"))
    args = parser.parse_args()
    module = IntentModule.load_from_checkpoint(args.ckpt, map_location="cpu")
    features, classes = list(module.hparams.features), list(module.hparams.classes)
    results = {}
    for name, folder in (("cpu", args.cpu), ("mjx", args.mjx)):
        x, y, _ = load_split(folder, "test", features, ClassMap.from_config(classes))
        results[name] = scores(predict(module.net, x), y, classes)
    cpu, mjx = results["cpu"], results["mjx"]
    print(
        f"# {args.ckpt} on {args.cpu} ({cpu['sequences']} test sequences) and "
        f"{args.mjx} ({mjx['sequences']})"
    )
    print("| measure | CPU test | MJX test | difference |\n| --- | ---: | ---: | ---: |")
    rows = [
        ("frame accuracy", cpu["frame_accuracy"], mjx["frame_accuracy"]),
        ("sequence accuracy", cpu["sequence_accuracy"], mjx["sequence_accuracy"]),
    ]
    for c in cpu["per_class"]:
        for what in ("precision", "recall"):
            a, b = cpu["per_class"][c][what], mjx["per_class"].get(c, {}).get(what)
            if a is not None and b is not None:
                rows.append((f"{c} {what}", a, b))
    for label, a, b in rows:
        a, b = (v[0] if isinstance(v, list | tuple) else v for v in (a, b))
        print(f"| {label} | {a:.2f} | {b:.2f} | {b - a:+.2f} |")
    write_atomic(args.json, json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
