# @package _global_
# The configuration that writes best (RESULTS.md, "Learners that use the writer's gradient"): the actor
# trained through the differentiable writer to write the stroke it is shown, on augmented data set strokes
# and the robot's own writing of random strokes (experiment pathwise_fidelity_mixed), for 16,000 actor
# iterations. Over 3 seeds it writes the held-out test strokes better than pathwise_fidelity (fidelity
# IoU and Inception FID) and pen-drawn strokes unlike the data set's far better. Not the paper's
# method: `python train.py` stays the paper's protocol.
defaults:
  - pathwise_fidelity_mixed
  - _self_
experiment: best
algorithm:
  actor_critic:
    max_iterations: 16000  # 8x the paper budget: the mixed states need the longer run (RESULTS.md: 2,000 / 8,000 / 16,000)
