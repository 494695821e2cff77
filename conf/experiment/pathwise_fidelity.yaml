# @package _global_
# The actor trained through the differentiable writer to write the data set stroke it is shown (soft IoU
# and chamfer terms, the fitter's loss): no GAN, no critic.  States are data set images.
defaults:
  - override /algorithm: pathwise
experiment: pathwise_fidelity
algorithm:
  gan:
    pretrain_iterations: 0
  pathwise:
    reward: fidelity
    d_steps: 0
  actor_critic:
    state: dataset
    discriminator_every: 0
model:
  actor_trains_trunk: true   # no discriminator trains the shared convolutions here, so the actor does
