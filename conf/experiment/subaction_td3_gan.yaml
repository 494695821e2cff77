# @package _global_
# Not in the paper: TorchRL's TD3 (algorithm=td3) writing each stroke in 3 sub-actions (env.sub_actions; 1 and 6
# are one override away), paid by env=subaction_gan (conf/env/subaction_gan.yaml).
defaults:
  - override /algorithm: td3
  - override /env: subaction_gan

experiment: subaction_td3_gan
env:
  sub_actions: 3
