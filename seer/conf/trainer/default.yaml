accelerator: auto      # the GPU when there is one
devices: 1
max_epochs: 8
gradient_clip_val: 1.0
precision: 32
log_every_n_steps: 20
fast_dev_run: false
limit_train_batches: null
enable_progress_bar: true
deterministic: false
