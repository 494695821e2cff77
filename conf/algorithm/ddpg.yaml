# Not in the paper: TorchRL's DDPG (torchrl.objectives.DDPGLoss) on the sub-action env; shared settings in sac.yaml.
defaults:
  - sac
  - _self_

name: ddpg
stock:
  sac: null
  ddpg:
    exploration_sigma: 0.1 # Gaussian exploration noise added to the actor's action (reading: in place of OU)
