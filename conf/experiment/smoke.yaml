# @package _global_
# The paper's method at the smoke budget (conf/budget/smoke.yaml): seconds on a CPU (tests use it).
defaults:
  - override /budget: smoke
experiment: smoke
