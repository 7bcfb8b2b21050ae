"""Dataset generation: presets, shards, resume, cleaning, sampling, the realistic variant,
and the dataset tools."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pytest
from repository import ROOT

from maya_mj.dataset import main as dataset_main
from maya_mj.generate import _claim, config_from, generate
from maya_mj.generation.realism import Realism
from maya_mj.record.dataset import read_split, verify
from maya_mj.record.manifest import read_manifest, sha256_of
from maya_mj.record.schema import INTENT_NAMES

TINY = {"scale": 0.002, "shard_sequences": 300, "episode_seconds": 40.0, "progress": False}


def config(tmp_path, dataset="A", **overrides):
    presets = {
        "A": ("highway", 12, 258_000, 33_000),
        "B": ("highway", 6, 500_000, 72_000),
        "C": ("urban", 12, 206_000, 83_000),
        "D": ("urban", 6, 215_000, 100_000),
    }
    scene, seq_len, train, test = presets[dataset]
    cfg = {
        "dataset": {
            "name": dataset,
            "scene": scene,
            "seq_len": seq_len,
            "train_sequences": train,
            "test_sequences": test,
        },
        "out": str(tmp_path / dataset),
        "workers": 2,
        **{k: v for k, v in TINY.items() if k != "progress"},
        **overrides,
    }
    return config_from(cfg)


@pytest.fixture(scope="module")
def dataset_a(tmp_path_factory):
    cfg = config(tmp_path_factory.mktemp("gen"))
    return cfg, generate(cfg, progress=False)


def test_a_preset_at_small_scale_has_its_sizes_shards_and_manifest(dataset_a):
    cfg, manifest = dataset_a
    assert manifest["splits"]["train"]["sequences"] == round(258_000 * 0.002)
    assert manifest["splits"]["test"]["sequences"] == round(33_000 * 0.002)
    assert manifest["splits"]["train"]["shards"] == 2  # 516 in shards of 300
    assert manifest["seq_len"] == 12 and manifest["rate_hz"] == 5.0
    assert manifest["sampling"]["rarity"] == 0.5
    for shard in manifest["shards"]:
        assert len(shard["sha256"]) == 64
    assert verify(cfg.out).ok


def test_train_and_test_come_from_disjoint_seeds(dataset_a):
    cfg, _ = dataset_a
    train = set(read_split(cfg.out, "train").context["seed"].tolist())
    test = set(read_split(cfg.out, "test").context["seed"].tolist())
    assert train and test and not train & test


def test_sequences_follow_the_schema_and_car_follow_is_dropped(dataset_a):
    cfg, manifest = dataset_a
    train = read_split(cfg.out, "train")
    assert train.frames["s"].shape == (516, 12)
    assert set(train.context["vehicle_type"].tolist()) <= {"car", "suv", "truck"}
    intents = train.frames["intent"]
    assert INTENT_NAMES.index("car_follow") not in intents
    dropped = manifest["splits"]["train"]["dropped_windows"]
    assert dropped["car_follow"] > 0, "every drop is counted"
    # Lane changes are well represented and some windows hold a transition.
    lane_change = np.isin(intents, [1, 2]).any(axis=1).mean()
    assert lane_change > 0.15
    assert (intents[:, 0] != intents[:, -1]).mean() > 0.05
    # Frames are consecutive readouts at 5 Hz: speed times 0.2 s is the step in s.
    step = np.diff(train.frames["s"], axis=1)
    assert np.median(np.abs(step - 0.2 * train.frames["speed"][:, 1:])) < 0.3


def test_the_lane_index_and_offset_follow_the_vehicles_centre(dataset_a):
    """The planner moves a vehicle onto its target lane when it decides to change; the
    recording shows the lane the centre is in, as a tracker on a map would."""
    cfg, _ = dataset_a
    train = read_split(cfg.out, "train")
    f, width = train.frames, train.context["lane_width"][:, None]
    # The realistic map's centre lines are off the lanes' by up to map_offset (on
    # lane_offset only), and the tracker adds its jitter.
    mapped = Realism().map_offset
    assert np.all(np.abs(f["lane_offset"]) <= 0.5 * width + mapped + 0.2)
    # d and lane_offset share the tracker's noise, so their difference is the lane centre's
    # place across the road (as the map draws it): it moves only with the lane index, by one
    # lane width and the two lanes' map errors.
    # (A ramp, lane index -1, runs on from lane 0's centre without a step.)
    centre = f["d"] - f["lane_offset"]
    step, switch = np.diff(centre, axis=1), np.diff(f["lane_index"], axis=1) != 0
    between_lanes = switch & (f["lane_index"][:, 1:] >= 0) & (f["lane_index"][:, :-1] >= 0)
    assert np.all(np.abs(step[~switch]) < 1e-3)
    crossing = np.abs(step[between_lanes])
    lane_width = np.broadcast_to(width, step.shape)[between_lanes]
    assert np.all(np.abs(crossing - lane_width) <= 2 * mapped + 1e-3)
    # A lane change's first frames are still in the lane it leaves.
    changing = np.isin(f["intent"], [1, 2])
    onset = changing[:, 1:] & ~changing[:, :-1]
    rows, cols = np.nonzero(onset)
    assert rows.size > 10
    assert np.all(f["lane_index"][rows, cols + 1] == f["lane_index"][rows, cols])
    assert switch.any(axis=1)[changing.any(axis=1)].mean() > 0.3


def test_datasets_of_the_first_schema_read_with_lane_offset_absent(dataset_a, tmp_path):
    import shutil

    from maya_mj.record.manifest import ManifestError, check_features, sha256_of, write_manifest
    from maya_mj.record.sequence_example import SequenceExample
    from maya_mj.record.tfrecord import RecordWriter, read_records

    cfg, _ = dataset_a
    old = tmp_path / "v1"
    shutil.copytree(cfg.out, old)
    manifest = json.loads((old / "manifest.json").read_text())
    for shard in manifest["shards"]:
        path = old / shard["file"]
        records = []
        for _, data in read_records(path):
            message = SequenceExample()
            message.ParseFromString(data)
            del message.feature_lists.feature_list["lane_offset"]
            records.append(message.SerializeToString())
        with RecordWriter(path) as writer:
            for data in records:
                writer.write(data)
        shard["sha256"] = sha256_of(path)
    manifest["schema_version"] = 1
    write_manifest(old, manifest)
    assert verify(old).ok
    before, now = read_split(cfg.out, "train"), read_split(old, "train")
    assert np.array_equal(now.frames["d"], before.frames["d"])
    assert not now.frames["lane_offset"].any()
    with pytest.raises(ValueError, match="lane_offset"):
        check_features(old, ["s", "d", "lane_offset"])
    check_features(old, ["s", "d"])
    manifest["schema_version"] = 99
    write_manifest(old, manifest)
    with pytest.raises(ManifestError, match="schema_version=99"):
        read_manifest(old)


def test_rarer_intents_are_favoured_when_asked(tmp_path):
    balanced = generate(config(tmp_path, rarity=1.0, out=str(tmp_path / "r1")), progress=False)
    plain = generate(config(tmp_path, rarity=0.0, out=str(tmp_path / "r0")), progress=False)

    def share(manifest, name):
        counts = manifest["splits"]["train"]["sequences_by_intent"]
        return counts.get(name, 0) / sum(counts.values())

    assert share(balanced, "lane_keep") < share(plain, "lane_keep")
    assert balanced["sampling"]["rarity"] == 1.0


def test_generation_is_reproducible_and_resumes(tmp_path, dataset_a):
    cfg, manifest = dataset_a
    again = generate(config(tmp_path), progress=False)
    assert [s["sha256"] for s in again["shards"]] == [s["sha256"] for s in manifest["shards"]]
    # A rerun reuses complete shards and rewrites one that was damaged.
    damaged = tmp_path / "A" / again["shards"][0]["file"]
    damaged.write_bytes(damaged.read_bytes()[:-10])
    resumed = generate(config(tmp_path), progress=False)
    assert resumed["generation"]["shards_written"] == 1
    assert resumed["generation"]["shards_reused"] == len(resumed["shards"]) - 1
    assert resumed["shards"][0]["sha256"] == manifest["shards"][0]["sha256"]
    # Rerun with larger shards: the old plan's extra shard goes, and the folder verifies.
    larger = generate(config(tmp_path, shard_sequences=600), progress=False)
    assert sorted(p.name for p in (tmp_path / "A" / "train").iterdir()) == [
        "shard-00000.json",
        "shard-00000.tfrecord",
    ]
    assert larger["splits"]["train"]["shards"] == 1 and verify(tmp_path / "A").ok


def test_a_generation_never_writes_into_another_dataset_unless_told(tmp_path, dataset_a):
    """Into another dataset's folder (another preset, or an imported recording, which the
    same name does not make ours) a generation writes only with ``overwrite=true``, and then
    replaces it: no shard or picture of the old data is left to be taken for the new."""
    cfg, _ = dataset_a
    other = tmp_path / "other"
    shutil.copytree(cfg.out, other)
    (other / "stats.png").write_bytes(b"the old data's picture")
    b = config(tmp_path, "B", out=str(other))
    with pytest.raises(
        FileExistsError, match=r"holds dataset A \(highway, realistic\).*overwrite=true"
    ):
        generate(b, progress=False)
    manifest = json.loads((other / "manifest.json").read_text())
    manifest["config"]["source"] = "recordings/"  # as an import writes it
    (other / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(FileExistsError, match="holds dataset A"):
        generate(config(tmp_path, out=str(other)), progress=False)
    foreign = tmp_path / "app"
    foreign.mkdir()
    (foreign / "manifest.json").write_text('{"name": "a web app"}')
    with pytest.raises(FileExistsError, match="not a dataset's"):
        _claim(foreign, config(tmp_path, out=str(foreign), overwrite=True))
    assert (foreign / "manifest.json").exists()
    _claim(other, config(tmp_path, "B", out=str(other), overwrite=True))
    assert not list(other.rglob("shard-*")) and not (other / "manifest.json").exists()
    assert not (other / "stats.png").exists()


def test_an_episode_whose_physics_diverges_is_left_out_and_named(tmp_path, monkeypatch):
    """A seed's episode diverges at every rerun: the shard takes the next seed instead of
    failing the generation (and every resume of it), and the manifest names the seed."""
    import maya_mj.generation.episode as episode
    from maya_mj.generation.shards import generate_shard
    from maya_mj.record.manifest import build_manifest
    from maya_mj.vehicle.fleet import PhysicsDiverged

    cfg = config(tmp_path)
    shard = cfg.shards()[0]
    real = episode.run_episode

    def run_episode(seed: int, **options):
        if seed == shard["first_seed"]:
            raise PhysicsDiverged(f"episode seed {seed}: physics diverged at t=3.000 s")
        return real(seed=seed, **options)

    monkeypatch.setattr(episode, "run_episode", run_episode)
    Path(cfg.out, shard["split"]).mkdir(parents=True)
    plain = {**asdict(cfg), "fingerprint": cfg.fingerprint()}
    meta = generate_shard(plain, shard)
    assert meta["sequences"] == shard["sequences"] and meta["seeds"][0] == shard["first_seed"] + 1
    (left_out,) = meta["diverged_episodes"]
    assert left_out["seed"] == shard["first_seed"] and "t=3.000 s" in left_out["error"]
    manifest = build_manifest(plain, [meta])
    assert manifest["splits"][shard["split"]]["diverged_episodes"] == [left_out]


def test_a_stop_while_a_shard_is_closed_leaves_no_partial_file(tmp_path, monkeypatch):
    """Closing a shard syncs it to disk, a wait long enough for a Ctrl-C (a worker's
    SIGTERM) to land in: a stop there leaves no temporary file (and no shard under its name,
    whose rename had not come)."""
    import maya_mj.record.tfrecord as tfrecord
    from maya_mj.generation.shards import generate_shard

    cfg = config(tmp_path)
    shard = cfg.shards()[0]

    def interrupted_sync(_fd: int) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(tfrecord.os, "fsync", interrupted_sync)
    Path(cfg.out, shard["split"]).mkdir(parents=True)
    with pytest.raises(KeyboardInterrupt):
        generate_shard({**asdict(cfg), "fingerprint": cfg.fingerprint()}, shard)
    assert not list(Path(cfg.out, shard["split"]).iterdir())


def test_an_aborted_shard_leaves_no_file_when_its_last_flush_fails(tmp_path, monkeypatch):
    """A full disk fails the buffer's last flush again as the half-written shard is closed
    to be dropped: the partial file must go all the same."""
    from maya_mj.record.tfrecord import RecordWriter

    writer = RecordWriter(tmp_path / "shard-00000.tfrecord")
    writer.write(b"x" * 100)
    real_close = writer._file.close

    def full_disk() -> None:
        real_close()
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(writer._file, "close", full_disk)
    writer.abort()
    assert not list(tmp_path.iterdir())


def test_the_realistic_variant_randomises_lanes_and_adds_a_trackers_noise(tmp_path):
    cfg = config(tmp_path, variant="realistic")
    manifest = generate(cfg, progress=False)
    train = read_split(cfg.out, "train")
    widths = np.unique(train.context["lane_width"])
    assert widths.min() >= 3.5 and widths.max() <= 3.75 and len(widths) > 1
    assert manifest["variant"] == "realistic"
    assert manifest["config"]["realism"]["lateral_wander"] == [0.35, 1.05]
    # The tracker's jitter: d no longer moves smoothly frame to frame, but only by
    # centimetres (tests/test_realism.py checks it against the real recordings).
    jerk = np.diff(train.frames["d"], n=2, axis=1)
    assert 0.002 < np.median(np.abs(jerk)) < 0.1


def test_the_default_variant_is_realistic_and_plain_stays_the_papers(tmp_path):
    assert config(tmp_path).variant == "realistic"
    assert config(tmp_path, backend="mjx").variant == "realistic"  # on either backend
    plain = generate(config(tmp_path, variant="plain", scale=0.001), progress=False)
    train = read_split(tmp_path / "A", "train")
    assert plain["variant"] == "plain" and set(train.context["lane_width"]) == {6.5}
    assert plain["config"]["realism"] == {}  # its shards do not depend on the ranges
    # No tracker: d moves smoothly (the realistic variant's jitter gives over 0.002 m).
    assert np.median(np.abs(np.diff(train.frames["d"], n=2, axis=1))) < 1e-4


@pytest.mark.parametrize("dataset", ["B", "C", "D"])
def test_every_preset_generates(tmp_path, dataset):
    cfg = config(tmp_path, dataset, scale=0.0005)
    manifest = generate(cfg, progress=False)
    assert manifest["scene"] == ("highway" if dataset == "B" else "urban")
    assert read_split(cfg.out, "test").frames["intent"].shape[1] == cfg.seq_len


def test_verify_names_a_corrupt_record_and_repair_keeps_the_rest(tmp_path, capsys):
    cfg = config(tmp_path, scale=0.001)
    manifest = generate(cfg, progress=False)
    shard = tmp_path / "A" / manifest["shards"][0]["file"]
    data = bytearray(shard.read_bytes())
    data[len(data) // 2] ^= 0x55
    shard.write_bytes(bytes(data))
    serial, parallel = verify(cfg.out, workers=1), verify(cfg.out, workers=2)
    assert not parallel.ok and parallel.problems == serial.problems != []
    assert parallel.records == serial.records > 0
    assert dataset_main(["verify", cfg.out]) == 1
    err = capsys.readouterr().err
    assert str(shard) in err and "byte offset" in err
    total = manifest["splits"]["train"]["sequences"] + manifest["splits"]["test"]["sequences"]
    assert dataset_main(["verify", str(cfg.out), "repair=true"]) == 0
    out = capsys.readouterr().out
    assert "skipped 1 bad record" in out
    assert dataset_main(["verify", cfg.out]) == 0
    after = read_manifest(cfg.out)
    assert after["splits"]["train"]["sequences"] + after["splits"]["test"]["sequences"] == total - 1
    # The generator's account of the shard as written no longer holds: gone, and a rerun
    # writes the shard anew, as it was.
    assert not shard.with_suffix(".json").exists()
    again = generate(cfg, progress=False)
    assert again["shards"][0]["sha256"] == manifest["shards"][0]["sha256"] == sha256_of(shard)
    assert again["splits"] == manifest["splits"]


def test_stats_prints_the_histograms_and_writes_a_plot(dataset_a, tmp_path, capsys):
    cfg, _ = dataset_a
    plot = tmp_path / "stats.png"
    assert dataset_main(["stats", str(cfg.out), f"plot={plot}"]) == 0
    out = capsys.readouterr().out
    assert "lane_keep" in out and "transitions" in out and "dropped windows" in out
    assert "lane changes in the episodes" in out
    assert plot.stat().st_size > 10_000


def test_a_folder_that_is_not_a_dataset_is_a_clear_error(tmp_path, capsys):
    assert dataset_main(["verify", str(tmp_path)]) == 2
    assert "no manifest.json" in capsys.readouterr().err


def test_bad_options_are_refused_by_name(tmp_path):
    with pytest.raises(ValueError, match="drop_intents names unknown intents"):
        config(tmp_path, drop_intents=["tailgating"])
    with pytest.raises(ValueError, match="variant='fancy'"):
        config(tmp_path, variant="fancy")
    with pytest.raises(ValueError, match=r"traffic.density=-1.0 must be in \(0, 1000\)"):
        config(tmp_path, traffic={"density": -1})
    # Caught here, not deep in a worker pool or numpy (a traceback, or a folder left).
    for key, value in (("workers", "abc"), ("workers", 1.5), ("workers", 0), ("seed", -1)):
        with pytest.raises(ValueError, match=f"{key}={value!r}: must be a whole number"):
            config(tmp_path, **{key: value})
    with pytest.raises(ValueError, match=r"warmup_seconds=-1.0 must not be negative"):
        config(tmp_path, warmup_seconds=-1.0)
    assert not (tmp_path / "A").exists()


def test_ctrl_c_stops_cleanly_and_the_same_command_resumes(tmp_path):
    out = tmp_path / "A"
    command = [
        sys.executable,
        "-m",
        "maya_mj.generate",
        "dataset=A",
        f"out={out}",
        "scale=0.008",
        "shard_sequences=260",
        "workers=2",
        "progress=false",
        "episode_seconds=60",
    ]
    # A shell that starts jobs in the background leaves SIGINT ignored in them; a person at
    # a terminal does not: restore the default, as pressing Ctrl-C would find it.
    process = subprocess.Popen(
        command,
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.default_int_handler),
    )
    deadline = time.time() + 300
    while time.time() < deadline and not list(out.glob("train/*.json")):
        time.sleep(0.2)
    interrupted = time.time()
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=120)
    assert process.returncode == 130 and "resume" in err
    assert not list(out.glob("*/.*tmp")), "no partial shard is left"
    # No shard is begun after the interrupt: a pool's worker took its exit for its task's
    # result and went on to the next shard queued for it, many seconds of work.
    finished_after = [p for p in out.glob("*/*.json") if p.stat().st_mtime > interrupted + 3.0]
    assert not finished_after, f"shards written after Ctrl-C: {finished_after}"
    finished = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert finished.returncode == 0, finished.stderr
    summary = json.loads(finished.stdout.strip().splitlines()[-1])
    assert summary["shards_reused"] >= 1
    assert verify(out).ok


def test_the_ray_executor_writes_the_same_dataset(tmp_path, dataset_a):
    pytest.importorskip("ray")
    os.environ.setdefault("RAY_ENABLE_UV_RUN_RUNTIME_ENV", "0")
    import ray

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        manifest = generate(config(tmp_path, executor="ray"), progress=False)
    finally:
        ray.shutdown()
    assert [s["sha256"] for s in manifest["shards"]] == [
        s["sha256"] for s in dataset_a[1]["shards"]
    ]


@pytest.mark.slow
def test_a_generator_stopped_by_sigterm_takes_its_workers_with_it(tmp_path):
    """``kill`` on the parent: its workers go too, not on with their episodes as orphans."""
    command = [sys.executable, "-m", "maya_mj.generate", "dataset=A", "scale=0.05"]
    command += ["progress=false", "episode_seconds=300", f"out={tmp_path / 'A'}"]
    parent = subprocess.Popen(command, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    children = Path(f"/proc/{parent.pid}/task/{parent.pid}/children")
    workers: set[int] = set()
    deadline = time.monotonic() + 60.0
    while len(workers) < 3 and time.monotonic() < deadline:  # the manager and two workers
        time.sleep(0.5)
        workers |= {int(p) for p in children.read_text().split()} if children.exists() else set()
    assert len(workers) >= 3, "the generator started no workers"
    time.sleep(3.0)  # into their first episodes
    parent.send_signal(signal.SIGTERM)
    parent.wait(timeout=90)

    def alive(pid: int) -> bool:
        status = Path(f"/proc/{pid}/status")
        return status.exists() and "zombie" not in status.read_text()

    deadline = time.monotonic() + 60.0
    while any(alive(p) for p in workers) and time.monotonic() < deadline:
        time.sleep(0.5)
    assert not [p for p in workers if alive(p)]
    out = tmp_path / "A"
    assert not list(out.glob("*/.*tmp")), "no partial shard is left"
    assert all(p.with_suffix(".json").exists() for p in out.glob("*/*.tfrecord"))


WORKER_SCRIPT = """
import os, sys, time
from concurrent.futures import ProcessPoolExecutor
import multiprocessing
from maya_mj.generation.executors import _worker_init

