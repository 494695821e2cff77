# @package _global_
# The configuration that writes best (RESULTS.md, "Learners that use the writer's gradient"): the actor
# trained through the differentiable writer to write the stroke it is shown, on augmented data set
# strokes and on the robot's own writing of random strokes (experiment pathwise_fidelity_mixed), so it
# also writes strokes unlike the data set's.  Not the paper's method: `python train.py` stays the paper's.
defaults:
  - pathwise_fidelity_mixed
  - _self_
experiment: best
