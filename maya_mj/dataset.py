"""Dataset tools: ``python -m maya_mj.dataset verify DIR [--repair]``, ``... stats DIR`` and
``... import-commonroad DIR out=OUT [rate_hz=5] [seq_len=12] [key=value ...]``."""

from __future__ import annotations

import argparse
import dataclasses
import sys
from collections import Counter
from pathlib import Path

import numpy as np

from maya_mj.realdata.labels import LabelRules  # numpy only: the help lists its thresholds
from maya_mj.record.dataset import read_split, verify
from maya_mj.record.files import save_figure
from maya_mj.record.manifest import ManifestError, read_manifest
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
        side = (folder / shard["file"]).with_suffix(".json")
        if side.exists():
            durations += json.loads(side.read_text()).get("lane_change_durations", [])
    axes[2].hist(durations, bins=30, color="tab:green")
    axes[2].set_title("lane-change durations in the episodes")
    axes[2].set_xlabel("s")
    fig.suptitle(f"dataset {manifest['dataset']} ({manifest['scene']}, {manifest['variant']})")
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)


IMPORT_HELP = """\
options (key=value):
  out=OUT              the dataset folder to write (required)
  rate_hz=5            frames per second (the recording's rate or below)
  seq_len=12           frames per window
  test_fraction=0.5    share of the tracks in the test split
  name=NAME            the dataset's name (default: the source's)
  shard_sequences=4000 windows per shard file
  max_gap_s=0.5        a longer gap in a track's states splits it
  overwrite=false      replace an existing dataset at OUT
  labels.FIELD=VALUE   a labelling threshold (maya_mj.realdata.labels.LabelRules):
""" + "\n".join(f"    labels.{f.name}={f.default}" for f in dataclasses.fields(LabelRules))


def import_options(source: Path, options: list[str]):
    """The importer's config (an :class:`~maya_mj.realdata.importer.ImportConfig`) from
    ``key=value`` options; unknown keys are errors."""
    from maya_mj.realdata.importer import ImportConfig

    values, rules = {}, {}
    fields = {f.name: f.type for f in dataclasses.fields(ImportConfig)}
    rule_names = {f.name for f in dataclasses.fields(LabelRules)}
    for option in options:
        key, sep, value = option.partition("=")
        if not sep:
            raise ValueError(f"{option!r}: options are key=value")
        if key.startswith("labels."):
            if key[7:] not in rule_names:
                raise ValueError(f"{key}: no such labelling threshold; have {sorted(rule_names)}")
            rules[key[7:]] = float(value)
        elif key in {"out", "name"}:
            values[key] = Path(value) if key == "out" else value
        elif key in {"seq_len", "shard_sequences"}:
            values[key] = int(value)
        elif key in {"rate_hz", "test_fraction", "max_gap_s"}:
            values[key] = float(value)
        elif key == "overwrite":
            values[key] = value.lower() in {"1", "true", "yes"}
        else:
            raise ValueError(f"{key}: no such option; have {sorted(set(fields) - {'source'})}")
    if "out" not in values:
        raise ValueError("out=OUT is required: the dataset folder to write")
    return ImportConfig(source=source, labels=LabelRules(**rules), **values)


def import_command(source: Path, options: list[str]) -> int:
    from rich.progress import Progress

    from maya_mj.realdata.importer import import_commonroad

    cfg = import_options(source, options)
    with Progress(transient=True) as bar:
        task = bar.add_task("reading scenarios", total=None)
        manifest = import_commonroad(cfg, lambda k, n: bar.update(task, completed=k, total=n))
    tracks, events = manifest["tracks"], manifest["lane_changes"]
    for path, why in manifest["source"]["skipped_files"].items():
        print(f"skipped {path}: {why}", file=sys.stderr)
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


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m maya_mj.dataset", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)
    check = commands.add_parser("verify", help="check CRCs, schema and the manifest's checksums")
    check.add_argument("folder", type=Path)
    check.add_argument("--repair", action="store_true", help="rewrite shards without bad records")
    check.add_argument(
        "--workers",
        type=int,
        default=None,
        help="processes that check shards (default: one a CPU for a large dataset)",
    )
    show = commands.add_parser("stats", help="class histograms, transitions, durations, drops")
    show.add_argument("folder", type=Path)
    show.add_argument(
        "--plot", type=Path, default=None, help="where to write the plot (default DIR/stats.png)"
    )
    real = commands.add_parser(
        "import-commonroad",
        help="real recordings (CommonRoad scenarios) into a dataset folder",
        description=IMPORT_HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    real.add_argument("source", type=Path, help="a CommonRoad .xml file or a folder of them")
    real.add_argument("options", nargs="*", help="key=value: out=OUT (required), ...")
    args = parser.parse_args(argv)
    try:
        if args.command == "import-commonroad":
            return import_command(args.source, args.options)
        if args.command == "verify":
            if args.workers is not None and args.workers < 1:
                parser.error(f"--workers {args.workers}: must be at least 1")
            report = verify(args.folder, repair=args.repair, workers=args.workers)
            for problem in report.problems:
                print(problem, file=sys.stderr)
            if report.repaired:
                print(
                    f"repaired {len(report.repaired)} shard(s): skipped {report.skipped} bad "
                    f"record(s), kept {report.records:,}"
                )
            status = "ok" if report.ok else "FAILED"
            print(
                f"{status}: {report.files} shard(s), {report.records:,} good record(s), "
                f"{len(report.problems)} problem(s)"
            )
            return 0 if report.ok else 1
        stats(args.folder, args.plot or args.folder / "stats.png")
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


if __name__ == "__main__":
    sys.exit(main())
