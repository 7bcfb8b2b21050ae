"""The prior shift of an exported model: the training set's class frequencies against those
of the episodes it was sampled from, on hand-made manifests."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seer.data import ClassMap
from seer.priors import PriorError, class_frequencies, prior_shift

CLASSES = ["lane_keep", "change_lane_right", "change_lane_left", "decelerate", "accelerate"]


def manifest(sampled: dict, recorded: dict) -> dict:
    split = {"frames_by_intent_in_sequences": sampled, "frames_by_intent_recorded": recorded}
    return {"splits": {"train": split}}


def test_ignored_intents_count_as_lane_keeping_when_recorded_and_not_when_sampled():
    class_map = ClassMap.from_config(CLASSES)  # car_follow and stop are not classes
    sampled = {"lane_keep": 599, "change_lane_right": 199, "change_lane_left": 199,
               "decelerate": 99, "accelerate": 99, "stop": 5000}  # fmt: skip
    recorded = {"lane_keep": 599, "car_follow": 300, "change_lane_right": 49,
                "change_lane_left": 49, "decelerate": 99, "accelerate": 99,
                "stop": 100}  # fmt: skip
    freq = class_frequencies(manifest(sampled, recorded), class_map.table, class_map.names)
    # One frame of each class to start with (Laplace): 600 of 1200, 1000 of 1300.
    assert freq["sampled"] == pytest.approx([0.5, 1 / 6, 1 / 6, 1 / 12, 1 / 12])
    assert freq["recorded"] == pytest.approx(
        [1000 / 1300, 50 / 1300, 50 / 1300, 0.0769, 0.0769], abs=1e-4
    )
    shift = prior_shift(freq)
    assert sum(shift) == pytest.approx(0.0, abs=1e-12)  # centred: a constant changes nothing
    # Lane changes, oversampled 4.3x against lane keeping, lose log(4.33) of their logit.
    assert shift[0] - shift[1] == pytest.approx(math.log((1000 / 600) / (50 / 200)))
    assert shift[1] == pytest.approx(shift[2])


def test_a_class_never_seen_keeps_a_finite_shift_and_class_weights_come_out_with_it():
    class_map = ClassMap.from_config(CLASSES)
    freq = class_frequencies(
        manifest({"lane_keep": 10}, {"lane_keep": 10, "accelerate": 4}),
        class_map.table,
        class_map.names,
    )
    assert np.isfinite(prior_shift(freq)).all()
    plain = prior_shift(freq)
    weighted = prior_shift(freq, [1.0, 1.0, 1.0, 1.0, 2.0])  # the loss doubled accelerate
    assert weighted[4] - weighted[0] == pytest.approx(plain[4] - plain[0] - math.log(2.0))


def test_a_manifest_without_the_counts_is_a_named_error():
    class_map = ClassMap.from_config(CLASSES)
    with pytest.raises(PriorError, match="frames_by_intent_recorded"):
        class_frequencies({"splits": {"train": {}}}, class_map.table, class_map.names)
    with pytest.raises(PriorError, match="no intent 'swerve'"):
        class_frequencies(manifest({"swerve": 1}, {}), class_map.table, class_map.names)
