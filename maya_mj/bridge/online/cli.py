"""``python -m maya_mj.bridge.online``: the online scores of an exported model, as JSON."""

from __future__ import annotations

from pathlib import Path

from maya_mj.bridge.online.config import OnlineConfig
from maya_mj.bridge.online.scenarios import StressTraffic, evaluate


def main(argv: list[str] | None = None) -> int:
    """``python -m maya_mj.bridge.online``; its options are
    ``maya_mj/conf/tools/online.yaml``'s (``cut_ins=0`` skips the stress traffic, its
    inattentive lane changes a minute)."""
    from maya_mj.paths import TOOLS_DIR
    from maya_mj.record.cli import run_tool

    return run_tool(TOOLS_DIR, "online", _online, argv)


def _online(cfg) -> int:
    import json
    import sys

    from maya_mj.record.cli import option
    from maya_mj.record.files import check_writable, write_atomic

    online = OnlineConfig(confirm=option(cfg, "confirm", int, least=1))
    rate = option(cfg, "cut_ins", float, least=0)
    try:
        check_writable("out", str(cfg.out))
        result = evaluate(
            str(cfg.model),
            option(cfg, "episodes", int, least=1),
            option(cfg, "seconds", float, least=1),
            str(cfg.scene),
            online,
            StressTraffic(cut_ins_per_minute=rate) if rate > 0 else None,
        )
    except (OSError, ValueError, RuntimeError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    write_atomic(Path(str(cfg.out)), json.dumps(result, indent=1))
    shown = {k: v for k, v in result.items() if k != "latencies_s"}
    print(json.dumps(shown, indent=1))
    return 0
