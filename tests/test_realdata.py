"""Real recordings in: CommonRoad files the tests write themselves import with the expected
features and labels, windows of one recording stitch, and bad files get named errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("commonroad")

from commonroad_files import (  # noqa: E402
    LANE_WIDTH,
    Vehicle,
    quintic_lane_change,
    straight_vehicle,
    write_scenario,
)

from maya_mj.dataset import main as dataset_main  # noqa: E402
from maya_mj.realdata.importer import ImportConfig, import_commonroad  # noqa: E402
from maya_mj.realdata.labels import LabelRules, label_track  # noqa: E402
from maya_mj.realdata.scenario import (  # noqa: E402
    Lanelet,
    ScenarioError,
    _contracted,
    read_scenario,
)
from maya_mj.record.dataset import read_split, verify  # noqa: E402
from maya_mj.record.schema import INTENT_NAMES  # noqa: E402

LEFT = INTENT_NAMES.index("change_lane_left")
RIGHT = INTENT_NAMES.index("change_lane_right")
CHANGE_START, CHANGE_SECONDS = 6.0, 5.0


def tracks(folder) -> dict[int, dict[str, np.ndarray]]:
    """Each vehicle's frames put back together from its stride-1 windows (both splits)."""
    out = {}
    manifest = json.loads((folder / "manifest.json").read_text())
    for split in manifest["splits"]:
        data = read_split(folder, split)
        order = np.lexsort((data.context["start_frame"], data.context["vehicle_id"]))
        for vid in np.unique(data.context["vehicle_id"]):
            rows = order[data.context["vehicle_id"][order] == vid]
            out[int(vid)] = {
                name: np.r_[values[rows[0]], values[rows[1:], -1]]
                for name, values in data.frames.items()
            }
            out[int(vid)]["start_frame"] = data.context["start_frame"][rows]
    return out


@pytest.fixture(scope="module")
def two_lane(tmp_path_factory):
    """A scripted left lane change, a lane keeper, and a drift over the marking that is
    too small to be a lane change; imported at 5 Hz from 10 Hz."""
    folder = tmp_path_factory.mktemp("commonroad")
    changer = straight_vehicle(
        101, 20.0, y=lambda t: quintic_lane_change(t, CHANGE_START, CHANGE_SECONDS)
    )
    keeper = straight_vehicle(102, 20.0, speed=25.0, x0=60.0)
    # 0.6 m over 6 s, from 0.3 m right of the marking to 0.3 m left of it, and it stays.
    drifter = straight_vehicle(
        103, 20.0, speed=18.0, x0=30.0, y=lambda t: 1.45 + 0.6 * np.clip((t - 5) / 6, 0, 1)
    )
    write_scenario(folder / "ZAM_Test-1_1_T-1.xml", [changer, keeper, drifter])
    out = tmp_path_factory.mktemp("imported") / "real"
    manifest = import_commonroad(ImportConfig(folder, out, test_fraction=0.5))
    return out, manifest


def test_a_vehicle_two_files_both_record_is_imported_once(tmp_path):
    """Overlapping windows of one recording in two files: the shared vehicle is one track,
    and a different vehicle under the same id elsewhere is not taken for it."""
    folder = tmp_path / "scenarios"
    folder.mkdir()
    shared = straight_vehicle(201, 20.0)
    write_scenario(folder / "ZAM_Test-1_1_T-1.xml", [shared, straight_vehicle(202, 20.0, x0=60.0)])
    elsewhere = straight_vehicle(202, 20.0, y=LANE_WIDTH)  # the id again, in the other lane
    write_scenario(folder / "ZAM_Test-2_1_T-1.xml", [shared, elsewhere])
    manifest = import_commonroad(ImportConfig(folder, tmp_path / "out"))
    assert manifest["source"]["tracks_recorded_twice"] == 1
    assert manifest["tracks"]["count"] == 3


def test_a_vehicle_two_files_record_in_frames_of_their_own_is_imported_once(tmp_path):
    """The second file holds the map and its vehicles 8.9 m away, as NGSIM's Lankershim
    2_13 and 2_14 do, and follows the shared vehicle for longer: still one track."""
    folder = tmp_path / "scenarios"
    folder.mkdir()
    write_scenario(folder / "ZAM_Test-1_1_T-1.xml", [straight_vehicle(201, 12.0)])
    later = [straight_vehicle(201, 20.0), straight_vehicle(203, 20.0, x0=60.0)]
    write_scenario(folder / "ZAM_Test-2_1_T-1.xml", later, origin=(-7.25, 5.21))
    manifest = import_commonroad(ImportConfig(folder, tmp_path / "out"))
    assert manifest["source"]["tracks_recorded_twice"] == 1
    assert manifest["tracks"]["count"] == 2


