"""Every command line refuses an option it does not know, in one line that names it and
the nearest valid one, instead of ignoring it or printing a traceback."""

from __future__ import annotations

import subprocess
import sys

import pytest

from maya_mj.paths import CONF_DIR
from maya_mj.record.cli import UsageError, check_overrides, key_values
from seer.paths import CONF_DIR as SEER_CONF_DIR


def test_key_values_take_only_known_keys_and_name_the_nearest():
    assert key_values(["ckpt=a.ckpt", "out=m.pt"], ("ckpt", "out", "format"), "usage") == {
        "ckpt": "a.ckpt", "out": "m.pt",
    }  # fmt: skip
    with pytest.raises(UsageError, match=r"^fromat: not an option; did you mean format\?"):
        key_values(["fromat=onnx"], ("ckpt", "out", "format"), "usage")
    with pytest.raises(UsageError, match="expected KEY=VALUE"):
        key_values(["model.pt"], ("model",), "usage: tool model=PATH")


def test_help_prints_the_usage(capsys):
    with pytest.raises(SystemExit) as stop:
        key_values(["--help"], ("model",), "usage: tool model=PATH")
    assert stop.value.code == 0 and "usage: tool model=PATH" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("config", "overrides", "message"),
    [
        ("train", ["+experiment=datasetA_lsmt"], "did you mean datasetA_lstm?"),
        ("train", ["+experiment=datasetA_lstm", "trainer.max_epoch=3"],
         "trainer.max_epoch: not an option; did you mean trainer.max_epochs?"),
        ("train", ["+experiment=datasetA_lstm", "+foo=1"], "foo: not an option"),
        ("train", ["model=lsmt"], "model=lsmt: no such model; did you mean lstm?"),
        ("maya", ["scene=mars"], "scene=mars: no such scene"),
        ("maya", ["lane_widht=3.5"], "lane_widht: not an option; did you mean lane_width?"),
        ("generate", ["dataset=E"], "dataset=E: no such dataset"),
    ],
)  # fmt: skip
def test_hydra_overrides_are_checked_before_the_run(config, overrides, message):
    folder = SEER_CONF_DIR if config == "train" else CONF_DIR
    with pytest.raises(UsageError) as error:
        check_overrides(str(folder), config, overrides)
    assert message in str(error.value) and "\n" not in str(error.value)


def test_valid_overrides_sweeps_and_hydras_own_keys_pass():
    check_overrides(
        str(SEER_CONF_DIR), "train",
        ["+experiment=datasetA_lstm", "model.cell=lstm,gru", "features=xy,xy_heading",
         "hydra.run.dir=somewhere", "trainer.max_epochs=2", "++brand_new=1"],
    )  # fmt: skip
    check_overrides(str(CONF_DIR), "maya", ["scene=urban", "duration=5", "skeleton=true"])


@pytest.mark.parametrize(
    "command",
    [
        ["seer.export", "ckpt=x.ckpt", "fromat=onnx"],
        ["seer.evaluate", "model=m.pt", "data=d", "splt=all"],
        ["seer.train", "+experiment=datasetA_lstm", "trainer.max_epoch=1"],
        ["maya_mj.generate", "dataset=A", "scael=0.01"],
    ],
)
def test_a_typo_on_the_command_line_is_one_line_and_exit_2(command, tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", *command], capture_output=True, text=True, cwd=tmp_path, timeout=300
    )
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "not an option" in lines[0]
    assert not list(tmp_path.iterdir()), "nothing is written"
