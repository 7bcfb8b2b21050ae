"""The package installs: a wheel built from the repository, installed without ``-e`` into a
fresh environment, runs a scene, generates a tiny dataset, trains a step and exports, from
a folder that is not the repository."""

from __future__ import annotations

import os
import subprocess
import sys
import sysconfig
import venv
import zipfile
from pathlib import Path

from repository import ROOT


def run(python: Path, *args: str, cwd: Path, env: dict) -> subprocess.CompletedProcess:
    out = subprocess.run(
        [str(python), *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=900
    )
    assert out.returncode == 0, f"{' '.join(args)}:\n{out.stderr[-3000:]}"
    return out


def test_the_wheel_installs_and_runs_the_pipeline_outside_the_repository(tmp_path):
    wheels = tmp_path / "wheels"
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
         "-w", str(wheels), str(ROOT)],
        check=True, capture_output=True, timeout=600,
    )  # fmt: skip
    (wheel,) = wheels.glob("maya_seer-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert "maya_mj/conf/maya.yaml" in names and "seer/conf/train.yaml" in names
    assert "maya_mj/assets/vehicles/car.xml" in names

    # A fresh environment with the wheel alone; its dependencies come from this one's
    # site-packages on PYTHONPATH (which holds the editable checkout only as a .pth file,
    # and .pth files on PYTHONPATH are not read, so the checkout stays out of sight).
    env_dir = tmp_path / "env"
    venv.create(env_dir, with_pip=False)
    python = env_dir / "bin" / "python"
    site = run(python, "-c", "import sysconfig; print(sysconfig.get_path('purelib'))",
               cwd=tmp_path, env=dict(os.environ)).stdout.strip()  # fmt: skip
    with zipfile.ZipFile(wheel) as archive:
        archive.extractall(site)
    deps = sysconfig.get_path("purelib")
    env = {**os.environ, "PYTHONPATH": deps, "MUJOCO_GL": "egl"}
    work = tmp_path / "elsewhere"
    work.mkdir()

    where = run(python, "-c", "import maya_mj, seer; print(maya_mj.__file__, seer.__file__)",
                cwd=work, env=env).stdout  # fmt: skip
    assert str(ROOT) not in where and site in where

    run(python, "-m", "maya_mj", "scene=highway", "duration=1", "progress=false", cwd=work, env=env)
    run(
        python, "-m", "maya_mj.generate", "dataset=A", "variant=plain", "out=data/A",
        "scale=0.0005", "episode_seconds=30", "progress=false", cwd=work, env=env,
    )  # fmt: skip
    run(
        python, "-m", "seer.train", "+experiment=datasetA_lstm", "paths.data_root=data",
        "trainer.max_epochs=1", "trainer.limit_train_batches=2", "logger=csv",
        "trainer.enable_progress_bar=false",
        "hydra.run.dir=run", "evaluate=false", cwd=work, env=env,
    )  # fmt: skip
    ckpt = next((work / "run").rglob("*.ckpt"))
    run(python, "-m", "seer.export", f"ckpt={ckpt}", "out=model.pt", cwd=work, env=env)
    assert (work / "model.pt").stat().st_size > 0
    assert not list(Path(site).rglob("*.tfrecord")), "nothing is written into the package"
