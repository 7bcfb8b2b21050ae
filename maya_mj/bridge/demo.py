"""``make demo``: the whole pipeline as far as it is built, on a small default.

Today: a test drive of each vehicle type (``testdrive.png``); both scenes with
traffic (a short skeleton-view video, stills of the highway and the urban grid, a frame of
the 3D chase camera); dataset A at 1 %, verified, with its statistics plotted; and a brief
training of the seer net on it, which prints the paper's table; the trained net exported to
TorchScript (and ONNX), run back over the test split from the exported file, and streamed
frame by frame through the per-vehicle predictor; then the exported net in the simulation
loop, as a skeleton video of its intents, predicted paths and risk boxes
(``outputs/demo_online.mp4``). The pictures go to ``pictures=`` (``outputs/demo``;
``make docs`` gives ``pictures=docs``, the ones the repository commits).
"""

from __future__ import annotations

from pathlib import Path

from omegaconf import OmegaConf
from rich.console import Console
from rich.table import Table


def traffic_demo(console: Console, pictures: Path) -> None:
    from maya_mj.bridge.online import run

    base = {"seed": 0, "progress": False, "width": 960, "height": 540}
    runs = [
        (
            "highway, skeleton video",
            {
                "scene_name": "highway",
                "duration": 12.0,
                "skeleton": True,
                "width": 640,
                "height": 360,
                "pixels_per_metre": 5.0,
                "video": str(pictures / "skeleton_highway.mp4"),
                "frame": str(pictures / "skeleton_highway.png"),
            },
        ),
        (
            "urban, skeleton still",
            {
                "scene_name": "urban",
                "duration": 45.0,
                "skeleton": True,
                "pixels_per_metre": 3.0,
                "frame": str(pictures / "skeleton_urban.png"),
            },
        ),
        (
            "highway, 3D chase camera",
            {
                "scene_name": "highway",
                "duration": 6.0,
                "frame": str(pictures / "chase_highway.png"),
            },
        ),
    ]
    table = Table(title=f"Traffic runs (written under {pictures}/)")
    for column in ("run", "simulated s", "vehicles", "lane changes", "collisions"):
        table.add_column(column, justify="right", no_wrap=True)
    for title, options in runs:
        summary = run({**base, **_scene_defaults(options["scene_name"]), **options})
        table.add_row(
            title,
            f"{summary['simulated_s']:.0f}",
            str(summary["vehicles"]),
            str(summary["lane_changes"]),
            str(summary["collisions"]),
        )
    console.print(table)


def _scene_defaults(name: str) -> dict:
    from maya_mj.paths import CONF_DIR

    return dict(OmegaConf.load(CONF_DIR / "scene" / f"{name}.yaml"))


def dataset_demo(console: Console, pictures: Path) -> None:
    """Dataset A at 1 %, verified, with its statistics plotted into ``pictures``."""
    from maya_mj.dataset import stats
    from maya_mj.generate import config_from, generate
    from maya_mj.paths import CONF_DIR
    from maya_mj.record.dataset import verify

    out = Path("data") / "demo_A"
    dataset = dict(OmegaConf.load(CONF_DIR / "dataset" / "A.yaml"))
    generation = config_from({"dataset": dataset, "out": str(out), "scale": 0.01})  # realistic
    manifest = generate(generation, progress=True)
    report = verify(out)
    console.print(
        f"dataset A at 1 %: {manifest['splits']['train']['sequences']:,} train and "
        f"{manifest['splits']['test']['sequences']:,} test sequences in {out} "
        f"({'verified' if report.ok else 'FAILED verification'})"
    )
    stats(out, pictures / "dataset_A_stats.png")


def training_demo(console: Console):
    """A brief training of the seer net on the demo dataset, and the paper's table."""
    from hydra import compose, initialize_config_dir

    from seer.paths import CONF_DIR
    from seer.train import train

    run_dir = Path("outputs") / "demo_train"
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose(
            config_name="train",
            overrides=[
                "+experiment=datasetA_lstm",
                f"paths.data_root={Path('data').resolve()}",
                "data.name=demo_A",
                f"run_dir={run_dir}",
                "trainer.max_epochs=12",
                "trainer.enable_progress_bar=false",
                "logger=csv",
            ],
        )
    console.print("training the seer net (LSTM, s, d, heading) on dataset A at 1 % ...")
    value = train(cfg)
    console.print(f"validation macro-F1 {value:.3f}; checkpoints and the table in {run_dir}")
    return run_dir / "checkpoints" / "best.ckpt"


