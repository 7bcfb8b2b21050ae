# usage: python -m maya_mj.bridge.report [runs=outputs/train] [online=outputs/online/highway.json] [pictures=true] [docs=docs]
# docs/RESULTS.md from real runs: the paper's Table 3 beside ours for every trained
# dataset, cell and feature set, the online scores, and pictures rendered with MuJoCo.

runs: outputs/train                      # the training runs (their *.evaluation.json)
online: outputs/online/highway.json      # python -m maya_mj.bridge.online's scores
pictures: true                           # false: the tables alone, no rendering
docs: docs                               # where RESULTS.md and the pictures go
