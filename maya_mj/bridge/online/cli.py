"""``python -m maya_mj.bridge.online``: the online scores of an exported model, as JSON."""

from __future__ import annotations

from pathlib import Path

from maya_mj.bridge.online.config import OnlineConfig
from maya_mj.bridge.online.scenarios import StressTraffic, evaluate


def main(argv: list[str] | None = None) -> int:
    """``python -m maya_mj.bridge.online model=M.pt [episodes=10] [seconds=120] [confirm=2]
    [cut_ins=6] [out=outputs/online/highway.json]``; ``cut_ins=0`` skips the stress
    traffic (its inattentive lane changes per minute)."""
    import json
    import sys

    from maya_mj.record.cli import options
    from maya_mj.record.files import write_atomic

    known = ("model", "episodes", "seconds", "confirm", "cut_ins", "scene", "out")
    args = options(argv, known, "usage: " + (main.__doc__ or "").split(";")[0].strip("`"))
    if args is None:
        raise SystemExit(2)
    if "model" not in args:
        print("error: model=PATH (an exported seer model) is needed", file=sys.stderr)
        return 2

    def number(key: str, kind: type, default, least: float):
        try:
            value = kind(args.get(key, default))
        except ValueError:
            value = None
        if value is None or value < least:
            print(f"error: {key}={args[key]!r} must be a number >= {least:g}", file=sys.stderr)
            raise SystemExit(2)
        return value

    cfg = OnlineConfig(confirm=number("confirm", int, 2, 1))
    rate = number("cut_ins", float, StressTraffic.cut_ins_per_minute, 0)
    try:
        result = evaluate(
            args["model"],
            number("episodes", int, 10, 1),
            number("seconds", float, 120.0, 1),
            args.get("scene", "highway"),
            cfg,
            StressTraffic(cut_ins_per_minute=rate) if rate > 0 else None,
        )
    except (OSError, ValueError, RuntimeError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    out = args.get("out", "outputs/online/highway.json")
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    write_atomic(out, json.dumps(result, indent=1))
    shown = {k: v for k, v in result.items() if k != "latencies_s"}
    print(json.dumps(shown, indent=1))
    return 0