def test_a_scripted_lane_change_imports_with_its_label_and_features(two_lane):
    out, manifest = two_lane
    changer = tracks(out)[101]
    times = np.arange(len(changer["intent"])) / 5.0  # 5 Hz from the recording's start
    labelled = times[changer["intent"] == LEFT]
    crossing = CHANGE_START + CHANGE_SECONDS / 2
    assert labelled.min() < crossing < labelled.max()
    # From the start of the lateral motion to its end (the quintic's lateral speed passes
    # 0.25 m/s 0.6 s after its start and before its end).
    assert CHANGE_START <= labelled.min() <= CHANGE_START + 1.2
    assert CHANGE_START + CHANGE_SECONDS - 1.2 <= labelled.max() <= CHANGE_START + CHANGE_SECONDS
    assert not np.any(changer["intent"] == RIGHT)
    assert set(changer["intent"][times < CHANGE_START - 0.5]) == {0}
    # d is continuous across the lanelets: it rises by a lane width, with no jump.
    assert changer["d"][-1] - changer["d"][0] == pytest.approx(LANE_WIDTH, abs=0.05)
    assert np.abs(np.diff(changer["d"])).max() < 0.4
    assert np.all(np.diff(changer["s"]) == pytest.approx(20.0 / 5, abs=0.05))
    assert list(np.unique(changer["lane_index"])) == [0, 1]
    assert changer["lane_index"][0] == 0 and changer["lane_index"][-1] == 1
    # The offset in the lane it is in: centred at both ends, and it jumps by a lane width
    # (from +w/2 to -w/2) where the centre crosses the marking, as the lane index switches.
    offset = changer["lane_offset"]
    assert offset[0] == pytest.approx(0.0, abs=0.05) and offset[-1] == pytest.approx(0.0, abs=0.05)
    switch = int(np.flatnonzero(np.diff(changer["lane_index"]))[0])
    assert offset[switch] > 0.35 * LANE_WIDTH and offset[switch + 1] < -0.35 * LANE_WIDTH
    assert offset[switch] - offset[switch + 1] == pytest.approx(LANE_WIDTH, abs=0.5)
    assert np.abs(changer["heading"]).max() < 0.1
    assert changer["speed"] == pytest.approx(20.0)
    assert changer["x"][:3] == pytest.approx([10.0, 14.0, 18.0])
    assert manifest["lane_changes"]["change_lane_left"]["count"] == 1
    assert manifest["lane_changes"]["change_lane_right"]["count"] == 0


def test_lane_keeping_and_a_small_drift_are_lane_keep(two_lane):
    out, _ = two_lane
    imported = tracks(out)
    assert set(imported[102]["intent"]) == {0}
    drifter = imported[103]
    assert drifter["lane_index"][0] == 0 and drifter["lane_index"][-1] == 1  # it did cross
    assert set(drifter["intent"]) == {0}  # but 0.6 m is no lane change


def test_an_imported_dataset_has_the_generators_manifest_and_verifies(two_lane):
    out, manifest = two_lane
    assert verify(out).ok
    assert manifest["schema"] == "maya_mj.dataset" and manifest["variant"] == "real"
    assert manifest["rate_hz"] == 5.0 and manifest["seq_len"] == 12
    assert {"throttle", "signal_left", "steer"} <= set(manifest["absent_features"])
    assert manifest["tracks"]["count"] == 3
    # 20 s at 5 Hz is 101 frames a track; every window of 12 frames is written.
    windows = sum(s["sequences"] for s in manifest["splits"].values())
    assert windows == 3 * (101 - 12 + 1)
    imported = tracks(out)
    assert all(np.all(np.diff(t["start_frame"]) == 1) for t in imported.values())
    assert all(t["throttle"].max() == 0 for t in imported.values())


