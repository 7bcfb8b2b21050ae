"""Every command line refuses an option it does not know, in one line that names it and
the nearest valid one, instead of ignoring it or printing a traceback."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import pytest

from maya_mj.paths import CONF_DIR, TOOLS_DIR
from maya_mj.record.cli import UsageError, check_overrides, checked, option, tool_config
from seer.paths import CONF_DIR as SEER_CONF_DIR
from seer.paths import TOOLS_DIR as SEER_TOOLS


def test_a_tool_composes_its_yaml_with_the_overrides_and_names_the_nearest_key():
    cfg = tool_config(SEER_TOOLS, "export", ["ckpt=a.ckpt", "out=m.pt"])
    assert (cfg.ckpt, cfg.out, cfg.format) == ("a.ckpt", "m.pt", "torchscript")
    with pytest.raises(UsageError, match=r"^fromat: not an option; did you mean format\?"):
        tool_config(SEER_TOOLS, "export", ["ckpt=a.ckpt", "fromat=onnx"])
    with pytest.raises(UsageError, match=r"^ckpt: required \(usage: python -m seer.export"):
        tool_config(SEER_TOOLS, "export", [])
    with pytest.raises(UsageError, match="expected KEY=VALUE"):
        tool_config(SEER_TOOLS, "export", ["model.pt"])
    with pytest.raises(UsageError, match=r"--repair: options are KEY=VALUE \(did you mean repair="):
        tool_config(TOOLS_DIR, "dataset_verify", ["data/A", "--repair"])


def test_a_bare_path_and_a_comma_list_read_as_a_tool_that_runs_once_expects():
    """A bare argument is the tool's positional key, whatever characters the path holds;
    a comma list is a list, not a sweep; Hydra's own list and dict syntax work as well."""
    odd = "runs/2026-12-22/it's a, b"
    cfg = tool_config(TOOLS_DIR, "dataset_verify", [odd, "repair=true"], positional="data")
    assert cfg.data == odd and cfg.repair is True
    cfg = tool_config(TOOLS_DIR, "calibration", ["real=MONA,NGSIM", "sim=[a/b,c]"])
    assert list(cfg.real) == ["MONA", "NGSIM"] and list(cfg.sim) == ["a/b", "c"]
    cfg = tool_config(SEER_TOOLS, "real_traffic", ["models={A:a.pt,C:c.pt}", "data=MONA:m"])
    assert dict(cfg.models) == {"A": "a.pt", "C": "c.pt"} and cfg.data == "MONA:m"
    with pytest.raises(UsageError, match="a sweep; this tool runs once"):
        tool_config(TOOLS_DIR, "calibration", ["real=range(1,3)"])


def test_a_value_is_the_text_it_is_where_the_key_holds_no_list():
    """Hydra's grammar would make a sentence with a comma a sweep, and a path with brackets,
    parentheses or an = in it an error; a tool takes them as written."""
    about = "trained on A, 30 epochs (lr 1e-3)"
    odd = "/tmp/run 1 (copy)/test_x[a-b]0/seq_len=12/best.ckpt"
    cfg = tool_config(
        SEER_TOOLS, "real_traffic", ["models=A:a.pt,C:c.pt", f"data=M:{odd}", f"about={about}"]
    )
    assert cfg.about == about and cfg.data == f"M:{odd}" and cfg.models == "A:a.pt,C:c.pt"
    assert tool_config(SEER_TOOLS, "export", [f"ckpt={odd}", "out=a,b.pt"]).out == "a,b.pt"
    assert tool_config(SEER_TOOLS, "evaluate", ["data=d", "threshold=0.8"]).threshold == 0.8


def test_a_value_of_the_wrong_kind_is_refused_by_its_key():
    cfg = tool_config(TOOLS_DIR, "dataset_verify", ["d", "repair=no", "workers=2.5"], "data")
    with pytest.raises(UsageError, match=r"^repair='no': must be true or false"):
        option(cfg, "repair", bool)
    with pytest.raises(UsageError, match=r"^workers=2.5: must be a whole number"):
        option(cfg, "workers", int)
    assert (
        option(
            tool_config(TOOLS_DIR, "dataset_verify", ["d", "workers=3"], "data"), "workers", int, 1
        )
        == 3
    )
    with pytest.raises(UsageError, match=r"^workers=0: must be at least 1"):
        option(
            tool_config(TOOLS_DIR, "dataset_verify", ["d", "workers=0"], "data"), "workers", int, 1
        )


