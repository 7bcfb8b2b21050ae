# Dataset B of the paper: highway, 6 frames per sequence at 5 Hz.
name: B
scene: highway
seq_len: 6
train_sequences: 500000   # at scale=1, the paper's size
test_sequences: 72000
