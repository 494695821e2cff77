# @package _global_
# The paper's method with the learned critic replaced by the true model: the actor trained through the
# differentiable writer on the paper's reward D(written | label), states G(z), D trained on the robot's
# writing every iteration (Eq. 7).  What the critic costs: compare with +experiment=paper.
defaults:
  - override /algorithm: pathwise
experiment: pathwise
