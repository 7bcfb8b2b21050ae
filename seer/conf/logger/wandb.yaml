kind: wandb
project: maya-seer
mode: offline          # set online (and log in) to sync
