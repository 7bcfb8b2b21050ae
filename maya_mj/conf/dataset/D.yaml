# Dataset D of the paper: urban, 6 frames per sequence at 5 Hz.
name: D
scene: urban
seq_len: 6
train_sequences: 215000   # at scale=1, the paper's size
test_sequences: 100000
