"""The drift-response probe: windows of a steady drift on a straight lane, in the features'
schema units, and the probability of the lane change toward the drift, read per side."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import torch

from seer.contract import quiet_jit
from seer.drift_response import drift_response, drift_windows, main

CLASSES = ["lane_keep", "change_lane_right", "change_lane_left", "decelerate", "accelerate"]


def test_a_drift_window_moves_along_at_the_speed_and_across_at_the_drift():
    x = drift_windows(["s", "lane_offset", "d", "heading", "speed"], 12, 5.0, 10.0, -0.3)
    assert x.shape == (1, 12, 5)
    s, offset, d, heading, speed = x[0].T
    np.testing.assert_allclose(np.diff(s), 2.0)  # 10 m/s at 5 Hz
    np.testing.assert_allclose(d, -0.3 * np.arange(12) / 5.0)  # to the right: d falls
    np.testing.assert_allclose(offset, d)  # from the lane's centre
    assert heading[0] == pytest.approx(math.atan2(-0.3, 10.0)) and speed[0] > 10.0
    with pytest.raises(ValueError, match=r"\['signal_left'\]"):
        drift_windows(["s", "signal_left"], 12, 5.0, 10.0, 0.3)


def test_each_side_reads_the_lane_change_toward_its_drift():
    """A detector that calls every rightward drift a change to the right and nothing else
    scores 1 to the right and 0 to the left, at every speed and drift."""

    def right_only(x: np.ndarray) -> np.ndarray:
        moving_right = x[0, -1, 1] < x[0, 0, 1]  # d, the features' second
        p = np.zeros((1, x.shape[1], len(CLASSES)))
        p[0, :, 1 if moving_right else 0] = 1.0
        return p

    response = drift_response(right_only, ["s", "d"], CLASSES, 12, 5.0, [3, 20], [0.2, 0.5])
    assert response["right"] == {"0.2": [1.0, 1.0], "0.5": [1.0, 1.0]}
    assert response["left"] == {"0.2": [0.0, 0.0], "0.5": [0.0, 0.0]}
    with pytest.raises(ValueError, match="lack"):
        drift_response(right_only, ["s", "d"], CLASSES[:2], 12, 5.0, [3], [0.2])


class LateralRule(torch.nn.Module):
    """The exported-model contract's forward: logits at every frame, here a lane change
    toward any lateral motion faster than 0.25 m/s (d, the second feature, at 5 Hz)."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        rate = (x[:, -1, 1] - x[:, 0, 1]) / ((x.shape[1] - 1) / 5.0)
        logits = torch.zeros(x.shape[0], x.shape[1], 5)
        logits[:, :, 2] = 50.0 * (rate - 0.25)
        logits[:, :, 1] = 50.0 * (-rate - 0.25)
        return logits


def test_the_command_line_measures_an_exported_model(tmp_path, capsys):
    model = tmp_path / "model.pt"
    meta = {"features": ["s", "d", "lane_offset"], "classes": CLASSES, "rate_hz": 5.0,
            "seq_len": 12, "config": {}}  # fmt: skip
    with quiet_jit():  # TorchScript is the exported contract; torch 2.13 says it is deprecated
        scripted = torch.jit.script(LateralRule())
        torch.jit.save(scripted, str(model), _extra_files={"meta.json": json.dumps(meta)})
    out, report = tmp_path / "drift.png", tmp_path / "drift.json"
    argv = [f"model={model}", f"out={out}", f"json={report}", "speeds=[5,25]", "drifts=[0.1,0.5]"]
    assert main(argv) == 0
    response = json.loads(report.read_text())["response"]
    for side in ("left", "right"):  # the rule is symmetric, and blind to the speed
        assert response[side]["0.1"] == pytest.approx([0.0, 0.0], abs=0.01)
        assert response[side]["0.5"] == pytest.approx([1.0, 1.0], abs=0.01)
    assert out.read_bytes()[:4] == b"\x89PNG"
    assert "0.50  right" in capsys.readouterr().out
    assert main([f"model={model}", "speeds=[fast]"]) == 2
    assert "speeds=" in capsys.readouterr().err
    assert main([f"model={tmp_path / 'none.pt'}"]) == 2
    assert "no such model file" in capsys.readouterr().err
