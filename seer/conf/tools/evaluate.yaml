# usage: python -m seer.evaluate (ckpt=PATH | model=model.pt) data=DIR [split=test] [min_hold=1] [threshold=0] [out=PATH] [device=cpu]
# The per-frame table (precision and recall per intent), the majority vote's sequence
# accuracy and, on a dataset with lane-change events, the event scores: the share detected
# before the crossing, the anticipation, the wrong direction and the false alarms.

ckpt: null        # a training checkpoint; or
model: null       # an exported model (python -m seer.export)
data: ???         # the dataset folder
split: test       # train, test, or all
# The decision rule for the events: a lane change from this probability (0: the argmax),
# held this many frames.
threshold: 0.0
min_hold: 1
out: null         # write the evaluation (json, confusion matrix) here
device: cpu       # for an exported model: cpu or cuda
