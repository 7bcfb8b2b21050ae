# usage: python -m seer.export ckpt=PATH[,PATH...] [out=model.pt] [format=torchscript|onnx]
# A trained checkpoint as the exported-model contract (docs/ARCHITECTURE.md): a
# TorchScript archive with meta.json inside, and with format=onnx an .onnx file beside it.
# Several checkpoints trained alike (other seeds) export as one ensemble: the mean of their
# class probabilities (seer/model.py, SeerEnsemble).

ckpt: ???             # the checkpoint (outputs/train/<run>/latest/checkpoints/best.ckpt), or a
                      # list: a,b,c or ['a','b'] (quoted, for a path with a comma)
out: model.pt         # the archive to write
format: torchscript   # torchscript, or onnx for both
# The class frequencies the logits are for (seer/priors.py): recorded, the traffic the
# training set was sampled from (its rarity sampling taken out), or sampled, as trained.
prior: recorded
priors_from: null     # the training set, for a checkpoint that predates the frequencies
