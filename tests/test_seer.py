"""seer: every experiment config runs, training learns, checkpoints resume, reports print."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import lightning as L
import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir
from seer_data import tiny_dataset

from maya_mj.record.files import json_text
from seer.evaluate import evaluate_checkpoint
from seer.model import SeerNet
from seer.paths import CONF_DIR
from seer.sweep_report import main as sweep_report
from seer.train import train

EXPERIMENTS = sorted(p.stem for p in (CONF_DIR / "experiment").glob("*.yaml"))


def compose_train(data_root: str, run_dir: Path, *overrides: str):
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose(
            config_name="train",
            overrides=[
                f"paths.data_root={data_root}",
                f"run_dir={run_dir}",
                *overrides,
            ],
        )


def run(cfg, run_dir: Path):
    cfg.run_dir = str(run_dir)
    return train(cfg)


@pytest.mark.parametrize("experiment", EXPERIMENTS)
def test_every_experiment_config_trains_a_few_steps(experiment, data_root, tmp_path):
    name = experiment.split("_")[0].removeprefix("dataset")
    root = tiny_dataset(data_root, name)
    cfg = compose_train(
        root,
        tmp_path,
        f"+experiment={experiment}",
        "trainer.fast_dev_run=2",
        "logger=csv",
        "trainer.enable_progress_bar=false",
    )
    assert cfg.data.name == name
    assert cfg.model.cell == ("gru" if "_gru" in experiment else "lstm")
    assert list(cfg.features.columns) == (
        ["s", "d"] if experiment.endswith("_xy") else ["s", "d", "heading"]
    )
    value = run(cfg, tmp_path)
    assert 0.0 <= value <= 1.0, "the validation macro-F1 of the smoke run is returned"
    assert (tmp_path / "summary.json").exists()


def test_a_short_training_clearly_beats_the_majority_class(data_root, tmp_path):
    root = tiny_dataset(data_root, "A", 0.004)
    cfg = compose_train(
        root,
        tmp_path,
        "+experiment=datasetA_lstm",
        "trainer.max_epochs=12",
        "logger=csv",
        "trainer.enable_progress_bar=false",
        "data.batch_size=64",
    )
    run(cfg, tmp_path)
    summary = json.loads((tmp_path / "summary.json").read_text())
    test = summary["test"]
    labelled = {k: v["labelled_frames"] for k, v in test["per_class"].items()}
    majority = max(labelled.values()) / sum(labelled.values()) * 100
    assert test["frame_accuracy"] > majority + 10, (test["frame_accuracy"], majority)
    for name in ("change_lane_left", "change_lane_right"):
        assert test["per_class"][name]["recall"] > 50
    # The evaluation files sit next to the checkpoint.
    best = Path(summary["best_checkpoint"])
    for suffix in (".evaluation.md", ".evaluation.json", ".confusion.png"):
        assert best.with_name(best.stem + suffix).exists()


class Killed(RuntimeError):
    pass


class KillAtEpoch(L.Callback):
    def __init__(self, epoch: int) -> None:
        self.epoch = epoch

    def on_train_epoch_start(self, trainer, module) -> None:
        if trainer.current_epoch == self.epoch:
            raise Killed(f"killed at the start of epoch {self.epoch}")


def test_a_killed_run_resumes_from_its_last_checkpoint(data_root, tmp_path):
    root = tiny_dataset(data_root, "A")
    options = [
        "+experiment=datasetA_gru",
        "logger=csv",
        "trainer.enable_progress_bar=false",
        "evaluate=false",
        "trainer.max_epochs=4",
    ]
    with pytest.raises(Killed):
        train(compose_train(root, tmp_path, *options), callbacks=[KillAtEpoch(2)])
    killed = torch.load(tmp_path / "checkpoints" / "last.ckpt", weights_only=False)
    run(compose_train(root, tmp_path, *options, "resume=true"), tmp_path)
    done = torch.load(tmp_path / "checkpoints" / "last.ckpt", weights_only=False)
    steps_per_epoch = killed["global_step"] // 2
    assert done["global_step"] == 4 * steps_per_epoch, "two finished epochs kept, two more run"
    assert done["epoch"] > killed["epoch"]
    with open(tmp_path / "csv" / "metrics.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    validated = [int(r["epoch"]) for r in rows if r.get("val/macro_f1")]
    assert validated == [0, 1, 2, 3], "the killed part's epochs stay in the log, once each"


def test_the_model_ignores_offsets_in_s_and_d():
    net = SeerNet(["s", "d", "heading"], 5)
    x = torch.randn(3, 12, 3)
    shifted = x.clone()
    shifted[..., 0] += 417.0
    shifted[..., 1] -= 9.5
    assert torch.allclose(net(x), net(shifted), atol=1e-5)
    with pytest.raises(ValueError, match="3 features"):
        net(torch.randn(2, 12, 4))


def test_evaluation_refuses_a_missing_checkpoint(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such checkpoint"):
        evaluate_checkpoint(tmp_path / "nope.ckpt", tmp_path)


def test_sweep_report_tables_every_run(tmp_path, capsys):
    for k, (cell, value) in enumerate([("lstm", 0.8), ("gru", 0.9)]):
        run_dir = tmp_path / f"{k}_A_{cell}"
        run_dir.mkdir()
        (run_dir / "summary.json").write_text(
            json.dumps(
                {
                    "optimized_metric": "val/macro_f1",
                    "value": value,
                    "data": "A",
                    "cell": cell,
                    "features": "xy_heading",
                    "seq_len": 12,
                    "epochs": 3,
                    "best_checkpoint": "",
                }
            )
        )
    assert sweep_report([str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert out.index("gru") < out.index("lstm"), "best first"
    assert (tmp_path / "sweep_report.md").exists()
    assert sweep_report([str(tmp_path / "empty")]) == 2


def test_results_page_puts_our_runs_beside_the_paper(tmp_path):
    from seer.results import collect, render

    result = {
        "data": "data/A",
        "cell": "lstm",
        "features": ["s", "d", "heading"],
        "split": "test",
        "frames": 1200,
        "sequences": 100,
        "sequence_accuracy": 93.0,
        "per_class": {
            name: {"precision": 95.0, "precision_error": 0.5, "recall": 96.0, "recall_error": 0.4}
            for name in ("lane_keep", "change_lane_right", "change_lane_left", "accelerate")
        },
    }
    run = tmp_path / "A_lstm"
    run.mkdir()
    (run / "best.evaluation.json").write_text(json.dumps(result))
    page = render(collect(tmp_path))
    assert "## Dataset A, xy_heading, LSTM" in page
    assert "| lane_keep | 95.00 ± 0.50 | 99.36 | 96.00 ± 0.40 | 98.36 |" in page
    assert "| accelerate | 95.00 ± 0.50 |  |" in page, "the paper has no accelerate row"
    from seer.results import shortfalls

    summary = shortfalls(collect(tmp_path))
    assert "2 of 6 of the paper's cells met or beaten" in summary
    assert "- A xy_heading LSTM lane_keep precision: 95.00 < 99.36" in summary
    # A class never predicted has no precision: null in the strict JSON evaluations write.
    result["per_class"]["change_lane_left"]["precision"] = math.nan
    (run / "best.evaluation.json").write_text(json_text(result))
    assert "| change_lane_left | – |" in render(collect(tmp_path))
    assert "change_lane_left precision: – < 91.65" in shortfalls(collect(tmp_path))


def test_scores_split_the_window_by_frame():
    from seer.evaluate import scores

    classes = ["lane_keep", "accelerate"]
    labels = torch.tensor([[1, 1, 1, 1], [0, 0, 0, -100]])
    # Frames 0-1 of the accelerating window read as lane keep, as they must without motion.
    predicted = torch.tensor([[0, 0, 1, 1], [0, 0, 0, 1]])
    result = scores(predicted, labels, classes)
    by_frame = np.asarray(result["confusion_by_frame"])
    assert by_frame.shape == (4, 2, 2) and (by_frame.sum(0) == result["confusion"]).all()
    assert result["per_class"]["lane_keep"]["precision"] == pytest.approx(60.0)
    settled = result["per_class_settled"]
    assert settled["lane_keep"]["precision"] == 100.0 and settled["accelerate"]["recall"] == 100.0


@pytest.mark.parametrize("logger", ["tensorboard", "csv", "wandb"])
def test_every_logger_can_be_made_from_a_fresh_install(logger, tmp_path, monkeypatch):
    """The default logger is TensorBoard: its writer must be installed, not assumed."""
    from seer.loggers import make_logger

    monkeypatch.setenv("WANDB_MODE", "offline")
    monkeypatch.setenv("WANDB_DIR", str(tmp_path))
    cfg = compose_train(str(tmp_path), tmp_path, f"logger={logger}")
    made = make_logger(cfg, tmp_path)
    made.log_metrics({"x": 1.0}, step=0)
    made.finalize("success")


def test_the_report_adds_the_online_figures_and_their_histogram(tmp_path):
    from maya_mj.bridge.report import main as report

    online = {
        "model": "m.pt", "scene": "highway", "episodes": 2, "seconds": 60.0, "confirm": 2,
        "lane_changes_detected": 40, "lane_changes_missed": 1, "latency_median_s": 0.35,
        "latency_p90_s": 0.5, "latencies_s": [0.3, 0.35, 0.5], "false_alarms": 1,
        "lane_keep_hours": 2.0, "false_alarms_per_vehicle_hour": 0.5, "ade_m": 0.5,
        "fde_m": 1.1, "paths_scored": 900, "warnings": 10, "warnings_confirmed": 2,
        "warning_precision": 0.2, "near_conflicts": 4, "near_conflicts_warned": 3,
        "warning_recall": 0.75, "warning_leads_s": [0.4, 0.6, 1.0],
        "stress": {"cut_ins_per_minute": 6.0, "gap": [3.0, 15.0], "closing": 3.0,
                   "cut_ins": 50, "warnings": 30, "warnings_confirmed": 15,
                   "warning_precision": 0.5, "near_conflicts": 20, "near_conflicts_warned": 16,
                   "warning_recall": 0.8, "warning_leads_s": [0.8] * 16,
                   "risk_by_horizon": {"1.0": {"warnings": 12, "warning_precision": 0.9,
                                               "warning_recall": 0.4,
                                               "warning_leads_s": [0.2]}}},
        "scripted": [{"scenario": "cut_in", "closest_distance_m": 9.4, "conflict_time_s": 4.3,
                      "warned": True, "warning_lead_s": 1.7}],
    }  # fmt: skip
    (tmp_path / "online.json").write_text(json.dumps(online))
    docs = tmp_path / "docs"
    code = report(
        [f"runs={tmp_path / 'runs'}", f"online={tmp_path / 'online.json'}", "pictures=false",
         f"docs={docs}"]
    )  # fmt: skip
    page = (docs / "RESULTS.md").read_text()
    assert code == 0 and (docs / "detection_latency.png").stat().st_size > 1000
    assert "| detection latency, median | 0.35 s | ≤ 0.40 s |" in page
    assert "| warning recall | 75.0 % | 80.0 % |" in page
    assert "| warning lead time, median | 0.60 s | 0.80 s |" in page
    assert "(50 such cut-ins)" in page
    assert "| 1 s | 12 | 90.0 % | 40.0 % | 0.20 s |" in page
    assert "| cut_in | 9.40 m | 4.3 s | yes | 1.70 s |" in page


# A stand-in for a machine with seer's dependencies only: MuJoCo, JAX and numba can't load.
WITHOUT_THE_SIMULATOR = """
import sys

