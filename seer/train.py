"""``python -m seer.train +experiment=datasetA_lstm`` (Hydra; ``-m`` sweeps).

Trains SeerNet with Lightning, checkpoints on validation macro-F1 (and the last epoch, so
that a killed run can be continued), evaluates the best checkpoint on the test split in the
paper's table format, and returns the optimised metric for sweepers.

Every run gets a folder of its own, ``outputs/train/<data>_<cell>_<features>/<time>``, and
``latest`` beside it points at the newest, so a rerun never overwrites an earlier run's
checkpoints. ``resume=true`` continues the newest run of the same data, cell and features;
``resume=RUN_DIR`` or ``resume=RUN_DIR/checkpoints/last.ckpt`` continues that one.
"""

from __future__ import annotations

import contextlib
import logging
import shutil
import sys
import warnings
from collections.abc import Callable
from functools import partial
from pathlib import Path

import hydra
from omegaconf import DictConfig, OmegaConf

from maya_mj.record.files import json_text, write_atomic
from seer.paths import CONF_DIR

LATEST = "latest"  # the link, in a run family's folder, to its newest run


def _resuming(resume) -> bool:
    return resume not in (None, False) and str(resume).lower() not in ("false", "")


def run_folder(family: str, resume, stamp: str) -> str:
    """``hydra.run.dir``: a new folder ``family/stamp`` for a new run; for ``resume=true``
    the family's newest run; for ``resume=PATH`` that run (a run folder, or a checkpoint
    in its ``checkpoints/``)."""
    if not _resuming(resume):
        return f"{family}/{stamp}"
    if resume is True or str(resume).lower() == "true":
        latest = Path(family) / LATEST
        return str(latest.resolve()) if latest.is_symlink() else str(latest)
    path = Path(str(resume))
    return str(path.parent.parent if path.suffix == ".ckpt" else path)


def window_frames(data_dir: str, seq_len) -> str:
    """The frames a run trains on, for folder names (``T12``): ``data.seq_len``, else the
    dataset's window (``?`` where its manifest cannot be read: the run then fails by name)."""
    if seq_len not in (None, "None", "null"):
        return str(seq_len)
    from maya_mj.record.manifest import read_manifest

    try:
        return str(int(read_manifest(data_dir)["seq_len"]))
    except Exception:  # noqa: BLE001 - a name only; prepare() reports the dataset's fault
        return "?"


def window_tag(seq_len) -> str:
    """``_T6`` in a run family's name when ``data.seq_len`` cuts the windows, so that
    ``resume=true`` continues a run of the same length; nothing otherwise."""
    return "" if seq_len in (None, "None", "null") else f"_T{seq_len}"


RESOLVERS = {"seer_run_dir": run_folder, "seer_frames": window_frames, "seer_window": window_tag}


def register_resolvers() -> None:
    """The resolvers train.yaml's folder names use; the entry point registers them."""
    for name, resolver in RESOLVERS.items():
        OmegaConf.register_new_resolver(name, resolver, replace=True)


def link_latest(run_dir: Path) -> None:
    """Point ``run_dir``'s family at it (``latest``), replacing the link atomically."""
    link = run_dir.parent / LATEST
    if link.exists() and not link.is_symlink():
        raise FileExistsError(f"{link}: in the way of the link to the newest run; move it")
    staging = run_dir.parent / f".{LATEST}.{run_dir.name}"
    staging.unlink(missing_ok=True)
    staging.symlink_to(run_dir.name, target_is_directory=True)
    staging.replace(link)


def resume_checkpoint(resume, run_dir: Path) -> Path | None:
    """The checkpoint a run continues from (None for a new run)."""
    if not _resuming(resume):
        return None
    given = Path(str(resume))
    ckpt = given if given.suffix == ".ckpt" else run_dir / "checkpoints" / "last.ckpt"
    if given.suffix == ".ckpt" and given.parent.name != "checkpoints":
        raise FileNotFoundError(
            f"resume={resume}: a run continues in its own folder, from RUN/checkpoints/*.ckpt "
            "(to start a new run from a checkpoint's weights, use init_from=)"
        )
    if not ckpt.is_file():
        raise FileNotFoundError(
            f"resume={resume}: no checkpoint at {ckpt} (resume takes true, a run folder or a "
            "checkpoint)"
        )
    return ckpt


def plain_config(cfg: DictConfig) -> dict:
    """The training config as plain data, resolved where it can be (outside a Hydra run,
    ``${hydra:...}`` cannot)."""
    try:
        return OmegaConf.to_container(cfg, resolve=True)
    except Exception:  # noqa: BLE001 - an unresolvable interpolation: keep it as written
        return OmegaConf.to_container(cfg, resolve=False)


