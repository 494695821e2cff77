# Not in the paper: the finished stroke's IoU with the target, paid at the last step alone (0 before it).
defaults:
  - single_step
  - _self_

reward: iou
timing: terminal