class Absent:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in ("mujoco", "jax", "jaxlib", "numba"):
            raise ImportError(f"{name} is not installed here")

sys.meta_path.insert(0, Absent())
module, *args = sys.argv[1:]
sys.argv = [module, *args]
import runpy
runpy.run_module(module, run_name="__main__")
"""


def test_seer_trains_exports_and_evaluates_with_mujoco_and_jax_absent(data_root, tmp_path):
    """README's "seer on its own": a dataset folder is all seer needs."""
    root = tiny_dataset(data_root, "A")

    def seer(module: str, *args: str) -> subprocess.CompletedProcess:
        return subprocess.run(
            [sys.executable, "-c", WITHOUT_THE_SIMULATOR, module, *args],
            capture_output=True, text=True, cwd=tmp_path, timeout=600,
        )  # fmt: skip

    trained = seer(
        "seer.train", "+experiment=datasetA_lstm", f"paths.data_root={root}",
        f"hydra.run.dir={tmp_path / 'run'}", "trainer.max_epochs=1", "logger=csv",
        "trainer.enable_progress_bar=false", "trainer.limit_train_batches=2",
    )  # fmt: skip
    assert trained.returncode == 0, trained.stderr[-2000:]
    ckpt = tmp_path / "run" / "checkpoints" / "best.ckpt"
    exported = seer("seer.export", f"ckpt={ckpt}", f"out={tmp_path / 'model.pt'}")
    assert exported.returncode == 0, exported.stderr[-2000:]
    scored = seer("seer.evaluate", f"model={tmp_path / 'model.pt'}", f"data={root}/A")
    assert scored.returncode == 0, scored.stderr[-2000:]
    assert "change_lane_left" in scored.stdout


