"""What a dataset generation needs to know, checked up front with errors that name the option."""

from __future__ import annotations

import functools
import hashlib
import json
import math
from dataclasses import asdict, dataclass, field

from maya_mj.generation.realism import Realism
from maya_mj.record.schema import INTENT_NAMES

SEEDS_PER_SHARD = 100_000  # episode seeds reserved for each shard
TEST_SEED_OFFSET = 500_000_000  # test seeds never meet train seeds
DATASET_SEED_STRIDE = 1_000_000_000


@dataclass
class GenerationConfig:
    name: str
    scene: str
    seq_len: int
    train_sequences: int
    test_sequences: int
    out: str
    scale: float = 1.0
    variant: str = "realistic"  # or "plain", the paper's presets
    seed: int = 0
    executor: str = "local"
    workers: int | None = None
    ray_address: str | None = None
    shard_sequences: int = 4000
    episode_seconds: float = 120.0
    warmup_seconds: float = 5.0
    window_stride: int = 2
    sample_fraction: float = 0.35
    rarity: float = 0.5
    min_episodes_per_shard: int = 2
    drop_intents: list[str] = field(default_factory=lambda: ["car_follow"])
    density: float = 6.0
    rate_hz: float = 5.0
    backend: str = "cpu"  # cpu: maya_mj.sim on a process pool; mjx: batched worlds in JAX
    ramp_traffic: bool = True  # highway traffic enters and leaves by the ramps too
    overwrite: bool = False  # replace another dataset at ``out`` (see maya_mj.generate)
    # The realistic variant's ranges (maya_mj/conf/realism/calibrated.yaml); plain ignores them.
    realism: dict = field(default_factory=dict)  # empty: the calibrated defaults

    def check(self) -> None:
        if self.backend not in ("cpu", "mjx"):
            raise ValueError(f"backend={self.backend!r} must be cpu or mjx")
        if self.scene not in ("highway", "urban"):
            raise ValueError(f"dataset.scene={self.scene!r} must be highway or urban")
        if self.variant not in ("plain", "realistic"):
            raise ValueError(f"variant={self.variant!r} must be plain or realistic")
        Realism.from_dict(self.realism)
        if self.executor not in ("local", "ray"):
            raise ValueError(f"executor={self.executor!r} must be local or ray")
        if not self.scale > 0:
            raise ValueError(f"scale={self.scale} must be positive")
        if self.workers is not None and not _whole(self.workers, 1):
            raise ValueError(f"workers={self.workers!r}: must be a whole number, at least 1")
        if not _whole(self.seed, 0):
            raise ValueError(f"seed={self.seed!r}: must be a whole number, at least 0")
        if not self.warmup_seconds >= 0:
            raise ValueError(f"warmup_seconds={self.warmup_seconds} must not be negative")
        if not 0 < self.density < 1000:
            raise ValueError(f"traffic.density={self.density} must be in (0, 1000) per km-lane")
        if self.seq_len < 1:
            raise ValueError(f"dataset.seq_len={self.seq_len} must be at least 1")
        if not 0 < self.sample_fraction <= 1:
            raise ValueError(f"sample_fraction={self.sample_fraction} must be in (0, 1]")
        if not 0 <= self.rarity <= 1:
            raise ValueError(f"rarity={self.rarity} must be in [0, 1]")
        for key in ("window_stride", "shard_sequences", "min_episodes_per_shard"):
            if getattr(self, key) < 1:
                raise ValueError(f"{key}={getattr(self, key)} must be at least 1")
        unknown = [i for i in self.drop_intents if i not in INTENT_NAMES]
        if unknown:
            raise ValueError(
                f"drop_intents names unknown intents {unknown}; have {list(INTENT_NAMES)}"
            )
        if self.episode_seconds <= self.warmup_seconds + self.seq_len / self.rate_hz:
            raise ValueError(
                f"episode_seconds={self.episode_seconds} leaves no room for a {self.seq_len}-frame "
                f"window after warmup_seconds={self.warmup_seconds}"
            )

    def split_sizes(self) -> dict[str, int]:
        return {
            "train": max(1, round(self.train_sequences * self.scale)),
            "test": max(1, round(self.test_sequences * self.scale)),
        }

    def shards(self) -> list[dict]:
        """Every shard: its split, index, sequence quota and seed range."""
        plan = []
        for split, total in self.split_sizes().items():
            count = math.ceil(total / self.shard_sequences)
            base = self.seed * DATASET_SEED_STRIDE + (TEST_SEED_OFFSET if split == "test" else 0)
            for k in range(count):
                # Full shards, then the remainder: a bigger scale reuses every full shard.
                quota = min(self.shard_sequences, total - k * self.shard_sequences)
                plan.append(
                    {
                        "split": split,
                        "index": k,
                        "of": count,
                        "sequences": quota,
                        "first_seed": base + k * SEEDS_PER_SHARD,
                    }
                )
        return plan

    def fingerprint(self) -> str:
        """A digest of everything that shapes a shard's content (not its size or place)."""
        shaping = {
            k: v
            for k, v in asdict(self).items()
            if k
            not in (
                "out",
                "overwrite",
                "scale",
                "executor",
                "workers",
                "ray_address",
                "train_sequences",
                "test_sequences",
            )
        }
        shaping["simulator"] = simulator_digest()
        return hashlib.sha256(json.dumps(shaping, sort_keys=True).encode()).hexdigest()[:16]


# realdata: the realistic variant's lane-change labels follow its labelling rules.
DATA_SHAPING_PACKAGES = (
    "vehicle",
    "world",
    "traffic",
    "generation",
    "record",
    "backends",
    "realdata",
)


@functools.cache
def simulator_digest() -> str:
    """A digest of the code that shapes the data (physics, world, traffic, the loop, the
    recorder) and of the vehicle/scene configs: a shard written by other code (other
    physics, other labels) is not reused. Views, sensors and I/O do not count."""
    from maya_mj.paths import CONF_DIR, PACKAGE_DIR

    package = PACKAGE_DIR
    files = [package / "sim.py"]
    for part in DATA_SHAPING_PACKAGES:
        files += sorted((package / part).rglob("*.py"))
    files += sorted(CONF_DIR.glob("vehicle/*.yaml"))
    files += sorted(CONF_DIR.glob("scene/*.yaml"))
    digest = hashlib.sha256()
    for path in files:
        digest.update(path.relative_to(PACKAGE_DIR).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def _whole(value, least: int) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value >= least
