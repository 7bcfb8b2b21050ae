"""``python -m maya_mj.bridge.report [runs=outputs/train] [online=outputs/online/highway.json]
[pictures=true] [docs=docs]``: regenerate ``docs/RESULTS.md`` from real runs.

- the paper's Table 3 beside ours for every trained dataset, cell and feature set, and the
  cells we miss (:mod:`seer.results`), with confusion matrices;
- online prediction in the loop (``python -m maya_mj.bridge.online``): the lane-change detection
  latency and its histogram, false alarms per vehicle-hour, the predicted paths' average
  and final displacement errors, and the risk warnings' precision and recall, with the
  scripted conflicts;
- pictures: a skeleton-view frame with predictions and a risk box, and a dash camera frame
  with the LIDAR's points drawn over it (rendered here, with MuJoCo under EGL).
"""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import numpy as np

from maya_mj.paths import TOOLS_DIR
from maya_mj.record.cli import option, run_tool
from maya_mj.record.files import save_figure, write_atomic
from maya_mj.render.skeleton import SkeletonConfig, SkeletonView
from maya_mj.render.video import write_image
from seer import results
from seer.results import END, START

TARGETS = {"latency_median_s": 0.4, "false_alarms_per_vehicle_hour": 1.0}


def _fmt(value, digits: int = 2, unit: str = "") -> str:
    return "n/a" if value is None else f"{value:.{digits}f}{unit}"


def latency_png(latencies: list[float], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.0, 3.4))
    bins = np.arange(0.0, max(latencies + [1.0]) + 0.2, 0.1)
    ax.hist(latencies, bins=bins, color="#3a7", edgecolor="white")
    ax.axvline(np.median(latencies), color="k", ls="--", label="median")
    ax.axvline(0.4, color="#c33", ls=":", label="target 0.4 s")
    ax.set_xlabel("signal onset to detection, s")
    ax.set_ylabel("lane changes")
    ax.legend()
    fig.tight_layout()
    save_figure(fig, path, dpi=120)
    plt.close(fig)


def online_section(online: dict) -> str:
    out = [
        "## Online prediction in the loop",
        "",
        f"From `python -m maya_mj.bridge.online` with `{online['model']}`: {online['episodes']} "
        f"seeded {online['scene']} episodes of {online['seconds']:g} s, every vehicle at "
        f"every readout (5 Hz), features without the signal lights. A vehicle's online "
        f"intent is the net's prediction at its newest frame, shown at once when the net gives "
        f"it a probability of {online.get('sure', 0.9):g} or more, otherwise once it has held "
        f"for {online['confirm']} readouts.",
        "",
        "| measure | ours | target |",
        "| --- | ---: | ---: |",
        f"| lane changes detected / missed | {online['lane_changes_detected']} / "
        f"{online['lane_changes_missed']} | |",
        f"| detection latency, median | {_fmt(online['latency_median_s'])} s | ≤ 0.40 s |",
        f"| detection latency, 90th percentile | {_fmt(online['latency_p90_s'])} s | |",
        f"| false alarms per vehicle-hour of lane keeping | "
        f"{_fmt(online['false_alarms_per_vehicle_hour'])} ({online['false_alarms']} in "
        f"{online['lane_keep_hours']:.2f} h) | < 1 |",
        f"| predicted path, average displacement error (3 s) | {_fmt(online['ade_m'])} m | |",
        f"| predicted path, final displacement error (at 3 s) | {_fmt(online['fde_m'])} m | |",
        "",
        "![detection latency](detection_latency.png)",
        "",
        *_risk_table(online),
        "",
        "Scripted conflicts (the scoring suite's scenarios, the basic planner driving the "
        "ego, a partner placed to conflict with it): the conflict is the ego's closest "
        "approach to the partner; a risk zone must name that pair before it.",
        "",
        "| scenario | closest distance | at | warned | lead time |",
        "| --- | ---: | ---: | --- | ---: |",
    ]
    for row in online["scripted"]:
        out.append(
            f"| {row['scenario']} | {_fmt(row['closest_distance_m'])} m | "
            f"{row['conflict_time_s']} s "
            f"| {'yes' if row['warned'] else 'no'} | {_fmt(row['warning_lead_s'])} s |"
        )
    return "\n".join(out) + "\n"


def _percent(value: float | None) -> str:
    return _fmt(100 * value if value is not None else None, 1, " %")


