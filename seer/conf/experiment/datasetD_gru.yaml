# @package _global_
# Dataset D, gru cell, s, d and heading.
defaults:
  - override /model: gru
  - override /features: xy_heading

data:
  name: D