@pytest.mark.parametrize("clock", ["window", "session"])
def test_consecutive_windows_of_a_recording_stitch_into_one_track(tmp_path, clock):
    """MONA's windows count their time steps from their start; commonroad-dataset-converter
    keeps the recording's by default: both stitch, no step lost or doubled."""
    source = tmp_path / "site"
    source.mkdir()
    dt = 0.2
    whole = straight_vehicle(107, 31.8, dt=dt)  # 160 steps at 5 Hz
    # Named as MONA names them: the first window holds steps 0 to 79 but is called 1 to 79.
    for first, name in ((0, "DEU_Site-2_1_T-79"), (80, "DEU_Site-2_80_T-159")):
        part = slice(first, first + 80)
        step = first if clock == "session" else 0
        piece = Vehicle(107, whole.x[part], whole.y[part], whole.speed[part], first_step=step)
        write_scenario(source / f"{name}.xml", [piece], dt=dt, benchmark_id=name)
    manifest = import_commonroad(ImportConfig(source, tmp_path / "out"))
    assert [r["files"] for r in manifest["source"]["recordings"]] == [2]
    assert manifest["tracks"]["count"] == 1
    track = tracks(tmp_path / "out")[107]
    assert len(track["intent"]) == 160
    assert np.diff(track["x"]) == pytest.approx(20.0 * dt)  # no step lost or doubled
    assert track["start_frame"][0] == 0


def test_a_lane_change_the_track_shows_in_part_is_labelled_from_its_motion():
    """A vehicle entering the view after its crossing (off its new lane's centre, moving in)
    or leaving before it (off its centre, moving out) is mid-change: labelled, partial."""
    rate, rules = 5.0, LabelRules()
    times = np.arange(0, 12, 1 / rate)
    whole = quintic_lane_change(times, 2.0, 5.0, width=3.5)  # to the left, 2-7 s
    offset = np.where(whole > 1.75, whole - 3.5, whole)  # from the centre of the lane it is in
    speed, no_switch = np.full(len(times), 15.0), np.zeros(len(times), dtype=int)
    # Entering at 5 s (past the crossing at 4.5 s), 1.1 m right of its new lane's centre.
    tail = times >= 5.0
    intents, changes = label_track(
        no_switch[tail], whole[tail], speed[tail], rate, rules, offset[tail]
    )
    assert [(c.direction, c.start, c.partial) for c in changes] == [(LEFT, 0, True)]
    assert intents[0] == LEFT and intents[-1] == 0  # labelled until the motion ends
    # Leaving at 4 s, 1.2 m left of its lane's centre and moving out.
    head = times <= 4.0
    intents, changes = label_track(
        no_switch[head], whole[head], speed[head], rate, rules, offset[head]
    )
    assert [(c.direction, c.end, c.partial) for c in changes] == [(LEFT, head.sum() - 1, True)]
    assert intents[0] == 0 and intents[-1] == LEFT
    # Held 1 m off the centre, or moving in from 0.5 m: lane keeping.
    for held in (np.full(60, 1.0), np.linspace(-0.5, 0.0, 60)):
        intents, changes = label_track(no_switch[:60], held, speed[:60], rate, rules, held)
        assert changes == [] and not np.isin(intents, (LEFT, RIGHT)).any()
    # Without lane_offset, as before: only whole changes.
    assert label_track(no_switch[tail], whole[tail], speed[tail], rate, rules)[1] == []


def test_a_slow_lane_change_that_dips_under_the_onset_speed_is_labelled_whole():
    """Quick, slow through the crossing, quick again (MONA's West arterial has such drifts
    of 2.9 m over 12 s): the hysteresis keeps the change whole, where the onset speed alone
    cut it to the crossing's frame and dropped it for want of displacement. A drift at
    the keep speed that never reaches the onset is still lane keeping."""
    rate, rules = 5.0, LabelRules()
    times = np.arange(0, 20, 1 / rate)
    lateral = np.select(
        [(times >= 4) & (times < 7), (times >= 7) & (times < 12), (times >= 12) & (times < 14.8)],
        [0.45, 0.18, 0.45],
        0.0,
    )
    d = np.cumsum(lateral) / rate  # 1.35 m, 0.9 m more across the marking, 1.26 m on
    side = np.zeros(len(times), dtype=int)
    crossing = int(np.argmax(d > 1.75))  # 9.2 s, at 0.18 m/s
    side[crossing] = 1
    speed = np.full(len(times), 14.0)
    intents, changes = label_track(side, d, speed, rate, rules)
    assert [(c.direction, c.crossing, c.partial) for c in changes] == [(LEFT, crossing, False)]
    labelled = times[intents == LEFT]
    assert 4.0 <= labelled.min() <= 4.6 and 13.6 <= labelled.max() <= 14.4  # within 5 s
    assert changes[0].displacement == pytest.approx(3.2, abs=0.3)
    slow = np.cumsum(np.where((times >= 4) & (times < 16), 0.18, 0.0)) / rate  # 2.2 m
    side = np.zeros(len(times), dtype=int)
    side[int(np.argmax(slow > 1.75))] = 1
    assert label_track(side, slow, speed, rate, rules)[1] == []