def _risk_table(online: dict) -> list[str]:
    """The risk warnings in random traffic and, where it ran, in stress traffic."""
    stress = online.get("stress")
    columns = [online] + ([stress] if stress else [])
    head = "| risk warnings | random traffic |" + (" stress traffic |" if stress else "")
    rule = "| --- | ---: |" + (" ---: |" if stress else "")

    def row(name: str, cell) -> str:
        return f"| {name} | " + " | ".join(cell(c) for c in columns) + " |"

    leads = [c.get("warning_leads_s") or [] for c in columns]
    out = [
        head,
        rule,
        row("warnings (events)", lambda c: str(c["warnings"])),
        row(
            "of them followed by a near-conflict of the pair",
            lambda c: str(c.get("warnings_confirmed", "–")),
        ),  # noqa: E501
        row("warning precision", lambda c: _percent(c["warning_precision"])),
        row("near-conflicts (TTC < 1.5 s)", lambda c: str(c["near_conflicts"])),
        row("of them warned before", lambda c: str(c.get("near_conflicts_warned", "–"))),
        row("warning recall", lambda c: _percent(c["warning_recall"])),
        "| warning lead time, median | "
        + " | ".join(_fmt(float(np.median(v)) if v else None, 2, " s") for v in leads)
        + " |",
        "",
        f"A warning is a pair whose predicted paths meet (footprints with 0.5 m to spare) "
        f"within {online.get('warn_within', 2.5):g} s; a pair warned again within the 3 s "
        "horizon is the same warning. The paths hold each vehicle's speed and acceleration "
        "(the class's typical one for accelerate and decelerate), brake for the vehicle "
        f"ahead in line (up to {online.get('brake', 3.0):g} m/s²; a conflict that only "
        "harder braking avoids is a risk) and take the online intent's lateral move. A "
        "near-conflict is a time to collision under 1.5 s with both holding their "
        "velocities, sideways closing included; a warning is confirmed if its pair comes "
        "into near-conflict while it lasts, and a near-conflict is warned if a warning of "
        "its pair came first.",
    ]
    horizons = (stress or {}).get("risk_by_horizon")
    if horizons:
        out += [
            "",
            "The stress traffic's warnings by how far ahead the paths meet (the operating "
            f"point above is {online.get('warn_within', 2.5):g} s):",
            "",
            "| paths meet within | warnings | precision | recall | lead time, median |",
            "| ---: | ---: | ---: | ---: | ---: |",
        ]
        for within, score in horizons.items():
            lead = score.get("warning_leads_s") or []
            out.append(
                f"| {float(within):g} s | {score['warnings']} | "
                f"{_percent(score['warning_precision'])} | {_percent(score['warning_recall'])} "
                f"| {_fmt(float(np.median(lead)) if lead else None, 2, ' s')} |"
            )
    if stress:
        out += [
            "",
            "In random traffic the drivers behind a lane change react at its driver's "
            "decision, so near-conflicts hardly arise. The stress traffic has the same "
            "seeds, but drivers notice a lane change only once the changer's body is in "
            f"their lane, and {stress['cut_ins_per_minute']:g} times a minute an "
            "inattentive driver changes lanes in front of a vehicle "
            f"{stress['gap'][0]:g}-{stress['gap'][1]:g} m behind it that closes at "
            f"{stress['closing']:g} m/s or more ({stress['cut_ins']} such cut-ins).",
        ]
    return out


def skeleton_picture(model: str, path: Path) -> bool:
    """A skeleton frame of the close cut-in with online intents, paths and the risk box of
    the cut-in's pair."""
    from maya_mj.bridge.online import SCRIPTS, OnlinePredictor, build_scripted

    scenario, sim = build_scripted("cut_in")
    online = OnlinePredictor(sim, model)
    view = SkeletonView(sim.map, SkeletonConfig(width=960, height=420, pixels_per_metre=7.0))
    best, state = None, {}
    for at_readout in sim.steps(scenario.duration, lambda: SCRIPTS["cut_in"](sim, state)):
        if at_readout:
            online.update()
            partner = state.get("partner")
            pair = {sim.ego.uid, partner.uid} if sim.ego and partner else None
            if pair and any(set(zone.uids) == pair for zone in online.zones):
                best = view.render(
                    online.drawn_vehicles(), sim.time, caption=f"cut-in t={sim.time:.1f}s",
                    risk_zones=online.zones,
                )  # fmt: skip
                break
    if best is None:
        return False
    write_image(path, best)
    return True


