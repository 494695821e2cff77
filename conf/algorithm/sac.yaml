# Not in the paper: TorchRL's own algorithms on the sub-action env (calligraphy/learners/stock.py), through its
# collector, replay buffer and loss modules, as TorchRL's sota-implementations drive them.  This file holds what
# the four share (td3, ddpg and ppo start from it); algorithm.stock.<name> holds each one's own settings.  The
# reward is the env's (env=dense_fidelity | terminal | subaction_gan); no GAN pre-training, no critic of Eq. 5.
defaults:
  - paper
  - _self_

name: sac
batch_size: 64             # strokes the env writes side by side (Table 1's batch)
lr: 0.0003                 # reading: the sota-implementations' Adam rate for SAC, TD3 and DDPG
actor_critic:
  max_iterations: 5000     # collections (the paper's 5,000 iterations of a 64-stroke batch: 320,000 strokes)
stock:
  episodes_per_batch: 1    # each collection writes every stroke of the env's batch once: batch_size x K frames
  sample_size: 256         # frames per update
  gamma: 1.0               # reading: an episode is K steps, undiscounted (the dense reward's return is the final IoU)
  off_policy:              # SAC, TD3 and DDPG (PPO: null)
    buffer_size: 20000     # frames kept (about 17 kB each at 32 x 32: 330 MB)
    init_random_frames: 2048  # frames of uniformly random actions before the first update
    updates_per_step: 1    # gradient updates per env step of batch_size strokes (K per collection)
    tau: 0.005             # target networks' soft update
  hidden: 256              # the encoder's and each head's hidden width
  discriminator_steps: 1   # env.reward=discriminator: D's WGAN steps per collection, on its canvases
  partial_strokes: oracle  # D's real partial strokes: oracle (the medians' waypoints, free) or fit (the fitted waypoints
                           # of the training split, python -m calligraphy.fit: closer to the data, cached after one fit)
  sac:
    alpha_init: 0.01       # reading: the starting temperature (learned from here); SAC's usual 0.2 over 18 action
                           # numbers outweighs an IoU reward of a few tenths, and the policy stays near uniform
    target_entropy: auto   # minus the action's size
exploration:
  type: none               # each algorithm explores its own way (SAC and PPO by sampling, TD3 and DDPG by Gaussian noise)
