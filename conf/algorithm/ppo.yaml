# Not in the paper: TorchRL's PPO (torchrl.objectives.ClipPPOLoss with GAE) on the sub-action env; shared settings
# in sac.yaml (its replay buffer, random frames and target networks are off-policy settings PPO does not use).
defaults:
  - sac
  - _self_

name: ppo
stock:
  episodes_per_batch: 4    # on-policy: each collection writes the batch four times over
  sac: null
  ppo:
    clip_epsilon: 0.2
    epochs: 4              # passes over each collection, in minibatches of sample_size
    gae_lambda: 0.95
    entropy_coeff: 0.001
    critic_coeff: 0.5
