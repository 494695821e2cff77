# Not in the paper, a reference: behaviour cloning of the actor on the waypoints fitted to each training
# stroke (python -m calligraphy.fit; StrokeDataset.fitted_waypoints, cached).  It uses per-stroke targets
# that the paper's method never has; no GAN, no critic, no reward.
defaults:
  - paper
  - _self_

name: supervised
gan:
  pretrain_iterations: 0   # no generator: the states are data set images
actor_critic:
  state: dataset
  reward: iou              # unused by the learner (the env's own reward of what the actor writes, logged)
  max_iterations: 3000     # the only stop
  discriminator_every: 0
exploration:
  type: none
fit:                       # the targets: python -m calligraphy.fit's settings (calligraphy/fit/optimise.py FitConfig)
  steps: 200
