# Dataset A of the paper: highway, 12 frames per sequence at 5 Hz.
name: A
scene: highway
seq_len: 12
train_sequences: 258000   # at scale=1, the paper's size
test_sequences: 33000
