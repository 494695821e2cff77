# @package _global_
# Not in the paper: pathwise_fidelity with the paper's reward beside the fidelity one. The actor steps up
# fidelity(written, state) + w * D(written | label) through the writer, and D keeps training on the robot's
# writing (Eq. 7), as in experiment=pathwise. D alone collapses there: it finds one shape it rates above real
# strokes, or the empty page (RESULTS.md). The stroke shown is meant to hold the shape, and D the look of its class.
defaults:
  - pathwise_fidelity
  - _self_
experiment: pathwise_fidelity_adversarial
algorithm:
  gan:
    pretrain_iterations: 2000  # p (Table 1): D has learnt real strokes before its score is a reward
  pathwise:
    d_steps: 1                 # D's steps of Eq. 7 per actor step, as experiment=pathwise
    discriminator_weight: 0.02 # a reading, not tuned: D's scores span tens (WGAN critic), the fidelity reward [-1, 0]
