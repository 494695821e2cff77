# @package _global_
# The configuration that writes best (RESULTS.md, "Learners that use the writer's gradient"): the actor
# trained through the differentiable writer to write the stroke it is shown (experiment
# pathwise_fidelity).  For strokes unlike the data set's (other hands, pens) pathwise_fidelity_mixed
# generalises further at some cost on the data set's own strokes (BENCHMARKS.md).  Not the paper's
# method: `python train.py` stays the paper's protocol.
defaults:
  - pathwise_fidelity
  - _self_
experiment: best
