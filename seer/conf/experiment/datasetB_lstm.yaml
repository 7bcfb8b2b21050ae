# @package _global_
# Dataset B, lstm cell, s, d and heading.
defaults:
  - override /model: lstm
  - override /features: xy_heading

data:
  name: B