def work(path):
    with open(path, "w") as f:
        f.write(str(os.getpid()))
    time.sleep(300)

if __name__ == "__main__":
    pool = ProcessPoolExecutor(
        1, mp_context=multiprocessing.get_context("spawn"), initializer=_worker_init
    )
    pool.submit(work, sys.argv[1]).result()
"""


def test_a_worker_follows_a_parent_killed_outright(tmp_path):
    """SIGKILL leaves the parent no chance to stop its workers: they notice themselves."""
    script, marker = tmp_path / "pool.py", tmp_path / "worker.pid"
    script.write_text(WORKER_SCRIPT)
    parent = subprocess.Popen([sys.executable, str(script), str(marker)], cwd=ROOT)
    deadline = time.monotonic() + 60.0
    while not (marker.exists() and marker.read_text()) and time.monotonic() < deadline:
        time.sleep(0.2)
    worker = int(marker.read_text())
    parent.kill()
    parent.wait(timeout=30)
    deadline = time.monotonic() + 15.0
    while Path(f"/proc/{worker}").exists() and time.monotonic() < deadline:
        status = Path(f"/proc/{worker}/status")
        if status.exists() and "zombie" in status.read_text():
            break
        time.sleep(0.2)
    status = Path(f"/proc/{worker}/status")
    assert not status.exists() or "zombie" in status.read_text(), "the worker outlived its parent"
