# @package _global_
# Behaviour cloning on the fitted waypoints of the training split (a reference with privileged labels).
defaults:
  - override /algorithm: supervised
experiment: supervised
model:
  actor_trains_trunk: true   # no discriminator trains the shared convolutions here, so the actor does
