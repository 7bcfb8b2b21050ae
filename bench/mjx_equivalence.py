"""Do the MJX and CPU backends make the same traffic? Distributions over many seeds.

    python bench/mjx_equivalence.py [--seeds 100] [--seconds 60] [--json F]

Both backends run the highway's main carriageways (no ramp traffic: ``ramp_share=0``,
``exit_share=0``) with the same vehicle count, from ``--seeds`` seeds each, readouts at
5 Hz after a 10 s warm-up. Each seed's random streams differ between the backends (numpy's
against JAX's), so the comparison is of distributions, with two-sample Kolmogorov-Smirnov
tests on samples that are independent: each vehicle's mean speed, each lane change's
duration (its run of lane-change frames), and each episode's share of every intent.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from scipy.stats import ks_2samp
from tqdm import tqdm

from maya_mj.generation.batched import lane_change_durations
from maya_mj.record.files import write_atomic
from maya_mj.record.schema import INTENT_NAMES
from maya_mj.world.highway import HighwayConfig, build_highway

WARMUP = 10.0


def statistics(tracks: dict) -> dict:
    """Samples from {(episode, uid): (intents, speeds)} at 5 Hz."""
    mean_speed, durations, shares = [], [], {}
    per_episode: dict = {}
    for (episode, _), (intents, speeds) in tracks.items():
        mean_speed.append(float(np.mean(speeds)))
        per_episode.setdefault(episode, []).append(intents)
        durations += lane_change_durations(intents, 0.2)  # whole changes only
    for name_id, name in enumerate(INTENT_NAMES):
        shares[name] = [float(np.mean(np.concatenate(v) == name_id)) for v in per_episode.values()]
    return {"mean_speed": mean_speed, "lane_change_s": durations, "shares": shares}


def cpu_tracks(seeds, seconds, vehicles):
    from maya_mj.sim import SimConfig, Simulation, TrafficConfig
    from maya_mj.traffic.planner import PlannerConfig

    tracks = {}
    for seed in tqdm(seeds, desc="CPU backend episodes"):
        cfg = SimConfig(
            seed=int(seed),
            traffic=TrafficConfig(vehicles=vehicles, ramp_share=0.0),
            planner=PlannerConfig(exit_share=0.0),
        )
        sim = Simulation(build_highway(HighwayConfig()), cfg)
        for at_readout in sim.steps(WARMUP + seconds):
            if at_readout and sim.time > WARMUP:
                for f in sim.readout():
                    intents, speeds = tracks.setdefault((seed, f.uid), ([], []))
                    intents.append(f.intent)
                    speeds.append(f.speed)
    return {k: (np.array(a), np.array(b)) for k, (a, b) in tracks.items()}


def mjx_tracks(seeds, seconds, vehicles):
    from maya_mj.backends.mjx.world import World, WorldConfig, rollout

    world = World(build_highway(HighwayConfig()), WorldConfig(vehicles=vehicles))
    tracks = {}
    first = int(round(WARMUP / world.readout_dt))
    chunks = rollout(world, np.asarray(seeds), WARMUP + seconds)
    for start, frames in tqdm(chunks, desc="MJX backend chunks of 5 s"):
        for r in range(frames["active"].shape[0]):
            if start + r < first:
                continue
            for w, seed in enumerate(seeds):
                on = frames["active"][r, w]
                for uid, intent, speed in zip(
                    frames["uid"][r, w][on],
                    frames["intent"][r, w][on],
                    frames["speed"][r, w][on],
                    strict=True,
                ):
                    intents, speeds = tracks.setdefault((seed, int(uid)), ([], []))
                    intents.append(int(intent))
                    speeds.append(float(speed))
    return {k: (np.array(a), np.array(b)) for k, (a, b) in tracks.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=100)
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--vehicles", type=int, default=36)
    parser.add_argument("--json", type=Path, default=Path("outputs/bench/mjx_equivalence.json"))
    args = parser.parse_args()
    seeds = list(range(args.seeds))
    # The MJX rollout first: XLA's thread pool deadlocked here (every thread in a futex
    # wait) when it started after 100 CPU-backend episodes in the same process.
    t0 = time.time()
    mjx = statistics(mjx_tracks(seeds, args.seconds, args.vehicles))
    t1 = time.time()
    cpu = statistics(cpu_tracks(seeds, args.seconds, args.vehicles))
    t2 = time.time()
    print(f"# {args.seeds} seeds x {args.seconds:g} s; MJX {t1 - t0:.0f} s, CPU {t2 - t1:.0f} s")
    print("| quantity | CPU | MJX | KS statistic | p |\n| --- | --- | --- | --- | --- |")
    rows = {}

    def row(name, a, b):
        test = ks_2samp(a, b)
        rows[name] = {
            "cpu_mean": float(np.mean(a)),
            "mjx_mean": float(np.mean(b)),
            "n": [len(a), len(b)],
            "ks": float(test.statistic),
            "p": float(test.pvalue),
        }
        print(
            f"| {name} | {np.mean(a):.3f} (n={len(a)}) | {np.mean(b):.3f} (n={len(b)}) | "
            f"{test.statistic:.3f} | {test.pvalue:.3f} |"
        )

    row("vehicle mean speed, m/s", cpu["mean_speed"], mjx["mean_speed"])
    row("lane change duration, s", cpu["lane_change_s"], mjx["lane_change_s"])
    for name in INTENT_NAMES:
        row(f"episode share of {name}", cpu["shares"][name], mjx["shares"][name])
    write_atomic(args.json, json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