def test_a_change_whose_motion_runs_into_the_tracks_start_is_shown_in_part():
    """The crossing is in view, but the track begins 0.6 s before it, mid-motion: half the
    displacement is enough, and the change is flagged partial (cut off, not whole). A
    keep speed above the onset speed is refused by name."""
    rate, rules = 5.0, LabelRules()
    times = np.arange(0, 12, 1 / rate)
    whole = quintic_lane_change(times, 2.0, 5.0, width=3.5)  # crossing at 4.5 s
    late = times >= 3.9
    d = whole[late]
    side = np.zeros(len(d), dtype=int)
    side[int(np.argmax(d > 1.75))] = 1
    _, changes = label_track(side, d, np.full(len(d), 15.0), rate, rules)
    assert [(c.direction, c.start, c.partial) for c in changes] == [(LEFT, 0, True)]
    # 2.2 m of it in view: enough against a whole change's 4 m only because it is halved.
    strict = LabelRules(min_lateral_displacement=4.0)
    assert 2.0 <= changes[0].displacement < strict.min_lateral_displacement
    _, changes = label_track(side, d, np.full(len(d), 15.0), rate, strict)
    assert [(c.direction, c.partial) for c in changes] == [(LEFT, True)]
    with pytest.raises(ValueError, match="keep_lateral_speed"):
        LabelRules(keep_lateral_speed=0.3)


def test_labels_extend_to_the_lateral_motion_and_follow_the_planners_speed_changes():
    rate = 5.0
    times = np.arange(0, 20, 1 / rate)
    d = quintic_lane_change(times, 6.0, 5.0, width=-3.5)  # to the right
    side = np.zeros(len(times), dtype=int)
    side[np.argmax(d < -1.75)] = -1
    speed = np.r_[np.full(30, 10.0), 10.0 + 2.0 * np.arange(1, 21) / rate, np.full(50, 18.0)]
    intents, changes = label_track(side, d, speed, rate, LabelRules())
    assert len(changes) == 1 and changes[0].direction == RIGHT
    assert changes[0].peak_lateral_speed == pytest.approx(1.875 * 3.5 / 5, rel=0.1)
    accelerate = INTENT_NAMES.index("accelerate")
    # 2 m/s² from 6 s to 10 s: accelerate while it lasts (the lane change wins the frames
    # it shares), give or take the half second of smoothing.
    accelerating = times[intents == accelerate]
    assert len(accelerating) >= 3
    assert accelerating.min() >= 5.4 and accelerating.max() <= 10.6
    stop = INTENT_NAMES.index("stop")
    braking = np.r_[np.full(25, 10.0), np.linspace(10.0, 0.0, 26)[1:], np.zeros(50)]
    intents, _ = label_track(np.zeros(100, dtype=int), np.zeros(100), braking, rate, LabelRules())
    # Two lanes to the left in one motion: two markings crossed, one lane change.
    double = quintic_lane_change(times, 6.0, 7.0, width=7.0)
    side = np.zeros(len(times), dtype=int)
    side[np.argmax(double > 1.75)] = side[np.argmax(double > 5.25)] = 1
    _, changes = label_track(side, double, np.full(100, 15.0), rate, LabelRules())
    assert len(changes) == 1 and changes[0].displacement == pytest.approx(7.0, abs=0.3)
    assert changes[0].crossing == np.argmax(double > 1.75)
    assert np.all(intents[55:] == stop)  # standing
    assert intents[45] == stop  # braking into it, within the stop horizon
    assert intents[10] == 0


def test_a_file_that_is_not_commonroad_gets_an_error_that_names_it(tmp_path):
    text = tmp_path / "notes.xml"
    text.write_text("just some text")
    with pytest.raises(ScenarioError, match="notes.xml: not a CommonRoad scenario"):
        read_scenario(text)
    other = tmp_path / "map.xml"
    other.write_text("<?xml version='1.0'?><osm><node/></osm>")
    with pytest.raises(ScenarioError, match=r"map.xml: not a CommonRoad .*<osm>"):
        read_scenario(other)


