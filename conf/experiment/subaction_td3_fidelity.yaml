# @package _global_
# Not in the paper: TorchRL's TD3 (algorithm=td3) writing each stroke in 3 sub-actions (env.sub_actions; 1 and 6
# are one override away), paid by env=dense_fidelity (conf/env/dense_fidelity.yaml).
defaults:
  - override /algorithm: td3
  - override /env: dense_fidelity

experiment: subaction_td3_fidelity
env:
  sub_actions: 3