def start_from(module, ckpt: Path) -> None:
    """Fine-tuning: the network of ``ckpt`` (its normalisation included) as the start of
    ``module`` (an :class:`~seer.module.IntentModule`), for the same features and classes."""
    from seer.contract import read_checkpoint
    from seer.module import IntentModule

    if not ckpt.is_file():
        raise FileNotFoundError(f"init_from={ckpt}: no such checkpoint")
    read_checkpoint(ckpt)  # refuses, by name, what a weights-only load would not take
    source = IntentModule.load_from_checkpoint(ckpt, map_location="cpu", weights_only=True)
    for key in ("features", "classes", "cell", "hidden_size", "embedding_size", "num_layers"):
        if source.hparams[key] != module.hparams[key]:
            raise ValueError(
                f"init_from={ckpt}: its {key} {source.hparams[key]!r} differ from this "
                f"run's {module.hparams[key]!r}"
            )
    module.net.load_state_dict(source.net.state_dict())


def _class_frequencies(data_dir, class_map) -> dict | None:
    """The training set's class frequencies (:mod:`seer.priors`), for the export's prior
    shift; None, with a warning, for a dataset whose manifest does not give them."""
    from maya_mj.record.manifest import read_manifest
    from seer.priors import PriorError, class_frequencies

    try:
        return class_frequencies(read_manifest(data_dir), class_map.table, class_map.names)
    except PriorError as error:
        print(f"warning: {data_dir}: {error}; the export keeps the trained prior", file=sys.stderr)
        return None


class _NoTips(logging.Filter):
    """Lightning's advertisements ("Tip: try installing ...") are not the run's news."""

    def filter(self, record: logging.LogRecord) -> bool:
        return "Tip:" not in record.getMessage()


def quiet_lightning() -> None:
    """Lightning's lines once, without tips or deprecation notices of its own internals.

    ``import lightning`` gives its logger a console handler of its own and lets records
    propagate too, so under Hydra's logging (the root's handlers: console and the run's
    log file) each line printed twice. Where the root has handlers, Lightning's goes.
    """
    lightning_log = logging.getLogger("lightning")
    if logging.getLogger().handlers:
        for handler in list(lightning_log.handlers):
            if type(handler) is logging.StreamHandler:
                lightning_log.removeHandler(handler)
    rank_zero = logging.getLogger("lightning.pytorch.utilities.rank_zero")
    if not any(isinstance(f, _NoTips) for f in rank_zero.filters):
        rank_zero.addFilter(_NoTips())
    # Its own use of torch's pytree API (lightning/pytorch/utilities/_pytree.py); nothing
    # a user of seer can act on.
    warnings.filterwarnings("ignore", ".*isinstance\\(treespec, LeafSpec\\).*")


def train(cfg: DictConfig, callbacks: list | None = None) -> float:
    """Train, checkpoint and evaluate one run; returns the optimised metric."""
    return prepare(cfg, callbacks)()


def prepare(cfg: DictConfig, callbacks: list | None = None) -> Callable[[], float]:
    """Everything a run needs, checked: the data, the network, the checkpoints to resume
    from or start at. Bad input fails here, with an error naming it, before any training;
    the returned function trains (an error in it is a defect, with its traceback)."""
    import lightning as L
    from lightning.pytorch.callbacks import ModelCheckpoint

    from seer.contract import read_checkpoint
    from seer.data import IntentDataModule
    from seer.loggers import make_logger
    from seer.module import IntentModule

    warnings.filterwarnings("ignore", ".*does not have many workers.*")
    quiet_lightning()
    L.seed_everything(cfg.seed, workers=True)
    run_dir = Path(cfg.run_dir)
    data = IntentDataModule(
        data_dir=cfg.data.dir,
        features=list(cfg.features.columns),
        classes=OmegaConf.to_container(cfg.data.classes),
        batch_size=cfg.data.batch_size,
        val_fraction=cfg.data.val_fraction,
        num_workers=cfg.data.num_workers,
        seed=cfg.seed,
        seq_len=cfg.data.seq_len,
    )
    model = {k: v for k, v in OmegaConf.to_container(cfg.model).items()}
    module = IntentModule(
        features=list(cfg.features.columns),
        classes=data.class_map.names,
        seq_len=data.seq_len,
        rate_hz=data.rate_hz,
        config=plain_config(cfg),
        class_frequencies=_class_frequencies(cfg.data.dir, data.class_map),
        **model,
    )
    module.net.normalizer.fit(data.train_features())
    if cfg.get("init_from"):
        start_from(module, Path(cfg.init_from))
    checkpoints = run_dir / "checkpoints"
    best = ModelCheckpoint(
        dirpath=checkpoints,
        filename="best",
        monitor=cfg.optimized_metric,
        mode="max",
        enable_version_counter=False,
    )
    # Every finished epoch, whatever its score: what resume=true continues from.
    last = ModelCheckpoint(
        dirpath=checkpoints,
        filename="last",
        monitor=None,
        save_top_k=1,
        every_n_epochs=1,
        save_on_train_epoch_end=True,
        enable_version_counter=False,
    )
    resumed = resume_checkpoint(cfg.resume, run_dir)
    resume_from = str(resumed) if resumed else None
    resume_step = None
    if resume_from:
        state = read_checkpoint(resume_from)
        resume_step = int(state["global_step"])
        done, wanted = int(state.get("epoch", 0)) + 1, cfg.trainer.get("max_epochs")
        if wanted is not None and 0 <= wanted < done:
            raise ValueError(
                f"resume={cfg.resume}: its run has done {done} epoch(s), more than "
                f"trainer.max_epochs={wanted}; ask for more to go on"
            )
    trainer_cfg = OmegaConf.to_container(cfg.trainer)
    trainer = L.Trainer(
        **{k: v for k, v in trainer_cfg.items() if v is not None},
        callbacks=[best, last, *(callbacks or [])],
        logger=make_logger(cfg, run_dir, resume_step),
        default_root_dir=str(run_dir),
    )
    return partial(_fit, cfg, trainer, module, data, resume_from, best)