def test_a_scenario_without_moving_vehicles_or_with_a_missing_lanelet_is_refused(tmp_path):
    empty = write_scenario(tmp_path / "empty.xml", [])
    with pytest.raises(ScenarioError, match="empty.xml: no moving vehicles"):
        read_scenario(empty)
    parked = write_scenario(tmp_path / "parked.xml", [straight_vehicle(101, 5.0, speed=0.0)])
    with pytest.raises(ScenarioError, match="parked.xml: no moving vehicles"):
        read_scenario(parked)
    broken = write_scenario(
        tmp_path / "broken.xml", [straight_vehicle(101, 5.0)], missing_successor=True
    )
    with pytest.raises(ScenarioError, match="broken.xml: lanelet 1 names successor 99"):
        read_scenario(broken)


def test_a_lanelet_with_no_length_is_left_out_and_the_lane_runs_on_through_it(tmp_path):
    """Converted maps carry lanelets of no length where roads join; one is no reason to
    lose the recording: its predecessor leads on to its successor, and the manifest names
    it."""
    keeper = straight_vehicle(101, 30.0)  # 10 m to 610 m on the right lane, past its stub
    path = write_scenario(
        tmp_path / "stub.xml", [keeper], benchmark_id="ZAM_Stub-1_1_T-1", stub=True
    )
    window = read_scenario(path)
    assert window.lanelets_without_length == (3,)
    assert 3 not in window.lanelets
    assert window.lanelets[1].successors == (4,) and window.lanelets[4].predecessors == (1,)
    manifest = import_commonroad(ImportConfig(tmp_path, tmp_path / "out"))
    assert manifest["source"]["lanelets_without_length"] == {"ZAM_Stub-1": [3]}
    track = tracks(tmp_path / "out")[101]
    assert track["x"].max() > 600.0
    assert np.all(np.diff(track["s"]) == pytest.approx(20.0 / 5, abs=0.05))  # one line on
    assert set(track["intent"]) == {0} and set(track["lane_index"]) == {0}


def test_stubs_in_a_row_and_links_named_from_one_end_are_contracted_away():
    """1 -> 5 -> 6 -> 4 with 5 and 6 of no length, where 6 names 4 its successor but 4 does
    not name 6 (and 1 names 5 but 5 not 1), and 2 names 5 its right neighbour."""
    line = np.array([[0.0, 0.0], [10.0, 0.0]])
    point = np.array([[10.0, 0.0], [10.0, 0.0]])
    graph = {
        1: Lanelet(1, line, line, line, successors=(5,)),
        5: Lanelet(5, point, point, point, successors=(6,)),
        6: Lanelet(6, point, point, point, successors=(4,), predecessors=(5,)),
        4: Lanelet(4, line + 10.0, line, line),
        2: Lanelet(2, line, line, line, right=5),
    }
    for stub in (5, 6):
        graph = _contracted(graph, stub)
    assert set(graph) == {1, 4, 2}
    assert graph[1].successors == (4,) and graph[4].predecessors == (1,)
    assert graph[2].right is None


def test_the_command_line_reports_bad_input_in_one_line_and_writes_nothing(tmp_path, capsys):
    source = tmp_path / "in"
    source.mkdir()
    write_scenario(source / "ZAM_Good-1_1_T-1.xml", [straight_vehicle(101, 10.0)])
    (source / "ZAM_Bad-1_1_T-1.xml").write_text("<commonRoad><broken")
    out = tmp_path / "out"
    assert dataset_main(["import-commonroad", str(source), f"out={out}"]) == 2
    error = capsys.readouterr().err.strip()
    assert len(error.splitlines()) == 1 and "ZAM_Bad-1_1_T-1.xml" in error
    assert not out.exists() and list(tmp_path.iterdir()) == [source]  # no partial folder
    assert dataset_main(["import-commonroad", str(source), "rate_hz=5"]) == 2
    assert "error: out: required (usage: python -m maya_mj.dataset import-commonroad" in (
        capsys.readouterr().err
    )
    good = source / "ZAM_Good-1_1_T-1.xml"
    assert dataset_main(["import-commonroad", str(good), f"out={out}", "rate_hz=20"]) == 2
    assert "rate_hz=20: above the 10 Hz" in capsys.readouterr().err
    assert dataset_main(["import-commonroad", str(good), f"out={out}", "labels.bogus=1"]) == 2
    assert "labels.bogus" in capsys.readouterr().err
    assert dataset_main(["import-commonroad", str(good), f"out={out}"]) == 0
    assert "1 tracks" in capsys.readouterr().out
    assert dataset_main(["import-commonroad", str(good), f"out={out}"]) == 2  # no overwrite
    assert "overwrite=true" in capsys.readouterr().err
    assert out.stat().st_mode & 0o777 == 0o755  # readable by others, as its files are
    assert dataset_main(["import-commonroad", str(good), f"out={out}", "overwrite=true"]) == 0
    capsys.readouterr()


