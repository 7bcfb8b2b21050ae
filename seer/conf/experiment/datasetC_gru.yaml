# @package _global_
# Dataset C, gru cell, s, d and heading.
defaults:
  - override /model: gru
  - override /features: xy_heading

data:
  name: C
