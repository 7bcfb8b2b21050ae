# @package _global_
# Dataset A, lstm cell, s, d and heading.
defaults:
  - override /model: lstm
  - override /features: xy_heading

data:
  name: A
