"""Dataset tools: ``python -m maya_mj.dataset verify DIR [repair=true] [workers=N]``,
``... stats DIR [plot=PNG]`` and ``... import-commonroad DIR out=OUT [rate_hz=5]
[seq_len=12] [labels.FIELD=VALUE ...]``, each with its options in a yaml of
``maya_mj/conf/tools/`` (``COMMAND --help``)."""

from __future__ import annotations

import sys
from collections import Counter
from functools import partial
from pathlib import Path

import numpy as np

from maya_mj.paths import TOOLS_DIR
from maya_mj.realdata.labels import LabelRules  # numpy only
from maya_mj.record.cli import nearest, option, run_tool
from maya_mj.record.dataset import read_split, verify
from maya_mj.record.files import save_figure
from maya_mj.record.manifest import ManifestError, read_manifest, shard_path
from maya_mj.record.schema import INTENT_NAMES
from maya_mj.record.sequence_example import SchemaError
from maya_mj.record.tfrecord import CorruptRecordError


def split_statistics(folder: Path, split: str) -> dict:
    """Class histograms (frames, and sequences by majority vote) and transitions."""
    intents = read_split(folder, split).frames["intent"].astype(int)
    frames = Counter(INTENT_NAMES[i] for i in intents.ravel())
    votes = (
        np.array([np.bincount(row, minlength=7).argmax() for row in intents])
        if len(intents)
        else []
    )
    sequences = Counter(INTENT_NAMES[i] for i in votes)
    transitions = Counter()
    for row in intents:
        for a, b in zip(row[:-1], row[1:], strict=True):
            if a != b:
                transitions[f"{INTENT_NAMES[a]} > {INTENT_NAMES[b]}"] += 1
    return {
        "sequences": len(intents),
        "frames_by_intent": frames,
        "sequences_by_intent": sequences,
        "transitions": transitions,
    }


def stats(folder: Path, plot: Path | None) -> dict:
    from rich.console import Console
    from rich.table import Table

    manifest = read_manifest(folder)
    console = Console(width=110)
    result = {}
    for split, info in manifest["splits"].items():
        s = split_statistics(folder, split)
        result[split] = s
        table = Table(
            title=f"{manifest['dataset']} {split}: {s['sequences']:,} sequences"
            f" of {manifest['seq_len']} frames"
        )
        for column in ("intent", "frames", "share", "sequences (majority)", "share "):
            table.add_column(column, justify="right")
        total_f = max(sum(s["frames_by_intent"].values()), 1)
        total_s = max(sum(s["sequences_by_intent"].values()), 1)
        for name in INTENT_NAMES:
            f, q = s["frames_by_intent"][name], s["sequences_by_intent"][name]
            table.add_row(name, f"{f:,}", f"{f / total_f:.1%}", f"{q:,}", f"{q / total_s:.1%}")
        console.print(table)
        top = ", ".join(f"{k}: {v:,}" for k, v in s["transitions"].most_common(8))
        console.print(f"transitions ({sum(s['transitions'].values()):,}): {top}")
        durations = info["lane_change_durations"]
        if durations.get("count"):
            console.print(
                f"lane changes in the episodes: {durations['count']:,}, median "
                f"{durations['median']:.2f} s "
                f"(p10 {durations['p10']:.2f}, p90 {durations['p90']:.2f})"
            )
        dropped = info["dropped_windows"]
        console.print(
            f"dropped windows: {sum(dropped.values()):,} of {info['candidate_windows']:,} "
            f"candidates ({', '.join(f'{k}: {v:,}' for k, v in dropped.items()) or 'none'})"
        )
    if plot is not None:
        _plot(manifest, result, folder, plot)
        console.print(f"plot written to {plot}")
    return result


def _plot(manifest: dict, result: dict, folder: Path, path: Path) -> None:
    import json

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    x = np.arange(len(INTENT_NAMES))
    for k, (split, s) in enumerate(result.items()):
        total = max(sum(s["sequences_by_intent"].values()), 1)
        axes[0].bar(
            x + 0.4 * k - 0.2,
            [s["sequences_by_intent"][n] / total for n in INTENT_NAMES],
            0.4,
            label=split,
        )
        total = max(sum(s["frames_by_intent"].values()), 1)
        axes[1].bar(
            x + 0.4 * k - 0.2,
            [s["frames_by_intent"][n] / total for n in INTENT_NAMES],
            0.4,
            label=split,
        )
    for ax, title in zip(
        axes[:2], ("sequences by majority intent", "frames by intent"), strict=True
    ):
        ax.set_xticks(x, INTENT_NAMES, rotation=35, ha="right")
        ax.set_title(title)
        ax.set_ylabel("share")
        ax.legend()
    durations = []
    for shard in manifest["shards"]:
        side = shard_path(folder, shard["file"]).with_suffix(".json")
        if side.exists():
            durations += json.loads(side.read_text()).get("lane_change_durations", [])
    axes[2].hist(durations, bins=30, color="tab:green")
    axes[2].set_title("lane-change durations in the episodes")
    axes[2].set_xlabel("s")
    fig.suptitle(f"dataset {manifest['dataset']} ({manifest['scene']}, {manifest['variant']})")
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)