def test_a_run_resumes_with_more_epochs_than_it_began_with(data_root, tmp_path):
    """The one-cycle schedule the run began with ends; the added epochs go on at its last
    rate (it crashed, stepping past the schedule's end)."""
    root = tiny_dataset(data_root, "A")
    options = [
        "+experiment=datasetA_gru",
        "logger=csv",
        "trainer.enable_progress_bar=false",
        "evaluate=false",
        "data.batch_size=16",  # batches enough for a schedule
    ]
    train(compose_train(root, tmp_path, *options, "trainer.max_epochs=2"))
    first = torch.load(tmp_path / "checkpoints" / "last.ckpt", weights_only=True)
    assert first["lr_schedulers"], "the run had a schedule"
    run(compose_train(root, tmp_path, *options, "trainer.max_epochs=3", "resume=true"), tmp_path)
    done = torch.load(tmp_path / "checkpoints" / "last.ckpt", weights_only=True)
    assert done["global_step"] == first["global_step"] * 3 // 2, "one more epoch ran"
    schedule = done["lr_schedulers"][0]
    assert schedule["total_steps"] == first["lr_schedulers"][0]["total_steps"]
    assert done["optimizer_states"][0]["param_groups"][0]["lr"] == pytest.approx(
        schedule["_last_lr"][0]
    )
    # Fewer epochs than the run has done: refused by name before training (Lightning's
    # refusal came from inside the fit, as a traceback).
    fewer = compose_train(root, tmp_path, *options, "trainer.max_epochs=1", "resume=true")
    with pytest.raises(ValueError, match=r"has done 3 epoch\(s\), more than trainer.max_epochs=1"):
        run(fewer, tmp_path)


