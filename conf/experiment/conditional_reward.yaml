# @package _global_
# Beyond the paper (design.md 5): the paper's reward D(written) ignores the state, so nothing teaches the
# actor to write the stroke it is shown.  Here D judges the pair (state, written), real pairs being
# (x, x) as in Learning to Paint; its fakes include mismatched real pairs (x, x') (GAN-CLS), so it
# learns matching before the robot writes anything.  Everything else is the paper's method.
experiment: conditional_reward
algorithm:
  actor_critic:
    reward: paired_discriminator
  gan:
    mismatch_fraction: 0.5   # share of D's fakes that are mismatched real pairs (the rest (G(z), G(z)))