def test_no_for_a_flag_is_an_error_not_a_yes(tmp_path, capsys):
    """``repair=no`` once meant yes (any string is true): a repair, or an overwrite, that the
    user refused."""
    from maya_mj.dataset import main as dataset_main

    assert dataset_main(["verify", str(tmp_path), "repair=no"]) == 2
    assert "repair='no': must be true or false" in capsys.readouterr().err
    assert dataset_main(["import-commonroad", str(tmp_path), "out=o", "overwrite=no"]) == 2
    assert "overwrite='no': must be true or false" in capsys.readouterr().err


def test_help_prints_the_tools_yaml_and_cfg_the_composed_config(capsys):
    with pytest.raises(SystemExit) as stop:
        tool_config(SEER_TOOLS, "evaluate", ["--help"])
    shown = capsys.readouterr().out
    assert stop.value.code == 0 and shown.startswith("# usage: python -m seer.evaluate")
    assert "min_hold: 1" in shown and "# the dataset folder" in shown
    with pytest.raises(SystemExit):
        tool_config(SEER_TOOLS, "evaluate", ["--cfg", "data=d", "threshold=0.8"])
    assert "threshold: 0.8" in capsys.readouterr().out


def test_an_entry_points_help_documents_its_keys_and_its_own_groups(capsys):
    """The ``hydra.main`` entry points' ``--help`` is their yaml with its comments, and the
    groups they compose, not Hydra's bare values with every group of the folder."""
    with pytest.raises(SystemExit) as stop:
        checked(str(CONF_DIR), "generate", ["--help"])
    shown = capsys.readouterr().out
    assert stop.value.code == 0 and shown.startswith("# python -m maya_mj.generate")
    assert "scale: 1.0                 # 1: the paper's sizes" in shown
    assert "#   dataset: A, B, C, D" in shown and "tools:" not in shown
    with pytest.raises(SystemExit):
        checked(str(SEER_CONF_DIR), "train", ["-h"])
    assert "#   experiment: datasetA_gru," in capsys.readouterr().out  # named as +experiment=


def test_a_dashed_key_with_a_value_is_told_its_spelling():
    with pytest.raises(UsageError, match=r"--model=m.pt: options are KEY=VALUE, without dashes"):
        tool_config(SEER_TOOLS, "evaluate", ["--model=m.pt", "data=d"])


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["dataset=A", "--scale=0.1"],
         "error: --scale=0.1: options are KEY=VALUE, without dashes (scale=0.1)"),
        (["--scal"], "error: --scal: options are KEY=VALUE (did you mean scal=...?)"),
        (["--out-dir=x"], "error: --out-dir=x: options are KEY=VALUE, without dashes (out_dir=x)"),
    ],
)  # fmt: skip
def test_a_dashed_option_to_a_hydra_entry_point_is_told_its_spelling(argv, message, capsys):
    """Hydra's own parser answers ``--scale=0.1`` with a lexer error that names neither the
    option nor the fix."""
    with pytest.raises(SystemExit) as stop:
        checked(str(CONF_DIR), "generate", argv)
    assert stop.value.code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(message), lines


def test_hydras_run_modes_pass_the_dashed_check():
    checked(str(SEER_CONF_DIR), "train", ["-m", "+experiment=datasetA_lstm", "seed=0,1"])


def test_the_importers_yaml_holds_the_labelling_rules_defaults():
    from dataclasses import asdict

    from maya_mj.realdata.labels import LabelRules

    cfg = tool_config(TOOLS_DIR, "dataset_import", ["src", "out=o"], positional="source")
    assert dict(cfg.labels) == asdict(LabelRules())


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
        ["maya_mj.dataset", "verify", "data/A", "repiar=true"],
        ["maya_mj.bridge.report", "pictres=false"],
        ["seer.real_traffic", "models=A:a.pt", "data=M:m", "abuot=x"],
        ["seer.sweep_report", "multirun", "sweeps=x"],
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


