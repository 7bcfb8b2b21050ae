"""Export and inference: TorchScript and ONNX agree with the trained network, the model
keeps its contract, streams of frames work per vehicle, and C++ gives Python's numbers."""

from __future__ import annotations

import copy
import json
import re
import shutil
import subprocess
import warnings
import zipfile
from pathlib import Path

import numpy as np
import onnxruntime as ort
import pytest
import torch
from repository import ROOT
from seer_data import tiny_dataset
from test_seer import compose_train

from seer.contract import quiet_jit
from seer.evaluate import evaluate_checkpoint, evaluate_exported, table_markdown
from seer.evaluate import main as evaluate_main
from seer.export import (
    SHARED_META,
    SeerModelError,
    ensemble,
    export,
    load_checkpoint,
    with_prior,
)
from seer.export import main as export_main
from seer.infer import Predictor, StreamingPredictor, load_model
from seer.infer import main as infer_main
from seer.model import SeerEnsemble
from seer.train import train


@pytest.fixture(scope="module")
def trained(data_root, tmp_path_factory):
    """A briefly trained LSTM on the tiny dataset A, exported to TorchScript and ONNX."""
    root = tiny_dataset(data_root, "A")
    run_dir = tmp_path_factory.mktemp("export_run")
    cfg = compose_train(
        root,
        run_dir,
        "+experiment=datasetA_lstm",
        "trainer.max_epochs=2",
        "logger=csv",
        "trainer.enable_progress_bar=false",
        "evaluate=false",
    )
    cfg.run_dir = str(run_dir)
    train(cfg)
    ckpt = run_dir / "checkpoints" / "best.ckpt"
    out = run_dir / "model.pt"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        written = export(ckpt, out, "onnx")
    net, meta = with_prior(*load_checkpoint(ckpt))  # the exported model's eager twin
    return {
        "ckpt": ckpt,
        "meta": meta,
        "model": out,
        "onnx": written[1],
        "net": net,
        "data": Path(root) / "A",
        "warnings": caught,
    }


def grid_windows(batch: int, time: int, seed: int) -> torch.Tensor:
    """Raw (s, d, heading) windows on a 1/1024 grid: sums with integer offsets are exact in
    float32, so that an offset's effect can be asserted bit for bit."""
    g = torch.Generator().manual_seed(seed)
    s = 200.0 + torch.cumsum(torch.rand(batch, time, generator=g) * 6.0, 1)
    d = torch.randn(batch, time, generator=g).cumsum(1) * 0.2
    heading = torch.randn(batch, time, generator=g) * 0.05
    return (torch.stack([s, d, heading], -1) * 1024).round() / 1024


def test_meta_json_sits_inside_the_archive(trained):
    with zipfile.ZipFile(trained["model"]) as archive:
        names = [n for n in archive.namelist() if n.endswith("extra/meta.json")]
        assert names, "meta.json is one of the archive's extra files"
        meta = json.loads(archive.read(names[0]))
    assert meta["features"] == ["s", "d", "heading"]
    assert meta["classes"] == [
        "lane_keep",
        "change_lane_right",
        "change_lane_left",
        "decelerate",
        "accelerate",
    ]
    assert meta["seq_len"] == 12 and meta["rate_hz"] == 5.0
    assert meta["config"]["model"]["cell"] == "lstm"


@pytest.mark.parametrize("batch,time", [(1, 1), (1, 12), (10, 12), (33, 7), (4, 40)])
def test_eager_torchscript_and_onnx_agree(trained, batch, time):
    x = grid_windows(batch, time, seed=batch * 1000 + time)
    with torch.no_grad():
        eager = trained["net"](x).numpy()
    scripted = Predictor(trained["model"]).logits(x).numpy()
    session = ort.InferenceSession(str(trained["onnx"]), providers=["CPUExecutionProvider"])
    onnx_out = session.run(None, {"x": x.numpy()})[0]
    assert scripted.shape == eager.shape == onnx_out.shape == (batch, time, 5)
    np.testing.assert_allclose(scripted, eager, atol=1e-5, rtol=0)
    np.testing.assert_allclose(onnx_out, eager, atol=1e-5, rtol=0)


