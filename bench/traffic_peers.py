"""Traffic speed against peers, in one run on one core: our highway (or town) beside SUMO's
sublane model (libsumo) and highway-env, each with the same number of vehicles.

    python bench/traffic_peers.py [--vehicles 20] [--seconds 60] [--rounds 1] [--scene urban]

Prints simulated vehicle-seconds per wall-clock second for each, and each one's ratio to
ours, all measured in this process on the same pinned core (figures differ 2-4x between
machines; ratios taken in one run do not). The peers install from the registry:
``pip install eclipse-sumo libsumo highway-env``.

- ours: the highway scene (``--scene urban``: the town), planning and control at 20 Hz,
  physics at 200 Hz, readouts at 5 Hz (as ``bench/traffic.py``);
- SUMO: a straight 3-lane, 30 km road, the sublane lane-change model (0.8 m resolution),
  step 0.01 s, vehicles inserted at the start in a platoon, Krauss car following;
- highway-env: ``highway-v0`` with its IDM/MOBIL traffic, simulation at 15 Hz (its
  default), the ego idle.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

from traffic import measure, pin_to_one_core  # bench/traffic.py: ours, measured the same way


def ours(vehicles: int, seconds: float, scene: str = "highway") -> float:
    return measure(scene, vehicles, seconds)["vehicle_seconds_per_s"]


def _sumo_network(folder: Path) -> Path:
    import sumo

    (folder / "road.nod.xml").write_text(
        '<nodes><node id="a" x="0" y="0"/><node id="b" x="30000" y="0"/></nodes>'
    )
    (folder / "road.edg.xml").write_text(
        '<edges><edge id="road" from="a" to="b" numLanes="3" speed="33.3"/></edges>'
    )
    net = folder / "road.net.xml"
    netconvert = Path(sumo.SUMO_HOME) / "bin" / "netconvert"
    subprocess.run(
        [str(netconvert), "-n", str(folder / "road.nod.xml"), "-e", str(folder / "road.edg.xml"),
         "-o", str(net), "--no-warnings"],
        check=True, capture_output=True,
    )  # fmt: skip
    return net


def sumo(vehicles: int, seconds: float) -> float:
    import libsumo

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        net = _sumo_network(folder)
        flows = "".join(
            f'<vehicle id="v{k}" type="car" route="r" depart="0" departLane="{k % 3}" '
            f'departPos="{2000 - 25 * (k // 3)}" departSpeed="max"/>'
            for k in range(vehicles)
        )
        routes = folder / "road.rou.xml"
        routes.write_text(
            '<routes><vType id="car" lcSublane="1.0" speedFactor="normc(1,0.1,0.8,1.2)"/>'
            f'<route id="r" edges="road"/>{flows}</routes>'
        )
        libsumo.start(
            ["sumo", "-n", str(net), "-r", str(routes), "--step-length", "0.01",
             "--lateral-resolution", "0.8", "--no-step-log", "--no-warnings"]
        )  # fmt: skip
        try:
            for _ in range(1000):  # 10 s of warm-up, as ours
                libsumo.simulationStep()
            steps = int(round(seconds / 0.01))
            on_map, start = 0.0, time.perf_counter()
            for _ in range(steps):
                libsumo.simulationStep()
                on_map += libsumo.vehicle.getIDCount() * 0.01
            return on_map / (time.perf_counter() - start)
        finally:
            libsumo.close()


def highway_env(vehicles: int, seconds: float) -> float:
    import gymnasium as gym
    import highway_env  # noqa: F401  (registers the environments)

    env = gym.make(
        "highway-v0",
        config={"vehicles_count": vehicles - 1, "duration": 10 * seconds, "lanes_count": 3},
    )
    env.reset(seed=0)
    road = env.unwrapped.road
    frequency = env.unwrapped.config["simulation_frequency"]
    dt = 1.0 / frequency
    idle = 1  # DiscreteMetaAction's IDLE
    policy_steps = int(round(seconds * env.unwrapped.config["policy_frequency"]))
    per_action = frequency // env.unwrapped.config["policy_frequency"]
    for _ in range(int(round(10.0 * env.unwrapped.config["policy_frequency"]))):
        env.step(idle)  # 10 s of warm-up, as ours and SUMO's, outside the clock
    on_map, start = 0.0, time.perf_counter()
    for _ in range(policy_steps):
        env.step(idle)
        on_map += len(road.vehicles) * dt * per_action
    env.close()
    return on_map / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--vehicles", type=int, default=20)
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--scene", choices=("highway", "urban"), default="highway")
    parser.add_argument(
        "--rounds", type=int, default=1,
        help="measure ours and SUMO this many times, alternating, and give each round's "
        "ratio and their median: a VM whose speed drifts over a minute skews one long run",
    )  # fmt: skip
    args = parser.parse_args()
    print(
        f"# {pin_to_one_core()}; ours: {args.scene}; {args.vehicles} vehicles, "
        f"{args.seconds:g} s simulated each"
    )
    if args.rounds > 1:
        ratios = []
        print(f"{'round':>5} {'ours':>8} {'SUMO':>8} {'ours / SUMO':>12}")
        for k in range(args.rounds):
            mine = ours(args.vehicles, args.seconds, args.scene)
            theirs = sumo(args.vehicles, args.seconds)
            ratios.append(mine / theirs)
            print(f"{k + 1:>5} {mine:>8,.0f} {theirs:>8,.0f} {ratios[-1]:>12.2f}")
        print(f"median ours / SUMO over {args.rounds} rounds: {statistics.median(ratios):.2f}")
        return
    rates = {}
    rates["ours"] = ours(args.vehicles, args.seconds, args.scene)
    for name, run in (("SUMO sublane, dt 0.01 s", sumo), ("highway-env, 15 Hz", highway_env)):
        rates[name] = run(args.vehicles, args.seconds)
    print(f"{'simulator':<26} {'vehicle-s/s':>12} {'ratio to ours':>14}")
    for name, rate in rates.items():
        print(f"{name:<26} {rate:>12,.0f} {rate / rates['ours']:>14.2f}")


if __name__ == "__main__":
    main()
