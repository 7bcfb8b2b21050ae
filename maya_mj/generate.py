"""``python -m maya_mj.generate dataset=A out=data/A [scale=0.01] [variant=plain]
[backend=mjx]``.

Writes ``out/{train,test}/shard-*.tfrecord`` with a sidecar each, then ``manifest.json``.
A rerun resumes: shards that are complete and verified are skipped. Ctrl-C stops cleanly
(no partial shard is left) and the same command picks up where it stopped.
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import asdict
from pathlib import Path

import hydra
from omegaconf import DictConfig, OmegaConf

from maya_mj.generation.config import GenerationConfig, simulator_digest
from maya_mj.generation.realism import Realism
from maya_mj.paths import CONF_DIR


def config_from(cfg: DictConfig | dict) -> GenerationConfig:
    dataset = cfg["dataset"]
    traffic = cfg.get("traffic") or {}
    generation = GenerationConfig(
        name=str(dataset["name"]),
        scene=str(dataset["scene"]),
        seq_len=int(dataset["seq_len"]),
        train_sequences=int(dataset["train_sequences"]),
        test_sequences=int(dataset["test_sequences"]),
        out=str(cfg["out"]),
        scale=float(cfg.get("scale", 1.0)),
        variant=_variant(cfg),
        seed=int(cfg.get("seed", 0)),
        executor=str(cfg.get("executor", "local")),
        workers=cfg.get("workers"),
        ray_address=cfg.get("ray_address"),
        shard_sequences=int(cfg.get("shard_sequences", 4000)),
        episode_seconds=float(cfg.get("episode_seconds", 120.0)),
        warmup_seconds=float(cfg.get("warmup_seconds", 5.0)),
        window_stride=int(cfg.get("window_stride", 2)),
        sample_fraction=float(cfg.get("sample_fraction", 0.35)),
        rarity=float(cfg.get("rarity", 0.5)),
        min_episodes_per_shard=int(cfg.get("min_episodes_per_shard", 2)),
        drop_intents=list(cfg.get("drop_intents", ["car_follow"])),
        density=float(traffic.get("density", 6.0)),
        backend=str(cfg.get("backend", "cpu")),
        ramp_traffic=_ramp_traffic(cfg),
        overwrite=bool(cfg.get("overwrite", False)),
        # Only the realistic variant's shards depend on it (plain ones stay reusable).
        realism=(
            Realism.from_dict(cfg.get("realism")).to_dict() if _variant(cfg) == "realistic" else {}
        ),
    )
    generation.check()
    return generation


def _variant(cfg) -> str:
    """The realistic variant unless told otherwise, on either backend."""
    value = cfg.get("variant")
    return str(value) if value else "realistic"


def _ramp_traffic(cfg) -> bool:
    """Whether highway traffic uses the ramps (unset: it does, on either backend)."""
    value = cfg.get("ramp_traffic")
    return True if value is None else bool(value)


def generate(generation: GenerationConfig, progress: bool = True) -> dict:
    """Write the dataset; returns its manifest."""
    from maya_mj.generation.executors import run_local, run_ray
    from maya_mj.generation.shards import completed, remove_partial_shards, remove_shards_outside
    from maya_mj.record.cli import sigterm_exits
    from maya_mj.record.manifest import build_manifest, write_manifest

    out = Path(generation.out)
    _claim(out, generation)
    out.mkdir(parents=True, exist_ok=True)
    remove_partial_shards(out)  # left by a run that was killed outright
    cfg = {
        **asdict(generation),
        "fingerprint": generation.fingerprint(),
        "simulator": simulator_digest(),  # the code that wrote the shards
    }
    plan = generation.shards()
    remove_shards_outside(out, plan)
    done = [meta for shard in plan if (meta := completed(out, shard, cfg["fingerprint"]))]
    finished = {(m["split"], m["index"]) for m in done}
    todo = [s for s in plan if (s["split"], s["index"]) not in finished]
    total = sum(s["sequences"] for s in plan)
    bar = _Progress(total, sum(m["sequences"] for m in done)) if progress else None
    start = time.perf_counter()
    timings: dict = {}
    # SIGTERM (a kill, a scheduler's preemption) exits through Python, so that every
    # backend's shards delete their temporary files as on Ctrl-C.
    with sigterm_exits():
        try:
            if todo:
                if generation.backend == "mjx":
                    from maya_mj.backends.mjx.generate import generate_shards

                    results = generate_shards(cfg, todo, bar.advance if bar else _ignore, timings)
                elif generation.executor == "ray":
                    results = run_ray(
                        cfg, todo, generation.ray_address, bar.advance if bar else _ignore
                    )
                else:
                    results = run_local(
                        cfg, todo, generation.workers, bar.advance if bar else _ignore
                    )
                for meta in results:
                    done.append(meta)
        finally:
            if bar is not None:
                bar.close()
    manifest = build_manifest(cfg, done)
    manifest["generation"] = {
        "shards_reused": len(plan) - len(todo),
        "shards_written": len(todo),
        "wall_seconds": round(time.perf_counter() - start, 1),
        **{k: round(v, 1) if isinstance(v, float) else v for k, v in timings.items()},
    }
    write_manifest(out, manifest)
    return manifest


def _claim(out: Path, generation: GenerationConfig) -> None:
    """Refuse to write into another dataset. A generation of the same dataset (name, scene,
    variant) resumes there, keeping the shards its config still makes; an imported
    recording or another dataset is replaced only with ``overwrite=true``."""
    from maya_mj.record.manifest import ManifestError, read_manifest

    manifest = out / "manifest.json"
    if not manifest.is_file():
        return
    try:
        old = read_manifest(out)["config"]
        identity = (old["name"], old["scene"], old["variant"])
    except (ManifestError, KeyError, TypeError) as error:
        # Some other program's manifest.json, or a damaged one: not this tool's to replace.
        raise FileExistsError(
            f"out={out}: holds a manifest.json that is not a dataset's ({error}); choose "
            "another folder"
        ) from None
    if identity == (generation.name, generation.scene, generation.variant) and "source" not in old:
        return
    if not generation.overwrite:
        raise FileExistsError(
            "out={}: holds dataset {} ({}, {}), not this generation's {} ({}, {}); "
            "overwrite=true replaces it".format(
                out, *identity, generation.name, generation.scene, generation.variant
            )
        )
    manifest.unlink()
    for path in [*out.glob("*/shard-*.tfrecord"), *out.glob("*/shard-*.json"), out / "stats.png"]:
        path.unlink(missing_ok=True)


def _ignore(_: int) -> None:
    pass


class _Progress:
    """Sequences written, sequences per second and the time left."""

    def __init__(self, total: int, already: int) -> None:
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeRemainingColumn,
        )

        self.bar = Progress(
            TextColumn("generating"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("{task.fields[rate]} seq/s"),
            TimeRemainingColumn(),
            transient=True,
        )
        self.task = self.bar.add_task("sequences", total=total, completed=already, rate="-")
        self.start, self.already, self.done = time.perf_counter(), already, already
        self.bar.start()

    def advance(self, sequences: int) -> None:
        self.done += sequences
        elapsed = max(time.perf_counter() - self.start, 1e-9)
        rate = f"{(self.done - self.already) / elapsed:,.0f}"
        self.bar.update(self.task, completed=self.done, rate=rate)

    def close(self) -> None:
        self.bar.stop()


@hydra.main(config_path=str(CONF_DIR), config_name="generate", version_base="1.3")
def main(cfg: DictConfig) -> None:
    try:
        generation = config_from(OmegaConf.to_container(cfg, resolve=True))
        manifest = generate(generation, progress=bool(cfg.get("progress", True)))
    except KeyboardInterrupt:
        print(
            f"stopped: complete shards are kept in {cfg['out']}; run the same command to resume",
            file=sys.stderr,
        )
        sys.exit(130)
    except (ValueError, RuntimeError, FileExistsError, ArithmeticError) as error:
        print(f"error: {error}", file=sys.stderr)
        sys.exit(2)
    except OSError as error:  # an out= that cannot be made (a read-only place, a file's path)
        print(f"error: out={cfg['out']}: {error}", file=sys.stderr)
        sys.exit(2)
    diverged = [d for v in manifest["splits"].values() for d in v.get("diverged_episodes", [])]
    if diverged:
        seeds = ", ".join(str(d["seed"]) for d in diverged[:10])
        print(
            f"warning: {len(diverged)} episode(s) left out, their physics diverged (seeds "
            f"{seeds}); manifest.json names each with its error",
            file=sys.stderr,
        )
    summary = {
        "out": generation.out,
        "splits": {k: v["sequences"] for k, v in manifest["splits"].items()},
        "dropped_windows": {k: v["dropped_windows"] for k, v in manifest["splits"].items()},
        **manifest["generation"],
    }
    print(json.dumps(summary, sort_keys=True))


if __name__ == "__main__":
    from maya_mj.record.cli import checked

    checked(str(CONF_DIR), "generate")  # an unknown option: one line naming the nearest
    main()
