# @package _global_
# The configuration that writes best (RESULTS.md, "Learners that use the writer's gradient"): the actor
# trained through the differentiable writer to write the stroke it is shown (experiment
# pathwise_fidelity). Not the paper's method: `python train.py` stays the paper's protocol.
defaults:
  - pathwise_fidelity
  - _self_
experiment: best
algorithm:
  pathwise:
    augment: true   # varied strokes (width, slant, scale): it must write other hands' strokes too
