# @package _global_
# Seconds on a CPU: every phase and schedule of Algorithm 1 runs, at toy sizes.  Any experiment runs
# at this budget with `budget=smoke`, e.g. `python train.py -m '+experiment=glob(*)' budget=smoke`.
data:
  max_per_class: 40
algorithm:
  batch_size: 16
  gan:
    pretrain_iterations: 10
  actor_critic:
    max_iterations: 30
    discriminator_every: 10
  exploration:
    reset_every: 8
  stop:
    lag: 5
    window: 2
    min_iterations: 20
model:
  generator_channels: [16, 8]
  discriminator_channels: [8, 16]
  discriminator_hidden: 32
  actor_hidden: 32
  critic_hidden: 32
run:
  log_every: 5
  images_every: 20
  checkpoint_every: 20
eval:
  samples_per_class: 20