def test_a_run_too_short_for_a_schedule_resumes_with_more_epochs(data_root, tmp_path):
    """It goes on without a schedule: one made at the resume crashed on the restored
    optimizer (KeyError: 'initial_lr')."""
    root = tiny_dataset(data_root, "A")
    options = ["+experiment=datasetA_gru", "logger=csv", "trainer.enable_progress_bar=false",
               "evaluate=false", "data.batch_size=4096"]  # fmt: skip
    train(compose_train(root, tmp_path, *options, "trainer.max_epochs=1"))
    first = torch.load(tmp_path / "checkpoints" / "last.ckpt", weights_only=True)
    assert not first["lr_schedulers"], "too few steps for a schedule"
    # Ten epochs' steps are enough for a schedule, had the run begun with them.
    run(compose_train(root, tmp_path, *options, "trainer.max_epochs=10", "resume=true"), tmp_path)
    done = torch.load(tmp_path / "checkpoints" / "last.ckpt", weights_only=True)
    assert done["global_step"] == 10 * first["global_step"] and not done["lr_schedulers"]


def test_every_run_gets_its_own_folder_and_resume_takes_a_run_or_a_checkpoint(data_root, tmp_path):
    root = tiny_dataset(data_root, "A")
    base = [
        "+experiment=datasetA_lstm", f"paths.data_root={root}", "logger=csv",
        "trainer.enable_progress_bar=false", "evaluate=false", "trainer.limit_train_batches=2",
    ]  # fmt: skip

    def seer_train(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run(
            [sys.executable, "-m", "seer.train", *base, *args],
            capture_output=True, text=True, cwd=tmp_path, timeout=600,
        )  # fmt: skip

    family = tmp_path / "outputs" / "train" / "A_lstm_xy_heading"
    nothing_yet = seer_train("resume=true")
    assert nothing_yet.returncode == 2 and "resume=true" in nothing_yet.stderr
    assert not family.exists(), "a refused resume makes no folder"
    for _ in range(2):
        trained = seer_train("trainer.max_epochs=1")
        assert trained.returncode == 0
    printed = trained.stdout + trained.stderr
    assert printed.count("GPU available") == 1, "Lightning's lines print once"
    assert "Tip:" not in printed and "deprecated" not in printed
    runs = sorted(p for p in family.iterdir() if not p.is_symlink())
    assert len(runs) == 2 and all((r / "checkpoints" / "best.ckpt").exists() for r in runs)
    assert (family / "latest").resolve() == runs[-1], "latest is the newest run"

    def steps(run: Path) -> int:
        return torch.load(run / "checkpoints" / "last.ckpt", weights_only=False)["global_step"]

    first, second = steps(runs[0]), steps(runs[1])
    assert seer_train("trainer.max_epochs=2", "resume=true").returncode == 0
    assert steps(runs[1]) == 2 * second and steps(runs[0]) == first, "the newest continued"
    last = runs[0] / "checkpoints" / "last.ckpt"
    assert seer_train("trainer.max_epochs=2", f"resume={last}").returncode == 0
    assert steps(runs[0]) == 2 * first, "a checkpoint path continues its own run"
    assert len([p for p in family.iterdir() if not p.is_symlink()]) == 2, "no new folders"
    # A run folder given (of a family with no run under outputs/): resume=true goes on there.
    elsewhere = [f"hydra.run.dir={tmp_path / 'elsewhere'}", "features=xy"]
    assert seer_train("trainer.max_epochs=1", *elsewhere).returncode == 0
    again = seer_train("trainer.max_epochs=2", *elsewhere, "resume=true")
    assert again.returncode == 0, again.stderr
    assert steps(tmp_path / "elsewhere") == 2 * first
    loose = tmp_path / "copy.ckpt"
    loose.write_bytes(last.read_bytes())
    outside = seer_train(f"resume={loose}")  # its run folder would be tmp_path itself
    assert outside.returncode == 2 and "init_from=" in outside.stderr
    missing = seer_train(f"resume={tmp_path / 'no_such_run'}")
    assert missing.returncode == 2 and not (tmp_path / "no_such_run").exists()
    assert missing.stderr.strip().splitlines()[-1].startswith("error: resume=")
    refused = seer_train("trainer.max_epochs=-5")  # Lightning's check, before any training
    assert refused.returncode == 2 and refused.stderr.strip().splitlines()[-1].startswith(
        "error: `max_epochs` must be"
    )
    assert (family / "latest").resolve() == runs[-1], "a refused run is never the newest"
    assert len([p for p in family.iterdir() if not p.is_symlink()]) == 2, "nor leaves a folder"
    alone = seer_train("features=xy", "trainer.max_epochs=-5")  # the first of its family
    assert alone.returncode == 2 and not (family.parent / "A_lstm_xy").exists()
    mine = tmp_path / "mine"  # a folder of the user's, empty: it stays
    mine.mkdir()
    placed = seer_train(f"hydra.run.dir={mine / 'run'}", "trainer.max_epochs=-5")
    assert placed.returncode == 2 and mine.is_dir() and not (mine / "run").exists()


def _validation_losses(run_dir: Path) -> list[float]:
    with open(run_dir / "csv" / "metrics.csv", newline="") as f:
        return [float(r["val/loss"]) for r in csv.DictReader(f) if r.get("val/loss")]


def test_a_resumed_run_reproduces_the_uninterrupted_one(data_root, tmp_path):
    """Killed after its first epoch and resumed, a run sees the batches, in the order, and
    the dropout draws the uninterrupted run saw: the same losses and the same weights."""
    root = tiny_dataset(data_root, "A")
    options = [
        "+experiment=datasetA_lstm",
        "logger=csv",
        "trainer.enable_progress_bar=false",
        "evaluate=false",
        "trainer.max_epochs=3",
        "data.batch_size=16",  # several batches an epoch: their order matters
        "model.num_layers=2",
        "model.dropout=0.3",  # draws from the global RNG
    ]
    whole, parts = tmp_path / "whole", tmp_path / "parts"
    run(compose_train(root, whole, *options), whole)
    with pytest.raises(Killed):
        train(compose_train(root, parts, *options), callbacks=[KillAtEpoch(1)])
    run(compose_train(root, parts, *options, "resume=true"), parts)
    assert _validation_losses(parts) == _validation_losses(whole)
    assert len(_validation_losses(whole)) == 3
    a = torch.load(whole / "checkpoints" / "last.ckpt", weights_only=True)["state_dict"]
    b = torch.load(parts / "checkpoints" / "last.ckpt", weights_only=True)["state_dict"]
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


def test_the_epoch_order_depends_on_the_seed_and_the_epoch_alone():
    from seer.data import EpochShuffle

    def order(seed: int, epoch: int) -> list[int]:
        sampler = EpochShuffle(50, seed)
        sampler.set_epoch(epoch)
        return list(sampler)

    assert order(0, 1) == order(0, 1) and sorted(order(0, 1)) == list(range(50))
    assert len({tuple(order(s, e)) for s in (0, 1) for e in (0, 1)}) == 4


def test_seq_len_trains_and_scores_the_last_frames_of_each_window(data_root, tmp_path):
    root = tiny_dataset(data_root, "A")  # 12-frame windows
    options = [
        "+experiment=datasetA_lstm",
        "logger=csv",
        "trainer.enable_progress_bar=false",
        "trainer.max_epochs=1",
        "data.seq_len=4",
    ]
    run(compose_train(root, tmp_path, *options), tmp_path)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["seq_len"] == 4 and "test" in summary
    best = torch.load(tmp_path / "checkpoints" / "best.ckpt", weights_only=True)
    assert best["hyper_parameters"]["seq_len"] == 4, "the export's meta gets the window"
    with pytest.raises(ValueError, match=r"data.seq_len=13: .* windows of 12 frames"):
        train(compose_train(root, tmp_path / "long", *options[:-1], "data.seq_len=13"))


def test_a_sweep_over_seq_len_names_each_folder_by_its_window(data_root, tmp_path):
    root = tiny_dataset(data_root, "A")
    swept = subprocess.run(
        [sys.executable, "-m", "seer.train", "-m", "+experiment=datasetA_lstm",
         f"paths.data_root={root}", "logger=csv", "trainer.enable_progress_bar=false",
         "evaluate=false", "trainer.fast_dev_run=1", "data.seq_len=null,6",
         "hydra.sweep.dir=sweep"],
        capture_output=True, text=True, cwd=tmp_path, timeout=600,
    )  # fmt: skip
    assert swept.returncode == 0, swept.stderr[-2000:]
    names = sorted(p.name for p in (tmp_path / "sweep").iterdir() if p.is_dir())
    assert names == ["0_A_lstm_xy_heading_T12", "1_A_lstm_xy_heading_T6"]


def test_a_batch_size_or_validation_share_out_of_range_is_refused_by_name(data_root):
    from seer.data import IntentDataModule

    root = tiny_dataset(data_root, "A")
    classes = ["lane_keep", "change_lane_right", "change_lane_left"]
    with pytest.raises(ValueError, match=r"data.batch_size=0: must be a whole number"):
        IntentDataModule(f"{root}/A", ["s", "d"], classes, batch_size=0)
    with pytest.raises(ValueError, match=r"data.val_fraction=1.5: must be in \[0, 1\)"):
        IntentDataModule(f"{root}/A", ["s", "d"], classes, val_fraction=1.5)
