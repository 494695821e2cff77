# @package _global_
# Not in the paper: TorchRL's SAC (algorithm=sac) writing each stroke in 3 sub-actions (env.sub_actions; 1 and 6
# are one override away), paid by env=subaction_gan (conf/env/subaction_gan.yaml).
defaults:
  - override /algorithm: sac
  - override /env: subaction_gan

experiment: subaction_sac_gan
env:
  sub_actions: 3
