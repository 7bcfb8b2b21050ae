# usage: python -m seer.infer model=model.pt input=x.pt [out=logits.pt] [device=cpu]
# The exported model on a batch of windows, as cpp/seer_infer runs it: the input is a
# tensor of raw features (batch, time, features in meta.json's order) written with
# torch.save. Prints each window's majority-vote intent and its frames' intents, and
# writes the logits (batch, time, classes) for torch.load. A whole dataset is scored with
# python -m seer.evaluate model=model.pt data=DIR.

model: ???        # an exported model (python -m seer.export)
input: ???        # a tensor (B, T, F) written with torch.save
out: null         # write the logits here (torch.save)
device: cpu       # cpu or cuda