def test_an_import_never_replaces_other_files_or_its_own_recordings(tmp_path, capsys):
    """Replacing ``out`` whole is for a dataset that ``overwrite=true`` names: a folder of
    other files, or the folder of the recordings themselves, is refused and kept."""
    source = tmp_path / "in"
    source.mkdir()
    good = write_scenario(source / "ZAM_Good-1_1_T-1.xml", [straight_vehicle(101, 10.0)])
    notes = tmp_path / "notes"
    notes.mkdir()
    (notes / "thesis.tex").write_text("months of work")
    (notes / "manifest.json").write_text('{"name": "a web app"}')  # not a dataset's
    for out in (notes, source, tmp_path):
        for overwrite in ("false", "true"):
            args = ["import-commonroad", str(source), f"out={out}", f"overwrite={overwrite}"]
            assert dataset_main(args) == 2
            error = capsys.readouterr().err.strip()
            assert len(error.splitlines()) == 1 and f"out={out}" in error
    assert (notes / "thesis.tex").read_text() == "months of work" and good.exists()
    assert dataset_main(["import-commonroad", str(source), f"out={good}"]) == 2
    assert "is a file" in capsys.readouterr().err


def test_seer_scores_events_on_an_imported_recording_and_refuses_absent_features(two_lane):
    import torch

    from seer.data import ClassMap, load_split
    from seer.evaluate import evaluate

    out, _ = two_lane
    classes = ["lane_keep", "change_lane_right", "change_lane_left"]
    with pytest.raises(ValueError, match=r"\['throttle'\] are absent"):
        load_split(out, "test", ["d", "throttle"], ClassMap.from_config(classes))

    def lateral_speed_rule(x: torch.Tensor) -> torch.Tensor:
        """Left from 0.5 m/s of lateral speed: a causal rule in place of a trained net."""
        speed = torch.diff(x[..., 0], dim=1, prepend=x[:, :1, 0]) * 5.0
        return torch.stack([torch.zeros_like(speed), -speed, speed - 0.5], -1) * 10

    result = evaluate(lateral_speed_rule, out, "all", ["d"], classes, seq_len=12)
    events = result["events"]
    assert events["lane_changes"] == 1 and events["detected"] == 1
    # The quintic passes 0.5 m/s 1.0 s after its start, 1.5 s before the crossing at 8.5 s.
    assert events["anticipation_median_s"] == pytest.approx(1.4, abs=0.21)
    assert events["false_alarms"] == 0 and events["wrong_direction"] == 0
    # A lane change decided only from a probability it never reaches is never announced.
    unsure = evaluate(lateral_speed_rule, out, "all", ["d"], classes, 12, threshold=0.999999)
    assert unsure["events"]["detected"] == 0 and unsure["events"]["threshold"] == 0.999999
    # A model of other frames than the data's is refused, not scored on motion it misreads.
    with pytest.raises(ValueError, match=r"frames are at 5 Hz, the model's at 10 Hz"):
        evaluate(lateral_speed_rule, out, "all", ["d"], classes, 12, rate_hz=10.0)


def test_calibration_measures_a_recording_and_draws_a_picture_a_quantity(two_lane, tmp_path):
    from maya_mj.realdata.calibration import QUANTITIES, compare

    out, _ = two_lane
    result = compare([out], [], tmp_path / "calibration")
    for name in QUANTITIES:
        assert (tmp_path / "calibration" / f"{name}.png").stat().st_size > 5_000
    (change,) = [result["lane_change_peak_lateral_speed"][f"real {out.name}"]["p50"]]
    assert change == pytest.approx(1.875 * LANE_WIDTH / CHANGE_SECONDS, rel=0.15)
    assert result["lane_change_duration"][f"real {out.name}"]["count"] == 1
    assert result["speed"][f"real {out.name}"]["p50"] == pytest.approx(20.0, abs=2.5)


