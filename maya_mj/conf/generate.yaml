# python -m maya_mj.generate dataset=A out=data/A [scale=0.01] [variant=plain]
defaults:
  - dataset: A
  - realism: calibrated
  - override hydra/job_logging: disabled
  - override hydra/hydra_logging: disabled
  - _self_

out: data/${dataset.name}
overwrite: false           # replace another dataset at out (the same dataset resumes there)
scale: 1.0                 # 1: the paper's sizes; 0.01: a quick set
variant: realistic         # roads, drivers and a tracker calibrated on real traffic
                           # (maya_mj/conf/realism/); plain: the paper's presets
seed: 0                    # the dataset's seed: train and test seed ranges derive from it
backend: cpu               # cpu: maya_mj.sim on all cores; mjx: batched worlds on the GPU (highway)
ramp_traffic: true         # highway traffic enters and leaves by the ramps too (both backends)
executor: local            # local: a process pool over all cores; ray: a Ray cluster
workers: null              # local processes; null: one per core
ray_address: null          # executor=ray: null starts a local Ray instance
shard_sequences: 4000      # sequences per shard file
episode_seconds: 120.0     # simulated time per episode
warmup_seconds: 5.0        # not recorded: traffic settling after the spawn
window_stride: 2           # frames between the starts of a vehicle's windows
sample_fraction: 0.35      # of the candidate windows an episode keeps
rarity: 0.5                # 0: windows as they come; 1: classes balanced (weight freq^-rarity)
min_episodes_per_shard: 2  # a shard's sequences come from at least this many episodes
drop_intents: [car_follow] # the paper drops sequences that contain car follow
traffic:
  density: 6.0
progress: true

hydra:
  output_subdir: null
  run:
    dir: .
  job:
    chdir: false
