# Not in the paper: the change of the canvas's IoU with the target over each step (a dense fidelity reward;
# its sum over the episode is the finished stroke's IoU, so it asks for what the terminal IoU asks).
defaults:
  - single_step
  - _self_

reward: iou
timing: dense
