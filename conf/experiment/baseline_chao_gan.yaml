# @package _global_
# Chao et al.'s GAN robot (section 4.4, Table 3): categorical waypoints, REINFORCE with a baseline,
# a WGAN discriminator on real vs written strokes.  conf/algorithm/chao_gan.yaml holds its readings.
defaults:
  - override /algorithm: chao_gan
experiment: baseline_chao_gan