def inference_demo(console: Console, ckpt) -> Path:
    """Export the demo model, evaluate the exported file, and stream a test episode."""
    import numpy as np

    from maya_mj.record.dataset import read_split
    from seer.evaluate import evaluate_exported, table_markdown
    from seer.export import export
    from seer.infer import StreamingPredictor

    data = Path("data") / "demo_A"
    written = export(ckpt, Path("outputs") / "demo_model.pt", "onnx")
    console.print("exported " + " and ".join(str(p) for p in written))
    result = evaluate_exported(written[0], data)
    console.print(table_markdown({"lstm": result}, "demo_A (test), from the exported model"))
    # Ten test windows streamed frame by frame, one vehicle id each: after the last frame,
    # each vehicle's streamed intent is its window's majority vote.
    windows = read_split(data, "test")
    stream = StreamingPredictor(written[0])
    x = np.stack([windows.frames[f][:10] for f in stream.predictor.features], -1)
    ids = [f"vehicle-{k}" for k in range(len(x))]
    for t in range(x.shape[1]):
        state = stream.update(ids, x[:, t])
    same = (state.intent == stream.predictor(x).intent).mean() * 100
    names = ", ".join(state.classes[k] for k in state.intent)
    console.print(f"streamed {len(ids)} vehicles: {names} ({same:.0f} % as in one batch)")
    return written[0]


def online_demo(console: Console, model) -> None:
    """The exported net in the simulation loop: a skeleton video with its intents (green
    arrows), predicted paths and risk boxes, and the run's online scores."""
    from maya_mj.bridge.online import run

    video = Path("outputs") / "demo_online.mp4"
    console.print("seer in the loop on the highway for 30 s (skeleton view) ...")
    summary = run(
        {
            "scene_name": "highway", "duration": 30.0, "predict": str(model),
            "skeleton": True, "video": str(video), "progress": False,
        }
    )  # fmt: skip
    online = summary["online"]
    console.print(
        f"wrote {video}: lane changes detected {online['lane_changes_detected']}, latency "
        f"median {online['latency_median_s']} s, false alarms {online['false_alarms']}, "
        f"path errors ADE {online['ade_m']:.2f} m / FDE {online['fde_m']:.2f} m, "
        f"risk warnings {online['warnings']}"
    )


def real_traffic_demo(console: Console, model) -> None:
    """The demo model, trained on the simulator only, on real drivers: the MONA recordings
    of ``../shared/realdata`` imported and scored for lane-change events."""
    import tarfile

    from maya_mj.realdata.importer import ImportConfig, import_commonroad
    from seer.evaluate import evaluate_exported, events_markdown

    archive = Path("..") / "shared" / "realdata" / "mona-west-merge.tar.gz"
    if not archive.exists():
        console.print(f"no real recordings at {archive}: skipping the real-traffic step")
        return
    source, data = Path("data") / "realdata" / "mona", Path("data") / "real_mona"
    if not source.exists():
        with tarfile.open(archive) as tar:
            tar.extractall(source, filter="data")
    if not (data / "manifest.json").exists():
        import_commonroad(ImportConfig(source, data))
    console.print(f"real traffic: {archive.name} imported into {data}; the demo model on it:")
    result = evaluate_exported(model, data, "all", min_hold=3, threshold=0.8)
    console.print(events_markdown(result["events"]))


def main(argv: list[str] | None = None) -> int:
    from maya_mj.paths import TOOLS_DIR
    from maya_mj.record.cli import run_tool

    return run_tool(TOOLS_DIR, "demo", _demo, argv)


def _demo(cfg) -> int:
    from maya_mj.render.offscreen import use_offscreen_gl

    use_offscreen_gl()  # before anything below imports mujoco
    from maya_mj.vehicle import demo as vehicle_demo

    console = Console(width=120)
    # make demo leaves the checkout as it was; make docs refreshes the committed pictures
    pictures = Path(str(cfg.pictures))
    pictures.mkdir(parents=True, exist_ok=True)
    vehicle_demo.main([f"out={pictures / 'testdrive.png'}"])
    traffic_demo(console, pictures)
    dataset_demo(console, pictures)
    model = inference_demo(console, training_demo(console))
    online_demo(console, model)
    real_traffic_demo(console, model)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
