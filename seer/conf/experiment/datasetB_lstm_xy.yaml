# @package _global_
# Dataset B, lstm cell, only s and d (the paper's "lateral and longitude coordinates").
defaults:
  - override /model: lstm
  - override /features: xy

data:
  name: B
