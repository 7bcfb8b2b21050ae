cell: gru
hidden_size: 128      # the paper's 128 units
embedding_size: 64    # the fully connected embedding with ReLU
num_layers: 1
dropout: 0.0          # the paper used none
lr: 3.0e-3
weight_decay: 1.0e-4
warmup_epochs: 0.5
class_weights: null