def import_config(cfg):
    """The importer's config (an :class:`~maya_mj.realdata.importer.ImportConfig`) from the
    tool's (``maya_mj/conf/tools/dataset_import.yaml``)."""
    from maya_mj.realdata.importer import ImportConfig

    rules = {k: option(cfg.labels, k, float) for k in cfg.labels}
    try:
        return ImportConfig(
            source=Path(str(cfg.source)),
            out=Path(str(cfg.out)),
            rate_hz=option(cfg, "rate_hz", float),
            seq_len=option(cfg, "seq_len", int),
            test_fraction=option(cfg, "test_fraction", float),
            name=str(cfg.name),
            shard_sequences=option(cfg, "shard_sequences", int),
            max_gap_s=option(cfg, "max_gap_s", float),
            overwrite=option(cfg, "overwrite", bool),
            labels=LabelRules(**rules),
            workers=None if cfg.workers is None else option(cfg, "workers", int, least=1),
        )
    except (TypeError, ValueError) as error:
        raise ValueError(f"import-commonroad: {error}") from None


def import_command(cfg) -> int:
    from rich.console import Console
    from rich.progress import Progress

    from maya_mj.realdata.importer import import_commonroad

    cfg = import_config(cfg)
    # On stderr: stdout is the result's line alone.
    with Progress(transient=True, console=Console(stderr=True)) as bar:
        task = bar.add_task("reading scenarios", total=None)
        manifest = import_commonroad(cfg, lambda k, n: bar.update(task, completed=k, total=n))
    tracks, events = manifest["tracks"], manifest["lane_changes"]
    for path, why in manifest["source"]["skipped_files"].items():
        print(f"skipped {path}: {why}", file=sys.stderr)
    for site, ids in manifest["source"]["lanelets_without_length"].items():
        print(f"left out of {site}'s lane graph, having no length: lanelets {ids}", file=sys.stderr)
    splits = ", ".join(f"{k} {v['sequences']:,}" for k, v in manifest["splits"].items())
    if manifest["source"]["tracks_recorded_twice"]:
        print(
            f"left out {manifest['source']['tracks_recorded_twice']} tracks recorded twice "
            "(files of one recording that overlap)",
            file=sys.stderr,
        )
    print(
        f"wrote {cfg.out}: {len(manifest['source']['recordings'])} recording(s), "
        f"{tracks['count']:,} tracks ({tracks['vehicle_hours']:.2f} vehicle-hours), "
        f"{events['all']['count']} lane changes "
        f"({events['change_lane_left']['count']} left, {events['change_lane_right']['count']} "
        f"right; and {events['partial']['count']} shown in part); windows: {splits}"
    )
    return 0


COMMANDS = {
    "verify": ("dataset_verify", "data", "check CRCs, schema and the manifest's checksums"),
    "stats": ("dataset_stats", "data", "class histograms, transitions, durations, drops"),
    "import-commonroad": ("dataset_import", "source", "real recordings into a dataset folder"),
}


def main(argv: list[str] | None = None) -> int:
    """``python -m maya_mj.dataset COMMAND ...``; each command's options are its yaml's in
    ``maya_mj/conf/tools/`` (``COMMAND --help`` prints it)."""
    argv = [str(a) for a in (sys.argv[1:] if argv is None else argv)]
    if not argv or argv[0] not in COMMANDS:
        lines = [f"  {name:18s} {about}" for name, (_, _, about) in COMMANDS.items()]
        print("usage: python -m maya_mj.dataset COMMAND [DIR] [KEY=VALUE ...]\n" + "\n".join(lines))
        if argv and argv[0] not in ("--help", "-h"):
            print(
                f"error: {argv[0]!r}: no such command{nearest(argv[0], COMMANDS)}", file=sys.stderr
            )
            return 2
        return 0 if argv else 2
    config, positional, _ = COMMANDS[argv[0]]
    return run_tool(TOOLS_DIR, config, partial(_run, argv[0]), argv[1:], positional)


def _run(command: str, cfg) -> int:
    try:
        if command == "import-commonroad":
            return import_command(cfg)
        folder = Path(str(cfg.data))
        if command == "verify":
            workers = None if cfg.workers is None else option(cfg, "workers", int, least=1)
            report = verify(folder, repair=option(cfg, "repair", bool), workers=workers)
            for problem in report.problems:
                print(problem, file=sys.stderr)
            if report.repaired:
                print(
                    f"repaired {len(report.repaired)} shard(s): skipped {report.skipped} bad "
                    f"record(s), kept their {report.kept:,} good ones"
                )
            status = "ok" if report.ok else "FAILED"
            resolved = len(report.problems) - len(report.unresolved)
            print(
                f"{status}: {report.files} shard(s), {report.records:,} good record(s), "
                f"{len(report.unresolved)} problem(s)"
                + (f" ({resolved} more repaired)" if resolved else "")
            )
            return 0 if report.ok else 1
        stats(folder, Path(str(cfg.plot)) if cfg.plot is not None else folder / "stats.png")
        return 0
    except (
        ManifestError,
        CorruptRecordError,
        SchemaError,
        KeyError,
        OSError,
        ValueError,
        ImportError,
    ) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        done = {
            "import-commonroad": "nothing was written",
            "verify": "the shards repaired so far are in the manifest",
            "stats": "its picture is written whole or not at all",
        }
        print(f"{command}: interrupted; {done[command]}", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
