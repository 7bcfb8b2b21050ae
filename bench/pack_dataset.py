"""Pack a dataset's training inputs into one compressed ``.npz``, for carrying to a GPU host.

    python bench/pack_dataset.py --data data/A --out .pack/A.npz

``bench/train.py --packed`` then trains from it without the TFRecord shards: the same
train split (validation episodes held out as ``IntentDataModule`` does), the same test
split, and the features ``s``, ``d``, ``heading`` with ``s`` and ``d`` taken relative to each
window's first frame. The model is invariant to those offsets, so this changes nothing but
the size (dataset A: 635 MB of shards, ~30 MB packed).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from seer.data import IntentDataModule

FEATURES = ["s", "d", "heading"]
CLASSES = ["lane_keep", "change_lane_right", "change_lane_left", "decelerate", "accelerate"]


def relative(x: np.ndarray) -> np.ndarray:
    x = x.copy()
    x[..., :2] -= x[:, :1, :2]
    return x


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default="data/A")
    parser.add_argument("--out", type=Path, default=Path(".pack/A.npz"))
    args = parser.parse_args()
    data = IntentDataModule(args.data, FEATURES, CLASSES)
    data.setup()
    (x_train, y_train), (x_test, y_test) = data._train.tensors, data._test.tensors
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.out.with_suffix(".tmp.npz")
    np.savez_compressed(
        tmp,
        x_train=relative(x_train.numpy()),
        y_train=y_train.numpy().astype(np.int8),
        x_test=relative(x_test.numpy()),
        y_test=y_test.numpy().astype(np.int8),
        meta=np.array(
            json.dumps(
                {
                    "data": args.data,
                    "features": FEATURES,
                    "classes": CLASSES,
                    "seq_len": data.seq_len,
                    "rate_hz": data.rate_hz,
                }
            )
        ),
    )
    tmp.replace(args.out)
    print(
        f"wrote {args.out} ({args.out.stat().st_size / 1e6:.1f} MB): "
        f"{len(x_train):,} train, {len(x_test):,} test sequences"
    )


if __name__ == "__main__":
    main()
