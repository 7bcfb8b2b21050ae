"""The real-traffic section: figures set against the targets, every miss listed, and the
section replaced in place on the results page."""

from __future__ import annotations

import json
import math

from maya_mj.record.files import json_text
from maya_mj.record.manifest import whole_tracks
from seer.real_traffic import END, START, _tradeoff_png, main, meets, section, with_section


def scores(detection=0.9, anticipation=1.5, wrong=0.02, alarms=3.0) -> dict:
    return {
        "lane_changes": 40,
        "detection_rate": detection,
        "anticipation_median_s": anticipation,
        "wrong_direction_rate": wrong,
        "false_alarms_per_hour": alarms,
    }


def test_figures_are_set_against_the_targets():
    assert all(meets(scores()).values())
    verdict = meets(scores(detection=0.79, alarms=5.0, anticipation=None))
    assert not verdict["detection_rate"] and not verdict["false_alarms_per_hour"]
    assert not verdict["anticipation_median_s"] and verdict["wrong_direction_rate"]


def test_the_section_lists_every_shortfall_and_replaces_itself_in_place():
    results = {
        "scores": [
            {
                "model": "A",
                "data": "MONA (all)",
                "split": "all",
                "rule": "cautious",
                "kind": "simulator only",
                "events": scores(alarms=92.0),
            },
            {
                "model": "A",
                "data": "MONA (all)",
                "split": "all",
                "rule": "argmax",
                "kind": "simulator only",
                "events": scores(detection=0.5),
            },
            {
                "model": "A",
                "data": "MONA (test)",
                "split": "test",
                "rule": "cautious",
                "kind": "simulator only",
                "events": scores(anticipation=0.4),
            },
        ]
    }
    text = section(results)
    assert text.startswith(START) and text.rstrip().endswith(END)
    assert "- A on MONA (all) (cautious): false alarms per vehicle-hour is 92 against < 5" in text
    assert "- A on MONA (all) (argmax): lane changes detected before the crossing is 50 %" in text
    assert "anticipation [s] is 0.4" not in text  # one split's rows are not judged: all are
    assert "all four are met by none of them" in text
    results["scores"][1]["events"] = scores()
    assert "all four are met by A on MONA (all) (argmax)." in section(results)
    # The notes, in words, follow the list inside the markers (a report rebuilt from its
    # runs carries the section over as it stands, and nothing beyond it).
    noted = section(results | {"notes": "### Why the shortfalls\n\nThe tracks' ends."})
    assert noted.index("- A on MONA (all) (cautious)") < noted.index("### Why the shortfalls")
    assert noted.index("The tracks' ends.") < noted.index(END)
    page = "# Results\n\nthe paper's table\n"
    once = with_section(page, text)
    assert once.startswith(page.rstrip("\n")) and once.count(START) == 1
    again = with_section(once + "\n## after\n", section({"scores": []}))
    assert again.count(START) == 1 and "- none" in again and again.endswith("## after\n")
    assert "92 against" not in again


def test_reports_are_strict_json():
    text = json_text({"rate": math.nan, "curve": [(math.inf, 0.5)], "n": 3})
    assert json.loads(text) == {"rate": None, "curve": [[None, 0.5]], "n": 3}
    assert "NaN" not in text and "Infinity" not in text


def test_the_tradeoff_picture_skips_a_recording_without_lane_changes(tmp_path):
    _tradeoff_png({"A on NONE": [], "A on MONA": [(40.0, 0.9), (3.0, 0.7)]}, tmp_path / "t.png")
    _tradeoff_png({"A on NONE": []}, tmp_path / "empty.png")
    assert (tmp_path / "t.png").stat().st_size > 0 and (tmp_path / "empty.png").exists()


def test_whole_tracks_need_every_window_the_episodes_gave():
    manifest = {
        "sampling": {"window_stride": 1, "sample_fraction": 1.0},
        "drop_intents": [],
        "splits": {"train": {"sequences": 100, "candidate_windows": 100}},
    }
    assert whole_tracks(manifest)
    manifest["splits"]["test"] = {"sequences": 66, "candidate_windows": 48_707}  # a quota
    assert not whole_tracks(manifest)


def test_a_missing_about_or_notes_file_is_one_line_before_any_scoring(tmp_path, capsys):
    for key in ("about_file", "notes_file"):
        missing = tmp_path / f"{key}.md"
        argv = ["models=A:a.pt", f"data=MONA:{tmp_path}", f"{key}={missing}", f"out={tmp_path}"]
        assert main(argv) == 2
        lines = capsys.readouterr().err.strip().splitlines()
        assert len(lines) == 1 and str(missing) in lines[0], lines
    assert not (tmp_path / "RESULTS.md").exists()
