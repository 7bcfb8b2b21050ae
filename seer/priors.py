"""The class priors a model learned, and the shift to those of the traffic it will judge.

A generated training set is not traffic as it happens: its windows are sampled by how rare
their majority intent is (``rarity``), and windows that are mostly car following are left
out (``drop_intents``). A model trained on it learns the posterior of those frequencies: on
the realistic highway it sees a lane change in 21 % of its frames where the traffic it was
cut from changes lanes in 7 %, so it calls lane changes about three times too readily. Under
such a label shift the likelihoods stay what they were, and the posterior for the traffic as
recorded is the trained one times the ratio of the priors (Saerens, Latinne and Decaestecker,
"Adjusting the outputs of a classifier to new a priori probabilities", Neural Computation
14, 2002): in logits, ``log(recorded / sampled)`` added to each class's.

Both frequencies come from the training set's manifest, that is from the simulator, never
from the recordings a model is scored on: ``frames_by_intent_in_sequences`` of the train
split (every frame of every window, as the loss sees them) and ``frames_by_intent_recorded``
(every frame of the episodes the windows were cut from, once). A frame whose intent the class
map leaves out of training (car following, stop) is lane keeping to whoever deploys the model:
it is neither a lane change nor a change of speed the model could name, and a real
recording's labels call it lane keep (car following cannot be read off the motion). Class
weights of the loss shift the learned prior as well, and are taken out with it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from maya_mj.record.schema import INTENT_NAMES

SAMPLED, RECORDED = "frames_by_intent_in_sequences", "frames_by_intent_recorded"
ABSORBING_CLASS = "lane_keep"  # where the intents a class map ignores count when recorded


class PriorError(ValueError):
    """A prior shift that the training set's manifest cannot give."""


def class_frequencies(
    manifest: Mapping, class_table: Sequence[int], classes: Sequence[str]
) -> dict[str, list[float]]:
    """``{"sampled": [...], "recorded": [...]}``: each class's share of the frames the model
    trained on and of the traffic they were sampled from (train split).

    ``class_table`` maps an intent id to its class index, or to a negative number for an
    intent the class map ignores (:class:`seer.data.ClassMap`'s ``table``)."""
    train = manifest.get("splits", {}).get("train", {})
    if SAMPLED not in train or RECORDED not in train:
        raise PriorError(
            f"the manifest's train split has no {SAMPLED} and {RECORDED} (a dataset of an "
            "older schema): its class frequencies are unknown"
        )
    absorbing = list(classes).index(ABSORBING_CLASS) if ABSORBING_CLASS in classes else None
    # One frame of each class to start with (Laplace's rule): a class a small training set
    # never shows keeps a finite shift.
    counts = {"sampled": [1.0] * len(classes), "recorded": [1.0] * len(classes)}
    for key, column in (("sampled", SAMPLED), ("recorded", RECORDED)):
        for intent, count in train[column].items():
            if intent not in INTENT_NAMES:
                raise PriorError(f"the manifest's {column} names no intent {intent!r}")
            k = int(class_table[INTENT_NAMES.index(intent)])
            if k < 0:
                if key == "sampled" or absorbing is None:
                    continue  # not trained on; nowhere to count it when deployed
                k = absorbing
            counts[key][k] += float(count)
    for key, values in counts.items():
        total = sum(values)
        counts[key] = [v / total for v in values]
    return counts


def prior_shift(
    frequencies: Mapping[str, Sequence[float]], class_weights: Sequence[float] | None = None
) -> list[float]:
    """Per class, what to add to the trained model's logits for the posterior of the traffic
    as recorded: ``log(recorded / (sampled × weight))``, centred (a constant added to every
    logit changes no probability)."""
    sampled, recorded = frequencies["sampled"], frequencies["recorded"]
    weights = list(class_weights) if class_weights else [1.0] * len(sampled)
    shift = [math.log(r / (s * w)) for r, s, w in zip(recorded, sampled, weights, strict=True)]
    mean = sum(shift) / len(shift)
    return [v - mean for v in shift]
