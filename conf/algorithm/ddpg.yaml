# Not in the paper: TorchRL's DDPG (torchrl.objectives.DDPGLoss) on the sub-action env; shared settings in sac.yaml.
defaults:
  - sac
  - _self_

name: ddpg
actor_lr: 0.0001           # reading: the DDPG paper's actor rate, below the critic's (lr): at the critic's rate the actor
                           # outruns its critic and a tiny run's strokes collapse (tests/test_stock.py)
stock:
  sac: null
  ddpg:
    exploration_sigma: 0.1 # Gaussian exploration noise added to the actor's action (reading: in place of OU)