def test_a_vehicle_that_drives_off_the_map_is_kept_only_while_on_it(tmp_path):
    leaving = straight_vehicle(109, 10.0, x0=700.0)  # to x = 900 m on a road of 800 m
    write_scenario(tmp_path / "ZAM_Edge-1_1_T-1.xml", [leaving])
    import_commonroad(ImportConfig(tmp_path, tmp_path / "out"))
    track = tracks(tmp_path / "out")[109]
    assert 795.0 <= track["x"].max() <= 801.5  # the lanelet's end and the margin past it


def test_the_import_is_the_same_in_one_process_and_in_several(tmp_path):
    """Files read and recordings placed in worker processes give the dataset of one
    process, shard for shard; a bad worker count is refused by name."""
    folder = tmp_path / "scenarios"
    folder.mkdir()
    for k in range(3):  # three recordings, each of its own file
        vehicles = [straight_vehicle(300 + k, 20.0, y=lambda t: quintic_lane_change(t, 6.0, 5.0)),
                    straight_vehicle(310 + k, 20.0, x0=60.0)]  # fmt: skip
        write_scenario(folder / f"ZAM_Test{k}-1_1_T-1.xml", vehicles)
    alone = import_commonroad(ImportConfig(folder, tmp_path / "alone", workers=1))
    shared = import_commonroad(ImportConfig(folder, tmp_path / "shared", workers=2))
    assert len(alone["source"]["recordings"]) == 3
    assert alone["shards"] == shared["shards"] and alone["tracks"] == shared["tracks"]
    with pytest.raises(ValueError, match="workers=0: must be at least 1"):
        import_commonroad(ImportConfig(folder, tmp_path / "none", workers=0))


def test_ids_whose_numbers_are_no_step_range_of_the_file_keep_their_files_apart(tmp_path):
    """``_1_T-5`` and ``_2_T-5`` over 20 s each are a configuration and a prediction id, not
    steps 1 to 5: two recordings (stitched, the second file's vehicle would be lost); and
    an interactive benchmark's id (``_I-1-1``, whose numbers commonroad-io reads as lists)
    is a recording of its own."""
    source = tmp_path / "in"
    source.mkdir()
    # _1_T-200 and _2_T-200 over 100 steps each fit as ranges, but overlap: no session.
    names = ("ZAM_Test-1_1_T-5", "ZAM_Test-1_2_T-5", "ZAM_Test-1_3_I-1-1")
    names += ("ZAM_Site-2_1_T-200", "ZAM_Site-2_2_T-200")
    for k, name in enumerate(names):
        vehicle = straight_vehicle(101, 9.9, speed=15.0 + 2 * k)  # one id, five vehicles
        write_scenario(source / f"{name}.xml", [vehicle], benchmark_id=name)
    manifest = import_commonroad(ImportConfig(source, tmp_path / "out"))
    assert [r["files"] for r in manifest["source"]["recordings"]] == [1] * 5
    assert manifest["tracks"]["count"] == 5


def test_a_window_counted_from_its_start_whose_vehicles_come_late_is_placed_by_its_end():
    """``_40_T-119`` with steps 45 to 79: counted from its start (its last step is its
    end's, 79), not the session's own steps 45 to 79, though those fit the range too."""
    from types import SimpleNamespace

    from maya_mj.realdata.scenario import _session_offset

    def track(steps):
        return SimpleNamespace(steps=np.asarray(steps))

    window = SimpleNamespace(configuration_id=40, prediction_id=119)
    assert _session_offset(window, [track(range(45, 80))]) == 40
    own = SimpleNamespace(configuration_id=201, prediction_id=399)
    assert _session_offset(own, [track(range(201, 390))]) == 0
    mona = SimpleNamespace(configuration_id=1040, prediction_id=1119)
    assert _session_offset(mona, [track(range(0, 80))]) == 1040
    assert _session_offset(mona, [track(range(0, 70))]) == 1040  # none at its end


