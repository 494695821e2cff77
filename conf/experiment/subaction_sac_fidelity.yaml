# @package _global_
# Not in the paper: TorchRL's SAC (algorithm=sac) writing each stroke in 3 sub-actions (env.sub_actions; 1 and 6
# are one override away), paid by env=dense_fidelity (conf/env/dense_fidelity.yaml).
defaults:
  - override /algorithm: sac
  - override /env: dense_fidelity

experiment: subaction_sac_fidelity
env:
  sub_actions: 3
