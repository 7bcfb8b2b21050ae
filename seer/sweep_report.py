"""``python -m seer.sweep_report DIR``: one table of every run of a Hydra sweep.

Reads each run's ``summary.json`` (written by :mod:`seer.train`) under ``DIR`` and prints
a Markdown table, best first; writes it to ``DIR/sweep_report.md`` and ``.json``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from maya_mj.record.cli import run_tool
from maya_mj.record.files import json_text, write_atomic
from seer.paths import TOOLS_DIR


def collect(folder: Path) -> list[dict]:
    runs = []
    for path in sorted(folder.rglob("summary.json")):
        summary = json.loads(path.read_text())
        summary["run"] = str(path.parent.relative_to(folder))
        runs.append(summary)
    return sorted(runs, key=lambda r: -(r["value"] if _known(r["value"]) else -1e9))


def _known(value: float | None) -> bool:
    """Not missing: a nan, or null in strict JSON, is a metric that was never logged."""
    return value is not None and value == value


def _fixed(value: float | None, digits: int) -> str:
    return f"{value:.{digits}f}" if _known(value) else "–"


def report(runs: list[dict]) -> str:
    classes = []
    for r in runs:
        for name in r.get("test", {}).get("per_class", {}):
            if name not in classes:
                classes.append(name)
    head = ["run", "data", "T", "cell", "features", "val macro-F1", "seq. acc. [%]"]
    head += [f"P/R {name} [%]" for name in classes]
    lines = ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    for r in runs:
        test = r.get("test", {})
        row = [
            r["run"],
            str(r["data"]),
            str(r["seq_len"]),
            r["cell"],
            r["features"],
            _fixed(r["value"], 4),
            _fixed(test["sequence_accuracy"], 2) if test else "–",
        ]
        for name in classes:
            m = test.get("per_class", {}).get(name)
            row.append(f"{_fixed(m['precision'], 1)} / {_fixed(m['recall'], 1)}" if m else "–")
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """``python -m seer.sweep_report DIR``; its options are
    ``seer/conf/tools/sweep_report.yaml``'s."""
    return run_tool(TOOLS_DIR, "sweep_report", _sweep_report, argv, positional="sweep")


def _sweep_report(cfg) -> int:
    folder = Path(str(cfg.sweep))
    runs = collect(folder) if folder.is_dir() else []
    if not runs:
        print(f"error: {folder}: no runs (no summary.json below it)", file=sys.stderr)
        return 2
    table = report(runs)
    print(table)
    write_atomic(folder / "sweep_report.md", table)
    write_atomic(folder / "sweep_report.json", json_text(runs))
    return 0


if __name__ == "__main__":
    sys.exit(main())