def camera_lidar_picture(path: Path) -> None:
    """The dash camera with the LIDAR's hits drawn over it, coloured by distance."""
    import cv2

    from maya_mj.sensors.suite import EgoSensors, SensorConfig
    from maya_mj.sim import SimConfig, Simulation
    from maya_mj.world.registry import build_scene_map

    sim = Simulation(build_scene_map("highway"), SimConfig(seed=3))
    for _ in range(200):
        sim.step()
    sensors = EgoSensors(sim, SensorConfig(camera_width=960, camera_height=540))
    try:
        frames, poses = sensors.cameras.render(sim.view_data(), sensors.body)
        scan = sensors.scan()
        world = scan.points.astype(np.float64) @ scan.rotation.T + scan.origin
        name = next(n for n in frames if "dash" in n or "front" in n)
        pose = poses[name]
        pixels, depth = pose.project(world)
        image = frames[name][:, :, ::-1].copy()
        keep = (depth > 0.5) & (pixels[:, 0] >= 0) & (pixels[:, 0] < pose.width)
        keep &= (pixels[:, 1] >= 0) & (pixels[:, 1] < pose.height)
        colours = cv2.applyColorMap(
            np.clip(255 * (1 - scan.distance[keep] / 60.0), 0, 255).astype(np.uint8)[:, None],
            cv2.COLORMAP_JET,
        )[:, 0]
        for (u, v), c in zip(pixels[keep].astype(int), colours, strict=True):
            cv2.circle(image, (int(u), int(v)), 2, tuple(int(x) for x in c), -1)
        write_image(path, image)
    finally:
        sensors.close()


def main(argv: list[str] | None = None) -> int:
    from maya_mj.render.offscreen import use_offscreen_gl

    use_offscreen_gl()  # the pictures render offscreen; before anything imports mujoco
    return run_tool(TOOLS_DIR, "report", _report, argv)


def _report(cfg) -> int:
    runs, online_path = Path(str(cfg.runs)), Path(str(cfg.online))
    pictures, docs = option(cfg, "pictures", bool), Path(str(cfg.docs))
    docs.mkdir(parents=True, exist_ok=True)
    cells = results.collect(runs)
    text = results.render(cells) + ("\n" + results.shortfalls(cells) if cells else "")
    if results.by_frame_png(cells, docs / "precision_by_frame.png"):
        text += "\n![precision and recall by frame](precision_by_frame.png)\n"
    confusions = []
    for (dataset, features, cell), (_, path) in sorted(cells.items()):
        png = path.parent / f"{path.name.split('.')[0]}.confusion.png"
        if features == "xy_heading" and cell == "lstm" and png.exists():
            target = docs / f"confusion_{dataset}_{cell}_{features}.png"
            shutil.copyfile(png, target)
            confusions.append(f"![confusion {dataset}]({target.name})")
    if confusions:
        text += "\n## Confusion matrices (LSTM, s/d/heading)\n\n" + "\n".join(confusions) + "\n"
    if online_path.exists():
        online = json.loads(online_path.read_text())
        if online["latencies_s"]:
            latency_png(online["latencies_s"], docs / "detection_latency.png")
        text += "\n" + online_section(online)
        if pictures:
            skeleton_picture(online["model"], docs / "online_skeleton.png")
        if (docs / "online_skeleton.png").exists():
            text += "\n![online prediction with a risk box](online_skeleton.png)\n"
    else:
        text += (
            "\nNo online evaluation yet: "
            f"`python -m maya_mj.bridge.online model=M.pt out={online_path}`.\n"
        )
    if pictures:
        camera_lidar_picture(docs / "camera_lidar.png")
    if (docs / "camera_lidar.png").exists():
        text += "\n## Sensors\n\nThe dash camera with the LIDAR's hits (red: near).\n\n"
        text += "![dash camera with LIDAR](camera_lidar.png)\n"
    path = docs / "RESULTS.md"
    # The real-traffic section is seer.real_traffic's: carried over as it stands.
    before = path.read_text() if path.exists() else ""
    if START in before and END in before:
        text += "\n" + before[before.index(START) : before.index(END) + len(END)] + "\n"
    write_atomic(path, text)
    print(f"wrote {path} from {runs} and {online_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