def test_onnx_is_dynamic_in_batch_and_time_all_the_way_through(trained, capfd):
    """No shape the graph declares holds the export example's length, so the runtime runs
    any T without a warning (it warned at every T but 5)."""
    import onnx

    graph = onnx.load(str(trained["onnx"])).graph

    def dims(value) -> list:
        return [d.dim_param or d.dim_value for d in value.type.tensor_type.shape.dim]

    assert dims(graph.input[0])[:2] == dims(graph.output[0])[:2] == ["batch", "time"]
    batched = [dims(v) for v in graph.value_info if dims(v)[:1] == ["batch"]]
    sequences = [d for d in batched if len(d) == 3]
    assert len(sequences) > 5, "the intermediate sequences are declared"
    assert all(isinstance(d[1], str) for d in sequences), "a time axis fixed at a length"
    options = ort.SessionOptions()
    options.log_severity_level = 1  # info and worse: nothing may show at warning level
    session = ort.InferenceSession(str(trained["onnx"]), options, ["CPUExecutionProvider"])
    capfd.readouterr()
    for time in (1, 3, 5, 8, 12, 50):
        session.run(None, {"x": grid_windows(2, time, seed=time).numpy()})
    assert "VerifyOutputSizes" not in capfd.readouterr().err


def test_onnx_carries_the_same_meta(trained):
    import onnx

    props = {p.key: p.value for p in onnx.load(str(trained["onnx"])).metadata_props}
    _, meta = load_model(trained["model"])
    assert json.loads(props["meta.json"]) == meta


def test_offsets_in_s_and_d_change_nothing(trained):
    model, _ = load_model(trained["model"])
    x = grid_windows(16, 12, seed=7)
    shifted = x.clone()
    shifted[..., 0] += 4096.0
    shifted[..., 1] -= 13.0
    with torch.no_grad():
        assert torch.equal(model(x), model(shifted))
        moved = x.clone()
        moved[:, 6:, 1] += 1.0  # a real lateral move is not an offset: it does change them
        assert not torch.equal(model(x), model(moved))


def test_a_wrong_feature_count_is_a_clear_error(trained):
    predictor = Predictor(trained["model"])
    with pytest.raises(ValueError, match=r"3 features: s, d, heading.*\[2, 12, 4\]"):
        predictor(torch.zeros(2, 12, 4))
    model, _ = load_model(trained["model"])
    with pytest.raises(Exception, match="3 features"):
        model(torch.zeros(2, 12, 2))


def test_files_that_are_not_seer_models_are_refused(trained, tmp_path):
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"\x00not a model at all" * 10)
    with pytest.raises(SeerModelError, match="not a TorchScript archive"):
        Predictor(junk)
    bare = tmp_path / "bare.pt"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        torch.jit.save(torch.jit.script(torch.nn.Linear(3, 5)), str(bare))
    with pytest.raises(SeerModelError, match="without meta.json"):
        Predictor(bare)
    with pytest.raises(FileNotFoundError, match="no such model"):
        Predictor(tmp_path / "missing.pt")
    assert evaluate_main([f"model={junk}", f"data={trained['data']}"]) == 2
    assert export_main([f"ckpt={junk}", f"out={tmp_path / 'x.pt'}"]) == 2
    assert not (tmp_path / "x.pt").exists(), "a failed export leaves no file behind"


def damage_weights(model: Path, damaged: Path) -> Path:
    """A copy of ``model`` with 64 bytes flipped inside its largest weight tensor (the
    archive's stored entries keep no checksum of their own that the reader checks)."""
    data = bytearray(model.read_bytes())
    with zipfile.ZipFile(model) as archive:
        storage = max(
            (i for i in archive.infolist() if "/data/" in i.filename), key=lambda i: i.file_size
        )
    # The entry's data follows its local header (30 bytes, the name and the extra field).
    name_length, extra_length = np.frombuffer(data, "<u2", 2, storage.header_offset + 26)
    start = storage.header_offset + 30 + int(name_length) + int(extra_length)
    for k in range(start + 8, start + 8 + 64):
        data[k] ^= 0x5A
    damaged.write_bytes(bytes(data))
    return damaged