def _fit(cfg: DictConfig, trainer, module, data, resume_from: str | None, best) -> float:
    trainer.fit(module, datamodule=data, ckpt_path=resume_from, weights_only=True)
    metric = float(trainer.callback_metrics.get(cfg.optimized_metric, float("nan")))
    summary = {
        "optimized_metric": cfg.optimized_metric,
        "value": metric,
        "data": cfg.data.name,
        "cell": cfg.model.cell,
        "features": cfg.features.name,
        "seq_len": data.seq_len,
        "epochs": trainer.current_epoch,
        "best_checkpoint": best.best_model_path,
    }
    if cfg.evaluate and not cfg.trainer.fast_dev_run and best.best_model_path:
        from seer.evaluate import evaluate_checkpoint, table_markdown

        result = evaluate_checkpoint(best.best_model_path, cfg.data.dir)
        summary["test"] = {
            k: result[k] for k in ("per_class", "sequence_accuracy", "frame_accuracy")
        }
        print(
            table_markdown(
                {cfg.model.cell: result}, f"dataset {cfg.data.name}, {cfg.features.name}"
            )
        )
    write_atomic(Path(cfg.run_dir) / "summary.json", json_text(summary))
    return metric


@hydra.main(config_path=str(CONF_DIR), config_name="train", version_base="1.3")
def main(cfg: DictConfig) -> float:
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode
    from lightning.fabric.utilities.exceptions import MisconfigurationException

    try:
        run = prepare(cfg)
        # After the checks, so that a run refused for bad input is never the newest; before
        # training, so that a killed run resumes as latest.
        if HydraConfig.get().mode == RunMode.RUN and not _resuming(cfg.resume):
            link_latest(Path(cfg.run_dir))
    except (FileNotFoundError, FileExistsError, ValueError, MisconfigurationException) as error:
        print(f"error: {error}", file=sys.stderr)  # bad input: one line
        if not _resuming(cfg.resume):
            # The family's folder is ours to remove where train.yaml's pattern made it, not
            # where a hydra.run.dir of the user's own put the run.
            ours = HydraConfig.get().mode == RunMode.RUN and not any(
                o.startswith("hydra.run.dir=") for o in HydraConfig.get().overrides.hydra
            )
            _discard_refused(Path(cfg.run_dir), family=ours)
        sys.exit(2)
    return run()


def _discard_refused(run_dir: Path, family: bool = False) -> None:
    """Remove the folder Hydra made for a new run that was refused, if it holds nothing but
    the run's log: an empty run beside the real ones would look like one that trained.
    With ``family`` (the run's parent is its family's folder, made for it) that folder goes
    too where the refused run was its only one."""
    if run_dir.is_dir() and all(p.name in ("train.log", ".hydra") for p in run_dir.iterdir()):
        shutil.rmtree(run_dir, ignore_errors=True)
        if family and run_dir.parent.resolve() != Path.cwd().resolve():
            with contextlib.suppress(OSError):  # not empty: the family has other runs
                run_dir.parent.rmdir()


def _check_resume(argv: list[str]) -> None:
    """``resume=`` names a run that exists (``true``: the family has a newest run), checked
    before Hydra makes its folder."""
    for arg in argv:
        key, _, value = arg.partition("=")
        if key.lstrip("+") != "resume" or value.lower() in ("false", "null", ""):
            continue
        if value.lower() == "true":
            from hydra import compose, initialize_config_dir

            # The run folder train.yaml's hydra.run.dir gives (run_folder: the newest run).
            # Hydra's own options are left out, but for where the runs go.
            overrides = [
                a for a in argv
                if not a.startswith(("-", "hydra")) or a.startswith("hydra.run.dir=")
            ]  # fmt: skip
            with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
                cfg = compose("train", overrides=overrides, return_hydra_config=True)
            resume_checkpoint(value, Path(cfg.hydra.run.dir))
        else:
            resume_checkpoint(value, Path(run_folder("", value, "")))


if __name__ == "__main__":
    from maya_mj.record.cli import checked

    checked(str(CONF_DIR), "train")  # an unknown option: one line naming the nearest
    register_resolvers()  # train.yaml's folder names; by the entry point, not on import
    try:
        _check_resume(sys.argv[1:])
    except FileNotFoundError as error:
        print(f"error: {error}", file=sys.stderr)
        sys.exit(2)
    main()
