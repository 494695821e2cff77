# Chao et al.'s GAN calligraphy robot (the paper's section 4.4 baseline; calligraphy/learners/chao.py).
# Table 1's shared values (batch, Adam lr, WGAN constraint) come from paper.yaml, so the comparison
# differs in the method alone.  Every reading below is a config value.
defaults:
  - paper
  - _self_

name: chao_gan
gan:
  pretrain_iterations: 0   # no generator: the states are data set images (Chao maps image -> actions)
actor_critic:
  state: dataset
  reward: discriminator    # D(written): a WGAN critic trained on real vs written strokes
  max_iterations: 2000     # the only stop (Eq. 8-10 watch a critic loss this method does not have). Reading:
                           # about the policy updates the paper's actor gets before its threshold stops it
                           # (1,200-1,900 here), so the comparison is at a similar number of updates
exploration:
  type: none               # the categorical policy explores by sampling its own distribution
chao:
  bins: [400, 400, 4]      # per waypoint x, y, z: 804 outputs (the paper's count; the split is a reading)
  baseline: batch_mean     # leave-one-out batch mean (unbiased, stateless); none: plain REINFORCE
  entropy_coef: 0.0        # reading: Chao et al. name no entropy bonus
  d_steps: 1               # discriminator steps (real vs written) per policy step
