# Not in the paper: TorchRL's PPO (torchrl.objectives.ClipPPOLoss with GAE) on the sub-action env; shared settings
# in sac.yaml; its off_policy settings (replay buffer, random frames, target networks) are null here: PPO uses none.
defaults:
  - sac
  - _self_

name: ppo
stock:
  episodes_per_batch: 4    # on-policy: each collection writes the batch four times over
  off_policy: {buffer_size: null, init_random_frames: null, updates_per_step: null, tau: null}
  sac: null
  ppo:
    clip_epsilon: 0.2
    epochs: 4              # passes over each collection, in minibatches of sample_size
    gae_lambda: 0.95
    entropy_coeff: 0.001
    critic_coeff: 0.5
