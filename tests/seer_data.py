"""Tiny generated datasets for the seer tests, made once per session and shared."""

from __future__ import annotations

import functools
from pathlib import Path

from maya_mj.generate import config_from, generate

PRESETS = {"A": ("highway", 12), "B": ("highway", 6), "C": ("urban", 12), "D": ("urban", 6)}


@functools.cache
def tiny_dataset(root: str, name: str, scale: float = 0.001) -> str:
    """Dataset ``name`` at ``scale`` of its full size; returns the folder above it, the
    ``paths.data_root`` under which the experiment configs find it by name."""
    scene, seq_len = PRESETS[name]
    out = Path(root) / f"scale_{scale:g}" / name
    generate(
        config_from(
            {
                "dataset": {
                    "name": name,
                    "scene": scene,
                    "seq_len": seq_len,
                    "train_sequences": 258_000,
                    "test_sequences": 33_000,
                },
                "out": str(out),
                # The paper's preset: these sets test the training machinery, which its
                # regular lane changes let a few epochs show (realism: test_realism.py).
                "variant": "plain",
                "scale": scale,
                "episode_seconds": 40.0,
                "shard_sequences": 1000,
            }
        ),
        progress=False,
    )
    return str(out.parent)
