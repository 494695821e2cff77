# Not in the paper: TorchRL's TD3 (torchrl.objectives.TD3Loss) on the sub-action env; shared settings in sac.yaml.
defaults:
  - sac
  - _self_

name: td3
actor_lr: 0.0001           # reading: the DDPG paper's actor rate, below the critic's (lr): at the critic's rate the actor
                           # outruns its critic and a tiny run's strokes collapse (tests/test_stock.py)
stock:
  sac: null
  td3:
    policy_noise: 0.1      # target smoothing noise, in action units of [0, 1] (0.2 of TD3's [-1, 1])
    noise_clip: 0.25       # (0.5 of [-1, 1])
    policy_delay: 2        # the actor and the targets every second update
    exploration_sigma: 0.1 # Gaussian exploration noise added to the actor's action
