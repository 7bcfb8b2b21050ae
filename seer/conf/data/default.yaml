name: A
dir: ${paths.data_root}/${data.name}
seq_len: null          # null: the dataset's windows; N: their last N frames (-m data.seq_len=4,6,8,12)
batch_size: 256
val_fraction: 0.1      # of the training episodes, held out by seed
num_workers: 0
# Intent -> class, in output order. The paper's 5 classes; car_follow and stop are left
# out (their frames get no loss). Merge with `- name: [intent, intent]`.
classes: [lane_keep, change_lane_right, change_lane_left, decelerate, accelerate]
