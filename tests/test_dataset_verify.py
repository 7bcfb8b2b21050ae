"""``dataset verify``: the manifest against the files, and a repair that touches nothing
outside the dataset and loses only damaged records."""

from __future__ import annotations

import json

import numpy as np
import pytest
from test_record import CONTEXT, window

from maya_mj.dataset import main as dataset_main
from maya_mj.record.dataset import read_split, verify
from maya_mj.record.manifest import (
    MANIFEST,
    ManifestError,
    read_manifest,
    sha256_of,
    write_manifest,
)
from maya_mj.record.schema import SCHEMA_VERSION
from maya_mj.record.sequence_example import encode_sequence_example
from maya_mj.record.tfrecord import RecordWriter, frame


def _dataset(folder, counts=(("train", 4), ("test", 3))) -> dict:
    """A dataset folder with a shard a split, written without the simulator."""
    shards, splits = [], {}
    for k, (split, count) in enumerate(counts):
        name = f"{split}/shard-00000.tfrecord"
        with RecordWriter(folder / name) as writer:
            for j in range(count):
                writer.write(encode_sequence_example(CONTEXT, window(seed=10 * k + j)))
        path = folder / name
        shards.append(
            {"file": name, "split": split, "index": 0, "sequences": count,
             "sha256": sha256_of(path), "bytes": path.stat().st_size, "seeds": [k, k]}
        )  # fmt: skip
        splits[split] = {"sequences": count, "shards": 1}
    manifest = {
        "schema": "maya_mj.dataset",
        "schema_version": SCHEMA_VERSION,
        "splits": splits,
        "shards": shards,
    }
    write_manifest(folder, manifest)
    return manifest


def _edit(folder, change) -> None:
    manifest = json.loads((folder / MANIFEST).read_text())
    change(manifest)
    (folder / MANIFEST).write_text(json.dumps(manifest))


def test_a_clean_dataset_verifies(tmp_path):
    _dataset(tmp_path)
    report = verify(tmp_path)
    assert report.ok and report.records == 7 and report.problems == []


@pytest.mark.parametrize("where", ["parent", "absolute", "device", "link"])
def test_repair_never_opens_a_file_outside_the_dataset(tmp_path, where):
    folder = tmp_path / "A"
    folder.mkdir()
    _dataset(folder)
    victim = tmp_path / "victim.txt"
    victim.write_text("not a shard")
    name = {
        "parent": "../victim.txt",
        "absolute": str(victim),
        "device": "/dev/zero",
        "link": "train/link.tfrecord",
    }[where]
    if where == "link":
        (folder / name).symlink_to(victim)
    _edit(folder, lambda m: m["shards"][0].update(file=name))
    report = verify(folder, repair=True)
    assert not report.ok and report.repaired == []
    assert any("outside the dataset folder" in p for p in report.problems), report.problems
    assert victim.read_text() == "not a shard", "the file outside is untouched"
    with pytest.raises(ManifestError, match="outside the dataset folder"):
        read_split(folder, "train")


def test_repair_rewrites_no_file_but_a_shard(tmp_path):
    _dataset(tmp_path)
    notes = tmp_path / "train" / "README.txt"
    notes.write_text("my notes")
    _edit(tmp_path, lambda m: m["shards"][0].update(file="train/README.txt"))
    report = verify(tmp_path, repair=True)
    assert not report.ok and any("not a .tfrecord file" in p for p in report.problems)
    assert notes.read_text() == "my notes"


@pytest.mark.parametrize(
    "change",
    [
        lambda m: m.update(splits=[]),
        lambda m: m["splits"].update(train=3),
        lambda m: m["shards"].append("x"),
        lambda m: m["shards"][0].update(sequences="4"),
        lambda m: m["shards"][0].pop("split"),
    ],
)
def test_a_malformed_manifest_is_one_named_error(tmp_path, change, capsys):
    _dataset(tmp_path)
    _edit(tmp_path, change)
    with pytest.raises(ManifestError, match="manifest.json: "):
        verify(tmp_path, repair=True)
    assert dataset_main(["verify", str(tmp_path)]) == 2
    assert capsys.readouterr().err.startswith("error: ")


def test_repair_keeps_the_count_of_a_shard_that_is_missing(tmp_path):
    _dataset(tmp_path)
    (tmp_path / "test" / "shard-00000.tfrecord").unlink()
    report = verify(tmp_path, repair=True)
    assert not report.ok and any("missing" in p for p in report.problems)
    assert read_manifest(tmp_path)["shards"][1]["sequences"] == 3


def test_edited_counts_and_an_unlisted_shard_are_found_and_counts_repaired(tmp_path):
    _dataset(tmp_path)
    _edit(tmp_path, lambda m: m["splits"]["train"].update(sequences=40))
    _edit(tmp_path, lambda m: m["shards"][1].update(sequences=30))
    report = verify(tmp_path)
    assert not report.ok
    assert any("split 'train' says 40 sequences, its shards 4" in p for p in report.problems)
    assert any("the manifest says 30 sequences, the file holds 3" in p for p in report.problems)
    assert verify(tmp_path, repair=True).ok
    manifest = read_manifest(tmp_path)
    assert manifest["splits"]["train"]["sequences"] == 4
    assert manifest["splits"]["test"]["sequences"] == manifest["shards"][1]["sequences"] == 3
    assert verify(tmp_path).ok

    stray = tmp_path / "train" / "shard-00001.tfrecord"
    stray.write_bytes((tmp_path / "train" / "shard-00000.tfrecord").read_bytes())
    report = verify(tmp_path, repair=True)
    assert not report.ok and any("does not list" in p for p in report.problems)
    assert stray.exists(), "an unlisted file is reported, not deleted"


def test_values_outside_the_schema_fail_verify_and_repair_drops_only_them(tmp_path, capsys):
    _dataset(tmp_path)
    frames = window(seed=99)
    frames["intent"][0] = 99
    bad = encode_sequence_example(CONTEXT, frames)
    path = tmp_path / "test" / "shard-00000.tfrecord"
    with open(path, "ab") as f:  # an extra record with a valid frame and a bad value
        f.write(frame(bad))
    assert dataset_main(["verify", str(tmp_path)]) == 1
    assert "outside 0-6" in capsys.readouterr().err
    assert dataset_main(["verify", str(tmp_path), "repair=true"]) == 0
    assert verify(tmp_path).ok
    sequences = read_split(tmp_path, "test")
    assert len(sequences) == 3 and np.isin(sequences.frames["intent"], range(7)).all()
