"""Streaming speed: messages per second and latency over TCP and shared memory.

    python bench/streams.py [--messages 2000]

Two payloads from the highway with traffic: the vehicle data of one readout, and one
10,000-ray LIDAR scan. The reader is another process. Latency is from just before the
writer encodes a message to just after the reader has decoded it (both read the same
monotonic clock); throughput is the rate at which the reader gets whole messages while
the writer publishes as fast as it can (the drop policy may skip some: counted).
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import platform
import statistics
import time
import uuid

from maya_mj.io.client import Subscriber
from maya_mj.io.protocol import encode
from maya_mj.io.shm import RingWriter
from maya_mj.io.streams import lidar_message, vehicles_message
from maya_mj.io.tcp import TcpPublisher


def _read(url: str, count: int, results) -> None:
    latencies, start, got = [], None, 0
    with Subscriber(url, timeout=30) as sub:
        while got < count:
            try:
                message = sub.receive(timeout=5)
            except TimeoutError:
                break
            now = time.monotonic_ns()
            if start is None:
                start = now
            latencies.append((now - message.meta["sent_ns"]) / 1e3)
            got += 1
            if message.meta.get("last"):
                break
    results.put((got, (time.monotonic_ns() - (start or 0)) / 1e9, latencies))


def measure(kind: str, url_of, make_writer, message, count: int, paced: bool) -> dict:
    ctx = multiprocessing.get_context("spawn")
    results = ctx.Queue()
    writer = make_writer()
    reader = ctx.Process(target=_read, args=(url_of(writer), count, results))
    reader.start()
    time.sleep(1.5)  # the reader connects
    for k in range(count):
        message.meta["sent_ns"] = time.monotonic_ns()
        message.meta["last"] = k == count - 1
        writer.publish(encode(message))
        if paced:
            time.sleep(0.002)  # one at a time: latency, not queueing
    got, seconds, latencies = results.get(timeout=60)
    reader.join(10)
    dropped = getattr(getattr(writer, "stats", None), "dropped", None)
    writer.close()
    return {
        "kind": kind,
        "received": got,
        "per_s": got / seconds if seconds > 0 else float("nan"),
        "median_us": statistics.median(latencies) if latencies else float("nan"),
        "p90_us": sorted(latencies)[int(0.9 * len(latencies))] if latencies else float("nan"),
        "dropped": dropped,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--messages", type=int, default=2000)
    args = parser.parse_args()
    from maya_mj.sensors.suite import EgoSensors, SensorConfig
    from maya_mj.sim import SimConfig, Simulation
    from maya_mj.world.highway import HighwayConfig, build_highway

    sim = Simulation(build_highway(HighwayConfig()), SimConfig(seed=0))
    for _ in range(200):
        sim.step()
    sensors = EgoSensors(sim, SensorConfig(cameras=False))
    payloads = {"vehicles": vehicles_message(sim), "lidar": lidar_message(sensors)}
    print(f"# {platform.processor() or platform.machine()}, {os.cpu_count()} cores")
    print("| payload | bytes | transport | mode | messages/s | median latency | p90 | dropped |")
    print("| --- | ---: | --- | --- | ---: | ---: | ---: | ---: |")
    for name, message in payloads.items():
        size = len(encode(message))
        transports = {
            "tcp": (lambda w: w.url, lambda: TcpPublisher(queue_frames=64)),
            "shm": (
                lambda w: w.url,
                lambda: RingWriter(f"maya_bench_{uuid.uuid4().hex[:8]}", 64, 1 << 20),
            ),
        }
        for transport, (url_of, make) in transports.items():
            for paced in (True, False):
                r = measure(name, url_of, make, message, args.messages, paced)
                print(
                    f"| {name} | {size:,} | {transport} | {'paced' if paced else 'flat out'} "
                    f"| {r['per_s']:,.0f} | {r['median_us']:,.0f} µs | {r['p90_us']:,.0f} µs "
                    f"| {r['dropped'] if r['dropped'] is not None else '-'} |",
                    flush=True,
                )


if __name__ == "__main__":
    main()
