# @package _global_
# learner=stable plus what a discriminator reward needs (the paper's D(written), or the paired
# D(state, written) of conditional_reward): without these the actor exploits a fixed D and saturates
# (BENCHMARKS.md).  `python train.py learner=stable_adversarial` (the paper's reward) or
# `python train.py +experiment=conditional_reward learner=stable_adversarial`.
defaults:
  - stable
recipe: stable_adversarial
algorithm:
  actor_critic:
    discriminator_every: 10    # the paper: 5 steps of Eq. 7 every 1,000 iterations; D then keeps judging
    discriminator_steps: 1     # what the robot writes now, not what it wrote 1,000 iterations ago
    invert_gradients: true     # Hausknecht & Stone 2016: a saturated sigmoid actor can come back
    logits_penalty: 0.01
  replay_buffer:
    rescore: true              # replayed writing is scored by the current D (stored scores go stale)
