# Dataset C of the paper: urban, 12 frames per sequence at 5 Hz.
name: C
scene: urban
seq_len: 12
train_sequences: 206000   # at scale=1, the paper's size
test_sequences: 83000
