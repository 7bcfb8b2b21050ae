# @package _global_
# Dataset B, gru cell, s, d and heading.
defaults:
  - override /model: gru
  - override /features: xy_heading

data:
  name: B
