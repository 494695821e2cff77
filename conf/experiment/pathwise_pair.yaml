# @package _global_
# As +experiment=pathwise with the paired discriminator D(state, written) of conditional_reward (its
# fakes include mismatched real pairs, GAN-CLS), so D asks for the stroke shown, not only its class.
defaults:
  - override /algorithm: pathwise
experiment: pathwise_pair
algorithm:
  pathwise:
    reward: pair
  gan:
    mismatch_fraction: 0.5
