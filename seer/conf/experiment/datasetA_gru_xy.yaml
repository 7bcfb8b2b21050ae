# @package _global_
# Dataset A, gru cell, only s and d (the paper's "lateral and longitude coordinates").
defaults:
  - override /model: gru
  - override /features: xy

data:
  name: A
