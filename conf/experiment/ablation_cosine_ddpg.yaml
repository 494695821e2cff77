# @package _global_
# Section 4.3 ablation (Table 2, "DDPG method"): no GAN; the state is a data set image and the reward
# the cosine similarity between it and the written image (Eq. 11); the same critic and actor updates.
experiment: ablation_cosine_ddpg
algorithm:
  actor_critic:
    state: dataset
    reward: cosine
    discriminator_every: 0   # there is no discriminator to refresh (the trainer skips GAN pre-training)
model:
  actor_trains_trunk: true   # no discriminator trains the shared convolutions here, so the actor does
