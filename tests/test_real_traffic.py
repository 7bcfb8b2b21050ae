"""The real-traffic section: figures set against the targets, every miss listed, and the
section replaced in place on the results page."""

from __future__ import annotations

from seer.real_traffic import END, START, meets, section, with_section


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
    page = "# Results\n\nthe paper's table\n"
    once = with_section(page, text)
    assert once.startswith(page.rstrip("\n")) and once.count(START) == 1
    again = with_section(once + "\n## after\n", section({"scores": []}))
    assert again.count(START) == 1 and "- none" in again and again.endswith("## after\n")
    assert "92 against" not in again