def test_a_model_with_damaged_weights_is_refused(trained, tmp_path):
    """Bytes flipped inside a weight tensor of the archive: the checksum in meta.json
    catches what the archive's own reader does not."""
    _, meta = load_model(trained["model"])
    assert len(meta["weights_sha256"]) == 64
    damaged = damage_weights(trained["model"], tmp_path / "damaged.pt")
    with pytest.raises(SeerModelError, match="weights differ from meta.json's weights_sha256"):
        load_model(damaged)
    assert evaluate_main([f"model={damaged}", f"data={trained['data']}"]) == 2


class _Payload:
    """A pickle that runs code when unpickled."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (Path.touch, (self.marker,))


def test_a_crafted_checkpoint_is_refused_without_running_its_code(trained, tmp_path):
    marker = tmp_path / "ran"
    crafted = tmp_path / "checkpoints" / "last.ckpt"
    crafted.parent.mkdir()
    state = torch.load(trained["ckpt"], weights_only=True)
    state["hyper_parameters"]["payload"] = _Payload(marker)
    torch.save(state, crafted)
    with pytest.raises(SeerModelError, match="not a checkpoint that a weights-only load accepts"):
        load_checkpoint(crafted)
    assert export_main([f"ckpt={crafted}", f"out={tmp_path / 'x.pt'}"]) == 2
    assert not marker.exists(), "the payload never ran"


def test_export_and_loading_keep_torch_jit_warnings_out_of_sight(trained, tmp_path):
    jit_warnings = [w for w in trained["warnings"] if "torch.jit" in str(w.message)]
    assert not jit_warnings
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        Predictor(trained["model"])(grid_windows(2, 12, seed=1))
    assert not [w for w in caught if "jit" in str(w.message)]


def test_predictor_returns_probabilities_and_the_majority_vote(trained):
    x = grid_windows(8, 12, seed=3)
    result = Predictor(trained["model"])(x)
    assert result.probabilities.shape == (8, 12, 5)
    np.testing.assert_allclose(result.probabilities.sum(-1), 1.0, atol=1e-5)
    frames = result.frame_intent
    for b in range(8):
        counts = np.bincount(frames[b], minlength=5)
        assert result.intent[b] == int(np.argmax(counts))
    assert result.intent_names[0] in result.classes


def test_streaming_predictor_follows_each_vehicle_over_its_last_frames(trained):
    predictor = Predictor(trained["model"])
    stream = StreamingPredictor(predictor, window=12)
    tracks = {uid: grid_windows(1, 30, seed=uid)[0] for uid in (5, 9, 11)}
    for t in range(30):
        ids = [5, 9] if t < 20 else [5, 11]  # 9 leaves at 20; 11 arrives at 20
        state = stream.update(ids, np.stack([tracks[uid][t].numpy() for uid in ids]))
        for k, uid in enumerate(ids):
            start = 0 if uid != 11 else 20
            seen = t - start + 1
            window = tracks[uid][max(start, t - 11) : t + 1][None]
            expected = predictor(window)
            assert state.frames[k] == min(seen, 12)
            assert state.intent[k] == expected.intent[0], (uid, t)
            np.testing.assert_allclose(
                state.probabilities[k], expected.probabilities[0, -1], atol=1e-6
            )
    assert sorted(stream.vehicles) == [5, 11], "a vehicle missing from a frame is forgotten"
    state = stream.update([9], tracks[9][:1].numpy())
    assert state.frames[0] == 1, "a returning id starts empty"
    with pytest.raises(ValueError, match="twice"):
        stream.update([1, 1], np.zeros((2, 3)))
    with pytest.raises(ValueError, match="3 features"):
        stream.update([1], np.zeros((1, 4)))


def test_a_streaming_predictors_thread_count_is_its_own(trained):
    """``threads=1`` holds for the predictor's calls; the host process's count stays."""
    host = torch.get_num_threads()
    torch.set_num_threads(2)  # not 1, or the test could not tell
    try:
        before = torch.get_num_threads()
        seen = []

        class Watching(Predictor):
            def __call__(self, x):
                seen.append(torch.get_num_threads())
                return super().__call__(x)

        stream = StreamingPredictor(Watching(trained["model"]), threads=1)
        assert torch.get_num_threads() == before
        stream.update([1, 2], np.zeros((2, 3)))
        assert seen and set(seen) == {1}
        assert torch.get_num_threads() == before
        with pytest.raises(ValueError, match="threads=0"):
            StreamingPredictor(trained["model"], threads=0)
    finally:
        torch.set_num_threads(host)


def test_streaming_predictor_grows_with_the_traffic(trained):
    stream = StreamingPredictor(trained["model"])
    ids = list(range(100))
    state = stream.update(ids, np.zeros((100, 3)))
    assert len(stream) == 100 and len(state.intent) == 100
    assert stream.update([], np.zeros((0, 3))).intent.shape == (0,)
    assert len(stream) == 0


def test_the_export_takes_the_training_sets_sampling_out_of_the_logits(trained, tmp_path):
    """The training set oversamples lane changes (by their rarity): the exported logits are
    the trained ones plus log(recorded / sampled) per class, which calls lane changes less
    readily; prior=sampled keeps them as trained."""
    manifest = json.loads((trained["data"] / "manifest.json").read_text())["splits"]["train"]
    changes = ("change_lane_left", "change_lane_right")

    def lane_change_share(column: str) -> float:
        counts = manifest[column]
        return sum(counts.get(c, 0) for c in changes) / sum(counts.values())

    assert lane_change_share("frames_by_intent_in_sequences") > lane_change_share(
        "frames_by_intent_recorded"
    )
    prior = trained["meta"]["prior"]
    assert prior["for"] == "recorded" and prior["from"] == "checkpoint"
    shift = dict(zip(trained["meta"]["classes"], prior["shift"], strict=True))
    # Oversampled as a group, the lane changes are called less readily: the shift of the
    # more oversampled direction lies below lane keeping's. (In a set this small, the
    # other direction's few windows may fall either side of its recorded share.)
    assert min(shift[c] for c in changes) < shift["lane_keep"]
    as_trained = export(trained["ckpt"], tmp_path / "sampled.pt", prior="sampled")[0]
    x = grid_windows(8, 12, seed=3)
    with torch.no_grad():
        recorded = Predictor(trained["model"]).logits(x)
        sampled = Predictor(as_trained).logits(x)
        raw = load_checkpoint(trained["ckpt"])[0](x)
    np.testing.assert_allclose(sampled.numpy(), raw.numpy(), atol=1e-5, rtol=0)
    np.testing.assert_allclose(
        (recorded - sampled).numpy(), np.broadcast_to(prior["shift"], x.shape[:2] + (5,)), atol=1e-5
    )
    assert load_model(as_trained)[1]["prior"] == {"for": "sampled", "shift": [0.0] * 5}
    with pytest.raises(ValueError, match="prior='as_is' must be one of recorded, sampled"):
        export(trained["ckpt"], tmp_path / "x.pt", prior="as_is")


def test_a_checkpoint_without_frequencies_takes_them_from_its_training_set(trained, capsys):
    net, meta = load_checkpoint(trained["ckpt"])
    old = {k: v for k, v in meta.items() if k != "class_frequencies"}
    kept, kept_meta = with_prior(net, old)
    assert kept is net and kept_meta["prior"]["for"] == "sampled"
    assert "holds no class frequencies" in capsys.readouterr().err
    again, again_meta = with_prior(net, old, priors_from=trained["data"])
    assert again_meta["prior"]["shift"] == pytest.approx(trained["meta"]["prior"]["shift"])
    assert again_meta["prior"]["from"] == str(trained["data"])


def test_an_ensemble_gives_the_mean_of_its_members_probabilities(trained):
    """Two different members: the softmax of the ensemble's logits is the average of theirs,
    frame by frame, and it keeps the contract (any B and T, offsets in s and d ignored)."""
    first = trained["net"]
    second = copy.deepcopy(first)
    with torch.no_grad():
        second.head.bias += torch.tensor([1.5, -0.5, 0.25, 0.0, -1.0])
        second.rnn.weight_hh_l0.mul_(0.5)
    both = SeerEnsemble([first, second]).eval()
    x = grid_windows(6, 9, seed=4)
    with torch.no_grad():
        mean = (first(x).softmax(-1) + second(x).softmax(-1)) / 2
        got = both(x).softmax(-1)
        assert not torch.allclose(first(x).softmax(-1), mean, atol=1e-3)
        np.testing.assert_allclose(got.numpy(), mean.numpy(), atol=1e-6, rtol=0)
        # The logits are the log of that mean, not merely proportional to it.
        np.testing.assert_allclose(both(x).exp().numpy(), mean.numpy(), atol=1e-6, rtol=0)
        with quiet_jit():
            scripted = torch.jit.script(both)
        np.testing.assert_allclose(scripted(x + 512.0 * torch.tensor([1.0, 1.0, 0.0])).numpy(),
                                   both(x).numpy(), atol=1e-5, rtol=0)  # fmt: skip
        assert scripted(x[:1, :1]).shape == (1, 1, 5)
    with pytest.raises(ValueError, match="at least two members"):
        SeerEnsemble([first])


def another_training(ckpt: Path, out: Path, seed: int, **data) -> Path:
    """A copy of checkpoint ``ckpt`` as if trained with ``seed`` (its head's weights moved,
    so that it predicts otherwise), and on other ``data`` settings where given."""
    state = torch.load(ckpt, map_location="cpu", weights_only=True)
    with torch.no_grad():
        state["state_dict"]["net.head.bias"] += torch.tensor([1.0, -0.5, 0.5, 0.0, -1.0])
        state["state_dict"]["net.head.weight"].mul_(0.7)
    config = state["hyper_parameters"]["config"]
    config["seed"] = seed
    config["data"] = {**config["data"], **data}
    out.parent.mkdir(parents=True, exist_ok=True)
    torch.save(state, out)
    return out


def test_checkpoints_export_as_one_ensemble(trained, tmp_path, capsys):
    """``ckpt=a,b`` writes one archive under the same contract, naming its members, whose
    probabilities are the mean of the members' exported alone, each with its prior;
    members of other features are refused, by checkpoint."""
    first = trained["ckpt"]
    second = another_training(first, tmp_path / "seed 1, moved" / "best.ckpt", seed=1)
    alone = export(second, tmp_path / "second.pt")[0]
    out = tmp_path / "ensemble.pt"
    assert export_main([f"ckpt=[{first},'{second}']", f"out={out}"]) == 0
    model, meta = load_model(out)
    assert meta["ensemble"] == {"checkpoints": [str(first), str(second)], "seeds": [0, 1]}
    assert meta["prior"] == trained["meta"]["prior"]
    assert {k: meta[k] for k in SHARED_META} == {k: trained["meta"][k] for k in SHARED_META}
    x = grid_windows(5, 12, seed=5)
    one, two = Predictor(trained["model"])(x).probabilities, Predictor(alone)(x).probabilities
    assert np.abs(one - two).max() > 0.05
    np.testing.assert_allclose(Predictor(out)(x).probabilities, (one + two) / 2, atol=1e-6)
    # A path with a comma in it, given alone, is one checkpoint.
    assert export_main([f"ckpt={second}", f"out={tmp_path / 'comma.pt'}"]) == 0
    other = {**trained["meta"], "features": ["s", "d", "lane_offset"]}
    with pytest.raises(ValueError, match=r"ckpt=b\.ckpt: its features .* not the first"):
        ensemble([(trained["net"], trained["meta"]), (trained["net"], other)], ["a.ckpt", "b.ckpt"])


@pytest.mark.parametrize(
    ("ckpt", "message"),
    [
        ("{a},{a}", "given more than once"),
        ("{a},", "item 2 of .* is empty"),
        ("", "item 1 of '' is empty"),
        ("{a},{town}", r"its training data .* not the first checkpoint's"),
        ("{a},{gone}", "no such checkpoint"),
    ],
)
def test_an_ensemble_of_unlike_or_missing_checkpoints_is_refused(
    trained, tmp_path, capsys, ckpt, message
):
    """Each refusal is one line naming the checkpoint or item, and writes nothing."""
    town = another_training(trained["ckpt"], tmp_path / "town.ckpt", seed=1, name="C")
    line = ckpt.format(a=trained["ckpt"], town=town, gone=tmp_path / "gone.ckpt")
    out = tmp_path / "none.pt"
    assert export_main([f"ckpt={line}", f"out={out}"]) == 2
    error = capsys.readouterr().err
    assert error.count("\n") == 1 and re.search(message, error), error
    assert not out.exists()


def test_infer_prints_the_evaluation_table_of_the_exported_model(trained, capsys, tmp_path):
    from_ckpt = evaluate_checkpoint(trained["ckpt"], trained["data"])
    as_trained = export(trained["ckpt"], tmp_path / "sampled.pt", prior="sampled")[0]
    from_export = evaluate_exported(as_trained, trained["data"])
    assert from_export["confusion"] == from_ckpt["confusion"]
    assert evaluate_main([f"model={as_trained}", f"data={trained['data']}"]) == 0
    out = capsys.readouterr().out
    title = f"{trained['data']} (test)"
    assert out.startswith(table_markdown({"lstm": from_ckpt}, title))
    assert from_export["events"] == from_ckpt["events"]


def test_the_infer_command_runs_a_saved_batch_as_the_cpp_program_does(trained, tmp_path, capsys):
    x = grid_windows(4, 12, seed=5)
    torch.save(x, tmp_path / "in.pt")
    out = tmp_path / "logits.pt"
    assert (
        infer_main([f"model={trained['model']}", f"input={tmp_path / 'in.pt'}", f"out={out}"]) == 0
    )
    expected = Predictor(trained["model"])(x)
    lines = capsys.readouterr().out.strip().splitlines()
    assert [line.split()[1] for line in lines] == expected.intent_names
    np.testing.assert_array_equal(torch.load(out).numpy(), Predictor(trained["model"]).logits(x))
    torch.save(x[..., :2], tmp_path / "narrow.pt")
    torch.save(torch.full_like(x, float("nan")), tmp_path / "nan.pt")
    for given, why in (
        (tmp_path / "narrow.pt", "expected windows of shape (batch >= 1, time >= 1, 3 features"),
        (tmp_path / "nan.pt", "holds nan or infinite values"),  # not a confident lane keep
        (trained["model"], "an exported model, not a tensor"),
        (tmp_path / "none.pt", "no such file"),
    ):
        assert infer_main([f"model={trained['model']}", f"input={given}"]) == 2
        assert f"input={given}: {why}" in capsys.readouterr().err


def test_a_checkpoint_and_an_exported_model_given_for_each_other_are_named(trained, capsys):
    data = f"data={trained['data']}"
    assert evaluate_main([f"model={trained['onnx']}", data]) == 2
    assert "an ONNX file; this takes the TorchScript archive" in capsys.readouterr().err
    assert evaluate_main([f"model={trained['ckpt']}", data]) == 2
    assert "a training checkpoint, not an exported model" in capsys.readouterr().err
    assert evaluate_main([f"ckpt={trained['model']}", data]) == 2
    assert "an exported model, not a training checkpoint" in capsys.readouterr().err
    assert export_main([f"ckpt={trained['model']}", f"out={trained['model']}.again"]) == 2
    assert "an exported model, not a training checkpoint" in capsys.readouterr().err
    assert export_main([f"ckpt={trained['ckpt']}", f"out={trained['data']}"]) == 2
    assert "is a folder" in capsys.readouterr().err


def test_scoring_refuses_an_output_it_cannot_write_and_sampled_windows_before_any_work(
    trained, tmp_path, capsys
):
    from seer.real_traffic import main as real_traffic_main

    model, data = f"model={trained['model']}", f"data={trained['data']}"
    assert evaluate_main([model, data, f"out={tmp_path}"]) == 2
    assert f"out={tmp_path}: is a folder" in capsys.readouterr().err
    assert evaluate_main([model, data, f"out={tmp_path / 'e.json'}"]) == 0
    assert "No lane-change event scores: its windows were sampled" in capsys.readouterr().out
    # Event scores of windows sampled from tracks would be of pieces, not of lane changes.
    report = tmp_path / "report"
    given = [f"models=A:{trained['model']}", f"data=GEN:{trained['data']}", f"out={report}"]
    assert real_traffic_main(given) == 2
    assert "data=GEN:" in (err := capsys.readouterr().err) and "were sampled" in err
    assert not report.exists()


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("cmake") is None, reason="needs cmake and a C++17 compiler")
def test_cpp_program_matches_python(trained, tmp_path):
    build = tmp_path / "build"
    prefix = torch.utils.cmake_prefix_path
    subprocess.run(
        ["cmake", "-S", str(ROOT / "cpp"), "-B", str(build), f"-DCMAKE_PREFIX_PATH={prefix}"],
        check=True,
        capture_output=True,
    )
    subprocess.run(["cmake", "--build", str(build), "-j2"], check=True, capture_output=True)
    x = grid_windows(10, 12, seed=11)
    torch.save(x, tmp_path / "in.pt")
    run = subprocess.run(
        [
            str(build / "seer_infer"),
            str(trained["model"]),
            str(tmp_path / "in.pt"),
            "--out",
            str(tmp_path / "out.pt"),
            "--threads",
            "1",
        ],
        check=True,
        capture_output=True,
        text=True,
    )
    logits = torch.load(tmp_path / "out.pt")
    expected = Predictor(trained["model"])(x)
    np.testing.assert_allclose(logits.numpy(), Predictor(trained["model"]).logits(x), atol=1e-5)
    lines = run.stdout.strip().splitlines()
    assert [line.split()[1] for line in lines] == expected.intent_names
    refused = subprocess.run(
        [str(build / "seer_infer"), str(tmp_path / "in.pt"), str(tmp_path / "in.pt")],
        capture_output=True,
        text=True,
    )
    assert refused.returncode == 2 and "not a TorchScript archive" in refused.stderr
    damaged = damage_weights(trained["model"], tmp_path / "damaged.pt")
    refused = subprocess.run(
        [str(build / "seer_infer"), str(damaged), str(tmp_path / "in.pt")],
        capture_output=True,
        text=True,
    )
    assert refused.returncode == 2 and "differ from meta.json's weights_sha256" in refused.stderr
    assert refused.stdout == "", "a damaged model predicts nothing"


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")
def test_cuda_predictors_match_the_cpu(trained):
    cpu = Predictor(trained["model"])
    x = grid_windows(10, 12, seed=5)
    expected = cpu.logits(x).numpy()
    plain = Predictor(trained["model"], "cuda")
    np.testing.assert_allclose(plain.logits(x).cpu().numpy(), expected, atol=1e-4)
    graphed = Predictor(trained["model"], "cuda", cuda_graph=True)
    for _ in range(3):  # replays of the captured graph, new data each time
        x = grid_windows(10, 12, seed=int(torch.randint(0, 1000, ()).item()))
        np.testing.assert_allclose(
            graphed.logits(x).cpu().numpy(), cpu.logits(x).numpy(), atol=1e-4
        )
    stream = StreamingPredictor(plain)
    track = grid_windows(3, 12, seed=9)
    for t in range(12):
        state = stream.update([1, 2, 3], track[:, t].numpy())
    np.testing.assert_array_equal(state.intent, cpu(track).intent)
