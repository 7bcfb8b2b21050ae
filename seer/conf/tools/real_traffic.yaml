# usage: python -m seer.real_traffic models=A:a.pt,C:c.pt data=MONA:data/mona,NGSIM:data/ngsim [finetuned=MONA:tuned.pt] [about_file=about.md] [notes_file=notes.md] [out=docs]
# Exported models trained on the simulator, scored on real recordings, into the "real
# traffic" section of out/RESULTS.md (and out/real_traffic.json, out/real_*.png). Each of
# models, data and finetuned is a list of NAME:PATH (a comma list, or Hydra's [..] or {..}).

models: ???       # NAME:PATH of exported models trained on the simulator
data: ???         # NAME:DIR of imported recordings (python -m maya_mj.dataset import-commonroad)
finetuned: []     # RECORDING:PATH of models fine-tuned on that recording's train split
about: ""         # how the models were made, for the section's header; or
about_file: null  # a file that says it
notes: ""         # what the shortfalls come from, in words, after their list; or
notes_file: null  # a file that says it
out: docs