@pytest.mark.parametrize(
    ("command", "message"),
    [
        (
            ["maya_mj", "lane_width=wide", "duration=1"],
            "error: lane_width='wide': must be a number",
        ),
        (
            ["maya_mj", "traffic.vehicles=many", "duration=1"],
            "error: traffic.vehicles='many': must be a whole number",
        ),
        (
            ["maya_mj", "traffic.density=-5", "duration=1"],
            "error: traffic.density=-5 must be in (0, 1000)",
        ),
        (
            ["maya_mj.vehicle.testdrive", "vehicle=car", "maneuver=nope"],
            "error: maneuver='nope' is not one of all, accel",
        ),
    ],
)
def test_a_value_out_of_range_or_of_the_wrong_kind_is_one_line_and_exit_2(
    command, message, tmp_path
):
    out = subprocess.run(
        [sys.executable, "-m", *command], capture_output=True, text=True, cwd=tmp_path, timeout=300
    )
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(message), lines


def test_the_papers_spellings_become_hydra_overrides():
    from maya_mj.__main__ import paper_spellings, top_level_options

    known = top_level_options()
    assert {"log_frequency", "dump_png", "num_lane_left", "intersections_x", "scene"} <= known
    argv = ["-batchmode", "--log_frequency", "20", "--seed=-1", "--traction", "-0.5", "--cfg",
            "job", "scene=urban", "--start_position", "[1,2,3]", "-nographics", "-m"]  # fmt: skip
    assert paper_spellings(argv, known) == [
        "batchmode=true", "log_frequency=20", "seed=-1", "traction=-0.5", "--cfg", "job",
        "scene=urban", "start_position=[1,2,3]", "nographics=true", "-m",
    ]  # fmt: skip
    with pytest.raises(UsageError, match=r"^--log_frequency: needs a value"):
        paper_spellings(["--log_frequency", "-batchmode"], known)
    with pytest.raises(UsageError, match=r"^--log_frequency: needs a value"):
        paper_spellings(["--log_frequency", "duration=1"], known)
    with pytest.raises(UsageError, match=r"^--log_frequncy: not an option; did you mean --log_fr"):
        paper_spellings(["--log_frequncy=5"], known)


def _maya(*argv: str, cwd) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "maya_mj", "progress=false", *argv],
        capture_output=True, text=True, cwd=cwd, timeout=300,
    )  # fmt: skip


def test_a_batch_run_in_the_papers_spellings_reads_out_and_dumps_at_their_rates(tmp_path):
    argv = ["-batchmode", "-nographics", "--log_frequency", "50", "--dump_lidar", "true",
            "--dump_lidar_frequency=100", "--scene=urban", "duration=2"]  # fmt: skip
    out = _maya(*argv, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    summary = json.loads(out.stdout.strip().splitlines()[-1])
    assert summary["scene"] == "urban" and summary["vehicles"] == summary["vehicles_seen"]
    readouts = sum(summary["readouts_by_intent"].values())
    assert readouts == summary["vehicles"] * 4, "every 0.5 s for 2 s, not every 0.2 s"
    assert summary["dumped_files"] == 2, "batch mode keeps the dumps: a scan every 1 s"
    assert len(list((tmp_path / "dumps" / "lidar").glob("*.npz"))) == 2


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--foo", "1"], "error: --foo: not an option"),
        (["-batchmod"], "error: -batchmod: not an option; did you mean -batchmode?"),
        (["--log_frequency"], "error: --log_frequency: needs a value"),
        (["-batchmode", "realtime=true"], "error: realtime=true: batchmode=true runs as fast"),
        (["batchmode=yes"], "error: batchmode='yes': must be true or false"),
        (["realtime=true", "realtime_factor=0"], "error: realtime_factor=0: must be a positive"),
        (["realtime_factor=4"], "error: realtime_factor=4 paces realtime=true, which is not"),
    ],
)
def test_a_dashed_word_that_names_no_option_is_one_line_and_exit_2(argv, message, tmp_path):
    out = _maya(*argv, "duration=1", "nographics=true", cwd=tmp_path)
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(message), lines
    assert not list(tmp_path.iterdir()), "nothing is written"


def test_the_test_drives_help_names_every_manoeuvre():
    from maya_mj.vehicle.testdrive import MANEUVERS

    words = set(re.findall(r"\w+", (CONF_DIR / "testdrive.yaml").read_text()))
    assert [m for m in MANEUVERS if m not in words] == []