@pytest.mark.parametrize("named_by", ["left", "right"])
def test_a_neighbour_named_from_one_side_only_still_gives_its_lane_changes(tmp_path, named_by):
    """Hand-drawn and converted maps name a neighbour from one of the two lanelets; a
    lane change either way between them is found all the same."""
    source = tmp_path / "in"
    source.mkdir()
    left = straight_vehicle(101, 20.0, y=lambda t: quintic_lane_change(t, 6.0, 5.0))
    right = straight_vehicle(
        102, 20.0, x0=80.0, y=lambda t: LANE_WIDTH - quintic_lane_change(t, 6.0, 5.0)
    )
    write_scenario(source / "a.xml", [left, right], left_named_by=named_by)
    manifest = import_commonroad(ImportConfig(source, tmp_path / "out"))
    assert manifest["lane_changes"]["change_lane_left"]["count"] == 1
    assert manifest["lane_changes"]["change_lane_right"]["count"] == 1


def test_states_without_an_orientation_take_the_heading_of_the_motion(tmp_path):
    source = tmp_path / "in"
    source.mkdir()
    changer = straight_vehicle(101, 20.0, y=lambda t: quintic_lane_change(t, 6.0, 5.0))
    # Westward, then standing (a light): it keeps heading west, not the 0 of no motion.
    times = np.arange(0.0, 20.0, 0.1)
    x = 700.0 - 15.0 * np.minimum(times, 10.0)
    stander = Vehicle(102, x, np.full_like(x, LANE_WIDTH), np.where(times < 10.0, 15.0, 0.0))
    write_scenario(source / "a.xml", [changer, stander], orientation=False)
    window = read_scenario(source / "a.xml")
    yaw = window.tracks[0].yaw
    peak = np.arctan2(1.875 * LANE_WIDTH / 5.0, 20.0)  # the quintic's peak lateral speed
    assert yaw.max() == pytest.approx(peak, abs=0.01) and abs(yaw[0]) < 1e-3
    west = np.abs(np.abs(window.tracks[1].yaw) - np.pi)
    assert west.max() < 1e-3
    import_commonroad(ImportConfig(source, tmp_path / "out"))
    assert np.abs(tracks(tmp_path / "out")[101]["heading"]).max() < 0.1


def test_a_file_of_a_folder_with_no_moving_vehicle_is_passed_over_and_named(tmp_path):
    """Windows with only pedestrians or parked cars (inD-style folders have them) do not
    stop the import of the rest; a folder of nothing but such files is refused."""
    source = tmp_path / "in"
    source.mkdir()
    write_scenario(source / "a.xml", [straight_vehicle(101, 20.0)])
    write_scenario(source / "b.xml", [straight_vehicle(102, 5.0, speed=0.0)])
    manifest = import_commonroad(ImportConfig(source, tmp_path / "out"))
    assert manifest["tracks"]["count"] == 1
    assert "parked" in manifest["source"]["skipped_files"]["b.xml"]
    (source / "a.xml").unlink()
    write_scenario(source / "c.xml", [straight_vehicle(103, 5.0, speed=0.0)])
    with pytest.raises(ScenarioError, match="in: none of its 2 files holds a moving vehicle"):
        import_commonroad(ImportConfig(source, tmp_path / "out2"))


def test_a_time_step_that_is_not_positive_is_refused_naming_the_file(tmp_path):
    bad = write_scenario(tmp_path / "zero.xml", [straight_vehicle(101, 5.0)], dt=0.0)
    with pytest.raises(ScenarioError, match=r"zero.xml: timeStepSize=0.0: must be a positive"):
        read_scenario(bad)


def test_a_map_that_names_its_neighbours_inconsistently_still_gives_the_change():
    """Lanelet 1 names 2 its left; 2 names 3 its right: the change from 2 into 1 is to the
    right all the same, whichever of the two lanelets the map asked."""
    from maya_mj.realdata.lanes import LaneGraph
    from maya_mj.realdata.scenario import Lanelet

    def lane(lid, y, **neighbours):
        xs = np.array([0.0, 100.0])
        centre, left, right = (np.c_[xs, np.full(2, y + dy)] for dy in (0, 1.75, -1.75))
        return Lanelet(lid, centre, left, right, **neighbours)

    graph = LaneGraph({1: lane(1, 0.0, left=2), 2: lane(2, 3.5, right=3), 3: lane(3, -3.5)})
    assert graph.side_of(2, 1) == -1 and graph.side_of(1, 2) == 1
