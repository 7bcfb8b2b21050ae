# python -m seer.train +experiment=datasetA_lstm
# python -m seer.train -m +experiment=datasetA_lstm model.cell=lstm,gru features=xy,xy_heading
defaults:
  - data: default
  - model: lstm
  - features: xy_heading
  - trainer: default
  - logger: tensorboard
  - _self_

seed: 0
resume: false          # true: the newest run of this data/cell/features; or a run folder or checkpoint
init_from: null        # fine-tune: start from this checkpoint's network (same features, classes)
optimized_metric: val/macro_f1
run_dir: ${hydra:runtime.output_dir}
evaluate: true         # after training, the paper's table on the test split
paths:
  data_root: data

hydra:
  run:  # a folder per run; latest beside them points at the newest (seer.train's docstring)
    dir: ${seer_run_dir:outputs/train/${data.name}_${model.cell}_${features.name}${seer_window:${data.seq_len}},${resume},${now:%Y-%m-%d_%H-%M-%S_%f}}
  sweep:
    dir: multirun/train/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_${data.name}_${model.cell}_${features.name}_T${seer_frames:${data.dir},${data.seq_len}}
  job:
    chdir: false
